"""The second agent's force distribution (paper Sec. V): direction uniform over the four
directions, magnitude uniform in [F_min, F_max].

Plain numpy (no MuJoCo), so that a node that only picks forces (the perturber) does not
load the physics engine.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np


class Direction(enum.Enum):
    """The four force directions of the paper, as seen from the top camera.

    ``LEFT``/``RIGHT`` are image left/right (world -x/+x); ``INWARD`` points to the
    image top (world +y, away from the robot's base), ``OUTWARD`` to the image bottom.
    """

    LEFT = (-1.0, 0.0)
    RIGHT = (1.0, 0.0)
    INWARD = (0.0, 1.0)
    OUTWARD = (0.0, -1.0)

    @property
    def vector(self) -> np.ndarray:
        return np.array([*self.value, 0.0])

    @classmethod
    def parse(cls, value: Direction | str | int) -> Direction:
        """Accept a Direction, its name (case-insensitive) or its index 0..3."""
        if isinstance(value, Direction):
            return value
        members = list(cls)
        if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
            if 0 <= int(value) < len(members):
                return members[int(value)]
        elif isinstance(value, str) and value.upper() in cls.__members__:
            return cls[value.upper()]
        raise ValueError(
            f"unknown force direction {value!r}: expected one of "
            f"{[m.name.lower() for m in members]} or an index 0..3"
        )


@dataclass(frozen=True)
class ForceRange:
    """F ~ U(F_min, F_max) with F_min = base * low, F_max = base * high, in newtons.

    The defaults are the authors' code: base 3.5 N times U(1.0, 2.9). ``scale`` (the
    object's ``force_scale``) multiplies the base per object.
    """

    base: float = 3.5
    low: float = 1.0
    high: float = 2.9

    def __post_init__(self) -> None:
        if not (np.isfinite(self.base) and self.base > 0):
            raise ValueError(f"ForceRange.base must be positive, got {self.base}")
        if not (np.isfinite(self.low) and np.isfinite(self.high) and 0 <= self.low <= self.high):
            raise ValueError(
                f"ForceRange needs 0 <= low <= high, got low={self.low}, high={self.high}"
            )

    def bounds(self, scale: float = 1.0) -> tuple[float, float]:
        """(F_min, F_max) in newtons for an object with ``force_scale`` = scale."""
        return self.base * scale * self.low, self.base * scale * self.high

    def sample(self, rng: np.random.Generator, scale: float = 1.0) -> tuple[Direction, float]:
        """Draw Dir ~ DU{left, right, inward, outward} and F ~ U(F_min, F_max)."""
        direction = list(Direction)[int(rng.integers(len(Direction)))]
        f_min, f_max = self.bounds(scale)
        return direction, float(rng.uniform(f_min, f_max))
