"""Second agents: the stand-ins for the person who pushes on the grasped object.

``RandomAgent`` is the paper's (direction uniform over the four, magnitude uniform in
[F_min, F_max], at the centre of mass). The others play a role, with forces that do what
their names say in the cell's physics (measured with ``python -m
mixadv_ros.experiment.probe agents``):

* ``AdversarialAgent`` twists the object in the fingers: it pushes perpendicular to the
  lever arm at a point of the object beyond the centre of mass, ``twist_offset`` (6 cm)
  further along the lever arm (offset = twist_offset x unit lever arm), in the upper half
  of the force range. The push at the centre of mass it used before snatched most objects
  and left the held ones as robust as before (bar: true robustness change of held attacks
  +0.04, t_shape 0.000); the off-centre push snatches about a third and leaves the held
  grasps less robust (bar -0.08, t_shape -0.04; measured with the cell's 1 s timing).
  Because the offset is perpendicular to the force, the wrench contract's torque.z
  (offset x force) gives the bridge back the same application point.
  With ``attack_mode="pull"`` the attacker uses a second hand instead, the mirror of the
  helper's reseat (``RobotCell.pull_through``): it pulls the held object 4 cm through the
  fingers away from the grasp, so that the grasp ends further from the centre of mass.
  Measured on 60 lifted random grasps per object, weighted as the person attacks them
  (``docs/results/pull_screen/``): it snatches 9-22 % where the twist snatches 20-45 %,
  and the held grasps' true robustness falls on every object (-0.03 to -0.13).
* ``CollaborativeAgent`` helps: it pushes the centre of mass straight towards the grasp
  (no torque about it), so that the object slides in the fingers and the grasp ends up
  nearer the centre of mass, the more robust configuration. Finger friction holds the
  object until the push nearly breaks it loose (a push at the centre of mass in the lower
  half of the range, as before, moved the object in 4 % of the helps), so the helper
  pushes in a band around that threshold (``help_band``, multiples of the object's base
  force); a push that overshoots it can still snatch the object.
  With ``help_mode="reseat"`` the helper uses a second hand instead
  (``RobotCell.reseat``): it takes the held object, slides it through the fingers towards
  its centre of mass and sets it upright, then lets go. Measured on 30 lifted random
  grasps per object (lever arm >= 2 cm; ``probe --slide --slide-reseat``,
  ``docs/results/slide_probe/reseat/``): 1 of 150 snatched, and the held grasps' true
  robustness rises on every object (in the hand +0.014 to +0.167; bar +0.167).
* ``MixedAgent`` helps with probability ``p_help`` and is adversarial otherwise.
* ``PersonAgent`` is the person of the paper's user study ("sometimes they challenge
  each other, other times they give a helping hand"): it helps a fragile grasp and
  challenges a robust one, helping with probability min(1, |lever arm| / help_lever).

The scripted roles see the simulator's lever arm (centre of mass minus grasp centre), which
the sim bridge publishes on its sim-only lever-arm topic; the robot never sees it.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from mixadv_ros.cell.forces import Direction, ForceRange


class Intent(enum.Enum):
    """What the second agent meant to do (hidden from the robot)."""

    UNKNOWN = "unknown"  # the random agent has no intent
    ADVERSARIAL = "adversarial"
    COLLABORATIVE = "collaborative"


def nearest_direction(force: np.ndarray) -> Direction:
    """The paper's direction closest to a horizontal force (for logs and old readers)."""
    members = list(Direction)
    vectors = np.array([d.value for d in members])
    return members[int(np.argmax(vectors @ np.asarray(force, float)[:2]))]


