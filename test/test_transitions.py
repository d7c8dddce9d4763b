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
