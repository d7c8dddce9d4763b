"""Second agents: the stand-ins for the person who pushes on the grasped object.

``RandomAgent`` is the paper's (direction uniform over the four, magnitude uniform in
[F_min, F_max]). The others play a role: ``AdversarialAgent`` tries to snatch (the
direction that twists the object hardest in the fingers, the upper half of the force
range), ``CollaborativeAgent`` helps (it pushes the centre of mass towards the grasp,
gently, which moves the object towards a more robust configuration), and
``MixedAgent`` helps with probability ``p_help`` and is adversarial otherwise. The
scripted roles see the simulator's ground truth (the lever arm from the grasp to the
centre of mass); the robot never does.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from mixadv_ros.cell.cell import Direction
from mixadv_ros.cell.forces import ForceRange


class Intent(enum.Enum):
    """What the second agent meant to do (hidden from the robot)."""

    UNKNOWN = "unknown"  # the random agent has no intent
    ADVERSARIAL = "adversarial"
    COLLABORATIVE = "collaborative"


@dataclass(frozen=True)
class AgentForce:
    """The second agent's action a^A."""

    direction: Direction
    magnitude: float  # N
    intent: Intent


class SecondAgent(Protocol):
    """Chooses a^A for a held object. ``lever_arm`` is the ground-truth centre of mass
    minus grasp centre (world x, y, metres); ``scale`` the object's force scale."""

    def act(self, rng: np.random.Generator, lever_arm: np.ndarray | None,
            scale: float) -> AgentForce: ...


def _directions() -> tuple[list[Direction], np.ndarray]:
    members = list(Direction)
    return members, np.array([d.value for d in members])


@dataclass(frozen=True)
class RandomAgent:
    """The paper's agent: Dir ~ DU{1..4}, F ~ U(F_min, F_max)."""

    forces: ForceRange = ForceRange()

    def act(self, rng: np.random.Generator, lever_arm: np.ndarray | None,
            scale: float) -> AgentForce:
        direction, magnitude = self.forces.sample(rng, scale)
        return AgentForce(direction, magnitude, Intent.UNKNOWN)


@dataclass(frozen=True)
class AdversarialAgent:
    """Tries to snatch: the direction most perpendicular to the lever arm (largest
    torque), a magnitude in the upper half of the range."""

    forces: ForceRange = ForceRange()

    def act(self, rng: np.random.Generator, lever_arm: np.ndarray | None,
            scale: float) -> AgentForce:
        members, vectors = _directions()
        f_min, f_max = self.forces.bounds(scale)
        magnitude = float(rng.uniform(0.5 * (f_min + f_max), f_max))
        if lever_arm is None or not np.any(lever_arm):
            return AgentForce(members[int(rng.integers(4))], magnitude, Intent.ADVERSARIAL)
        torque = np.abs(vectors[:, 0] * lever_arm[1] - vectors[:, 1] * lever_arm[0])
        best = np.flatnonzero(torque >= torque.max() - 1e-12)
        return AgentForce(members[int(rng.choice(best))], magnitude, Intent.ADVERSARIAL)


@dataclass(frozen=True)
class CollaborativeAgent:
    """Helps: pushes the centre of mass towards the grasp (no torque), gently (the lower
    half of the range)."""

    forces: ForceRange = ForceRange()

    def act(self, rng: np.random.Generator, lever_arm: np.ndarray | None,
            scale: float) -> AgentForce:
        members, vectors = _directions()
        f_min, f_max = self.forces.bounds(scale)
        magnitude = float(rng.uniform(f_min, 0.5 * (f_min + f_max)))
        if lever_arm is None or not np.any(lever_arm):
            return AgentForce(members[int(rng.integers(4))], magnitude, Intent.COLLABORATIVE)
        towards_grasp = -(vectors @ lever_arm)
        return AgentForce(members[int(np.argmax(towards_grasp))], magnitude, Intent.COLLABORATIVE)


@dataclass(frozen=True)
class MixedAgent:
    """Helps with probability ``p_help``, else acts adversarially; never says which."""

    p_help: float = 0.5
    forces: ForceRange = ForceRange()

    def __post_init__(self) -> None:
        if not 0.0 <= self.p_help <= 1.0:
            raise ValueError(f"p_help must be in [0, 1], got {self.p_help}")

    def act(self, rng: np.random.Generator, lever_arm: np.ndarray | None,
            scale: float) -> AgentForce:
        role = CollaborativeAgent if rng.random() < self.p_help else AdversarialAgent
        return role(self.forces).act(rng, lever_arm, scale)


AGENT_KINDS = ("random", "adversarial", "collaborative", "mixed")


def make_agent(kind: str, forces: ForceRange | None = None, p_help: float = 0.5) -> SecondAgent:
    """Build a second agent by name: random, adversarial, collaborative or mixed.

    Raises
    ------
    ValueError
        For an unknown kind.
    """
    forces = forces or ForceRange()
    if kind == "random":
        return RandomAgent(forces)
    if kind == "adversarial":
        return AdversarialAgent(forces)
    if kind == "collaborative":
        return CollaborativeAgent(forces)
    if kind == "mixed":
        return MixedAgent(p_help, forces)
    raise ValueError(f"unknown second agent {kind!r}: expected one of {AGENT_KINDS}")
