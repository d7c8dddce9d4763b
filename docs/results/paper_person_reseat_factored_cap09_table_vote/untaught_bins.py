"""The angle bins of a factored net's P(hold | lift) that no recorded force has taught:
an untaught bin's hold output is exactly 0.5 on any patch (its weights never moved from
the factored prior's).

    python docs/results/paper_person_reseat_factored_cap09_table_vote/untaught_bins.py CKPT...

Prints, per checkpoint, the bins (of ``num_angles``) whose hold is 0.5 on 64 random
patches.
"""

import sys

import numpy as np

from mixadv_ros.learning.checkpoints import load_checkpoint
from mixadv_ros.learning.policy import extract_patches


def untaught(path: str) -> list[int]:
    net = load_checkpoint(path).build_net().eval()
    if not net.factored:
        raise SystemExit(f"{path}: not a factored net")
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (224, 224, 3), dtype=np.uint8)
    centres = rng.uniform(40, 184, (64, 2))
    hold = net.predict(extract_patches(image, centres, net.patch_size), output="hold")
    return [int(b) for b in np.flatnonzero(np.all(hold == 0.5, axis=0))]


if __name__ == "__main__":
    for path in sys.argv[1:]:
        bins = untaught(path)
        print(f"{path}: {len(bins)} untaught bins {bins}")
