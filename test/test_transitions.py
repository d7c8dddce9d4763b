"""TransitionAssembler (no DDS): transitions from episode messages in any order, and
every kind of drop."""

import logging

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import Header
from synthetic_episodes import CAMERA, SIZE, camera_messages, make_episodes

from mixadv_ros.graph import contract
from mixadv_ros.graph.contract import stamp_from_key
from mixadv_ros.graph.transitions import (
    TransitionAssembler,
    cell_topic,
    normalise_namespace,
    split_topic,
)
from mixadv_ros.learning.grasp_net import nearest_angle_index


def assert_same(got, expected):
    assert got.pre_success == expected.pre_success
    assert got.force_applied == expected.force_applied
    assert got.snatched == expected.snatched
    assert got.episode == expected.episode
    for name in ("image", "image_lifted", "image_after"):
        a, b = getattr(got, name), getattr(expected, name)
        assert (a is None) == (b is None), name
        if a is not None:
            np.testing.assert_array_equal(a, b)
    for name in ("grasp", "held_before", "held_after"):
        a, b = getattr(got, name), getattr(expected, name)
        assert (a is None) == (b is None), name
        if a is not None:
            np.testing.assert_allclose(a[:2], b[:2], atol=1e-9)
            assert nearest_angle_index(a.theta, 18) == nearest_angle_index(b.theta, 18)
            assert a.theta == pytest.approx(b.theta, abs=1e-9)


def feed(assembler, messages, cell="/cell0", now=None):
    out = []
    for topic, msg in messages:
        out += assembler.add(topic, msg, cell, now=now)
    return out


def test_in_order_episodes_give_their_transitions_and_aborted_ones_none(caplog):
    episodes = make_episodes(8, seed=1, outcomes=("grasp_failed", "withstood", "snatched",
                                                  "aborted"))
    assembler = TransitionAssembler()
    out = feed(assembler, camera_messages())
    for episode in episodes:
        out += feed(assembler, episode.messages())
    learnable = [e for e in episodes if e.outcome != "aborted"]
    assert [a.key for a in out] == [e.key for e in learnable]
    for index, (assembled, episode) in enumerate(zip(out, learnable, strict=True)):
        assert assembled.cell == "/cell0"
        assert_same(assembled.transition, episode.transition(index))
    assert assembler.stats.emitted == 6 and assembler.stats.aborted == 2
    assert assembler.open_episodes == 0
    assert "aborted, not learned from" in caplog.text


def test_shuffled_messages_give_the_same_transitions_in_stamp_order():
    episodes = make_episodes(6, seed=2)
    messages = camera_messages() + [m for e in episodes for m in e.messages()]
    for seed in range(5):
        order = np.random.default_rng(seed).permutation(len(messages))
        assembler = TransitionAssembler()
        out = feed(assembler, [messages[i] for i in order])
        assert [a.key for a in out] == [e.key for e in episodes]
        for index, (assembled, episode) in enumerate(zip(out, episodes, strict=True)):
            assert_same(assembled.transition, episode.transition(index))


def test_cells_are_assembled_apart_with_an_episode_index_each():
    a, b = make_episodes(3, seed=3), make_episodes(3, seed=4, first_key=2_000_000_000_000)
    assembler = TransitionAssembler()
    feed(assembler, camera_messages(), "/cell0")
    feed(assembler, camera_messages(), "cell1")
    out = []
    for ea, eb in zip(a, b, strict=True):
        out += feed(assembler, eb.messages(), "/cell1")
        out += feed(assembler, ea.messages(), "/cell0")
    assert [(x.cell, x.transition.episode) for x in out] == [
        ("/cell1", 0), ("/cell0", 0), ("/cell1", 1), ("/cell0", 1), ("/cell1", 2), ("/cell0", 2)]
    # Camera of one cell does not stand in for another's.
    lone = TransitionAssembler()
    feed(lone, camera_messages(), "/cell0")
    assert feed(lone, a[0].messages(), "/cell2") == []
    assert lone.camera("/cell2") is None and lone.camera("/cell0") == CAMERA


