"""RobotCell.slide: a guarded push moves a held object in the fingers, where the constant
help does not; bad settings are refused."""

import math

import numpy as np
import pytest

from mixadv_ros.cell.cell import ObjectPose, RobotCell
from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.cell.objects import resolve_object
from mixadv_ros.experiment.episodes import lifting_object_grasps

POSE = ObjectPose(0.0, 0.0, 0.0, 0.0)


def _off_centre_grasps(cell: RobotCell, count: int, min_arm: float = 0.03, seed: int = 1,
                       tries: int = 200):
    """Lifted random grasps on the bar with a lever arm >= ``min_arm`` (seeded)."""
    found = lifting_object_grasps(cell, "bar", POSE, np.random.default_rng(seed), count,
                                  lambda c: np.hypot(*c.lever_arm()) >= min_arm, tries)
    assert len(found) == count
    return found


def test_a_guarded_slide_moves_the_object_in_the_fingers_where_a_constant_help_does_not():
    cell = RobotCell(render=True)
    base = ForceRange().base * resolve_object("bar").force_scale
    slid = []
    for grasp in _off_centre_grasps(cell, 4):
        cell.reset("bar", pose=POSE)
        cell.grasp(*grasp)
        arm = np.hypot(*cell.lever_arm())
        towards = -cell.lever_arm() / arm
        constant = cell.perturb(0.8 * base * towards)  # the helper's strongest push
        if constant.withstood:
            assert np.hypot(*cell.lever_arm()) > arm - 0.005  # barely moves
        cell.reset("bar", pose=POSE)
        cell.grasp(*grasp)
        tilt = cell.object_tilt()
        outcome = cell.slide(towards, 3.0 * base, 0.75 * arm, ramp=3.0 * base)
        assert 0 < np.hypot(*outcome.force[:2]) <= 3.0 * base + 1e-9
        if outcome.withstood:
            slid.append((arm, np.hypot(*cell.lever_arm()), cell.object_tilt() - tilt))
            assert outcome.held_configuration is not None
    assert slid, "every slide snatched the bar"
    for before, after, _ in slid:
        assert after < 0.6 * before  # the grasp ends much nearer the centre of mass
    # ... but tipped over in the fingers: while the bar slides, the fingers' friction
    # has no torsion left to hold it level, and it pitches under its own weight.
    assert np.mean([tipped for *_, tipped in slid]) > 10.0


def test_a_supported_slide_carries_the_weight_while_the_object_slides():
    """With the whole weight carried the bar still slides towards the grasp and stays
    in the fingers."""
    cell = RobotCell(render=True)
    base = ForceRange().base * resolve_object("bar").force_scale
    (grasp,) = _off_centre_grasps(cell, 1)
    cell.reset("bar", pose=POSE)
    cell.grasp(*grasp)
    arm = np.hypot(*cell.lever_arm())
    outcome = cell.slide(-cell.lever_arm() / arm, 3.0 * base, 0.75 * arm, ramp=3.0 * base,
                         support=1.0)
    assert outcome.withstood and np.hypot(*cell.lever_arm()) < arm
    cell.close()
    cell.close()


def test_a_levelling_hand_keeps_the_sliding_object_from_tipping_over():
    """The same supported slides with and without a hand that holds the bar upright:
    where both keep the bar, the levelled one leaves it less tipped in the fingers."""
    cell = RobotCell(render=True)
    base = ForceRange().base * resolve_object("bar").force_scale
    tipped = []
    for grasp in _off_centre_grasps(cell, 4):
        tilts = []
        for level in (False, True):
            cell.reset("bar", pose=POSE)
            cell.grasp(*grasp)
            arm = np.hypot(*cell.lever_arm())
            before = cell.object_tilt()
            outcome = cell.slide(-cell.lever_arm() / arm, 3.0 * base, 0.75 * arm,
                                 ramp=3.0 * base, support=1.0, level=level)
            tilts.append(cell.object_tilt() - before if outcome.withstood else None)
        if None not in tilts:
            tipped.append(tilts)
    assert tipped, "the bar was snatched in every pair"
    assert np.mean([levelled - plain for plain, levelled in tipped]) < -10.0
    cell.close()


def test_slide_refuses_bad_settings_and_needs_a_held_object():
    cell = RobotCell(render=True)
    (grasp,) = _off_centre_grasps(cell, 1)
    cell.reset("bar", pose=POSE)
    cell.grasp(*grasp)
    for kwargs, match in (({"direction": (0.0, 0.0)}, "direction"),
                          ({"direction": (math.nan, 1.0)}, "direction"),
                          ({"max_force": -1.0}, "max_force"),
                          ({"shift": math.inf}, "shift"),
                          ({"max_duration": -0.1}, "max_duration"),
                          ({"support": 1.5}, "support"),
                          ({"support": math.nan}, "support"),
                          ({"level": 1}, "level")):
        args = {"direction": (1.0, 0.0), "max_force": 5.0, "shift": 0.01} | kwargs
        with pytest.raises(ValueError, match=match):
            cell.slide(**args)
    cell.reset("bar", pose=POSE)
    with pytest.raises(RuntimeError, match="held object"):
        cell.slide((1.0, 0.0), 5.0, 0.01)
    cell.close()
