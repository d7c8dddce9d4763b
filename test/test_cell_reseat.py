"""RobotCell.reseat: a second hand slides a held object through the fingers towards its
centre of mass and sets it upright; the grasp it leaves is more robust in the hand. The
hand is off otherwise (no constraint), and bad settings are refused."""

import mujoco
import numpy as np
import pytest
from test_cell_slide import POSE, _off_centre_grasps

from mixadv_ros.cell.cell import RobotCell
from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.cell.objects import resolve_object
from mixadv_ros.experiment.episodes import in_hand_robustness, lifting_object_grasps


def _weld_rows(cell: RobotCell) -> int:
    data, weld = cell.data, cell._cell.helper_weld
    rows = (data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY) \
        & (data.efc_id[: data.nefc] == weld)
    return int(rows.sum())


def _bar_grasps(cell: RobotCell, count: int):
    return _off_centre_grasps(cell, count, min_arm=0.035, seed=2, tries=300)


def test_the_helper_hand_is_off_unless_it_reseats():
    cell = RobotCell(render=True)
    cell.reset("bar", pose=POSE)
    weld = cell._cell.helper_weld
    assert cell.data.eq_active[weld] == 0
    (grasp,) = _bar_grasps(cell, 1)
    cell.reset("bar", pose=POSE)
    cell.grasp(*grasp)
    assert _weld_rows(cell) == 0
    cell.reseat()
    assert cell.data.eq_active[weld] == 0  # let go again
    mujoco.mj_forward(cell.model, cell.data)
    assert _weld_rows(cell) == 0
    cell.close()


def test_a_reseat_moves_the_grasp_towards_the_centre_of_mass_and_makes_it_more_robust():
    """Bar grasps >= 3.5 cm off the centre of mass: the hand keeps every one in the
    fingers, ends nearer the centre of mass and less tipped, and the grasps it leaves
    withstand the paper's random forces more often, in the hand (common random numbers:
    the same forces before and after)."""
    cell = RobotCell(render=True)
    scale = resolve_object("bar").force_scale
    before, after = [], []
    for k, grasp in enumerate(_bar_grasps(cell, 3)):
        cell.reset("bar", pose=POSE)
        cell.grasp(*grasp)
        arm, tilt = np.hypot(*cell.lever_arm()), cell.object_tilt()
        before.append(in_hand_robustness(cell, ForceRange(), scale, 4, seed=k))
        outcome = cell.reseat()
        assert outcome.withstood and outcome.held_configuration is not None
        assert np.hypot(*cell.lever_arm()) < 0.6 * arm
        assert cell.object_tilt() < tilt
        assert np.hypot(*outcome.force[:2]) > 0  # it pulled against the pads' friction
        after.append(in_hand_robustness(cell, ForceRange(), scale, 4, seed=k))
    assert np.mean(after) > np.mean(before)
    cell.close()


def test_a_reseat_is_refused_without_a_held_object_or_with_bad_settings():
    cell = RobotCell(render=False)
    cell.reset("bar", pose=POSE)
    with pytest.raises(RuntimeError, match="held object"):
        cell.reseat()
    for bad in ({"keep": -0.1}, {"keep": 1.5}, {"speed": 0.0}, {"speed": float("nan")},
                {"hold": -1.0}):
        with pytest.raises(ValueError, match="reseat"):
            cell.reseat(**bad)
    cell.close()


def _near_centre_grasps(cell: RobotCell, count: int):
    """Lifted bar grasps within 1.5 cm of the centre of mass (robust ones, as the person
    attacks them; seeded)."""
    found = lifting_object_grasps(cell, "bar", POSE, np.random.default_rng(5), count,
                                  lambda c: np.hypot(*c.lever_arm()) < 0.015, 300)
    assert len(found) == count
    return found


def test_a_pull_moves_the_grasp_away_from_the_centre_of_mass_along_the_pads():
    """The second hand's attack: pulled along the lever arm, the held bar slides about the
    pull's length through the fingers, the grasp ends further from the centre of mass, the
    hand lets go, and the hand is off again; the pull takes force against the pads."""
    cell = RobotCell(render=True)
    held = 0
    for grasp in _near_centre_grasps(cell, 3):
        cell.reset("bar", pose=POSE)
        cell.grasp(*grasp)
        arm = cell.lever_arm()
        yaw = cell.data.qpos[cell._cell.hand_qpos[3]]
        pads = np.array([-np.sin(yaw), np.cos(yaw)])
        away = pads * np.sign(pads @ arm if abs(pads @ arm) > 1e-6 else 1.0)
        outcome = cell.pull_through(away, shift=0.03)
        assert cell.data.eq_active[cell._cell.helper_weld] == 0 and _weld_rows(cell) == 0
        if not outcome.withstood:
            continue
        held += 1
        moved = cell.lever_arm() - arm
        assert 0.02 < float(moved @ away) < 0.04  # the centre of mass went the pull's way
        assert np.hypot(*cell.lever_arm()) > np.hypot(*arm) + 0.015
        assert np.hypot(*outcome.force[:2]) > 0
    assert held >= 2  # the fingers keep most pulled bars (the screen: 13 % snatched)
    cell.close()


def test_a_pull_is_refused_without_a_held_object_or_with_bad_settings():
    cell = RobotCell(render=False)
    cell.reset("bar", pose=POSE)
    with pytest.raises(RuntimeError, match="held object"):
        cell.pull_through((1.0, 0.0))
    for bad in ({"direction": (float("nan"), 0.0)}, {"direction": (1.0, 0.0, 0.0)},
                {"direction": (1.0, 0.0), "shift": -0.01},
                {"direction": (1.0, 0.0), "speed": 0.0},
                {"direction": (1.0, 0.0), "hold": float("inf")}):
        with pytest.raises(ValueError, match="pull_through"):
            cell.pull_through(**bad)
    cell.close()
