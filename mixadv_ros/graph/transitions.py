"""Assembly of the learner's transitions (s, a^R, s+, a^A, s++) from the episode topics.

No ROS node lives here: :class:`TransitionAssembler` takes messages one at a time —
the topic relative to its cell's namespace, the message object and the namespace — and
returns each episode's :class:`~mixadv_ros.learning.algorithm.Transition` once its
terminal message and every part that terminal needs have arrived. The learner node
feeds it live subscriptions; ``tools.offline`` feeds it a bag, so both learn from the
very same transitions.

What each terminal needs (``msg_docs/topics.md``):

* ``episode/grasp_failed``: ``episode/state`` and ``episode/grasp``;
* ``episode/snatched``: those, ``episode/lifted``, ``episode/held``, ``episode/wrench``
  and ``episode/after_force``;
* ``episode/withstood``: those and ``episode/held_after``;
* ``episode/aborted``: nothing; the episode is discarded (never learned from).

Order: a cell's transitions come out in the order of their episode stamps (for a cell
that runs one episode at a time, the order its terminals were published, whatever
order the subscriptions deliver them in); an episode waits while an older episode of
its cell is still open. Across cells, transitions come out as they complete.

Stamps (``graph.stamps``): each cell has an :class:`EpisodeStampGate`. A message of an
episode not yet open whose stamp is more than ``max_clock_skew`` s from the receiver's
clock is refused, so one message stamped far in the future or past cannot open an
episode. A cell's stale logic is anchored on its newest *assembled* episode (a single
message can never complete one), and a stamp more than the gate's ``jump_threshold``
older than that is a clock that jumped back (a restarted simulation): it is followed.
An episode waits only for older open episodes of its cell within ``jump_threshold`` of
its stamp, and an open, unfinished episode more than ``jump_threshold`` older than a
newly begun one is dropped (superseded), so a stray old message blocks nothing.

Held configurations: ``episode/held`` and ``episode/held_after`` are the gripper's
configuration in s+ and s++, with the object lifted; near the image border such a
point may project just outside the image. It is clipped to the image (the patch and
the vote samples are cut there; the count is ``held_clipped``), not dropped. Only
``episode/grasp`` (a^R on the table) outside the image makes an episode malformed.

Drops, each counted in :class:`AssemblerStats` and logged (a repeated reason is logged
once, then summarised every ``warn_interval`` s): a message whose stamp belongs to an
episode that is already finished, or is older than one (stale or unknown); a second
copy of a part or a second terminal (duplicate); a stamp far from the clock; a message
that fails the contract's checked conversions, e.g. an image of another encoding or
size, a pose outside ``world`` (malformed: its episode is dropped when it terminates);
an episode that stays open for ``assembly_timeout`` s after its last message, that is
pushed out by more than ``max_open_per_cell`` newer open episodes, or superseded
(incomplete). Every episode the assembler resolves without a transition — and every
terminal it refuses — is also reported to ``on_drop(cell, key, reason)``, so the
learner can count it and acknowledge it (contract C3).
"""

from __future__ import annotations

import logging
import re
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

from geometry_msgs.msg import PoseStamped, WrenchStamped
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from mixadv_ros.cell.camera import TopCamera
from mixadv_ros.graph import contract
from mixadv_ros.graph.contract import episode_key
from mixadv_ros.graph.stamps import EpisodeStampGate, StampVerdict

if TYPE_CHECKING:  # at run time imported where a transition is built: the recorder and
    # other users of the topic tables must not load torch (learning.algorithm imports it)
    from mixadv_ros.learning.algorithm import Transition

_LOG = logging.getLogger(__name__)

#: Parts of an episode (relative topic -> message type).
PART_TYPES: dict[str, type] = {
    contract.EPISODE_STATE: Image,
    contract.EPISODE_GRASP: PoseStamped,
    contract.EPISODE_LIFTED: Image,
    contract.EPISODE_HELD: PoseStamped,
    contract.EPISODE_WRENCH: WrenchStamped,
    contract.EPISODE_AFTER_FORCE: Image,
    contract.EPISODE_HELD_AFTER: PoseStamped,
}
#: The camera model of a cell (latched).
CAMERA_TYPES: dict[str, type] = {contract.CAMERA_INFO: CameraInfo,
                                 contract.CAMERA_POSE: PoseStamped}
