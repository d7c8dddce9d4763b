"""Initialise W on R^R only, as its own command with its own checkpoint.

The paper starts from weights pre-trained by Pinto et al.; no weights can be downloaded
here, so the prior comes from self-supervised grasping in the cell: random grasps on the
object (the exploration rule), reward +1 lifted / -1 failed, then gradient steps. The
checkpoint is what the learner and grasp planner nodes take as ``initial_weights``.

    python -m mixadv_ros.experiment.pretrain --object bar --out out/prior_bar.safetensors
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import time
from pathlib import Path

import torch

from mixadv_ros.cell.cell import RobotCell
from mixadv_ros.cell.objects import resolve_object
from mixadv_ros.experiment.protocol import ExperimentConfig, pretrain_prior
from mixadv_ros.learning.algorithm import Learner, LearnerConfig
from mixadv_ros.learning.checkpoints import save_checkpoint
from mixadv_ros.learning.grasp_net import REWARD_MODELS, GraspNet, configure_cpu
from mixadv_ros.learning.policy import GraspPolicy, GraspPolicyConfig
from mixadv_ros.seeding import EpisodeStreams

log = logging.getLogger(__name__)


def pretrain(obj: str, episodes: int, updates: int, seed: int, out: Path,
             config: ExperimentConfig | None = None, patch_size: int = 0,
             input_pool: int = 0, reward_model: str = "") -> Path:
    """Run the R^R initialisation for ``obj`` and write the prior checkpoint.
    ``patch_size``: the CNN's grasp patch in px (0: ``config.net``'s, 64 px);
    ``input_pool``: ``GraspNetConfig.input_pool`` (0: ``config.net``'s, 1);
    ``reward_model``: ``GraspNetConfig.reward_model`` ("": ``config.net``'s, direct; a
    factored prior learns P(lift) only)."""
    config = config or ExperimentConfig()
    net = config.net.resized(patch_size, input_pool)
    if reward_model:  # a factored net combines at the config's alpha (ExperimentConfig)
        net = dataclasses.replace(net, reward_model=reward_model)
    config = dataclasses.replace(config, net=net)
    torch.manual_seed(seed)
    configure_cpu(1)
    net = GraspNet(config.net)
    learner = Learner(net, LearnerConfig(kind="baseline", seed=seed, alpha=config.alpha))
    cell = RobotCell(render=True)
    policy = GraspPolicy(net, GraspPolicyConfig(num_patches=config.num_patches))
    start = time.perf_counter()
    lifted = pretrain_prior(learner, cell, obj, policy, EpisodeStreams.from_seed(seed),
                            episodes, updates, resolve_object(obj).force_scale)
    cell.close()
    log.info("%s: %d random grasps (%d lifted), %d updates in %.0f s", obj, episodes, lifted,
             updates, time.perf_counter() - start)
    out.parent.mkdir(parents=True, exist_ok=True)
    return save_checkpoint(out, net, iteration=0, learner_kind="prior", seed=seed)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--object", default="bar", help="built-in object or MJCF path")
    parser.add_argument("--episodes", type=int, default=ExperimentConfig.pretrain_episodes)
    parser.add_argument("--updates", type=int, default=ExperimentConfig.pretrain_updates)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--patch-size", type=int, default=0, metavar="PX",
                        help="side of the CNN's grasp patch (0: the default, 64 px)")
    parser.add_argument("--input-pool", type=int, default=0, metavar="K",
                        help="average the patch K x K before conv1 (0: the default, 1 = none)")
    parser.add_argument("--reward-model", choices=REWARD_MODELS, default="",
                        help="how the CNN predicts R (default direct; factored: P(lift) x "
                             "P(hold | lift), the prior learning P(lift))")
    parser.add_argument("--out", type=Path, default=Path("out/prior.safetensors"))
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    resolve_object(args.object)
    for name in ("patch_size", "input_pool"):
        if getattr(args, name) < 0:
            parser.error(f"--{name.replace('_', '-')}: must be >= 0, got {getattr(args, name)}")
    try:
        pretrain(args.object, args.episodes, args.updates, args.seed, args.out,
                 patch_size=args.patch_size, input_pool=args.input_pool,
                 reward_model=args.reward_model)
    except ValueError as error:  # a patch the net's layers cannot take
        parser.error(f"--patch-size / --input-pool: {error}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