@dataclass(frozen=True)
class AgentForce:
    """The second agent's action a^A.

    ``force`` (world fx, fy, 0 in N) is what is applied; ``offset`` ((dx, dy) m, world
    axes) is the application point relative to the object's centre of mass, ``None`` for
    a push at the centre of mass. ``direction`` is the paper's direction nearest to the
    force (exact for the random agent) and ``magnitude`` its norm. ``intent`` is the
    agent's own label, what the paper's experimenter wrote down.

    ``reseat`` is a help with the person's second hand instead of a push
    (``RobotCell.reseat``: the hand slides the object through the fingers towards its
    centre of mass and sets it upright); ``force`` then only records the direction it
    moves the object in (towards the grasp), and the cell reports the force it took.
    ``pull`` is an attack with that hand (``RobotCell.pull_through``): ``force`` records
    the direction the hand pulls the object in (away from the grasp).
    """

    direction: Direction
    magnitude: float  # N
    intent: Intent
    force: np.ndarray = field(default=None)  # type: ignore[assignment]
    offset: np.ndarray | None = None
    reseat: bool = False
    pull: bool = False

    def __post_init__(self) -> None:
        if self.reseat and self.pull:
            raise ValueError("AgentForce is a reseat (help) or a pull (attack), not both")
        if self.force is None:
            object.__setattr__(self, "force", self.direction.vector * float(self.magnitude))
        force = np.asarray(self.force, dtype=float)
        if force.shape == (2,):
            force = np.array([force[0], force[1], 0.0])
        if force.shape != (3,) or not np.isfinite(force).all() or abs(force[2]) > 1e-9:
            raise ValueError(f"AgentForce.force must be a finite horizontal (fx, fy, 0), got "
                             f"{self.force!r}")
        object.__setattr__(self, "force", force)
        if self.offset is not None:
            offset = np.asarray(self.offset, dtype=float)
            if offset.shape != (2,) or not np.isfinite(offset).all():
                raise ValueError(f"AgentForce.offset must be a finite (dx, dy), got "
                                 f"{self.offset!r}")
            object.__setattr__(self, "offset", offset)

    @classmethod
    def push(cls, force: np.ndarray, intent: Intent, offset: np.ndarray | None = None,
             reseat: bool = False, pull: bool = False) -> AgentForce:
        """A push of any horizontal force vector (fx, fy) in N (or, with ``reseat``, the
        second hand's help in that direction; with ``pull``, its attack)."""
        vector = np.array([force[0], force[1], 0.0], dtype=float)
        return cls(nearest_direction(vector), float(np.linalg.norm(vector)), intent, vector,
                   offset, reseat, pull)

    @property
    def torque(self) -> float:
        """Torque z about the centre of mass (offset x force), N m; 0 at the centre."""
        if self.offset is None:
            return 0.0
        return float(self.offset[0] * self.force[1] - self.offset[1] * self.force[0])


class SecondAgent(Protocol):
    """Chooses a^A for a held object. ``lever_arm`` is the ground-truth centre of mass
    minus grasp centre (world x, y, metres); ``scale`` the object's force scale."""

    def act(self, rng: np.random.Generator, lever_arm: np.ndarray | None,
            scale: float) -> AgentForce: ...


def _arm(lever_arm: np.ndarray | None) -> tuple[np.ndarray, float] | None:
    """Unit lever arm and its length, or None if it is unknown or (near) zero."""
    if lever_arm is None:
        return None
    arm = np.asarray(lever_arm, dtype=float)[:2]
    length = float(np.hypot(*arm))
    if not np.isfinite(length) or length < 1e-4:
        return None
    return arm / length, length


@dataclass(frozen=True)
class RandomAgent:
    """The paper's agent: Dir ~ DU{1..4}, F ~ U(F_min, F_max), at the centre of mass."""

    forces: ForceRange = ForceRange()

    def act(self, rng: np.random.Generator, lever_arm: np.ndarray | None,
            scale: float) -> AgentForce:
        direction, magnitude = self.forces.sample(rng, scale)
        return AgentForce(direction, magnitude, Intent.UNKNOWN)


#: Attacker's application point: this far beyond the centre of mass along the lever arm
#: (m). Chosen from the held bar/t_shape grasps' true robustness change (2 to 10 cm
#: measured; at 10 cm the point lies beyond the bar's end for grasps 4 cm off centre).
DEFAULT_TWIST_OFFSET = 0.06

#: How an attacker attacks: ``twist`` (the push beyond the centre of mass, perpendicular
#: to the lever arm) or ``pull`` (the second hand pulls the object through the fingers
#: away from the grasp, ``RobotCell.pull_through``).
ATTACK_MODES = ("twist", "pull")


def _check_attack_mode(attack_mode: str) -> None:
    if attack_mode not in ATTACK_MODES:
        raise ValueError(f"attack_mode must be one of {ATTACK_MODES}, got {attack_mode!r}")


