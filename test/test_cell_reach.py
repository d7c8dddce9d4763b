"""RobotCell.grasp_can_touch_object: a grasp it rules out misses in the physics, and a
ground-truth map that skips such grasps is the map that simulates them all."""

import math
from dataclasses import replace

import numpy as np
import pytest

from mixadv_ros.cell import ObjectPose
from mixadv_ros.cell.cell import GraspFailure, RobotCell
from mixadv_ros.cell.objects import PAPER_OBJECTS
from mixadv_ros.cell.robustness import MapConfig, compute_map

POSE = ObjectPose(0.01, -0.02, 0.0, 0.4)


@pytest.mark.parametrize("obj", PAPER_OBJECTS)
def test_a_grasp_ruled_out_near_the_bound_closes_on_nothing(obj):
    cell = RobotCell(render=False)
    cell.reset(obj, pose=POSE)
    rng = np.random.default_rng(7)
    size = cell.config.image_size
    near, reachable = [], 0
    while len(near) < 12:
        u, v = rng.uniform(0, size - 1, 2)
        theta = float(rng.uniform(0, math.pi))
        if cell.grasp_can_touch_object(u, v, theta):
            reachable += 1
        elif cell.grasp_can_touch_object(u, v, theta, clearance=0.02):
            near.append((u, v, theta))  # ruled out, but within 2 cm of the bound
    assert reachable > 0
    for u, v, theta in near:
        cell.reset(obj, pose=POSE)
        before = cell.object_pose()
        outcome = cell.grasp(u, v, theta)
        after = cell.object_pose()
        assert not outcome.pre_success and outcome.failure is GraspFailure.MISSED, (u, v, theta)
        assert math.dist((before.x, before.y), (after.x, after.y)) < 1e-4


def test_grasps_on_the_object_are_not_ruled_out():
    cell = RobotCell(render=False)
    cell.reset("bar", pose=POSE)
    u, v = cell.camera.world_to_pixel(POSE.x, POSE.y, cell.config.grasp_plane)
    assert all(cell.grasp_can_touch_object(u, v, t) for t in np.linspace(0, math.pi, 7))
    with pytest.raises(ValueError, match="finite"):
        cell.grasp_can_touch_object(float("nan"), v, 0.0)


def test_the_map_that_skips_out_of_reach_trials_is_the_full_map():
    config = MapConfig(grid_step=25, trials=3, seed=5)
    fast = compute_map("t_shape", POSE, config, workers=1, progress=False)
    full = compute_map("t_shape", POSE, replace(config, skip_out_of_reach=False), workers=1,
                       progress=False)
    assert np.array_equal(fast.grid_scores, full.grid_scores)
    assert fast.grid_scores.max() > 0.0
    assert full.skipped_trials == 0 and fast.skipped_trials > fast.grid_scores.size  # most
