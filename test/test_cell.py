"""The robot cell's scenes, episodes and physics outcomes."""

import math

import mujoco
import numpy as np
import pytest

from mixadv_ros.cell import (
    PAPER_OBJECTS,
    CellConfig,
    Direction,
    GraspFailure,
    ObjectPose,
    RobotCell,
    SceneParameters,
)
from mixadv_ros.cell.cell import force_vector

CENTRED = ObjectPose(0.0, 0.0, 0.0, 0.0)
ACROSS = math.pi / 2  # closing axis across a bar lying along x


@pytest.fixture(scope="module")
def cell():
    c = RobotCell(render=False)
    yield c
    c.close()


def _grasp_world(cell, x, y, theta):
    u, v = cell.camera.world_to_pixel(x, y, cell.config.grasp_plane)
    return cell.grasp(u, v, theta)


@pytest.mark.parametrize("name", PAPER_OBJECTS)
def test_every_scene_compiles_and_steps_one_second_without_warnings(cell, name):
    cell.reset(name, seed=1)
    model, data = cell.model, cell.data
    mujoco.mj_step(model, data, int(round(1.0 / model.opt.timestep)))
    assert all(w.number == 0 for w in data.warning), [w.number for w in data.warning]
    assert np.all(np.isfinite(data.qpos))
    pose = cell.object_pose()
    assert abs(pose.z - cell.initial_pose.z) < 2e-3  # resting, not sinking or jumping


def test_rendering_is_deterministic_for_a_seed():
    a, b = RobotCell(render=True), RobotCell(render=True)
    image_a = a.reset("t_shape", seed=7)
    image_b = b.reset("t_shape", seed=7)
    assert image_a.shape == (285, 285, 3) and image_a.dtype == np.uint8
    assert np.array_equal(image_a, image_b)
    assert not np.array_equal(image_a, a.reset("t_shape", seed=8))
    a.close()
    b.close()


def test_random_pose_stays_in_the_configured_range(cell):
    cfg = cell.config
    for seed in range(20):
        cell.reset("bar", seed=seed)
        pose = cell.initial_pose
        assert abs(pose.x) <= cfg.position_range + 1e-3 and abs(pose.y) <= cfg.position_range + 1e-3
        assert abs(pose.yaw) <= cfg.yaw_range + 1e-3


def test_centred_grasp_lifts_the_bar(cell):
    cell.reset("bar", pose=CENTRED)
    assert cell.object_tilt() == pytest.approx(0.0, abs=0.5)  # lying on the table
    outcome = _grasp_world(cell, 0.0, 0.0, ACROSS)
    assert cell.object_tilt() < 3.0  # held at its centre of mass: stays level
    assert outcome.pre_success and outcome.failure is None
    assert outcome.lift > cell.config.lift_height
    held = outcome.held_configuration
    u, v = cell.camera.world_to_pixel(0.0, 0.0, cell.config.grasp_plane)
    on_table = cell.held_grasp_on_table()
    assert (on_table.u, on_table.v) == pytest.approx((u, v), abs=3.0)
    assert held.theta == pytest.approx(ACROSS, abs=0.05)


def test_grasp_beside_the_object_fails(cell):
    cell.reset("bar", pose=CENTRED)
    outcome = _grasp_world(cell, 0.0, 0.12, ACROSS)
    assert not outcome.pre_success and outcome.failure is GraspFailure.MISSED
    assert outcome.held_configuration is None
    with pytest.raises(RuntimeError, match="held object"):
        cell.perturb("left", 5.0)


def test_grasp_along_a_long_bar_does_not_lift_it(cell):
    cell.reset("bar", pose=CENTRED)
    assert not _grasp_world(cell, 0.0, 0.0, 0.0).pre_success


