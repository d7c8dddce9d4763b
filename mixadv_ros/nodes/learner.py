"""ROS 2 node ``learner``: Algorithm 1 over the episode topics of one or more cells.

The node subscribes to every episode topic of every cell in ``cells``, assembles the
transitions (``graph.transitions.TransitionAssembler``) and hands them to the shared
training loop, ``learning.run.LearningRun`` (``Learner.observe`` for each transition,
``Learner.update`` after every ``episodes_per_iteration`` (M), the state written
atomically after each; the in-process protocol runs the same loop). After each update
it publishes ``/weights`` (latched).

Keeping up: reception and learning run in different threads. The executor only
assembles messages (fast), so the DDS queues are drained at any cell rate; a learning
thread takes the assembled transitions in order from a queue of at most
``max_queued_transitions``. A transition that finds the queue full is dropped, counted
and acknowledged as such, never lost silently. Every complete episode of a cell is
acknowledged on ``<cell>/episode/learned`` (``std_msgs/Header``: the episode's stamp,
``frame_id`` ``"learned"`` or ``"dropped: <reason>"``; contract C3), which a sim bridge
with ``pace_to_learner`` waits for, and counted in ``/diagnostics``
(``episodes_learned``, ``episodes_dropped``, ``dropped: <reason>``). A repeated drop
reason is logged once, then summarised.

Stopping: on SIGINT or SIGTERM the transition being learned is finished (its files
written), transitions still queued are not learned (nor acknowledged; one log line
counts them), and nothing is published once the context is gone. The files then
resume exactly (``learning.run.LearnerStore``); a SIGKILL loses at most the
transition in progress, which was never acknowledged.

Files, beside ``checkpoint`` (``~/.ros/mixadv_ros/learner.safetensors`` by default):
``<name>.safetensors`` (W, Adam, iteration), ``<name>.data.safetensors`` (data set,
random states, counters) and ``<name>.pending.safetensors`` (transitions since the last
update); see ``learning.run``.
"""

from __future__ import annotations

import ctypes
import functools
import math
import os
import threading
import time
from collections import Counter, deque
from dataclasses import dataclass
from pathlib import Path

import rclpy.logging
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header, UInt8MultiArray

from mixadv_ros.graph import contract
from mixadv_ros.graph.params import check_finite, declare_settings, setting
from mixadv_ros.graph.runtime import REFUSED, run_node
from mixadv_ros.graph.stamps import format_key
from mixadv_ros.graph.transitions import (
    ASSEMBLER_TOPICS,
    CAMERA_TYPES,
    AssembledTransition,
    TransitionAssembler,
    cell_namespaces,
    cell_topic,
)
from mixadv_ros.learning.algorithm import FORCE_RULES, LEARNER_KINDS, LearnerConfig, Transition
from mixadv_ros.learning.checkpoints import CheckpointError
from mixadv_ros.learning.grasp_net import configure_cpu
from mixadv_ros.learning.run import LearnerStore, LearningRun, RunConfig

DEFAULT_CHECKPOINT = "~/.ros/mixadv_ros/learner.safetensors"
DIAGNOSTICS = contract.DIAGNOSTICS
#: ``<cell>/episode/learned``: one acknowledgement per complete episode (contract C3).
EPISODE_LEARNED = contract.EPISODE_LEARNED
LEARNED_QOS = contract.LEARNED_QOS
# The reader side of the episode topics: deeper than the writers' 50 so that a burst
# (e.g. both cells ending an episode while the executor runs a timer) never overwrites
# an untaken message; depth does not enter QoS compatibility.
RECEPTION_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                           history=HistoryPolicy.KEEP_LAST, depth=500,
                           durability=DurabilityPolicy.VOLATILE)
LEARNED = "learned"
BEHIND = "learner behind (max_queued_transitions)"
DONE = "max_iterations reached"