def test_stale_and_duplicate_messages_are_dropped_with_a_log(caplog):
    first, second, third = make_episodes(3, seed=5, outcomes=("withstood",))
    assembler = TransitionAssembler()
    feed(assembler, camera_messages())
    messages = first.messages()
    out = feed(assembler, messages[:3])
    out += feed(assembler, [messages[1]])  # a duplicate grasp
    out += feed(assembler, messages[3:])
    out += feed(assembler, [messages[-1]])  # the terminal again: stale now
    assert len(out) == 1 and assembler.stats.dropped_duplicate == 1
    assert assembler.stats.dropped_stale == 1
    feed(assembler, third.messages())
    # An episode older than a finished one is unknown: dropped.
    assert feed(assembler, second.messages()) == []
    assert assembler.stats.dropped_stale == 1 + len(second.messages())
    # A finished (here: aborted) episode's late terminal is stale.
    aborted = make_episodes(1, seed=6, first_key=third.key + 10**9)[0]
    stamp = stamp_from_key(aborted.key)
    feed(assembler, aborted.messages()[:1])
    feed(assembler, [(contract.EPISODE_ABORTED, Header(stamp=stamp))])
    feed(assembler, [(contract.EPISODE_SNATCHED, Header(stamp=stamp))])
    assert assembler.stats.aborted == 1
    assert assembler.stats.dropped_stale == 2 + len(second.messages())
    # Two terminals for one open episode: the second is a duplicate.
    fourth = make_episodes(1, seed=6, first_key=aborted.key + 10**9)[0]
    stamp = stamp_from_key(fourth.key)
    feed(assembler, fourth.messages()[:2])
    feed(assembler, [(contract.EPISODE_WITHSTOOD, Header(stamp=stamp))])  # waits for parts
    feed(assembler, [(contract.EPISODE_SNATCHED, Header(stamp=stamp))])
    assert assembler.stats.dropped_duplicate == 2
    assert "stale" in caplog.text and "second terminal" in caplog.text


def test_malformed_parts_drop_their_episode_and_later_ones_still_come(caplog):
    bad_encoding, bad_size, bad_frame, wrong_type, good = make_episodes(
        5, seed=7, outcomes=("withstood",))
    assembler = TransitionAssembler()
    feed(assembler, camera_messages())
    out = []
    messages = bad_encoding.messages()
    messages[0][1].encoding = "mono8"
    out += feed(assembler, messages)
    small = contract.image_to_msg(np.zeros((100, 100, 3), np.uint8),
                                  stamp_from_key(bad_size.key))
    out += feed(assembler, [(contract.EPISODE_LIFTED, small) if t == contract.EPISODE_LIFTED
                            else (t, m) for t, m in bad_size.messages()])
    messages = bad_frame.messages()
    messages[1][1].header.frame_id = "base_link"
    out += feed(assembler, messages)
    out += feed(assembler, [(t, Header(stamp=m.header.stamp)) if t == contract.EPISODE_HELD
                            else (t, m) for t, m in wrong_type.messages()])
    out += feed(assembler, good.messages())
    assert [a.key for a in out] == [good.key]
    assert_same(out[0].transition, good.transition(0))
    assert assembler.stats.dropped_malformed >= 4 and assembler.open_episodes == 0
    assert "encoding 'mono8'" in caplog.text and "expected 285x285" in caplog.text
    assert "'base_link'" in caplog.text and "expected PoseStamped" in caplog.text


def test_a_grasp_outside_the_image_or_a_broken_camera_is_refused(caplog):
    episode = make_episodes(1, seed=8, outcomes=("grasp_failed",))[0]
    assembler = TransitionAssembler()
    feed(assembler, camera_messages())
    messages = episode.messages()
    messages[1][1].pose.position.x = 5.0  # metres: far off the table
    assert feed(assembler, messages) == [] and "outside the image" in caplog.text
    broken = TransitionAssembler()
    info, pose = camera_messages()
    info[1].k[2] = 10.0
    feed(broken, [info, pose])
    assert broken.camera("/cell0") is None and "principal point" in caplog.text


