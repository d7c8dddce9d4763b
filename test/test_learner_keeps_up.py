"""The learner keeps up (issue 8, item 5): episodes sent much faster than it learns, from
1 and 2 cells, are each either learned or counted as dropped with the reason in
/diagnostics, and acknowledged on ``<cell>/episode/learned`` (contract C3); nothing is
lost in the DDS queues and a repeated drop reason does not flood the log."""

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from ros_harness import launch, spin_until, stop
from ros_harness import test_node as driver_node
from std_msgs.msg import Header
from synthetic_episodes import EpisodeDriver, make_episodes, now_key

from mixadv_ros.graph.contract import episode_key
from mixadv_ros.graph.transitions import cell_topic
from mixadv_ros.nodes.learner import BEHIND, EPISODE_LEARNED, LEARNED_QOS


def run_flood(tmp_path, cells: list[str], per_cell: int, queue: int) -> tuple[dict, dict, str]:
    """Publish ``per_cell`` episodes on each cell back to back; return the acknowledgements
    ((cell, key) -> texts), the learner's last diagnostics and its log."""
    log = tmp_path / "learner.log"
    learner = launch("learner", params={
        "cells": cells, "episodes_per_iteration": 4, "unclassified_iterations": 100,
        "updates_per_iteration": 10, "seed": 1, "max_queued_transitions": queue,
        "checkpoint": str(tmp_path / "learner.safetensors")}, log_path=log)
    acks: dict[tuple[str, int], list[str]] = {}
    diagnostics: dict[str, str] = {}
    first = now_key()
    episodes = {cell: make_episodes(per_cell, seed=10 + i, first_key=first + i * 10**8,
                                    spacing=10**9 // 4)
                for i, cell in enumerate(cells)}
    try:
        with driver_node() as (node, executor):
            drivers = {cell: EpisodeDriver(node, cell) for cell in cells}
            for cell in cells:
                node.create_subscription(
                    Header, cell_topic(cell, EPISODE_LEARNED),
                    lambda m, c=cell: acks.setdefault((c, episode_key(m.stamp)), []).append(
                        m.frame_id), LEARNED_QOS)

            def on_diagnostics(msg: DiagnosticArray) -> None:
                for status in msg.status:
                    if status.name == "/learner":
                        diagnostics.update({kv.key: kv.value for kv in status.values})

            node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 10)
            assert spin_until(executor, lambda: all(d.matched(1) for d in drivers.values())
                              and "iteration" in diagnostics, 60.0), log.read_text()[-2000:]
            spin_until(executor, lambda: False, 1.0)  # discovery on the learner's side
            for driver in drivers.values():
                driver.publish_camera()
            spin_until(executor, lambda: False, 0.5)
            for i in range(per_cell):  # as fast as the driver can publish: no waiting
                for cell, driver in drivers.items():
                    driver.publish(episodes[cell][i])
            total = per_cell * len(cells)
            assert spin_until(executor, lambda: len(acks) == total and int(
                diagnostics.get("episodes_learned", 0)) + int(
                diagnostics.get("episodes_dropped", 0)) == total, 240.0), (
                len(acks), diagnostics, log.read_text()[-3000:])
    finally:
        stop(learner, timeout=30.0)
    expected = {(cell, e.key) for cell in cells for e in episodes[cell]}
    assert set(acks) == expected
    return acks, diagnostics, log.read_text()


@pytest.mark.parametrize("cells", [["/cell0"], ["/cell0", "/cell1"]])
def test_every_episode_sent_faster_than_learned_is_learned(tmp_path, cells):
    per_cell = 24 // len(cells)
    acks, diagnostics, _ = run_flood(tmp_path, cells, per_cell, queue=64)
    assert all(texts == ["learned"] for texts in acks.values()), acks
    assert diagnostics["episodes_learned"] == str(per_cell * len(cells))
    assert diagnostics["episodes_dropped"] == "0"
    assert diagnostics["observed"] == str(per_cell * len(cells))


@pytest.mark.parametrize("cells", [["/cell0"], ["/cell0", "/cell1"]])
def test_a_learner_that_falls_behind_counts_and_acknowledges_each_drop(tmp_path, cells):
    per_cell = 30 // len(cells)
    acks, diagnostics, log = run_flood(tmp_path, cells, per_cell, queue=2)
    texts = [t for texts in acks.values() for t in texts]
    assert len(texts) == len(acks)  # one acknowledgement per episode
    dropped = [t for t in texts if t != "learned"]
    assert f"dropped: {BEHIND}" in dropped and all(t.startswith("dropped: ") for t in dropped)
    for reason in {t.removeprefix("dropped: ") for t in dropped}:  # each counted by reason
        assert diagnostics[f"dropped: {reason}"] == str(dropped.count(f"dropped: {reason}"))
    assert diagnostics["episodes_learned"] == diagnostics["observed"] == str(
        len(texts) - len(dropped))
    behind_lines = [line for line in log.splitlines() if "transitions behind" in line]
    assert len(behind_lines) <= 4, behind_lines  # once, then summaries every 10 s
    behind = dropped.count(f"dropped: {BEHIND}")
    summarised = sum(int(line.split("] ")[-1].split(": ", 1)[1].split(" more")[0])
                     for line in behind_lines if " more like this" in line)
    assert 1 + summarised == behind, behind_lines  # every drop logged or counted
