"""Rewards of the grasping game (paper Eq. 2 and Eq. 4) and the CNN's training target.

Eq. 2:  r = R^R(s, a^R, s+) - alpha * R^A(s+, a^adv, s++)

with R^R = +1 when the robot lifts the object from the ground and -1 otherwise, and
R^A = 1 when the second agent snatches the object out of the gripper and 0 when the
force fails. For alpha = 1 this is Eq. 4: -1 failed grasp, +1 lifted and held, 0 lifted
but snatched.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Range of r that the training target maps onto (0, 1); alpha in [0, 2] stays inside.
REWARD_MIN = -1.0
REWARD_MAX = 1.0
ALPHA_MAX = REWARD_MAX - REWARD_MIN


@dataclass(frozen=True)
class Reward:
    """The reward r of one episode, with its parts."""

    # r = R^R - alpha * R^A.
    total: float
    # R^R: +1 lifted from the ground (pre-success), -1 failed grasp.
    grasp_term: float
    # R^A: 1 snatched by the second agent, 0 held (or no force applied).
    adversary_term: float
    # alpha, the trade-off between lifting and withstanding the force.
    alpha: float


def _check_bool(name: str, value: object) -> None:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a bool, got {value!r}")


def robot_reward(pre_success: bool, snatched: bool | None, alpha: float = 1.0) -> Reward:
    """Reward r of Eq. 2 for one episode.

    Parameters
    ----------
    pre_success
        The robot lifted the object from the ground (s+ is not terminal).
    snatched
        The second agent's force removed the object from the gripper (s++ terminal).
        ``None`` when no force was applied: always for a failed grasp, and for lifts in
        the initialisation stage that optimises R^R only. A failed grasp cannot be
        snatched.
    alpha
        alpha of Eq. 2, in [0, 2] so that r stays in [-1, 1] (see :func:`reward_to_target`).

    Returns
    -------
    Reward
        For alpha = 1 (Eq. 4): -1 failed grasp, +1 held against the force, 0 snatched.
    """
    _check_bool("pre_success", pre_success)
    if snatched is not None:
        _check_bool("snatched", snatched)
    if isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or np.isnan(alpha):
        raise ValueError(f"alpha must be a number, got {alpha!r}")
    if not 0.0 <= alpha <= ALPHA_MAX:
        raise ValueError(
            f"alpha must be in [0, {ALPHA_MAX:g}] so that r stays in "
            f"[{REWARD_MIN:g}, {REWARD_MAX:g}], got {alpha!r}"
        )
    if not pre_success and snatched:
        raise ValueError("snatched=True with pre_success=False: a failed grasp holds nothing")
    grasp_term = REWARD_MAX if pre_success else REWARD_MIN
    adversary_term = 1.0 if snatched else 0.0
    return Reward(
        total=grasp_term - alpha * adversary_term,
        grasp_term=grasp_term,
        adversary_term=adversary_term,
        alpha=float(alpha),
    )


def reward_to_target(reward: float) -> float:
    """Training target in [0, 1] of a reward r in [-1, 1] for the CNN's BCE loss.

    The map is affine, ``target = (r + 1) / 2``: -1 (failed) -> 0, 0 (snatched) -> 0.5,
    +1 (held) -> 1. Being affine and increasing, it keeps the order of rewards, so the
    sigmoid response p of the CNN reads back as a predicted reward ``2 p - 1``
    (:func:`target_to_reward`), and comparing p compares predicted rewards. With
    R^R only (initialisation) the target is the plain grasp-success label 0/1.
    """
    value = float(reward)
    if not REWARD_MIN <= value <= REWARD_MAX:
        raise ValueError(
            f"reward {reward!r} is outside [{REWARD_MIN:g}, {REWARD_MAX:g}]; "
            "alpha > 2 is not representable as a (0, 1) target"
        )
    return (value - REWARD_MIN) / (REWARD_MAX - REWARD_MIN)


def target_to_reward(target: float | np.ndarray) -> float | np.ndarray:
    """Inverse of :func:`reward_to_target`: a CNN response p in [0, 1] -> reward 2 p - 1."""
    values = np.asarray(target, dtype=np.float64)
    bad = ~np.isfinite(values) | (values < 0.0) | (values > 1.0)
    if np.any(bad):
        raise ValueError(f"targets must lie in [0, 1], got {values[bad].ravel()[:5]}")
    rewards = REWARD_MIN + values * (REWARD_MAX - REWARD_MIN)
    return float(rewards) if rewards.ndim == 0 else rewards