def test_incomplete_episodes_are_dropped_after_the_timeout_and_unblock_newer_ones(caplog):
    stuck, never_ends, fine = make_episodes(3, seed=9, outcomes=("withstood",))
    assembler = TransitionAssembler(assembly_timeout=5.0)
    feed(assembler, camera_messages(), now=0.0)
    # stuck: terminal arrives but episode/lifted never does.
    feed(assembler, [m for m in stuck.messages() if m[0] != contract.EPISODE_LIFTED], now=1.0)
    feed(assembler, never_ends.messages()[:3], now=2.0)
    assert feed(assembler, fine.messages(), now=3.0) == []  # waits for the older two
    assert assembler.expire(6.5) == []  # stuck dropped; never_ends still within its time
    assert assembler.stats.dropped_incomplete == 1
    out = assembler.expire(7.5)
    assert [a.key for a in out] == [fine.key] and out[0].transition.episode == 0
    assert assembler.stats.dropped_incomplete == 2
    assert "missing ['episode/lifted']" in caplog.text and "no terminal message" in caplog.text
    # Without a clock, the count bound still holds.
    counted = TransitionAssembler(assembly_timeout=0.0, max_open_per_cell=2)
    feed(counted, camera_messages())
    for episode in make_episodes(4, seed=10):
        feed(counted, episode.messages()[:1])
    assert counted.open_episodes == 2 and counted.stats.dropped_incomplete == 2


def test_episodes_wait_for_the_camera():
    episodes = make_episodes(2, seed=11)
    assembler = TransitionAssembler()
    assert feed(assembler, [m for e in episodes for m in e.messages()]) == []
    out = feed(assembler, camera_messages())
    assert [a.key for a in out] == [e.key for e in episodes]


def test_topic_names_and_namespaces():
    assert split_topic("/cell0/episode/held_after") == ("/cell0", "episode/held_after")
    assert split_topic("/site/cell3/episode/held") == ("/site/cell3", "episode/held")
    assert split_topic("/episode/state") == ("/", "episode/state")
    assert split_topic("/cell0/episode/state", ["/cell1"]) is None
    assert split_topic("/cell0/grasp_command") is None
    assert normalise_namespace("cell0/") == "/cell0"
    assert cell_topic("/", contract.EPISODE_STATE) == "/episode/state"
    for bad in ("", "/cell 0", "/0cell", "a//b"):
        with pytest.raises(ValueError):
            normalise_namespace(bad)
    with pytest.raises(ValueError, match="not an episode topic"):
        TransitionAssembler().add("grasp_command", PoseStamped())
    with pytest.raises(ValueError):
        TransitionAssembler(assembly_timeout=-1)
    assert SIZE == CAMERA.width


@pytest.fixture(autouse=True)
def _log_level(caplog):
    caplog.set_level(logging.INFO)


def test_a_complete_episode_behind_a_stuck_one_survives_the_timeout():
    stuck, fine = make_episodes(2, seed=12, outcomes=("withstood",))
    assembler = TransitionAssembler(assembly_timeout=5.0)
    feed(assembler, camera_messages(), now=0.0)
    feed(assembler, [m for m in stuck.messages() if m[0] != contract.EPISODE_LIFTED], now=1.0)
    assert feed(assembler, fine.messages(), now=1.5) == []  # waits behind the stuck one
    out = assembler.expire(60.0)  # both are past the timeout, but only one is incomplete
    assert [a.key for a in out] == [fine.key]
    assert assembler.stats.dropped_incomplete == 1


# --------------------------------------------------------------- stamps (issue 9, defect 2)
S = 1_000_000_000  # ns


def feed_clocked(assembler, messages, clock_ns, cell="/cell0"):
    out = []
    for topic, msg in messages:
        out += assembler.add(topic, msg, cell, now=clock_ns / S, clock_ns=clock_ns)
    return out


def poisoned(key: int) -> list:
    """One well-formed message of an episode stamped ``key``, nothing else of it."""
    return make_episodes(1, seed=30, first_key=key, outcomes=("withstood",))[0].messages()[:1]


