"""The graph benchmark's issue-8 figures at a tiny size: camera-to-grasp median and p95,
episodes learned per episode run with one cell at full rate, and the peak RSS (VmHWM) of
each of the 4 node processes and of all of them — each printed with the command that
reproduces it."""

import json
import os
import subprocess
import sys
import time

from mixadv_ros.tools import graph_benchmark
from mixadv_ros.tools.processes import peak_rss_bytes


def test_episodes_after_a_failed_grasp_of_their_cell_are_exploring():
    from mixadv_ros.tools.monitor import Terminal

    failed, held = "episode/grasp_failed", "episode/withstood"
    terminals = [Terminal(5, "/cell0", failed, 1), Terminal(6, "/cell1", held, 1),
                 Terminal(7, "/cell0", held, 2), Terminal(8, "/cell1", failed, 2),
                 Terminal(9, "/cell0", held, 3), Terminal(10, "/cell1", held, 3)]
    assert graph_benchmark.exploring_episodes(terminals) == {("/cell0", 2), ("/cell1", 3)}


def test_peak_rss_reads_vmhwm_of_a_live_process_and_none_of_a_gone_one():
    child = subprocess.Popen([sys.executable, "-c",
                              "b = bytearray(200_000_000); import time; time.sleep(30)"])
    try:
        deadline = time.monotonic() + 20
        while (peak_rss_bytes(child.pid) or 0) < 200_000_000 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert peak_rss_bytes(child.pid) >= 200_000_000
    finally:
        child.kill()
        child.wait()
    assert peak_rss_bytes(child.pid) is None
    assert peak_rss_bytes(os.getpid()) > 0


def test_figures_name_each_measurement_and_the_rss_target():
    rss = {"/learner": 500e6, "/cell0/sim_bridge": 300e6, "/cell0/grasp_planner": 300e6,
           "/cell0/perturber": 200e6}
    results = {
        "config": {"candidates": "sampled_dense"},
        "graph_1cell": {"camera_to_grasp": {"median_ms": 12.5, "p95_ms": 30.0, "n": 40},
                        "episodes_per_s": 2.0, "peak_rss_bytes": rss,
                        "peak_rss_total_bytes": 1.3e9},
        "graph_free": {"seconds": 30.0, "learned_per_episode_run": 0.75, "learned": 30,
                       "learnable": 40, "cell_episodes_per_s": 1.5,
                       "learned_source": "episode/learned acks", "peak_rss_bytes": rss,
                       "peak_rss_total_bytes": 1.3e9},
    }
    lines = dict(graph_benchmark.figures(results))
    assert lines["graph camera-to-grasp, 1 cell, CNN, sampled_dense (median / p95)"] == \
        "12.5 ms / 30.0 ms (n 40)"
    assert lines["episodes learned per episode run, 1 cell at full rate (30 s)"].startswith(
        "0.75 (30 of 40 complete episodes")
    assert lines["peak RSS /learner"] == "0.50 GB"
    assert lines["peak RSS of the 4 node processes"] == "1.30 GB (target <= 1.2 GB: missed)"


def test_graph_benchmark_prints_latency_learned_per_run_and_rss_with_its_command(tmp_path):
    # The paced run (--paced-seconds) is the free run's code with the bridge paced to the
    # learner: its parameters and figure are tested in test_graph_benchmark_paced.py, the
    # paced bridge against the real learner in test_bridge_pacing.py; left out here, it
    # saves a third graph start.
    out = tmp_path / "bench"
    args = ["--episodes", "4", "--warmup", "2", "--no-scale", "--no-in-process",
            "--free-seconds", "8", "--paced-seconds", "0", "--num-patches", "32",
            "--out", str(out)]
    done = subprocess.run([sys.executable, "-m", "mixadv_ros.tools.graph_benchmark", *args],
                          capture_output=True, text=True, timeout=400)
    assert done.returncode == 0, done.stderr[-3000:]
    assert f"reproduce: python -m mixadv_ros.tools.graph_benchmark {' '.join(args)}" \
        in done.stdout
    # A fresh net fails most grasps, so most grasps are the exploration rule's: either
    # latency line (CNN or random after a failure) may be the one printed.
    for figure in ("graph camera-to-grasp, 1 cell, ",
                   "episodes learned per episode run, 1 cell at full rate (8 s)",
                   "peak RSS /learner", "peak RSS /cell0/sim_bridge",
                   "peak RSS /cell0/grasp_planner", "peak RSS /cell0/perturber",
                   "peak RSS of the 4 node processes"):
        assert figure in done.stdout, done.stdout
    results = json.loads((out / "graph_benchmark.json").read_text())
    free = results["graph_free"]
    assert free["learnable"] > 0 and 0 < free["learned"] <= free["learnable"]
    # The window opens at the first complete episode, which its rate does not count.
    assert free["first_episode_s"] > 0
    assert round(free["cell_episodes_per_s"] * free["seconds"]) <= free["episodes_run"] - 1
    assert free["terminals"]["episodes"] >= free["learnable"]
    assert free["bridge_diagnostics"]["episodes"] <= free["terminals"]["episodes"] + 1
    assert set(free["peak_rss_bytes"]) == {"/learner", "/cell0/sim_bridge",
                                           "/cell0/grasp_planner", "/cell0/perturber"}
    assert all(v > 10_000_000 for v in free["peak_rss_bytes"].values())
    one = results["graph_1cell"]
    c, e = one["camera_to_grasp"], one["camera_to_grasp_exploring"]
    assert c["n"] + e["n"] + one["camera_to_grasp_held_for_weights"]["n"] >= 1
    for q in (c, e):
        assert q["n"] == 0 or 0 < q["median_ms"] <= q["p95_ms"]
