"""One algorithm, two runners: the node graph (sim_bridge, grasp_planner with
``sync_weights``, perturber, learner, each in its own process) and the in-process runner
(``experiment.protocol.train_iteration``) run the same seed and give the same
transitions, force labels, data set and weights.

The graph's transitions are assembled in the test from the episode topics with the
learner's own ``TransitionAssembler``; its labels come from the learner's log, its data
set, counters and weights from the learner's files.

What is equal, and to what tolerance:

* images (s, s+, s++), outcomes (pre-success, snatched), forces, labels, the recorded
  patches, angle bins and targets, the learner's counters and the final weights:
  **exactly** (``np.array_equal``, ``==``, ``torch.equal``);
* grasp and held configurations (u, v, theta): within ``POSE_TOLERANCE``. The graph
  carries a grasp as a world point and a yaw quaternion: the planner maps its integer
  pixel onto the grasp plane with the camera rebuilt from ``camera/camera_info`` +
  ``camera/pose`` (focal length recomputed from K), the bridge maps it back to a pixel
  for the cell and publishes the executed grasp as a world point, which the learner maps
  to a pixel once more; the yaw goes through sin/cos/atan2. The round trips cost at most
  ~1.5e-14 px (the yaw of the 18 bins comes back exact). Nothing downstream sees it:
  patches are cut at rounded pixels, angles binned to 10 deg, and MuJoCo, started
  1e-17 m apart, ends every episode with the same outcome and the same images.

Start-up: the bridge's autostart begins the first episode as soon as ``episode/state``
has one subscriber (here the planner or this probe), before the learner may have
subscribed; the learner then misses that episode's state (VOLATILE), waits
``assembly_timeout`` for it, and the planner, which counted the episode, waits for
weights that never come. So the bridge starts with ``autostart: false`` and is switched
on once the probe sees every endpoint of the episode in the ROS graph.
"""

import math
import re

import numpy as np
import pytest
import torch
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from ros_harness import launch, spin_until, stop
from ros_harness import test_node as driver_node
from safetensors import safe_open
from std_msgs.msg import UInt8MultiArray

from mixadv_ros.cell.cell import RobotCell
from mixadv_ros.cell.objects import resolve_object
from mixadv_ros.cell.settings import load_cell_settings
from mixadv_ros.experiment.protocol import ExperimentConfig, train_iteration
from mixadv_ros.graph import contract
from mixadv_ros.graph.transitions import ASSEMBLER_TOPICS, CAMERA_TYPES, TransitionAssembler
from mixadv_ros.learning.agents import make_agent
from mixadv_ros.learning.algorithm import Learner, LearnerConfig
from mixadv_ros.learning.checkpoints import load_checkpoint, save_checkpoint
from mixadv_ros.learning.grasp_net import GraspNet, GraspNetConfig, configure_cpu
from mixadv_ros.learning.policy import GraspPolicy, GraspPolicyConfig
from mixadv_ros.learning.run import LearnerStore, weights_iteration
from mixadv_ros.nodes.learner import LearnerNodeConfig
from mixadv_ros.seeding import EpisodeStreams

SEED = 10  # its 9 episodes hold a snatch, a collaborative and an adversarial vote
OBJECT = "bar"
M = 3  # episodes per iteration
ITERATIONS = 3
PATCHES = 32
UPDATES = 2
POSE_TOLERANCE = 1e-9  # px and rad; see the module docstring
LOG_LINE = re.compile(r"episode (\d+)\.(\d+) \(transition (\d+)\): ([^,]+), ([^,]+), "
                      r"(recorded|ignored)")


class RecordingAgent:
    """The in-process second agent, recording what it does."""

    def __init__(self, agent) -> None:
        self.agent, self.forces, self.acts = agent, agent.forces, []

    def act(self, rng, lever_arm, scale):
        force = self.agent.act(rng, lever_arm, scale)
        self.acts.append(force)
        return force


def make_prior(path) -> None:
    torch.manual_seed(SEED)
    save_checkpoint(path, GraspNet(GraspNetConfig(patch_size=48)), iteration=0,
                    learner_kind="prior", seed=SEED)