def test_strong_force_snatches_and_weak_force_does_not(cell):
    cell.reset("bar", pose=CENTRED)
    assert _grasp_world(cell, 0.06, 0.0, ACROSS).pre_success
    weak = cell.perturb(Direction.INWARD, 1.0)
    assert weak.withstood and weak.held_configuration is not None
    cell.reset("bar", pose=CENTRED)
    assert _grasp_world(cell, 0.06, 0.0, ACROSS).pre_success
    strong = cell.perturb(Direction.INWARD, 40.0)
    assert not strong.withstood and strong.held_configuration is None
    assert np.allclose(strong.force, [0.0, 40.0, 0.0])
    assert cell.object_pose().z < 0.1  # it fell back towards the table


def test_off_centre_grasp_is_less_robust_than_a_centred_one(cell):
    """Robustness comes from torque about the grasp: the same force keeps a centred
    grasp and snatches one far from the centre of mass."""
    held = {}
    for offset in (0.0, 0.09):
        wins = 0
        for direction in Direction:
            cell.reset("bar", pose=CENTRED)
            assert _grasp_world(cell, offset, 0.0, ACROSS).pre_success
            wins += cell.perturb(direction, 9.0).withstood
        held[offset] = wins
    assert held[0.0] == 4 and held[0.09] <= 2, held


def test_images_of_an_episode(cell):
    rcell = RobotCell(render=True)
    s = rcell.reset("bar", pose=CENTRED)
    outcome = _grasp_world(rcell, 0.0, 0.0, ACROSS)
    s_plus = outcome.image
    s_plus_plus = rcell.perturb("right", 2.0).image
    for image in (s, s_plus, s_plus_plus):
        assert image.shape == (285, 285, 3)
    red = [((im[..., 0] > 150) & (im[..., 1] < 100)).sum() for im in (s, s_plus)]
    assert red[1] > red[0] * 1.2  # the lifted bar is closer to the camera: it looks larger
    rcell.close()


def test_user_object_from_mjcf(cell, tmp_path):
    path = tmp_path / "block.xml"
    path.write_text(
        '<mujoco><worldbody><body name="object">'
        '<geom type="box" size="0.02 0.05 0.02" pos="0 0 0.02" mass="0.2"/>'
        "</body></worldbody></mujoco>"
    )
    cell.reset(str(path), pose=CENTRED)
    assert _grasp_world(cell, 0.0, 0.0, 0.0).pre_success


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda c: c.grasp(float("nan"), 100.0, 0.0), "finite"),
        (lambda c: c.grasp(100.0, 100.0, float("inf")), "finite"),
        (lambda c: c.grasp(400.0, 100.0, 0.0), "outside the workspace"),
        (lambda c: c.grasp(-3.0, 100.0, 0.0), "outside the workspace"),
    ],
)
def test_bad_grasps_raise_value_error(cell, call, message):
    cell.reset("bar", pose=CENTRED)
    with pytest.raises(ValueError, match=message):
        call(cell)


def test_bad_forces_raise_value_error(cell):
    cell.reset("bar", pose=CENTRED)
    assert _grasp_world(cell, 0.0, 0.0, ACROSS).pre_success
    with pytest.raises(ValueError, match="magnitude must be >= 0"):
        cell.perturb("left", -1.0)
    with pytest.raises(ValueError, match="finite"):
        cell.perturb("left", float("nan"))
    with pytest.raises(ValueError, match="unknown force direction"):
        cell.perturb("upward", 1.0)
    assert cell.perturb("left", 1.0).withstood  # the bad calls changed nothing


def test_unknown_and_malformed_objects(cell, tmp_path):
    with pytest.raises(ValueError, match="unknown object 'teapot'"):
        cell.reset("teapot")
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody><body name='object'><geom type=")
    with pytest.raises(ValueError, match="malformed MJCF"):
        cell.reset(str(broken))
    nobody = tmp_path / "nobody.xml"
    nobody.write_text("<mujoco><worldbody><geom size='.01'/></worldbody></mujoco>")
    with pytest.raises(ValueError, match="no body in its worldbody"):
        cell.reset(str(nobody))


