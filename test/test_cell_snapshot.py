"""RobotCell.snapshot / restore: stepping on from a restored instant is bit for bit what
simulating up to it again gives, so the ground-truth labels may grasp once per
configuration (experiment.episodes.configuration_robustness)."""

import numpy as np
import pytest

from mixadv_ros.cell.camera import GraspPose
from mixadv_ros.cell.cell import ObjectPose, RobotCell
from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.cell.robustness import score_grasp
from mixadv_ros.experiment.episodes import (
    configuration_robustness,
    in_hand_robustness,
    lifting_object_grasps,
)

POSE = ObjectPose(0.01, -0.01, 0.0, 0.3)


def _lifting_grasp(cell: RobotCell, obj: str) -> tuple[float, float, float]:
    """A seeded random grasp on the object (foreground pixel) that lifts it."""
    (grasp,) = lifting_object_grasps(cell, obj, POSE, np.random.default_rng(0), 1,
                                     max_tries=100)
    return grasp


def test_a_restored_cell_steps_on_exactly_as_a_fresh_simulation():
    cell = RobotCell(render=True)
    grasp = _lifting_grasp(cell, "bar")
    pushes = [((1.0, -0.5), None), ("inward", 9.0), ((-60.0, 20.0), None)]
    fresh = []
    for force, magnitude in pushes:  # reset, grasp and push, every time from scratch
        cell.reset("bar", pose=POSE)
        cell.grasp(*grasp)
        outcome = cell.perturb(force, magnitude)
        fresh.append((outcome.withstood, cell.data.qpos.copy(), cell.data.time))
    cell.reset("bar", pose=POSE)
    cell.grasp(*grasp)
    lifted = cell.snapshot()
    for (force, magnitude), (withstood, qpos, time) in zip(pushes, fresh, strict=True):
        cell.restore(lifted)
        outcome = cell.perturb(force, magnitude)
        assert outcome.withstood == withstood
        np.testing.assert_array_equal(cell.data.qpos, qpos)
        assert cell.data.time == time
    assert {w for w, _, _ in fresh} == {True, False}  # a push it withstood, one it did not
    cell.close()


def test_configuration_robustness_equals_full_trials():
    cell, judge = RobotCell(render=True), RobotCell(render=False)
    scale = 2.0  # strong enough that some trials snatch
    for obj in ("bar", "t_shape"):
        lifting = _lifting_grasp(cell, obj)
        cell.reset(obj, pose=POSE)  # the episode cell: its initial pose is the reset pose
        for u, v, theta in (lifting, (5.0, 5.0, 0.0)):  # one that lifts, one that misses
            grasp = GraspPose(u, v, theta)
            fast = configuration_robustness(judge, obj, cell, grasp, ForceRange(), scale, 6, 7)
            rng = np.random.default_rng(7)
            full = np.mean([score_grasp(judge, obj, cell.initial_pose, u, v, theta,
                                        ForceRange(), rng, scale) for _ in range(6)])
            assert fast == full, (obj, grasp)
    cell.close()
    judge.close()


def test_in_hand_robustness_pushes_the_held_object_from_now_and_leaves_it_so():
    cell = RobotCell(render=True)
    grasp = _lifting_grasp(cell, "bar")
    scale = 2.0
    cell.reset("bar", pose=POSE)
    cell.grasp(*grasp)
    cell.perturb((0.0, 3.0))  # some history in the hand: the state it is scored from
    before = cell.data.qpos.copy()
    score = in_hand_robustness(cell, ForceRange(), scale, 6, 11)
    np.testing.assert_array_equal(cell.data.qpos, before)  # left as it was
    assert in_hand_robustness(cell, ForceRange(), scale, 6, 11) == score  # same forces
    now, rng, scores = cell.snapshot(), np.random.default_rng(11), []
    for _ in range(6):  # the same pushes by hand, each from this instant
        direction, magnitude = ForceRange().sample(rng, scale)
        scores.append(1.0 if cell.perturb(direction, magnitude).withstood else 0.5)
        cell.restore(now)
    assert score == np.mean(scores) and 0.5 <= score <= 1.0
    cell.reset("bar", pose=POSE)
    cell.grasp(5.0, 5.0, 0.0)  # misses: nothing held
    assert in_hand_robustness(cell, ForceRange(), scale, 6, 11) == 0.0
    cell.close()


def test_restore_refuses_a_snapshot_of_another_object():
    cell = RobotCell(render=False)
    cell.reset("bar", pose=POSE)
    snap = cell.snapshot()
    cell.reset("t_shape", pose=POSE)
    with pytest.raises(ValueError, match="same object"):
        cell.restore(snap)
    with pytest.raises(ValueError, match="same object"):
        cell.restore("not a snapshot")
    cell.close()