@pytest.mark.parametrize("offset_s", [100_000, -100_000, 200, -200, 10])
def test_no_single_message_stops_later_episodes(offset_s):
    """A future (100,000 s ahead), far-past, or within-the-skew stamp: later real
    episodes are all learned (on the old code every real state after the 100,000 s
    stamp was dropped as stale or waited behind it)."""
    drops = []
    assembler = TransitionAssembler(assembly_timeout=60.0,
                                    on_drop=lambda c, k, r: drops.append(r))
    now = 5_000_000 * S
    feed_clocked(assembler, camera_messages(), now)
    feed_clocked(assembler, poisoned(now + offset_s * S), now)
    real = make_episodes(6, seed=31, first_key=now + S)
    out = []
    for i, episode in enumerate(real):
        out += feed_clocked(assembler, episode.messages(), now + (i + 1) * S)
    assert [a.key for a in out] == [e.key for e in real]
    if abs(offset_s) > 300:
        assert assembler.stats.dropped_far_from_clock == 1 and assembler.open_episodes == 0
    if offset_s == -200:  # a stray old message: its episode is superseded, not waited for
        assert drops == ["superseded"]


def test_a_future_complete_episode_costs_at_most_the_jump_threshold():
    """Even a whole episode stamped ahead (within the skew) cannot stop the cell: real
    episodes older than it by more than jump_threshold are a clock jump, followed."""
    assembler = TransitionAssembler()
    now = 5_000_000 * S
    feed_clocked(assembler, camera_messages(), now)
    fake = make_episodes(1, seed=32, first_key=now + 250 * S)[0]
    assert len(feed_clocked(assembler, fake.messages(), now)) == 1
    real = make_episodes(3, seed=33, first_key=now + S)
    out = [a for i, e in enumerate(real)
           for a in feed_clocked(assembler, e.messages(), now + (i + 1) * S)]
    assert [a.key for a in out] == [e.key for e in real]
    assert assembler.stats.clock_jumps == 1


def test_a_clock_that_jumps_back_is_followed():
    """A restarted simulation: stamps (and, with sim time, the receiver's clock) start
    over; the new episodes are learned, and so is a sender jump within the skew."""
    assembler = TransitionAssembler()
    t = 5_000_000 * S
    feed_clocked(assembler, camera_messages(), t)
    before = make_episodes(3, seed=34, first_key=t)
    out = [a for e in before for a in feed_clocked(assembler, e.messages(), e.key)]
    # An episode in progress when the simulation restarted: never finished.
    unfinished = make_episodes(1, seed=35, first_key=t + 3 * S, outcomes=("withstood",))[0]
    assert feed_clocked(assembler, unfinished.messages()[:3], t + 3 * S) == []
    restarted = make_episodes(3, seed=36, first_key=10 * S)  # receiver on sim time too
    out += [a for e in restarted for a in feed_clocked(assembler, e.messages(), e.key)]
    # The sender alone goes back 90 s, within the skew of the receiver's clock (400 s).
    ahead = make_episodes(2, seed=37, first_key=390 * S)
    back = make_episodes(2, seed=38, first_key=300 * S)
    out += [a for e in ahead + back for a in feed_clocked(assembler, e.messages(), 400 * S)]
    assert [a.key for a in out] == [e.key for e in before + restarted + ahead + back]
    assert [a.transition.episode for a in out] == list(range(10))
    assert assembler.stats.clock_jumps == 2  # the restart, and the sender going back