def run_in_process(prior) -> tuple[Learner, list, RecordingAgent]:
    """``ITERATIONS`` iterations of ``train_iteration`` as the experiment runs them."""
    cell_config, forces = load_cell_settings()  # what sim_bridge and perturber read
    cell = RobotCell(render=True)
    assert cell.config == cell_config
    net = load_checkpoint(prior).build_net()
    learner = Learner(net, LearnerConfig(kind="mixed", unclassified_iterations=1,
                                         updates_per_iteration=UPDATES, seed=SEED))
    observed = []  # (transition, decision) of every learner.observe
    observe = learner.observe

    def recording_observe(t):
        decision = observe(t)
        observed.append((t, decision))
        return decision

    learner.observe = recording_observe
    policy = GraspPolicy(net, GraspPolicyConfig(num_patches=PATCHES))
    agent = RecordingAgent(make_agent("random", forces))
    streams = EpisodeStreams.from_seed(SEED)
    config = ExperimentConfig(objects=(OBJECT,), iterations=ITERATIONS,
                              episodes_per_iteration=M, unclassified_iterations=1,
                              updates_per_iteration=UPDATES, label_trials=0,
                              num_patches=PATCHES, net=net.config)
    state = {"episode": 0, "failed": False}
    try:
        for _ in range(ITERATIONS):
            train_iteration(learner, cell, None, OBJECT, policy, agent, streams, config,
                            resolve_object(OBJECT).force_scale, [], state)
    finally:
        cell.close()
    return learner, observed, agent


# (topic, node, "pub" | "sub"): the endpoints an episode needs, as the probe sees them.
ENDPOINTS = [
    *((f"/cell0/{t}", "learner", "sub") for t in ASSEMBLER_TOPICS),
    ("/cell0/episode/state", "grasp_planner", "sub"),
    ("/cell0/episode/grasp_failed", "grasp_planner", "sub"),
    ("/cell0/grasp_command", "grasp_planner", "pub"),
    ("/cell0/grasp_command", "sim_bridge", "sub"),
    ("/cell0/episode/held", "perturber", "sub"),
    ("/cell0/wrench_command", "perturber", "pub"),
    ("/cell0/wrench_command", "sim_bridge", "sub"),
    ("/cell0/episode/state", "sim_bridge", "pub"),
    ("/cell0/episode/withstood", "sim_bridge", "pub"),
]
DISCOVERY_MARGIN = 2.0  # s for the bridge to match what the probe sees


def graph_ready(node) -> bool:
    for topic, name, kind in ENDPOINTS:
        infos = (node.get_publishers_info_by_topic(topic) if kind == "pub"
                 else node.get_subscriptions_info_by_topic(topic))
        if name not in {i.node_name for i in infos}:
            return False
    return True


def read_data(store: LearnerStore) -> tuple[dict, dict]:
    with safe_open(str(store.data), framework="pt") as f:
        return {k: f.get_tensor(k) for k in f.keys()}, f.metadata()  # noqa: SIM118


