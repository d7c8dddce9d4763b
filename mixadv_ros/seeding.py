"""The run seed's random streams, one per role of an episode.

Lives at the bottom of the package (numpy only) because every layer seeds from it: the
in-process runner (``experiment``) and the nodes (``nodes``), which must draw exactly the
same numbers from the same run seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class EpisodeStreams:
    """One random stream per role, so that the ROS graph (a node per role, each seeded
    with its own stream) replays exactly what the in-process runner does.

    ``cell``: object poses (sim_bridge); ``policy``: candidate patches and exploration
    (grasp_planner); ``agent``: the second agent's forces (perturber); ``judge``: the
    ground-truth labels (sim only).
    """

    cell: np.random.Generator
    policy: np.random.Generator
    agent: np.random.Generator
    judge: np.random.Generator

    ROLES = ("cell", "policy", "agent", "judge")

    @classmethod
    def from_seed(cls, seed: int | list[int]) -> EpisodeStreams:
        return cls(*(np.random.default_rng(s) for s in role_seeds(seed)))


def role_seeds(seed: int | list[int]) -> list[np.random.SeedSequence]:
    """The seed sequences of the roles (``EpisodeStreams.ROLES`` order) for a run seed."""
    return np.random.SeedSequence(seed).spawn(len(EpisodeStreams.ROLES))