def test_refused_terminals_and_dropped_episodes_are_reported():
    drops = []
    assembler = TransitionAssembler(assembly_timeout=5.0,
                                    on_drop=lambda c, k, r: drops.append((c, k, r)))
    now = 5_000_000 * S
    feed_clocked(assembler, camera_messages(), now)
    first, second = make_episodes(2, seed=38, first_key=now, outcomes=("withstood",))
    aborted = make_episodes(1, seed=39, first_key=now + 5 * S, outcomes=("aborted",))[0]
    feed_clocked(assembler, second.messages(), now)
    feed_clocked(assembler, aborted.messages(), now)
    late_terminal = first.messages()[-1]  # older than an assembled episode: stale
    feed_clocked(assembler, [late_terminal], now)
    feed_clocked(assembler, [second.messages()[-1]], now)  # a copy of a finished one: silent
    future = make_episodes(1, seed=40, first_key=now + 100_000 * S)[0].messages()[-1:]
    feed_clocked(assembler, future, now)
    incomplete = make_episodes(1, seed=41, first_key=now + 6 * S)[0]
    feed_clocked(assembler, incomplete.messages()[:2], now)
    assembler.expire(now / S + 10.0)
    assert [(k, r) for _, k, r in drops] == [
        (aborted.key, "aborted"), (first.key, "stale"),
        (now + 100_000 * S, "stamp far from the clock"), (incomplete.key, "incomplete")]


def test_a_held_configuration_outside_the_image_is_clipped_not_dropped():
    """The real-arm gap: held z is the pad-tip height + 0.02 m, so near the border a
    lifted grasp projects just outside the image. The episode is learned, with the
    held pixel clipped to the image (on the old code it was dropped)."""
    episode = make_episodes(1, seed=42, outcomes=("withstood",))[0]
    assembler = TransitionAssembler()
    feed(assembler, camera_messages())
    messages = episode.messages()
    for topic, msg in messages:
        if topic in (contract.EPISODE_HELD, contract.EPISODE_HELD_AFTER):
            msg.pose.position.x = 0.3  # m: beyond the image's edge at the lifted height
    (out,) = feed(assembler, messages)
    t = out.transition
    assert t.held_before.u == SIZE - 1 and t.held_after.u == SIZE - 1
    assert t.held_before.v == pytest.approx(episode.held[1], abs=1e-6)
    assert assembler.stats.held_clipped == 2 and assembler.stats.dropped_malformed == 0


def test_repeated_warnings_are_logged_once_then_summarised(caplog):
    clock = [0.0]
    from mixadv_ros.graph.transitions import RepeatedWarnings

    warnings = RepeatedWarnings(logging.getLogger("test"), interval=10.0,
                                clock=lambda: clock[0])
    for i in range(100):
        clock[0] = i * 0.05
        warnings.warn(f"/cell0 episode {i}.000000000: dropped, stale")
    warnings.warn("/cell0 episode 7.0: dropped, malformed")
    clock[0] = 11.0
    warnings.flush()
    lines = [r.getMessage() for r in caplog.records if r.name == "test"]
    assert lines[0] == "/cell0 episode 0.000000000: dropped, stale"
    assert len(lines) == 3 and "99 more like this" in lines[2]
    assert "last: /cell0 episode 99.000000000" in lines[2]
    warnings.warn("/cell0 episode 12.0: dropped, stale")  # the flood goes on: counted
    warnings.warn("/cell0 episode 13.0: dropped, stale")
    warnings.flush(force=True)  # at a stop, nothing stays uncounted
    lines = [r.getMessage() for r in caplog.records if r.name == "test"]
    assert len(lines) == 4 and lines[3].startswith("2 more like this")


def test_an_episode_helped_by_the_second_hand_is_assembled_like_a_push():
    """episode/wrench in frame helper_hand (the hand's peak force, which may exceed the
    push limit) is a valid part: the episode becomes its transition; a malformed one
    (a torque) still drops it."""
    first, second = make_episodes(2, seed=3, outcomes=("withstood",))
    assembler = TransitionAssembler()
    feed(assembler, camera_messages())

    def with_hand(episode, torque_z: float):
        out = []
        for topic, msg in episode.messages():
            if topic == contract.EPISODE_WRENCH:
                msg = contract.wrench_to_msg(np.array([0.0, 150.0, 0.0]), msg.header.stamp,
                                             frame_id=contract.HELPER_HAND_FRAME,
                                             torque_z=torque_z)
            out.append((topic, msg))
        return out

    (assembled,) = feed(assembler, with_hand(first, 0.0))
    assert_same(assembled.transition, first.transition(0))
    assert feed(assembler, with_hand(second, 0.3)) == []
    assert assembler.stats.dropped_malformed > 0 and assembler.stats.emitted == 1