# glibc malloc settings of the learner process (mallopt's parameter numbers, malloc.h).
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD, _M_ARENA_MAX = -1, -3, -8
#: Heap arenas: the executor, the learning thread and the DDS threads would otherwise get
#: one each (up to 8 per core), each keeping its own freed memory.
MALLOC_ARENA_MAX = 2
#: Blocks from this size up (images 285 x 285 x 3 = 244 kB, the update's activations)
#: get their own mapping, returned to the system when freed. Setting it also stops
#: glibc from raising the threshold after each large free (up to 32 MB), after which
#: every image and batch would land in the heaps and fragment them as episodes go by.
MALLOC_MMAP_THRESHOLD = 128 * 1024
MALLOC_TRIM_THRESHOLD = 1024 * 1024  # free heap top kept before it is given back


@functools.cache
def _libc() -> ctypes.CDLL | None:
    try:
        libc = ctypes.CDLL("libc.so.6")  # glibc's soname on Linux
    except OSError:
        return None
    return libc if hasattr(libc, "mallopt") and hasattr(libc, "malloc_trim") else None


def lean_malloc() -> bool:
    """Set the learner's glibc malloc options (see ``MALLOC_ARENA_MAX`` and
    ``MALLOC_MMAP_THRESHOLD``); call before the node's threads start. Returns False
    where the C library is not glibc (nothing changed). What is learned is unchanged:
    only where freed memory goes."""
    libc = _libc()
    if libc is None:
        return False
    return all(libc.mallopt(option, value) == 1 for option, value in (
        (_M_ARENA_MAX, MALLOC_ARENA_MAX), (_M_MMAP_THRESHOLD, MALLOC_MMAP_THRESHOLD),
        (_M_TRIM_THRESHOLD, MALLOC_TRIM_THRESHOLD)))


def release_free_memory() -> None:
    """Give the heaps' free pages back to the system (``malloc_trim``), e.g. after an
    update freed its batches; no-op without glibc."""
    libc = _libc()
    if libc is not None:
        libc.malloc_trim(0)