@dataclass(frozen=True)
class AdversarialAgent:
    """Twists the grasp: pushes perpendicular to the lever arm (either sense) at the point
    ``twist_offset`` beyond the centre of mass along the lever arm (torque about the grasp
    = F x (|lever arm| + twist_offset)), magnitude in the upper half of the range.
    ``twist_offset = 0`` is the earlier push at the centre of mass.

    With the lever arm unknown or zero (a grasp at the centre of mass) the arm's axis is
    drawn at random, so the attack still twists.

    ``attack_mode="pull"`` makes the same draws, but the second hand pulls the object
    through the fingers along the lever arm, away from the grasp (``AgentForce.pull``;
    the force only records the direction and the drawn magnitude)."""

    forces: ForceRange = ForceRange()
    twist_offset: float = DEFAULT_TWIST_OFFSET
    attack_mode: str = "twist"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.twist_offset) and self.twist_offset >= 0):
            raise ValueError(f"twist_offset must be a length >= 0 (m), got {self.twist_offset}")
        _check_attack_mode(self.attack_mode)

    def act(self, rng: np.random.Generator, lever_arm: np.ndarray | None,
            scale: float) -> AgentForce:
        f_min, f_max = self.forces.bounds(scale)
        magnitude = float(rng.uniform(0.5 * (f_min + f_max), f_max))
        arm = _arm(lever_arm)
        if arm is None:  # the grasp is at the centre of mass: twist about a random axis
            angle = float(rng.uniform(0.0, 2.0 * math.pi))
            unit = np.array([math.cos(angle), math.sin(angle)])
        else:
            unit = arm[0]
        sense = 1.0 if rng.random() < 0.5 else -1.0  # drawn in both modes: the same draws
        if self.attack_mode == "pull":  # away from the grasp: the lever arm grows
            return AgentForce.push(magnitude * unit, Intent.ADVERSARIAL, pull=True)
        perpendicular = sense * np.array([-unit[1], unit[0]])
        offset = None if self.twist_offset == 0 else self.twist_offset * unit
        return AgentForce.push(magnitude * perpendicular, Intent.ADVERSARIAL, offset)


#: Helper's push, in multiples of the base force x the object's force scale: the band
#: around the force at which the bar's grasp starts to slide in the fingers (measured:
#: 1.5 base at a 8 cm lever arm, 2.3 base at 6 cm, no slide below 2.6 base at 3 cm).
DEFAULT_HELP_BAND = (0.3, 0.8)

#: How a helper helps: ``push`` (the constant push at the centre of mass towards the
#: grasp) or ``reseat`` (the second hand, ``RobotCell.reseat``).
HELP_MODES = ("push", "reseat")


def _check_help_mode(help_mode: str) -> None:
    if help_mode not in HELP_MODES:
        raise ValueError(f"help_mode must be one of {HELP_MODES}, got {help_mode!r}")


@dataclass(frozen=True)
class CollaborativeAgent:
    """Helps: pushes the centre of mass straight towards the grasp (no torque about it),
    hard enough to slide the object in the fingers (``help_band``, multiples of the base
    force x scale), so the grasp ends nearer the centre of mass. With ``help_mode``
    ``reseat`` the same draw becomes the second hand's help (``AgentForce.reseat``)
    towards the grasp; a grasp at the centre of mass still gets the gentle push."""

    forces: ForceRange = ForceRange()
    help_band: tuple[float, float] = DEFAULT_HELP_BAND
    help_mode: str = "push"

    def __post_init__(self) -> None:
        low, high = self.help_band
        if not (np.isfinite(low) and np.isfinite(high) and 0 <= low <= high):
            raise ValueError(f"help_band must be 0 <= low <= high, got {self.help_band}")
        _check_help_mode(self.help_mode)

    def act(self, rng: np.random.Generator, lever_arm: np.ndarray | None,
            scale: float) -> AgentForce:
        low, high = self.help_band
        magnitude = float(rng.uniform(low, high)) * self.forces.base * scale
        arm = _arm(lever_arm)
        if arm is None:  # nothing to improve: a gentle push in a random direction
            f_min, _ = self.forces.bounds(scale)
            direction = list(Direction)[int(rng.integers(4))]
            return AgentForce(direction, f_min, Intent.COLLABORATIVE)
        return AgentForce.push(-magnitude * arm[0], Intent.COLLABORATIVE,
                               reseat=self.help_mode == "reseat")


@dataclass(frozen=True)
class MixedAgent:
    """Helps with probability ``p_help``, else acts adversarially; never says which."""

    p_help: float = 0.5
    forces: ForceRange = ForceRange()
    help_band: tuple[float, float] = DEFAULT_HELP_BAND
    twist_offset: float = DEFAULT_TWIST_OFFSET
    help_mode: str = "push"
    attack_mode: str = "twist"

    def __post_init__(self) -> None:
        if not 0.0 <= self.p_help <= 1.0:
            raise ValueError(f"p_help must be in [0, 1], got {self.p_help}")
        self._attacker()  # refuses a bad twist_offset or attack_mode
        _check_help_mode(self.help_mode)

    def _attacker(self) -> AdversarialAgent:
        return AdversarialAgent(self.forces, self.twist_offset, self.attack_mode)

    def act(self, rng: np.random.Generator, lever_arm: np.ndarray | None,
            scale: float) -> AgentForce:
        if rng.random() < self.p_help:
            return CollaborativeAgent(self.forces, self.help_band,
                                      self.help_mode).act(rng, lever_arm, scale)
        return self._attacker().act(rng, lever_arm, scale)


