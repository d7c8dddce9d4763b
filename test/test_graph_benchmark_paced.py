"""The graph benchmark's paced run (issue 8 item 5, contract C3): the bridge waits for the
learner's acknowledgements, and the figure "episodes learned per episode run" is
computed from those acks."""

import pytest

from mixadv_ros.tools import graph_benchmark


def test_learned_per_episode_run_counts_acks_over_complete_episodes():
    terminals = {"episodes": 14, "grasp_failed": 3, "withstood": 5, "snatched": 2,
                 "aborted": 4}
    r = graph_benchmark.learned_per_episode_run(terminals, {"learned": 9, "dropped": 1},
                                                observed="12")
    # Aborted episodes are not learnable; the acks, not the diagnostics, count.
    assert r == {"learnable": 10, "learned": 9, "learned_source": "episode/learned acks",
                 "learned_per_episode_run": 0.9}
    silent = graph_benchmark.learned_per_episode_run(terminals, {"learned": 0, "dropped": 0},
                                                     observed="7")
    assert silent["learned"] == 7 and silent["learned_source"] == \
        "learner diagnostics 'observed'"


class _Group:
    def __init__(self) -> None:
        self.started = []

    def start(self, node, namespace="", parameters=None):
        self.started.append((node, namespace, dict(parameters or {})))


@pytest.mark.parametrize("paced", [False, True])
def test_paced_run_starts_the_bridge_with_pace_to_learner(tmp_path, paced):
    group = _Group()
    config = graph_benchmark.GraphBenchmarkConfig()
    graph_benchmark._start_graph(group, config, tmp_path / "w.safetensors",
                                 tmp_path / "learner.safetensors", ("/cell0",),
                                 sync_weights=False, paced=paced)
    bridge = next(p for node, _, p in group.started if node == "sim_bridge")
    planner = next(p for node, _, p in group.started if node == "grasp_planner")
    assert bridge["pace_to_learner"] is paced
    assert planner["sync_weights"] is False  # the cell runs at its full rate either way


def test_figures_report_the_paced_run_beside_the_free_run():
    rss = {"/learner": 400e6, "/cell0/sim_bridge": 200e6}
    run = {"learned_source": "episode/learned acks", "peak_rss_bytes": rss,
           "peak_rss_total_bytes": 600e6}
    results = {"config": {"candidates": "sampled_dense"},
               "graph_free": {**run, "seconds": 60.0, "learned_per_episode_run": 0.45,
                              "learned": 404, "learnable": 904, "cell_episodes_per_s": 15.1},
               "graph_paced": {**run, "seconds": 30.0, "learned_per_episode_run": 1.0,
                               "learned": 200, "learnable": 200, "cell_episodes_per_s": 6.7}}
    lines = dict(graph_benchmark.figures(results))
    assert lines["episodes learned per episode run, 1 cell at full rate (60 s)"].startswith(
        "0.45 (404 of 904")
    assert lines["episodes learned per episode run, 1 cell paced to the learner (30 s)"] \
        .startswith("1.00 (200 of 200 complete episodes")
    assert lines["cell episodes/s, 1 cell paced to the learner (pace_to_learner)"] == "6.70"


def test_negative_paced_seconds_is_refused():
    with pytest.raises(ValueError, match="paced_seconds"):
        graph_benchmark.GraphBenchmarkConfig(paced_seconds=-1.0)
