"""The stamp gate: no single message poisons the stale/duplicate logic."""

import pytest

from mixadv_ros.graph.stamps import NS, EpisodeStampGate, StampVerdict

NOW = 1_800_000_000 * NS


def test_new_duplicate_stale():
    gate = EpisodeStampGate()
    assert gate.check(NOW, NOW) is StampVerdict.NEW
    assert gate.check(NOW, NOW) is StampVerdict.DUPLICATE
    assert gate.check(NOW - NS, NOW) is StampVerdict.STALE
    assert gate.check(NOW + NS, NOW + NS) is StampVerdict.NEW


def test_future_stamp_is_refused_and_does_not_poison():
    gate = EpisodeStampGate(max_clock_skew=300.0)
    assert gate.check(NOW + 100_000 * NS, NOW) is StampVerdict.FAR_FROM_CLOCK
    assert gate.check(NOW, NOW) is StampVerdict.NEW  # the real episode after it


def test_far_past_stamp_is_refused():
    gate = EpisodeStampGate(max_clock_skew=300.0)
    assert gate.check(NOW, NOW) is StampVerdict.NEW
    assert gate.check(NOW - 100_000 * NS, NOW) is StampVerdict.FAR_FROM_CLOCK
    assert gate.check(NOW + NS, NOW + NS) is StampVerdict.NEW


def test_future_stamp_within_skew_cannot_block_later_episodes():
    gate = EpisodeStampGate(max_clock_skew=300.0, jump_threshold=30.0)
    assert gate.check(NOW + 200 * NS, NOW).admitted
    verdict = gate.check(NOW + NS, NOW + NS)  # 199 s older than the bad one
    assert verdict is StampVerdict.CLOCK_JUMP and verdict.admitted
    assert gate.check(NOW + 2 * NS, NOW + 2 * NS) is StampVerdict.NEW


def test_sender_clock_jumps_back():
    gate = EpisodeStampGate(max_clock_skew=float("inf"))
    gate.check(5000 * NS, 5000 * NS)
    assert gate.check(3 * NS, 5001 * NS) is StampVerdict.CLOCK_JUMP
    assert gate.check(4 * NS, 5002 * NS) is StampVerdict.NEW


def test_receiver_clock_jumps_back():
    gate = EpisodeStampGate()
    gate.check(5000 * NS, 5000 * NS)
    assert gate.check(10 * NS, 10 * NS) is StampVerdict.NEW  # both restarted
    assert gate.check(11 * NS, 11 * NS) is StampVerdict.NEW


@pytest.mark.parametrize("bad", [0, -1, float("nan"), True, "1"])
def test_bad_settings(bad):
    with pytest.raises(ValueError, match="must be a number"):
        EpisodeStampGate(max_clock_skew=bad)