@dataclass(frozen=True)
class LearnerNodeConfig:
    """Settings of the learner node (its ROS parameters) and of offline training."""

    cells: tuple[str, ...] = setting(("/cell0",), "namespaces of the cells whose episodes "
                                     "are learned from")
    kind: str = setting("mixed", "mixed (force classification, the paper) or baseline "
                        "(every force adversarial)")
    episodes_per_iteration: int = setting(10, "M: observed transitions per update of W")
    unclassified_iterations: int = setting(LearnerConfig.unclassified_iterations,
                                           "first iterations that call every force "
                                           "adversarial (the reward prior)")
    updates_per_iteration: int = setting(LearnerConfig.updates_per_iteration,
                                         "gradient steps per update of W")
    learning_rate: float = setting(LearnerConfig.learning_rate, "Adam's learning rate")
    seed: int = setting(0, "seed of the learner (vote samples, augmentation, batches) "
                        "and of a fresh net's weights")
    initial_weights: str = setting("", "checkpoint to start from (e.g. the R^R prior); "
                                   "'' = a fresh net from seed")
    patch_size: int = setting(0, "px: side of the CNN's grasp patch; 0 = the "
                              "initial_weights' (a fresh net: 64); else a fresh net of this "
                              "size, or a check that initial_weights has it")
    checkpoint: str = setting(DEFAULT_CHECKPOINT, "the learner's checkpoint ('~' expanded); "
                              "its .data and .pending files sit beside it; resumed on start")
    max_iterations: int = setting(0, "stop learning after this many iterations; 0 = never")
    assembly_timeout: float = setting(60.0, "s an incomplete episode may wait for its "
                                      "missing parts")
    max_open_episodes: int = setting(64, "open (incomplete) episodes per cell before the "
                                     "oldest is dropped: a burst delivers the topics of "
                                     "one episode out of step by tens of episodes")
    max_clock_skew: float = setting(300.0, "s an episode stamp may differ from this node's "
                                    "clock before it is refused (.inf: no check, e.g. "
                                    "for a sim clock the node does not share)")
    max_queued_transitions: int = setting(64, "assembled transitions waiting to be learned "
                                          "before new ones are dropped (and acknowledged "
                                          "as dropped)")
    alpha: float = setting(LearnerConfig.alpha, "Eq. 2 trade-off between grasping and "
                           "withstanding the force")
    batch_size: int = setting(LearnerConfig.batch_size, "records per gradient step")
    weight_decay: float = setting(LearnerConfig.weight_decay, "Adam's weight decay")
    augment: bool = setting(LearnerConfig.augment, "mirror patches at random (exact "
                            "symmetries of a top-down grasp)")
    vote_samples: int = setting(LearnerConfig.vote_samples, "grasp samples of the force "
                                "classification vote")
    vote_sigma_px: float = setting(LearnerConfig.vote_sigma_px, "px: sigma of the vote's "
                                   "samples around the held configuration")
    vote_min_gain: float = setting(-1.0, "a vote sample is collaborative only if "
                                   "R(s++) > R(s+) + this; negative: Algorithm 1's printed "
                                   "R(s++) >= R(s+)")
    vote_tolerance: float = setting(-1.0, "a vote sample is collaborative if R(s++) >= "
                                    "R(s+) - this (the CNN's noise on an unchanged grasp); "
                                    "negative: none. Not with vote_min_gain")
    vote_rescale: float = setting(1.0, "magnification of the lifted views s+, s++ against "
                                  "s, undone before the vote ((H - grasp plane) / (H - grasp "
                                  "plane - lift) for the cell's camera); 1 = the paper's "
                                  "unscaled views")
    vote_weights: str = setting(LearnerConfig.vote_weights, "whose predicted reward the vote "
                                "compares: current (the net being trained, Algorithm 1) or "
                                "prior (a frozen copy of initial_weights, which must be set)")
    vote_head: str = setting(LearnerConfig.vote_head, "which output the vote compares: "
                             "reward (R, Algorithm 1) or hold (a factored net's P(hold | "
                             "lift); initial_weights must be a factored net's)")
    vote_view: str = setting(LearnerConfig.vote_view, "where the vote asks the CNN: lifted "
                             "(s+ and s++ at the held configuration, Algorithm 1) or table "
                             "(the table image s at the grasps that hold the object as s+ "
                             "and s++ show it, the object registered between the views); "
                             "table needs lifted_magnification")
    lifted_magnification: float = setting(0.0, "how much larger the lifted object looks than "
                                          "on the table, (H - grasp plane) / (H - grasp "
                                          "plane - lift) of the top camera (the sim cell's: "
                                          "1.222); 0 = not set, only vote_view table reads it")
    lifted_views: bool = setting(LearnerConfig.lifted_views, "also record each recorded "
                                 "force's outcome on the lifted view s+ at the held "
                                 "configuration, so the CNN learns the views the vote "
                                 "compares (false: the paper's data set, s only)")
    force_rule: str = setting(LearnerConfig.force_rule, "rule for a force the object "
                              "survived: vote (Algorithm 1). The oracle rules of the "
                              "ablations need the agent's intent or the true label, which "
                              "no episode topic carries, so the node refuses them")

    def __post_init__(self) -> None:
        object.__setattr__(self, "cells", cell_namespaces(self.cells))
        if self.kind not in LEARNER_KINDS:
            raise ValueError(f"kind must be one of {LEARNER_KINDS}, got {self.kind!r}")
        for name, minimum in (("episodes_per_iteration", 1), ("unclassified_iterations", 0),
                              ("updates_per_iteration", 1), ("seed", 0),
                              ("max_iterations", 0), ("max_queued_transitions", 1),
                              ("max_open_episodes", 1), ("batch_size", 1), ("vote_samples", 1),
                              ("patch_size", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
                raise ValueError(f"{name} must be an int >= {minimum}, got {value!r}")
        if not (isinstance(self.learning_rate, (int, float)) and self.learning_rate > 0
                and math.isfinite(self.learning_rate)):
            raise ValueError(f"learning_rate must be > 0, got {self.learning_rate!r}")
        for name in ("assembly_timeout", "alpha", "weight_decay", "vote_sigma_px"):
            check_finite(name, getattr(self, name), minimum=0.0)
        check_finite("vote_min_gain", self.vote_min_gain)
        if isinstance(self.max_clock_skew, bool) or not isinstance(
                self.max_clock_skew, (int, float)) or not self.max_clock_skew > 0:
            raise ValueError(f"max_clock_skew must be > 0 s (or .inf), got "
                             f"{self.max_clock_skew!r}")
        for name in ("augment", "lifted_views"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be true or false, got {getattr(self, name)!r}")
        if not isinstance(self.checkpoint, str) or not self.checkpoint.strip():
            raise ValueError("checkpoint must be a file path")
        if not isinstance(self.initial_weights, str):
            raise ValueError(f"initial_weights must be a path or '', got {self.initial_weights!r}")
        check_finite("vote_tolerance", self.vote_tolerance)
        check_finite("vote_rescale", self.vote_rescale)
        check_finite("lifted_magnification", self.lifted_magnification, minimum=0.0)
        if self.vote_view == "table" and not self.lifted_magnification > 0:
            raise ValueError("vote_view 'table' needs lifted_magnification > 0: (H - grasp "
                             "plane) / (H - grasp plane - lift) of the top camera (the sim "
                             "cell's: 1.222)")
        if self.force_rule in FORCE_RULES and self.force_rule != "vote":
            raise ValueError(f"force_rule {self.force_rule!r} needs what no episode topic "
                             "carries (the agent's intent, the true label or the grasp's lever "
                             "arm); the learner node runs 'vote'")
        self.learner_config()  # LearnerConfig's own checks (e.g. an unknown force_rule)
        if self.vote_head == "hold" and not self.initial_weights:
            raise ValueError("vote_head 'hold' needs a factored net: set initial_weights to "
                             "a checkpoint of GraspNetConfig.reward_model 'factored'")
        if self.vote_weights == "prior" and not self.initial_weights:
            raise ValueError("vote_weights 'prior' votes with initial_weights: set it to the "
                             "R^R prior's checkpoint")

    def learner_config(self) -> LearnerConfig:
        """The ``LearnerConfig`` of Algorithm 1."""
        return LearnerConfig(
            kind=self.kind, alpha=float(self.alpha),
            unclassified_iterations=self.unclassified_iterations,
            learning_rate=float(self.learning_rate), weight_decay=float(self.weight_decay),
            batch_size=self.batch_size, updates_per_iteration=self.updates_per_iteration,
            vote_samples=self.vote_samples, vote_sigma_px=float(self.vote_sigma_px),
            vote_min_gain=None if self.vote_min_gain < 0 else float(self.vote_min_gain),
            vote_tolerance=None if self.vote_tolerance < 0 else float(self.vote_tolerance),
            vote_rescale=None if self.vote_rescale == 1 else float(self.vote_rescale),
            vote_weights=self.vote_weights, vote_head=self.vote_head,
            vote_view=self.vote_view, lifted_magnification=(float(self.lifted_magnification)
                                  if self.vote_view == "table" else None),
            force_rule=self.force_rule, augment=self.augment,
            lifted_views=self.lifted_views, seed=self.seed)

    def run_config(self) -> RunConfig:
        """What ``learning.run.LearningRun`` takes."""
        return RunConfig(self.learner_config(), self.episodes_per_iteration,
                         self.initial_weights, self.max_iterations, self.patch_size)

    def assembler(self, logger=None, on_drop=None) -> TransitionAssembler:
        """The transition assembler with these settings."""
        return TransitionAssembler(self.assembly_timeout, self.max_open_episodes,
                                   logger=logger, max_clock_skew=self.max_clock_skew,
                                   on_drop=on_drop)

    @property
    def checkpoint_path(self) -> Path:
        return Path(self.checkpoint).expanduser()


class _Log:
    """The node's logger while its context is valid; once a signal has shut the context
    down (the learning thread may still be finishing an update), a logger that is not the
    node's, so rcl does not try to publish the lines on /rosout."""

    def __init__(self, node: Node) -> None:
        self._node = node
        self._stopping = rclpy.logging.get_logger(f"{node.get_name()}.stopping")

    def __getattr__(self, level: str):
        logger = self._node.get_logger() if self._node.context.ok() else self._stopping
        return getattr(logger, level)


def _describe_outcome(t: Transition) -> str:
    if not t.pre_success:
        return "grasp failed"
    return "snatched" if t.snatched else "withstood"


class LearnerNode(Node):
    """The ``learner`` node; see the module docstring."""

    def __init__(self) -> None:
        super().__init__("learner")
        self.settings = declare_settings(self, LearnerNodeConfig)
        self.log = _Log(self)
        self.run = LearningRun(self.settings.run_config(),
                               LearnerStore(self.settings.checkpoint_path), log=self.log)
        state = "resumed" if self.run.resumed else "started"
        self.get_logger().info(
            f"{state} a {self.settings.kind} learner at iteration {self.run.iteration} with "
            f"{len(self.run.learner.data)} records ({self.run.pending} transitions pending), "
            f"checkpoint {self.settings.checkpoint_path}")
        self.assembler = self.settings.assembler(self.log, self._on_drop)
        self._weights_pub = self.create_publisher(UInt8MultiArray, contract.WEIGHTS,
                                                  contract.LATCHED_QOS)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        self._learned_pubs = {cell: self.create_publisher(
            Header, cell_topic(cell, EPISODE_LEARNED), LEARNED_QOS)
            for cell in self.settings.cells}
        self._lock = threading.Condition()
        self._queue: deque[AssembledTransition] = deque()
        self._stopping = False
        self._drops: Counter[str] = Counter()
        self._learned = 0
        self._last_loss: float | None = None
        self._done_logged = False
        self._episode_subscriptions = []
        for cell in self.settings.cells:
            for topic, msg_type in ASSEMBLER_TOPICS.items():
                qos = contract.LATCHED_QOS if topic in CAMERA_TYPES else RECEPTION_QOS
                self._episode_subscriptions.append(self.create_subscription(
                    msg_type, cell_topic(cell, topic),
                    lambda msg, c=cell, t=topic: self._on_message(t, msg, c), qos))
        self._worker = threading.Thread(target=self._work, name="learning")
        self._worker.start()
        self.create_timer(1.0, self._on_timer)
        self._publish(self._weights_pub, contract.weights_to_msg(self.run.weights_blob()))
        self._publish_diagnostics()

    # ---------------------------------------------------------------- reception
    def _on_message(self, topic: str, msg, cell: str) -> None:
        clock_ns = self.get_clock().now().nanoseconds
        self._enqueue(self.assembler.add(topic, msg, cell, now=time.monotonic(),
                                         clock_ns=clock_ns))

    def _on_timer(self) -> None:
        self._enqueue(self.assembler.expire(time.monotonic()))
        self._publish_diagnostics()

    def _enqueue(self, assembled: list[AssembledTransition]) -> None:
        for item in assembled:
            with self._lock:
                full = len(self._queue) >= self.settings.max_queued_transitions
                if not full:
                    self._queue.append(item)
                    self._lock.notify()
            if full:
                self.assembler.warnings.warn(
                    f"{item.cell} episode {format_key(item.key)}: dropped, the "
                    f"learner is {self.settings.max_queued_transitions} transitions behind "
                    "(max_queued_transitions)")
                self._on_drop(item.cell, item.key, BEHIND)

    def _on_drop(self, cell: str, key: int, reason: str) -> None:
        with self._lock:
            self._drops[reason] += 1
        self._acknowledge(cell, key, f"dropped: {reason}")

    def _acknowledge(self, cell: str, key: int, text: str) -> None:
        publisher = self._learned_pubs.get(cell)
        if publisher is not None:
            self._publish(publisher, Header(stamp=contract.stamp_from_key(key), frame_id=text))

    # ----------------------------------------------------------------- learning
    def _work(self) -> None:
        """The learning thread: one transition at a time, in assembly order."""
        while True:
            with self._lock:
                while not self._queue and not self._stopping:
                    self._lock.wait()
                if self._stopping:
                    return
                item = self._queue.popleft()
            try:
                self._learn(item)
            except (OSError, ValueError) as error:  # e.g. a full disk: nothing more is learned
                self.log.fatal(f"cannot learn: {error}; stopping")
                self.context.try_shutdown()
                return

    def _learn(self, assembled: AssembledTransition) -> None:
        t = assembled.transition
        observation = self.run.observe(t)
        if observation is None:
            if not self._done_logged:
                self.log.info(f"max_iterations {self.settings.max_iterations} reached: "
                                       "no longer learning")
                self._done_logged = True
            self._on_drop(assembled.cell, assembled.key, DONE)
            return
        decision = observation.decision
        label = decision.label.value if decision.label is not None else "no force"
        self.log.info(
            f"{assembled.cell} episode {format_key(assembled.key)} "
            f"(transition {self.run.learner.stats.observed}): "
            f"{_describe_outcome(t)}, {label}, "
            f"{'recorded' if decision.recorded else 'ignored'}")
        with self._lock:
            self._learned += 1
            if observation.updated:
                self._last_loss = observation.loss
        if observation.updated and self._publish(
                self._weights_pub, contract.weights_to_msg(self.run.weights_blob())):
            self.log.info(f"published the weights of iteration {self.run.iteration}")
        if observation.updated:
            release_free_memory()  # the update's batches and the data file's bytes
        self._acknowledge(assembled.cell, assembled.key, LEARNED)
        self._publish_diagnostics()

    # ----------------------------------------------------------------- output
    def _publish(self, publisher, msg) -> bool:
        """Publish unless the context is gone (a signal shut it down while learning)."""
        if not self.context.ok():
            return False
        try:
            publisher.publish(msg)
        except Exception:
            if self.context.ok():
                raise  # a real failure, not the shutdown race
            return False
        return True

    def _publish_diagnostics(self) -> None:
        stats, assembler = self.run.learner.stats, self.assembler.stats
        with self._lock:
            drops, learned, queued = dict(self._drops), self._learned, len(self._queue)
            loss = self._last_loss
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name=self.get_fully_qualified_name(),
                                  message=f"iteration {self.run.iteration}")
        if drops.get(BEHIND):
            status.level = DiagnosticStatus.WARN
            status.message += f"; {drops[BEHIND]} episodes dropped, the learner fell behind"
        values = {
            "iteration": self.run.iteration, "pending": self.run.pending,
            "records": len(self.run.learner.data), "observed": stats.observed,
            "forces": stats.forces, "ignored_collaborative": stats.ignored_collaborative,
            "labelled_adversarial": stats.labelled_adversarial,
            "recorded_lifted": stats.recorded_lifted,
            "last_loss": "" if loss is None else f"{loss:.6f}",
            "done": self.run.done, "open_episodes": self.assembler.open_episodes,
            "queued": queued, "episodes_learned": learned,
            "episodes_dropped": sum(drops.values()),
            **{f"dropped: {reason}": count for reason, count in sorted(drops.items())},
            **{f"assembler_{k}": v for k, v in vars(assembler).items()},
        }
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._publish(self._diagnostics_pub, array)

    def close(self) -> None:
        """Finish the transition being learned, then stop the learning thread (called by
        ``run_node`` on shutdown)."""
        with self._lock:
            self._stopping = True
            left = len(self._queue)
            self._lock.notify_all()
        try:
            self._worker.join()
        except KeyboardInterrupt:
            # A second Ctrl-C: stop now. Every file write is atomic, so the files hold the
            # state before the update in progress, which a resume redoes.
            self.log.warning("second interrupt: stopping without finishing the "
                                      "update in progress (it is redone on resume)")
            os._exit(130)
        self.assembler.warnings.flush(force=True)  # the counts of repeated drops so far
        if left:
            self.log.info(f"stopped with {left} assembled transitions not learned "
                                   "(not acknowledged)")


def main(args: list[str] | None = None) -> int:
    """``ros2 run mixadv_ros learner``."""
    configure_cpu(1)  # several nodes share a few cores
    lean_malloc()  # before rclpy's and the learning thread start
    return run_node("learner", LearnerNode, args, (*REFUSED, CheckpointError),
                    settings=LearnerNodeConfig, summary=__doc__.split("\n\n")[0])


if __name__ == "__main__":
    raise SystemExit(main())
