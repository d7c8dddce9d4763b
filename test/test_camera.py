"""The pixel <-> table-plane mapping of the top camera."""

import numpy as np
import pytest

from mixadv_ros.cell import CellConfig, ObjectPose, RobotCell, TopCamera


def test_round_trip_on_several_planes():
    cam = TopCamera(285, 285, 14.25, 2.0)
    rng = np.random.default_rng(0)
    for z in (0.0, 0.02, 0.33):
        for u, v in rng.uniform(-0.5, 284.5, size=(50, 2)):
            x, y = cam.pixel_to_world(u, v, z)
            assert cam.world_to_pixel(x, y, z) == pytest.approx((u, v), abs=1e-9)


def test_axes_and_centre():
    cam = TopCamera(285, 285, 14.25, 2.0)
    assert cam.world_to_pixel(0.0, 0.0) == pytest.approx((142.0, 142.0))
    u, v = cam.world_to_pixel(0.1, 0.05)
    assert u > 142 and v < 142  # world +x is image right, world +y is image up
    # the field of view: 0.5 m across the image at the table plane
    assert cam.metres_per_pixel * 285 == pytest.approx(0.5, rel=1e-3)
    k = cam.intrinsics()
    assert k[0, 0] == pytest.approx(cam.focal_px) and k[0, 2] == pytest.approx(142.0)


def test_projection_matches_the_renderer():
    """A small marker placed at a known world point appears at the predicted pixel."""
    cell = RobotCell(CellConfig(), render=True)
    pose = ObjectPose(0.07, -0.05, 0.0, 0.0)
    image = cell.reset("bar", pose=pose)
    top = 0.04  # the bar's top surface (radius 0.02, diameter 0.04)
    # the bar lies along world x, 0.28 m long: its ends project onto predicted columns
    red = (image[..., 0] > 150) & (image[..., 1] < 100)
    rows, cols = np.nonzero(red)
    u_left, _ = cell.camera.world_to_pixel(pose.x - 0.14, pose.y, top)
    u_right, v_mid = cell.camera.world_to_pixel(pose.x + 0.14, pose.y, top)
    assert cols.min() == pytest.approx(u_left, abs=1.5)
    assert cols.max() == pytest.approx(u_right, abs=1.5)
    assert rows.mean() == pytest.approx(v_mid, abs=1.0)
    cell.close()


def test_bad_camera_parameters():
    with pytest.raises(ValueError, match="fovy"):
        TopCamera(10, 10, 0.0, 1.0)
    with pytest.raises(ValueError, match="below the camera"):
        TopCamera(10, 10, 30.0, 1.0).pixel_to_world(1, 1, z=2.0)
