"""Rewards of Eq. 2 / Eq. 4 and the training-target mapping."""

import pytest

from mixadv_ros.learning.rewards import (
    Reward,
    reward_to_target,
    robot_reward,
    target_to_reward,
)


@pytest.mark.parametrize(
    ("pre_success", "snatched", "total", "grasp_term", "adversary_term"),
    [
        (False, None, -1.0, -1.0, 0.0),  # failed grasp
        (True, False, 1.0, 1.0, 0.0),  # lifted and held against the force
        (True, True, 0.0, 1.0, 1.0),  # lifted but snatched
        (True, None, 1.0, 1.0, 0.0),  # lifted, no force applied (R^R only)
    ],
)
def test_eq4_table_for_alpha_one(
    pre_success: bool, snatched: bool | None, total: float, grasp_term: float, adversary_term: float
) -> None:
    assert robot_reward(pre_success, snatched) == Reward(total, grasp_term, adversary_term, 1.0)


@pytest.mark.parametrize(("alpha", "snatched_total"), [(0.5, 0.5), (0.0, 1.0), (2.0, -1.0)])
def test_eq2_with_other_alpha(alpha: float, snatched_total: float) -> None:
    assert robot_reward(True, True, alpha).total == pytest.approx(snatched_total)
    assert robot_reward(True, False, alpha).total == 1.0
    assert robot_reward(False, None, alpha).total == -1.0


def test_reward_refuses_inconsistent_input() -> None:
    with pytest.raises(ValueError, match="a failed grasp holds nothing"):
        robot_reward(False, True)
    with pytest.raises(ValueError, match="alpha must be in"):
        robot_reward(True, True, alpha=3.0)
    with pytest.raises(ValueError, match="alpha must be in"):
        robot_reward(True, True, alpha=-0.1)
    with pytest.raises(ValueError, match="pre_success must be a bool"):
        robot_reward(1.0, None)  # type: ignore[arg-type]


@pytest.mark.parametrize(("reward", "target"), [(-1.0, 0.0), (0.0, 0.5), (1.0, 1.0), (0.5, 0.75)])
def test_reward_to_target_and_back(reward: float, target: float) -> None:
    assert reward_to_target(reward) == target
    assert target_to_reward(target) == reward


def test_target_mapping_refuses_out_of_range() -> None:
    with pytest.raises(ValueError, match="outside \\[-1, 1\\]"):
        reward_to_target(-2.0)
    with pytest.raises(ValueError, match="must lie in \\[0, 1\\]"):
        target_to_reward(1.5)
