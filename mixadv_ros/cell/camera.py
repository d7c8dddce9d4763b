"""The top camera's pinhole model: pixel <-> table-plane mapping.

Conventions (used everywhere in the package):

* World frame: the table surface is the plane ``z = 0``; the camera sits at
  ``(0, 0, height)`` and looks straight down, image right = world +x, image up = world +y.
* Pixel coordinates ``(u, v)``: ``u`` is the column (to the right), ``v`` the row
  (downwards), and pixel centres are at integer coordinates, so the image centre is
  ``((W - 1) / 2, (H - 1) / 2)``.
* A grasp angle ``theta`` is the angle of the finger-closing axis, counter-clockwise
  from +u as the image is displayed; since the image shows the table seen from above
  with +y up, it is the same angle as the hand's yaw about world +z.

For a point at height ``z`` the projection is exact:
``u = cx + f * x / (height - z)``, ``v = cy - f * y / (height - z)``, with the focal
length ``f = (H / 2) / tan(fovy / 2)`` in pixels (MuJoCo's ``fovy`` is vertical).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


class GraspPose(NamedTuple):
    """A top-down grasp configuration in the state image: centre (u, v) in px (u right,
    v down), finger-closing-axis angle theta in rad in [0, pi). The one (u, v, theta) type
    of the package: the robot action a^R, the held configuration a^{R+} in s+ and s++."""

    u: float
    v: float
    theta: float

@dataclass(frozen=True)
class TopCamera:
    """Intrinsics and pose of the top-down camera.

    Parameters
    ----------
    width, height_px:
        Image size in pixels.
    fovy_deg:
        Vertical field of view in degrees (as MuJoCo's ``camera/@fovy``).
    height:
        Height of the optical centre above the table plane, metres.
    """

    width: int
    height_px: int
    fovy_deg: float
    height: float

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height_px <= 0:
            raise ValueError(f"image size must be positive, got {self.width}x{self.height_px}")
        if not 0.0 < self.fovy_deg < 180.0:
            raise ValueError(f"fovy_deg must be in (0, 180), got {self.fovy_deg}")
        if not self.height > 0.0:
            raise ValueError(f"camera height must be positive, got {self.height}")

    @property
    def focal_px(self) -> float:
        """Focal length f in pixels."""
        return (self.height_px / 2.0) / math.tan(math.radians(self.fovy_deg) / 2.0)

    @property
    def cx(self) -> float:
        return (self.width - 1) / 2.0

    @property
    def cy(self) -> float:
        return (self.height_px - 1) / 2.0

    @property
    def metres_per_pixel(self) -> float:
        """Size of one pixel on the table plane (z = 0)."""
        return self.height / self.focal_px

    def intrinsics(self) -> np.ndarray:
        """The 3x3 camera matrix K of ``sensor_msgs/CameraInfo`` (optical frame:
        x right, y down, z forward = world -z)."""
        f = self.focal_px
        return np.array([[f, 0.0, self.cx], [0.0, f, self.cy], [0.0, 0.0, 1.0]])

    def world_to_pixel(self, x: float, y: float, z: float = 0.0) -> tuple[float, float]:
        """Project the world point ``(x, y, z)`` to pixel ``(u, v)``."""
        depth = self.height - z
        if not depth > 0.0:
            raise ValueError(f"point at z={z} is not below the camera (height {self.height})")
        f = self.focal_px
        return self.cx + f * x / depth, self.cy - f * y / depth

    def pixel_to_world(self, u: float, v: float, z: float = 0.0) -> tuple[float, float]:
        """Intersect the ray through pixel ``(u, v)`` with the plane at height ``z``."""
        depth = self.height - z
        if not depth > 0.0:
            raise ValueError(f"plane z={z} is not below the camera (height {self.height})")
        f = self.focal_px
        return (u - self.cx) * depth / f, -(v - self.cy) * depth / f

    def contains(self, u: float, v: float) -> bool:
        """Whether ``(u, v)`` lies inside the image (pixel centres span [0, W-1])."""
        return -0.5 <= u <= self.width - 0.5 and -0.5 <= v <= self.height_px - 0.5