def test_bad_configuration_is_refused():
    with pytest.raises(ValueError, match="lift_height"):
        CellConfig(lift_height=0.5, lift_target=0.4)
    with pytest.raises(ValueError, match="grip_force"):
        SceneParameters(grip_force=-1.0)
    with pytest.raises(ValueError, match="image_size"):
        CellConfig(image_size=0)


def test_episode_order_is_enforced(cell):
    fresh = RobotCell(render=False)
    with pytest.raises(RuntimeError, match="reset"):
        fresh.grasp(10.0, 10.0, 0.0)
    cell.reset("bar", pose=CENTRED)
    _grasp_world(cell, 0.0, 0.0, ACROSS)
    with pytest.raises(RuntimeError, match="already called"):
        _grasp_world(cell, 0.0, 0.0, ACROSS)


def test_settings_file_loads_and_refuses_unknown_keys(tmp_path):
    from mixadv_ros.cell.settings import load_cell_settings

    config, forces = load_cell_settings()  # the shipped config/cell.yaml
    assert config == CellConfig() and forces.bounds() == pytest.approx((3.5, 10.15))
    bad = tmp_path / "bad.yaml"
    bad.write_text("cell:\n  lift_heigth: 0.3\n")
    with pytest.raises(ValueError, match="unknown CellConfig keys \\['lift_heigth'\\]"):
        load_cell_settings(bad)
    bad.write_text("forces:\n  base: -2\n")
    with pytest.raises(ValueError, match="base must be positive"):
        load_cell_settings(bad)


def test_force_vector_takes_any_horizontal_vector_or_a_direction():
    assert np.array_equal(force_vector((6.0, 6.0)), [6.0, 6.0, 0.0])  # diagonal, as given
    assert np.array_equal(force_vector([1.0, -2.0, 0.0]), [1.0, -2.0, 0.0])
    assert np.array_equal(force_vector("inward", 3.0), [0.0, 3.0, 0.0])
    with pytest.raises(ValueError, match="horizontal"):
        force_vector((1.0, 0.0, 2.0))
    with pytest.raises(ValueError, match="magnitude=None"):
        force_vector((1.0, 0.0), 2.0)
    with pytest.raises(ValueError, match="finite"):
        force_vector((float("inf"), 0.0))
    with pytest.raises(ValueError, match=r"\(fx, fy\)"):
        force_vector((1.0, 2.0, 0.0, 0.0))


def _held_bar_push(cell, force, offset=None):
    """Grasp the centred bar at its middle and push; returns (outcome, yaw change)."""
    cell.reset("bar", pose=CENTRED)
    assert _grasp_world(cell, 0.0, 0.0, ACROSS).pre_success
    com = cell.data.xipos[cell.load("bar").object_body].copy()
    yaw = cell.object_pose().yaw
    point = None if offset is None else com + np.array([offset[0], offset[1], 0.0])
    outcome = cell.perturb(force, None, None, point)
    return outcome, cell.object_pose().yaw - yaw


def test_perturb_applies_a_diagonal_force_vector_as_given(cell):
    outcome, _ = _held_bar_push(cell, (2.0, 2.0))
    assert np.allclose(outcome.force, [2.0, 2.0, 0.0])  # not snapped to one of the four
    assert outcome.withstood


def test_a_push_at_a_point_off_the_centre_of_mass_turns_the_object(cell):
    # Inward (+y) at x = +0.1 m from the centre of mass: torque +z, the bar turns
    # counter-clockwise in the fingers; at x = -0.1 m clockwise; at the centre not at all.
    # (Measured 1 s after the push, at rest: the turn that stays is ~0.8 deg.)
    _, at_com = _held_bar_push(cell, (0.0, 6.0))
    _, right = _held_bar_push(cell, (0.0, 6.0), (0.1, 0.0))
    _, left = _held_bar_push(cell, (0.0, 6.0), (-0.1, 0.0))
    assert abs(at_com) < 0.005
    assert right > 0.01 and left < -0.01, (right, left)
    with pytest.raises(ValueError, match="three finite world coordinates"):
        cell.perturb((1.0, 0.0), None, None, (0.0, float("nan"), 0.3))
