"""Scale over real DDS: two namespaced cells (sim_bridge + grasp_planner + perturber each,
seeds differing) feed ONE learner, all separate processes started by
``mixadv_ros.tools.processes`` and watched by the one monitor (``tools.monitor``). Each
cell plays a few episodes; the learner must take in every learnable one from both cells
— counted per cell from the bridges' /diagnostics and the learner's ``episode/learned``
acknowledgements, not from log lines — and publish weights whose iteration no single
cell could have produced, and both planners must report swapping them in on
``grasp_planner/weights_iteration``."""

from pathlib import Path

from mixadv_ros.graph import contract
from mixadv_ros.tools.monitor import GraphMonitor
from mixadv_ros.tools.processes import pick_domain_id, running_nodes

CELLS = ("/cell0", "/cell1")
M = 3  # episodes per iteration of the learner
EPISODES_PER_CELL = 4  # < 2 * M: two iterations need transitions of both cells
PATCHES = 32


def test_two_cells_feed_one_learner_that_publishes_weights_learned_from_both(tmp_path):
    with GraphMonitor(CELLS, timing=True, name="scale_test") as monitor, \
            running_nodes(pick_domain_id(), tmp_path) as group:
        group.start("learner", "", {
            "cells": list(CELLS), "kind": "mixed", "seed": 3, "episodes_per_iteration": M,
            "unclassified_iterations": 1000, "updates_per_iteration": 2,
            "checkpoint": str(tmp_path / "learner.safetensors")})
        for k, cell in enumerate(CELLS):
            group.start("grasp_planner", cell, {"seed": 10 + k, "num_patches": PATCHES})
            group.start("perturber", cell, {"mode": "random", "seed": 10 + k})
            group.start("sim_bridge", cell, {"seed": 10 + k, "autostart": False,
                                             "max_episodes": EPISODES_PER_CELL})
        names = ["/learner"] + [f"{c}/{n}" for c in CELLS
                                for n in ("sim_bridge", "grasp_planner", "perturber")]
        monitor.spin_until(lambda: all(n in monitor.diagnostics for n in names)
                           and 0 in monitor.weights_rx, "nodes up", 90.0, group)
        monitor.spin(1.0)  # let the bridges match their readers
        for cell in CELLS:
            monitor.set_parameter(f"{cell}/sim_bridge", "autostart", True)

        def terminals(cell: str) -> dict[int, str]:
            return {t.key: t.topic for t in monitor.terminals if t.cell == cell}

        monitor.spin_until(lambda: all(len(terminals(c)) == EPISODES_PER_CELL for c in CELLS),
                           "episodes of both cells", 60.0, group)
        learnable = {c: sum(t != contract.EPISODE_ABORTED for t in terminals(c).values())
                     for c in CELLS}
        total = sum(learnable.values())
        assert all(n > 0 for n in learnable.values()), monitor.terminals
        iteration = total // M
        assert iteration >= 2, f"too many aborted episodes to learn from: {monitor.terminals}"

        # Each bridge's diagnostics count what the monitor saw of its cell...
        # (a bridge publishes its diagnostics once a second, so wait until its last one
        # counts the last terminal too)
        monitor.spin_until(lambda: all(
            monitor.cell_counts(c)["episodes"] == EPISODES_PER_CELL
            and all(monitor.cell_counts(c)[t.rsplit("/", 1)[-1]]
                    == list(terminals(c).values()).count(t) for t in contract.TERMINAL_TOPICS)
            for c in CELLS), "the bridges' diagnostics", 20.0, group)
        for cell in CELLS:
            counts = monitor.cell_counts(cell)
            seen = list(terminals(cell).values())
            for topic in contract.TERMINAL_TOPICS:
                assert counts[topic.rsplit("/", 1)[-1]] == seen.count(topic), (cell, counts)
        # ...every learnable episode of both cells reached the learner, acknowledged per
        # cell...
        monitor.spin_until(lambda: monitor.learner_taken() == total
                           and {c: a["learned"] for c, a in monitor.acks.items()} == learnable,
                           "the learner's acknowledgements", 30.0, group)
        # ...which published W of an iteration that needs more transitions than one cell
        # played, and both planners swapped it in.
        monitor.spin_until(lambda: iteration in monitor.weights_rx and all(
            (c, iteration) in monitor.swap_rx for c in CELLS), "the swaps", 20.0, group)
        assert max(learnable.values()) < M * iteration <= total
        assert monitor.diagnostics["/learner"]["iteration"] == str(iteration)
        assert all(a["dropped"] == 0 for a in monitor.acks.values()), monitor.acks

    # msg_docs names every /diagnostics key each node published (a real cell's monitor
    # is written from the documents alone).
    docs = (Path(__file__).resolve().parents[1] / "msg_docs" / "topics.md").read_text()
    rows = {line.split("|")[1].strip(): line for line in docs.splitlines()
            if line.startswith(("| sim_bridge |", "| grasp_planner |", "| perturber |",
                                "| learner |"))}
    assert len(monitor.diagnostics) == len(names)
    for name, values in monitor.diagnostics.items():
        row = rows[name.rsplit("/", 1)[-1]]
        for key in values:
            if not key.startswith("dropped: "):  # one key per drop reason, documented so
                assert f"`{key}`" in row, (name, key)