#: Every topic the assembler reads, relative to a cell's namespace, with its type.
ASSEMBLER_TOPICS: dict[str, type] = {
    **CAMERA_TYPES,
    **PART_TYPES,
    **{topic: Header for topic in contract.TERMINAL_TOPICS},
}

_FAILED_PARTS = (contract.EPISODE_STATE, contract.EPISODE_GRASP)
_SNATCHED_PARTS = _FAILED_PARTS + (contract.EPISODE_LIFTED, contract.EPISODE_HELD,
                                   contract.EPISODE_WRENCH, contract.EPISODE_AFTER_FORCE)
#: The parts each learnable terminal needs.
REQUIRED_PARTS: dict[str, tuple[str, ...]] = {
    contract.EPISODE_GRASP_FAILED: _FAILED_PARTS,
    contract.EPISODE_SNATCHED: _SNATCHED_PARTS,
    contract.EPISODE_WITHSTOOD: _SNATCHED_PARTS + (contract.EPISODE_HELD_AFTER,),
}
_IMAGES = (contract.EPISODE_STATE, contract.EPISODE_LIFTED, contract.EPISODE_AFTER_FORCE)
_POSES = (contract.EPISODE_GRASP, contract.EPISODE_HELD, contract.EPISODE_HELD_AFTER)


class Logger(Protocol):
    """What the assembler logs through: a stdlib logger or an rclpy node's logger (both
    take one preformatted string)."""

    def info(self, message: str) -> Any: ...

    def warning(self, message: str) -> Any: ...


class AssembledTransition(NamedTuple):
    """A transition with the episode it came from."""

    cell: str  # the cell's namespace, e.g. "/cell0"
    key: int  # contract.episode_key of the episode's stamp (ns)
    transition: Transition


@dataclass
class AssemblerStats:
    """Counters over the assembler's life (diagnostics)."""

    emitted: int = 0
    aborted: int = 0
    dropped_stale: int = 0
    dropped_duplicate: int = 0
    dropped_malformed: int = 0
    dropped_incomplete: int = 0
    dropped_far_from_clock: int = 0  # messages refused by the stamp gate
    clock_jumps: int = 0  # a cell's stamps went back by more than jump_threshold
    held_clipped: int = 0  # held configurations clipped to the image


@dataclass
class _Episode:
    cell: str
    key: int
    last_seen: float | None
    parts: dict[str, Any] = field(default_factory=dict)
    malformed: dict[str, str] = field(default_factory=dict)  # topic -> reason
    terminal: str | None = None
    order: int = 0  # arrival order of its first message


@dataclass
class _Camera:
    info: CameraInfo | None = None
    pose: PoseStamped | None = None
    model: TopCamera | None = None


def split_topic(topic: str, cells: tuple[str, ...] | list[str] | None = None
                ) -> tuple[str, str] | None:
    """Split an absolute topic into (cell namespace, assembler topic), e.g.
    ``"/cell0/episode/state"`` -> ``("/cell0", "episode/state")``; ``None`` for a topic
    the assembler does not read or of a cell not in ``cells`` (all cells when None)."""
    wanted = None if cells is None else {normalise_namespace(c) for c in cells}
    for relative in ASSEMBLER_TOPICS:
        suffix = "/" + relative
        if topic.endswith(suffix):
            try:
                cell = normalise_namespace(topic[: -len(suffix)] or "/")
            except ValueError:
                return None
            return (cell, relative) if wanted is None or cell in wanted else None
    return None