#: Person: lever arm (m) from which it always helps (issue 7's person-like helper).
DEFAULT_HELP_LEVER = 0.04


@dataclass(frozen=True)
class PersonAgent:
    """The person of the paper's user study: helps a fragile grasp, challenges a robust
    one. It helps with probability min(``help_cap``, |lever arm| / ``help_lever``) (a grasp
    far from the centre of mass is fragile), else attacks like ``AdversarialAgent``.
    ``help_cap`` < 1 is a person who helps even the most fragile grasp only that often and
    otherwise attacks it (the paper's participants "occasionally" helped); 1 helps every
    grasp beyond ``help_lever``."""

    help_lever: float = DEFAULT_HELP_LEVER
    forces: ForceRange = ForceRange()
    help_band: tuple[float, float] = DEFAULT_HELP_BAND
    twist_offset: float = DEFAULT_TWIST_OFFSET
    help_cap: float = 1.0
    help_mode: str = "push"
    attack_mode: str = "twist"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.help_lever) and self.help_lever > 0):
            raise ValueError(f"help_lever must be a positive length (m), got {self.help_lever}")
        if not (isinstance(self.help_cap, (int, float)) and 0.0 <= self.help_cap <= 1.0):
            raise ValueError(f"help_cap must be a probability in [0, 1], got {self.help_cap!r}")
        self._attacker()  # refuses a bad twist_offset or attack_mode
        _check_help_mode(self.help_mode)

    def _attacker(self) -> AdversarialAgent:
        return AdversarialAgent(self.forces, self.twist_offset, self.attack_mode)

    def help_probability(self, lever_arm: np.ndarray | None) -> float:
        """min(help_cap, |lever arm| / help_lever); 0 when the lever arm is unknown."""
        if lever_arm is None:
            return 0.0
        return min(float(self.help_cap),
                   float(np.hypot(*np.asarray(lever_arm, float)[:2])) / self.help_lever)

    def act(self, rng: np.random.Generator, lever_arm: np.ndarray | None,
            scale: float) -> AgentForce:
        if rng.random() < self.help_probability(lever_arm):
            return CollaborativeAgent(self.forces, self.help_band,
                                      self.help_mode).act(rng, lever_arm, scale)
        return self._attacker().act(rng, lever_arm, scale)


AGENT_KINDS = ("random", "adversarial", "collaborative", "mixed", "person")


def make_agent(kind: str, forces: ForceRange | None = None, p_help: float = 0.5,
               help_lever: float = DEFAULT_HELP_LEVER,
               help_band: tuple[float, float] = DEFAULT_HELP_BAND,
               twist_offset: float = DEFAULT_TWIST_OFFSET,
               help_cap: float = 1.0, help_mode: str = "push",
               attack_mode: str = "twist") -> SecondAgent:
    """Build a second agent by name: random, adversarial, collaborative, mixed or person.

    ``twist_offset`` (m) is the adversarial role's application point beyond the centre of
    mass along the lever arm (adversarial, mixed, person); the random agent (the paper's
    test forces) always pushes at the centre of mass. ``help_cap``: the person's largest
    help probability (``PersonAgent``). ``help_mode``: how the helping roles help
    (collaborative, mixed, person): ``push`` or ``reseat`` (``HELP_MODES``).
    ``attack_mode``: how the attacking roles attack (adversarial, mixed, person):
    ``twist`` or ``pull`` (``ATTACK_MODES``).

    Raises
    ------
    ValueError
        For an unknown kind or a bad setting.
    """
    forces = forces or ForceRange()
    _check_attack_mode(attack_mode)
    if kind == "random":
        return RandomAgent(forces)
    if kind == "adversarial":
        return AdversarialAgent(forces, twist_offset, attack_mode)
    if kind == "collaborative":
        return CollaborativeAgent(forces, help_band, help_mode)
    if kind == "mixed":
        return MixedAgent(p_help, forces, help_band, twist_offset, help_mode, attack_mode)
    if kind == "person":
        return PersonAgent(help_lever, forces, help_band, twist_offset, help_cap, help_mode,
                           attack_mode)
    raise ValueError(f"unknown second agent {kind!r}: expected one of {AGENT_KINDS}")