def test_graph_and_in_process_runner_learn_the_same(tmp_path):
    configure_cpu(1)  # as the nodes
    prior = tmp_path / "prior.safetensors"
    make_prior(prior)
    checkpoint = tmp_path / "learner.safetensors"
    node_config = LearnerNodeConfig(kind="mixed", episodes_per_iteration=M,
                                    unclassified_iterations=1, updates_per_iteration=UPDATES,
                                    seed=SEED, initial_weights=str(prior),
                                    checkpoint=str(checkpoint), max_iterations=ITERATIONS)
    # The in-process learner below has the node's settings, defaults included.
    assert node_config.learner_config() == LearnerConfig(
        kind="mixed", unclassified_iterations=1, updates_per_iteration=UPDATES, seed=SEED)
    logs = {n: tmp_path / f"{n}.log" for n in ("bridge", "planner", "perturber", "learner")}

    with driver_node("equivalence_probe") as (node, executor):
        assembler = TransitionAssembler(assembly_timeout=0.0)
        graph: list = []
        keys: list[int] = []
        for topic, msg_type in ASSEMBLER_TOPICS.items():
            qos = contract.LATCHED_QOS if topic in CAMERA_TYPES else contract.EPISODE_QOS

            def on_message(msg, topic=topic) -> None:
                for assembled in assembler.add(topic, msg, "/cell0"):
                    graph.append(assembled.transition)
                    keys.append(assembled.key)

            node.create_subscription(msg_type, f"/cell0/{topic}", on_message, qos)
        wrenches: dict[int, WrenchStamped] = {}
        node.create_subscription(
            WrenchStamped, "/cell0/wrench_command",
            lambda m: wrenches.setdefault(contract.episode_key(m.header.stamp), m),
            contract.EPISODE_QOS)
        iterations: list[int] = []
        node.create_subscription(
            UInt8MultiArray, contract.WEIGHTS,
            lambda m: iterations.append(weights_iteration(bytes(m.data))), contract.LATCHED_QOS)

        processes = [
            launch("learner", "", {"cells": ["/cell0"], "kind": "mixed",
                                   "episodes_per_iteration": M, "unclassified_iterations": 1,
                                   "updates_per_iteration": UPDATES, "seed": SEED,
                                   "initial_weights": str(prior), "checkpoint": str(checkpoint),
                                   "max_iterations": ITERATIONS}, logs["learner"]),
            launch("grasp_planner", "/cell0", {"seed": SEED, "initial_weights": str(prior),
                                                "num_patches": PATCHES, "sync_weights": True,
                                                "episodes_per_iteration": M,
                                                "terminal_wait": 60.0}, logs["planner"]),
            launch("perturber", "/cell0", {"mode": "random", "seed": SEED, "object": OBJECT},
                   logs["perturber"]),
            launch("sim_bridge", "/cell0", {"object": OBJECT, "seed": SEED,
                                             "grasp_timeout": 120.0, "force_timeout": 120.0,
                                             "max_episodes": M * ITERATIONS + 3,
                                             "autostart": False}, logs["bridge"]),
        ]
        try:
            # The in-process run while the nodes start.
            learner, observed, agent = run_in_process(prior)
            # Start the episodes once every node is subscribed: the bridge's autostart waits
            # for one episode/state subscriber only (see the module docstring).
            assert spin_until(executor, lambda: graph_ready(node) and iterations == [0],
                              60.0), "the graph did not come up"
            spin_until(executor, lambda: False, DISCOVERY_MARGIN)
            client = node.create_client(SetParameters, "/cell0/sim_bridge/set_parameters")
            assert client.wait_for_service(timeout_sec=10.0)
            future = client.call_async(SetParameters.Request(
                parameters=[Parameter("autostart", value=True).to_parameter_msg()]))
            assert spin_until(executor, future.done, 10.0)
            assert future.result().results[0].successful
            assert spin_until(executor, lambda: ITERATIONS in iterations, 120.0), (
                iterations, len(graph), logs["learner"].read_text()[-3000:])
            spin_until(executor, lambda: len(graph) >= M * ITERATIONS, 10.0)
        finally:
            stop(*processes)

    # --- transitions: the same episodes, in the same order
    assert len(observed) == M * ITERATIONS
    voted = [d.label.value for t, d in observed[M:] if t.force_applied and not t.snatched]
    assert {"collaborative", "adversarial"} <= set(voted), voted  # the vote was exercised
    graph, keys = graph[: M * ITERATIONS], keys[: M * ITERATIONS]
    assert len(graph) == M * ITERATIONS, len(graph)
    forces = iter(agent.acts)
    for (mine, _), theirs, key in zip(observed, graph, keys, strict=True):
        where = f"transition {theirs.episode}"
        assert np.array_equal(mine.image, theirs.image), where
        _same_pose(mine.grasp, theirs.grasp, where)
        assert (mine.pre_success, mine.snatched, mine.force_applied) == (
            theirs.pre_success, theirs.snatched, theirs.force_applied), where
        if mine.force_applied:
            force = next(forces)
            f = wrenches[key].wrench.force
            assert (f.x, f.y) == tuple(force.direction.vector[:2] * force.magnitude), where
            _same_pose(mine.held_before, theirs.held_before, where)
            if not mine.snatched:
                _same_pose(mine.held_after, theirs.held_after, where)
            assert np.array_equal(mine.image_lifted, theirs.image_lifted), where
            assert np.array_equal(mine.image_after, theirs.image_after), where
    assert next(forces, None) is None

    # --- labels (the learner's log), data set and counters (its data file)
    lines = [m.groups() for m in LOG_LINE.finditer(logs["learner"].read_text())]
    assert len(lines) == M * ITERATIONS, lines
    for (_, decision), line in zip(observed, lines, strict=True):
        label = decision.label.value if decision.label is not None else "no force"
        assert (label, "recorded" if decision.recorded else "ignored") == line[4:], line
    tensors, metadata = read_data(LearnerStore(checkpoint))
    patches, angles, targets = learner.data.arrays()
    assert torch.equal(tensors["patches"], torch.from_numpy(patches))
    assert torch.equal(tensors["angles"], torch.from_numpy(angles))
    assert torch.equal(tensors["targets"], torch.from_numpy(targets))
    for name in ("observed", "recorded", "ignored_collaborative", "forces",
                 "labelled_adversarial"):
        assert int(metadata[name]) == getattr(learner.stats, name), name
    assert metadata["numpy_rng"] and int(metadata["iteration"]) == ITERATIONS

    # --- weights
    final = load_checkpoint(checkpoint)
    assert final.iteration == learner.iteration == ITERATIONS
    theirs = final.state_dict
    mine = learner.net.state_dict()
    assert mine.keys() == theirs.keys()
    for name in mine:
        assert torch.equal(mine[name], theirs[name]), name


def _same_pose(mine, theirs, where: str) -> None:
    assert mine is not None and theirs is not None, where
    assert mine.u == pytest.approx(theirs.u, abs=POSE_TOLERANCE), where
    assert mine.v == pytest.approx(theirs.v, abs=POSE_TOLERANCE), where
    turn = (theirs.theta - mine.theta + math.pi / 2) % math.pi - math.pi / 2
    assert abs(turn) <= POSE_TOLERANCE, where