def normalise_namespace(namespace: str) -> str:
    """``"cell0"``, ``"/cell0/"`` -> ``"/cell0"``; the root namespace is ``"/"``.

    Raises
    ------
    ValueError
        For an empty name or one with characters ROS names do not allow.
    """
    stripped = namespace.strip("/")
    if not namespace or any(not (c.isalnum() or c in "_/") for c in stripped) \
            or "//" in stripped or (stripped and stripped[0].isdigit()):
        raise ValueError(f"{namespace!r} is not a valid ROS namespace")
    return "/" + stripped


def cell_namespaces(cells: str | tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """The ``cells`` setting of a node that listens to several cells: one namespace or a
    list, normalised (``normalise_namespace``).

    Raises
    ------
    ValueError
        For no cell, an invalid namespace or the same cell twice.
    """
    cells = (cells,) if isinstance(cells, str) else tuple(cells)
    if not cells:
        raise ValueError("cells must name at least one cell namespace")
    normalised = tuple(normalise_namespace(c) for c in cells)
    if len(set(normalised)) != len(normalised):
        raise ValueError(f"cells has duplicates: {list(normalised)}")
    return normalised


def cell_topic(cell: str, relative: str) -> str:
    """The absolute topic of ``relative`` in ``cell`` (``/cell0`` + ``episode/state``)."""
    cell = normalise_namespace(cell)
    return f"{cell}/{relative}" if cell != "/" else f"/{relative}"


DropCallback = Callable[[str, int, str], None]

# Reasons reported to on_drop (also the learner's acknowledgement text, "dropped: <reason>").
ABORTED = "aborted"
INCOMPLETE = "incomplete"
MALFORMED = "malformed"
STALE = "stale"
FAR_FROM_CLOCK = "stamp far from the clock"
SUPERSEDED = "superseded"
_NUMBERS = re.compile(r"[-+]?\d[\d.]*")
_RESOLVED_MEMORY = 4096  # keys per cell remembered as finished (late copies are stale)


class RepeatedWarnings:
    """Warnings that repeat (one per message at the cell's rate) logged once, then one
    summary line per ``interval`` s per kind: no flood, and nothing silent.

    Parameters
    ----------
    log : where the lines go
    interval : seconds between summaries of one kind; 0 logs every warning
    clock : seconds (monotonic by default)
    """

    def __init__(self, log: Logger, interval: float = 10.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.log, self.interval, self.clock = log, float(interval), clock
        self._since: dict[str, tuple[float, int, str]] = {}  # kind -> (first, count, last)

    def warn(self, message: str, kind: str | None = None) -> None:
        """Log ``message``, or count it when one of its ``kind`` (default: the message
        with its numbers masked, e.g. the episode stamp) was logged within ``interval``."""
        kind = _NUMBERS.sub("#", message) if kind is None else kind
        now = self.clock()
        first, count, _ = self._since.get(kind, (None, 0, ""))
        if first is None or self.interval <= 0:
            self.log.warning(message)
            self._since[kind] = (now, 0, "")
        else:
            self._since[kind] = (first, count + 1, message)
        self.flush(now)

    def flush(self, now: float | None = None, force: bool = False) -> None:
        """Log the summaries whose interval is over (all of them with ``force``, e.g. when
        the node stops)."""
        now = self.clock() if now is None else now
        for kind, (first, count, last) in list(self._since.items()):
            if now - first < self.interval and not (force and count):
                continue
            if count:
                self.log.warning(f"{count} more like this in {now - first:.0f} s ({kind}); "
                                 f"last: {last}")
                self._since[kind] = (now, 0, "")
            else:
                del self._since[kind]


class TransitionAssembler:
    """Builds transitions from the episode messages of any number of cells.

    Parameters
    ----------
    assembly_timeout
        Seconds (on the clock of the ``now`` values passed in) an episode may stay open
        after its last message before it is dropped; 0 disables the time limit.
    max_open_per_cell
        More open episodes than this in one cell drop the one opened first (a bound that
        does not depend on time, so a replay drops exactly what the live run dropped).
    logger
        Where drops are logged (an rclpy node's logger, or the module's logger).
    max_clock_skew
        Seconds an episode's stamp may differ from the receiver's clock (``clock_ns``
        of :meth:`add`); ``inf`` turns the check off.
    jump_threshold
        Seconds; see the module docstring (stale vs clock jump, superseded episodes).
    on_drop
        Called with (cell, episode key, reason) for every episode resolved without a
        transition and every refused terminal message.
    warn_interval
        Seconds between summaries of a repeated warning (see :class:`RepeatedWarnings`).
    """

    def __init__(self, assembly_timeout: float = 60.0, max_open_per_cell: int = 16,
                 logger: Logger | None = None, max_clock_skew: float = 300.0,
                 jump_threshold: float = 30.0, on_drop: DropCallback | None = None,
                 warn_interval: float = 10.0) -> None:
        if not assembly_timeout >= 0.0:
            raise ValueError(f"assembly_timeout must be >= 0 s, got {assembly_timeout!r}")
        if isinstance(max_open_per_cell, bool) or not isinstance(max_open_per_cell, int) \
                or max_open_per_cell < 1:
            raise ValueError(f"max_open_per_cell must be an int >= 1, got {max_open_per_cell!r}")
        EpisodeStampGate(max_clock_skew, jump_threshold)  # validates both
        self.assembly_timeout = float(assembly_timeout)
        self.max_open_per_cell = max_open_per_cell
        self.max_clock_skew = float(max_clock_skew)
        self.jump_threshold = float(jump_threshold)
        self.log: Logger = logger or _LOG
        self.warnings = RepeatedWarnings(self.log, warn_interval)
        self.on_drop = on_drop
        self.stats = AssemblerStats()
        self._open: dict[tuple[str, int], _Episode] = {}
        self._terminated: list[_Episode] = []  # in terminal-arrival order
        self._gates: dict[str, EpisodeStampGate] = {}
        self._newest_assembled: dict[str, int] = {}  # cell -> key of its newest transition
        self._resolved: dict[str, deque[int]] = {}  # cell -> recently finished keys
        self._cameras: dict[str, _Camera] = {}
        self._emitted: dict[str, int] = {}  # cell -> transitions emitted (episode index)
        self._arrivals = 0

    # ------------------------------------------------------------------ input
    def add(self, topic: str, msg: Any, cell: str = "/cell0", now: float | None = None,
            clock_ns: int | None = None) -> list[AssembledTransition]:
        """Take one message; return the transitions it completes (often none).

        Parameters
        ----------
        topic
            Topic relative to the cell's namespace, one of :data:`ASSEMBLER_TOPICS`.
        msg
            The message object (rclpy message class of that topic).
        cell
            The cell's namespace.
        now
            Arrival time in s (monotonic clock, or a bag's receive time); None skips
            the time limit for this call.
        clock_ns
            The receiver's clock in ns (the node's ROS time, or a bag's receive time),
            against which stamps are checked; None skips the check.
        """
        cell = normalise_namespace(cell)
        expected = ASSEMBLER_TOPICS.get(topic)
        if expected is None:
            raise ValueError(f"{topic!r} is not an episode topic; expected one of "
                             f"{sorted(ASSEMBLER_TOPICS)}")
        wrong_type = None
        if not isinstance(msg, expected):
            wrong_type = f"a {type(msg).__name__}, expected {expected.__name__}"
        stamp = _stamp_of(msg)
        if wrong_type and (stamp is None or topic not in PART_TYPES):
            self.stats.dropped_malformed += 1
            self.warnings.warn(f"{cell}/{topic}: dropped {wrong_type}")
            return self._release(now)
        if topic in CAMERA_TYPES:
            self._add_camera(cell, topic, msg)
            return self._release(now)
        key = episode_key(stamp)
        episode = self._open.get((cell, key))
        if episode is None:
            refused = self._refuse(cell, topic, key, clock_ns)
            if refused is not None:
                if topic in contract.TERMINAL_TOPICS and refused != "finished":
                    self._report(cell, key, refused)
                return self._release(now)
            episode = self._open_episode(cell, key, now)
        if now is not None:
            episode.last_seen = now
        if topic in contract.TERMINAL_TOPICS:
            if episode.terminal is not None:
                self.stats.dropped_duplicate += 1
                self.warnings.warn(f"{cell}/{topic}: dropped a second "
                                   f"terminal of episode {_stamp(key)} (already "
                                   f"{episode.terminal})")
            else:
                episode.terminal = topic
                self._terminated.append(episode)
        elif topic in episode.parts or topic in episode.malformed:
            self.stats.dropped_duplicate += 1
            self.warnings.warn(f"{cell}/{topic}: dropped a duplicate of episode {_stamp(key)}")
        else:
            problem = wrong_type or _check_part(topic, msg)
            if problem is None:
                episode.parts[topic] = msg
            else:
                self.stats.dropped_malformed += 1
                episode.malformed[topic] = problem
                self.warnings.warn(f"{cell}/{topic}: dropped a malformed message of episode "
                                   f"{_stamp(key)}: {problem}")
        return self._release(now)

    def expire(self, now: float) -> list[AssembledTransition]:
        """Drop episodes open for longer than ``assembly_timeout`` since their last message;
        return the transitions that this unblocks."""
        self.warnings.flush()
        return self._release(now)

    @property
    def open_episodes(self) -> int:
        """Episodes with some parts but no transition yet."""
        return len(self._open)

    def camera(self, cell: str) -> TopCamera | None:
        """The camera model of ``cell``, once its camera_info and pose have arrived."""
        camera = self._cameras.get(normalise_namespace(cell))
        return camera.model if camera else None

    # ------------------------------------------------------------------ internals
    def _refuse(self, cell: str, topic: str, key: int, clock_ns: int | None) -> str | None:
        """Why a message of an episode that is not open must not open one (None: open it);
        "finished" for a late copy of a finished episode."""
        gate = self._gates.get(cell)
        if gate is None:
            gate = self._gates[cell] = EpisodeStampGate(self.max_clock_skew,
                                                        self.jump_threshold)
        # Without a clock the stamp itself stands in: only the skew check is skipped.
        verdict = gate.check(key, key if clock_ns is None else clock_ns)
        if verdict is StampVerdict.FAR_FROM_CLOCK:
            self.stats.dropped_far_from_clock += 1
            self.warnings.warn(f"{cell}/{topic}: refused a message "
                               f"of stamp {_stamp(key)}: "
                               f"{gate.describe(verdict, key, clock_ns or key)}")
            return FAR_FROM_CLOCK
        if key in self._resolved.get(cell, ()):
            self.stats.dropped_stale += 1
            self.warnings.warn(f"{cell}/{topic}: dropped a message of stamp "
                               f"{_stamp(key)}: stale (that episode is finished)")
            return "finished"
        newest = self._newest_assembled.get(cell)
        if newest is not None and key <= newest:
            if newest - key <= self.jump_threshold * 1e9:
                self.stats.dropped_stale += 1
                self.warnings.warn(f"{cell}/{topic}: dropped a message of "
                                   f"stamp {_stamp(key)}: stale (a newer episode, "
                                   f"{_stamp(newest)}, is finished)")
                return STALE
            # Much older than the newest transition: the cell's clock went back.
            self.stats.clock_jumps += 1
            self.log.warning(f"{cell}: episode stamps went back by {(newest - key) / 1e9:.1f} s "
                             "(a restarted clock?): following them")
            del self._newest_assembled[cell]
        return None

    def _add_camera(self, cell: str, topic: str, msg: Any) -> None:
        camera = self._cameras.setdefault(cell, _Camera())
        if topic == contract.CAMERA_INFO:
            camera.info = msg
        else:
            camera.pose = msg
        if camera.info is None or camera.pose is None:
            return
        try:
            camera.model = contract.camera_from_msgs(camera.info, camera.pose)
        except ValueError as error:
            self.stats.dropped_malformed += 1
            kept = "keeping the previous camera" if camera.model else "no camera yet"
            self.log.warning(f"{cell}/{topic}: camera refused: {error}; {kept}")

    def _open_episode(self, cell: str, key: int, now: float | None) -> _Episode:
        self._arrivals += 1
        episode = _Episode(cell, key, now, order=self._arrivals)
        jump = self.jump_threshold * 1e9
        for old in [e for e in self._open.values() if e.cell == cell and e.key < key - jump]:
            if old.terminal is None or not self._ready(old):
                self._drop(old, f"{SUPERSEDED}: unfinished, and an episode "
                           f"{(key - old.key) / 1e9:.0f} s newer began", SUPERSEDED)
        self._open[(cell, key)] = episode
        in_cell = sorted((e for e in self._open.values() if e.cell == cell),
                         key=lambda e: e.order)
        for old in in_cell[: max(0, len(in_cell) - self.max_open_per_cell)]:
            self._drop(old, f"more than {self.max_open_per_cell} episodes of the cell are open")
        return episode

    def _release(self, now: float | None) -> list[AssembledTransition]:
        if now is not None and self.assembly_timeout > 0.0:
            for episode in list(self._open.values()):
                complete = episode.terminal is not None and self._ready(episode)
                if not complete and episode.last_seen is not None and \
                        now - episode.last_seen > self.assembly_timeout:
                    missing = self._missing(episode)
                    what = f"missing {missing}" if episode.terminal else "no terminal message"
                    self._drop(episode, f"incomplete after {self.assembly_timeout:g} s ({what})")
        out: list[AssembledTransition] = []
        progress = True
        while progress:
            progress = False
            for episode in list(self._terminated):
                if self._older_open(episode) or not self._ready(episode):
                    continue
                self._terminated.remove(episode)
                assembled = self._finish(episode)
                if assembled is not None:
                    out.append(assembled)
                progress = True
                break
        return out

    def _older_open(self, episode: _Episode) -> bool:
        """An older open episode of its cell close enough in time to be its predecessor
        (one far older is from before a clock jump or stray: it holds nothing up)."""
        jump = self.jump_threshold * 1e9
        return any(c == episode.cell and episode.key - jump <= k < episode.key
                   for c, k in self._open)

    def _missing(self, episode: _Episode) -> list[str]:
        needed = REQUIRED_PARTS.get(episode.terminal or "", ())
        return [p for p in needed if p not in episode.parts]

    def _ready(self, episode: _Episode) -> bool:
        """Whether the terminated episode can be resolved now (assembled or dropped)."""
        if episode.terminal == contract.EPISODE_ABORTED:
            return True
        needed = REQUIRED_PARTS[episode.terminal]
        if any(p in episode.malformed for p in needed):
            return True  # dropped at once, it can never complete
        return not self._missing(episode) and self.camera(episode.cell) is not None

    def _finish(self, episode: _Episode) -> AssembledTransition | None:
        del self._open[(episode.cell, episode.key)]
        self._mark_resolved(episode)
        name = f"{episode.cell} episode {_stamp(episode.key)}"
        if episode.terminal == contract.EPISODE_ABORTED:
            self.stats.aborted += 1
            self.log.info(f"{name}: aborted, not learned from")
            self._report(episode.cell, episode.key, ABORTED)
            return None
        bad = {p: r for p, r in episode.malformed.items() if p in REQUIRED_PARTS[episode.terminal]}
        if bad:
            self.stats.dropped_malformed += 1
            self.warnings.warn(f"{name}: dropped, malformed parts {bad}")
            self._report(episode.cell, episode.key, MALFORMED)
            return None
        index = self._emitted.get(episode.cell, 0)
        try:
            transition = _build(episode, self._cameras[episode.cell], index, self.stats)
        except ValueError as error:
            self.stats.dropped_malformed += 1
            self.warnings.warn(f"{name}: dropped, {error}")
            self._report(episode.cell, episode.key, MALFORMED)
            return None
        self._emitted[episode.cell] = index + 1
        self._newest_assembled[episode.cell] = max(
            episode.key, self._newest_assembled.get(episode.cell, episode.key))
        self.stats.emitted += 1
        return AssembledTransition(episode.cell, episode.key, transition)

    def _drop(self, episode: _Episode, detail: str, reason: str = INCOMPLETE) -> None:
        del self._open[(episode.cell, episode.key)]
        if episode in self._terminated:
            self._terminated.remove(episode)
        self._mark_resolved(episode)
        self.stats.dropped_incomplete += 1
        self.warnings.warn(f"{episode.cell} episode {_stamp(episode.key)}: dropped, {detail}; "
                           f"it had {sorted(episode.parts)}")
        self._report(episode.cell, episode.key, reason)

    def _mark_resolved(self, episode: _Episode) -> None:
        self._resolved.setdefault(episode.cell, deque(maxlen=_RESOLVED_MEMORY)).append(
            episode.key)

    def _report(self, cell: str, key: int, reason: str) -> None:
        if self.on_drop is not None:
            self.on_drop(cell, key, reason)


def _stamp_of(msg: Any) -> Any:
    """The stamp of a Header or of a message with a header; None otherwise."""
    if isinstance(msg, Header):
        return msg.stamp
    header = getattr(msg, "header", None)
    return header.stamp if isinstance(header, Header) else None


def _stamp(key: int) -> str:
    return f"{key // 1_000_000_000}.{key % 1_000_000_000:09d}"


_CHECKS: dict[type, Callable[[Any], object]] = {
    Image: contract.image_from_msg,
    PoseStamped: contract.pose_from_msg,
    # C2: a push (torque.z = off the centre of mass) or the second hand (frame helper_hand)
    WrenchStamped: contract.applied_from_msg,
}


def _check_part(topic: str, msg: Any) -> str | None:
    """The contract's checked conversion of a part (without the camera): the reason it
    fails, or None."""
    try:
        _CHECKS[PART_TYPES[topic]](msg)
    except ValueError as error:
        return str(error)
    return None


def _build(episode: _Episode, camera: _Camera, index: int,
           stats: AssemblerStats | None = None) -> Transition:
    """Convert the parts (pixels from world poses, images of the camera's size); held
    configurations outside the image are clipped to it (see the module docstring)."""
    from mixadv_ros.learning.algorithm import Transition  # torch: only where one is built
    from mixadv_ros.learning.policy import GraspPose

    model = camera.model
    size = (camera.info.height, camera.info.width)
    images = {p: contract.image_from_msg(episode.parts[p], size)
              for p in _IMAGES if p in episode.parts}
    poses = {}
    for part in _POSES:
        if part in episode.parts:
            x, y, z, yaw = contract.pose_from_msg(episode.parts[part])
            u, v = model.world_to_pixel(x, y, z)
            if not model.contains(u, v):
                if part == contract.EPISODE_GRASP:
                    raise ValueError(f"{part} at ({x:.3f}, {y:.3f}, {z:.3f}) m is outside the "
                                     f"image: pixel ({u:.1f}, {v:.1f})")
                u = min(max(u, 0.0), size[1] - 1.0)
                v = min(max(v, 0.0), size[0] - 1.0)
                if stats is not None:
                    stats.held_clipped += 1
            poses[part] = GraspPose(u, v, yaw)
    state, grasp = images[contract.EPISODE_STATE], poses[contract.EPISODE_GRASP]
    if episode.terminal == contract.EPISODE_GRASP_FAILED:
        return Transition(index, state, grasp, False)
    contract.applied_from_msg(episode.parts[contract.EPISODE_WRENCH])
    snatched = episode.terminal == contract.EPISODE_SNATCHED
    return Transition(
        index, state, grasp, True,
        image_lifted=images[contract.EPISODE_LIFTED],
        held_before=poses[contract.EPISODE_HELD],
        force_applied=True,
        image_after=images[contract.EPISODE_AFTER_FORCE],
        held_after=None if snatched else poses[contract.EPISODE_HELD_AFTER],
        snatched=snatched,
    )
