"""Which episode stamps a node admits: no single message may poison its stale/duplicate
logic, and a clock that jumps backward (a restarted simulation) is followed.

Every episode of the contract is named by its header stamp (``contract.episode_key``,
nanoseconds). A node that keeps "the newest episode seen" to drop stale and duplicate
messages is open to one message stamped far in the future: every real episode after it
looks stale. :class:`EpisodeStampGate` therefore

* refuses a stamp more than ``max_clock_skew`` seconds from the receiving node's own
  clock (future or past);
* drops a stamp equal to the newest admitted one (duplicate) or a little older than it
  (stale: a late part of an episode that is over);
* follows a stamp that is more than ``jump_threshold`` seconds older than the newest
  admitted one: the sender's clock jumped back (a restarted simulation), or the newest
  admitted stamp was wrong; either way the newest is reset to this stamp;
* forgets the newest stamp when the receiver's own clock jumps back by more than
  ``jump_threshold``.

The gate is plain Python (no rclpy) so nodes and tests share it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

NS = 1_000_000_000


class StampVerdict(Enum):
    """What the gate made of a stamp."""

    NEW = "new"  # newer than every admitted stamp: admitted
    CLOCK_JUMP = "clock_jump"  # much older than the newest: the clock jumped back; admitted
    DUPLICATE = "duplicate"  # the newest admitted stamp again: dropped
    STALE = "stale"  # a little older than the newest: dropped
    FAR_FROM_CLOCK = "far_from_clock"  # too far from the receiver's clock: refused

    @property
    def admitted(self) -> bool:
        return self in (StampVerdict.NEW, StampVerdict.CLOCK_JUMP)


@dataclass
class EpisodeStampGate:
    """Admission of episode stamps for one stream (one cell's episodes at one node).

    Parameters
    ----------
    max_clock_skew : seconds a stamp may differ from the receiver's clock; ``inf`` turns
        the check off (e.g. for a bag replayed long after it was recorded).
    jump_threshold : seconds; an admitted stream going back by more than this is a clock
        jump, not a stale message.
    """

    max_clock_skew: float = 300.0
    jump_threshold: float = 30.0

    def __post_init__(self) -> None:
        for name in ("max_clock_skew", "jump_threshold"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or math.isnan(value) or value <= 0:
                raise ValueError(f"{name} must be a number > 0 s, got {value!r}")
        self.newest: int | None = None
        self._last_now: int | None = None

    def check(self, key: int, now_ns: int) -> StampVerdict:
        """Judge the stamp ``key`` (ns) at the receiver's time ``now_ns`` (ns); an
        admitted stamp becomes the newest."""
        jump = int(self.jump_threshold * NS)
        if self._last_now is not None and now_ns < self._last_now - jump:
            self.newest = None  # our own clock went back: what we saw is from another time
        self._last_now = now_ns
        if math.isfinite(self.max_clock_skew) and abs(key - now_ns) > self.max_clock_skew * NS:
            return StampVerdict.FAR_FROM_CLOCK
        if self.newest is None or key > self.newest:
            self.newest = key
            return StampVerdict.NEW
        if key == self.newest:
            return StampVerdict.DUPLICATE
        if self.newest - key > jump:
            self.newest = key
            return StampVerdict.CLOCK_JUMP
        return StampVerdict.STALE

    def describe(self, verdict: StampVerdict, key: int, now_ns: int) -> str:
        """A log line's reason for a verdict."""
        if verdict is StampVerdict.FAR_FROM_CLOCK:
            return (f"stamp {(key - now_ns) / NS:+.1f} s from this node's clock "
                    f"(max_clock_skew {self.max_clock_skew:g} s)")
        if verdict is StampVerdict.CLOCK_JUMP:
            return f"clock jumped back by more than {self.jump_threshold:g} s: following it"
        return f"{verdict.value} stamp (newest admitted {format_key(self.newest)})"


def format_key(key: int | None) -> str:
    """A stamp key as ``sec.nanosec``."""
    if key is None:
        return "none"
    return f"{key // NS}.{key % NS:09d}"
