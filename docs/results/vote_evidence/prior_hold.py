"""Is a factored R^R prior's P(hold | lift) output flat? (the refusal in Learner.vote_with)

    python docs/results/vote_evidence/prior_hold.py OUT/RUN/*_prior.safetensors

For each prior checkpoint (the protocol writes ``<object>_seed<k>_prior.safetensors`` into
its ``--out`` folder), ``GraspNet.output_scale`` of each output (the largest absolute weight or
bias of its rows of the last layer), and ``GraspNet.output_is_flat`` of the hold output.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))
from mixadv_ros.learning.checkpoints import load_checkpoint  # noqa: E402


def main(paths: list[str]) -> None:
    print("| prior | largest lift row | largest hold row | hold output flat |")
    print("|---|---|---|---|")
    for path in paths:
        net = load_checkpoint(path).build_net()
        print(f"| {Path(path).name} | {net.output_scale('lift'):.3g} | "
              f"{net.output_scale('hold'):.3g} | "
              f"{net.output_is_flat('hold')} |")


if __name__ == "__main__":
    main(sys.argv[1:])
