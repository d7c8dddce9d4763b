"""The grasp_planner node as a process over DDS: it answers each state with the grasp the
in-process policy would choose (same stamp, inside the image), hot-swaps valid weights,
refuses broken ones with the reason and keeps planning, and drops bad images."""

import re
import time

import numpy as np
import torch
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from ros_harness import launch, spin_until, stop
from ros_harness import test_node as driver_node
from safetensors.torch import save as safetensors_save
from sensor_msgs.msg import Image
from std_msgs.msg import Header, UInt8MultiArray
from synthetic_episodes import CAMERA, camera_messages, make_episodes

from mixadv_ros.graph import contract
from mixadv_ros.graph.contract import episode_key, stamp_from_key
from mixadv_ros.learning.grasp_net import GraspNet
from mixadv_ros.learning.policy import GraspPolicy, GraspPolicyConfig
from mixadv_ros.learning.run import initial_net, weights_blob
from mixadv_ros.seeding import role_seeds

SEED = 7
PATCHES = 32
NS = 1_000_000_000
# Episode stamps near this machine's clock: the planner refuses stamps more than
# max_clock_skew (300 s) away from it.


def _now() -> int:
    """This moment's whole second in ns (read when a test runs, not when the module is
    imported: the planner refuses stamps more than max_clock_skew from its clock)."""
    return time.time_ns() // NS * NS


def _episodes(count: int, seed: int, first_key: int | None = None):
    first_key = _now() - 20 * NS if first_key is None else first_key
    return make_episodes(count, seed=seed, first_key=first_key)


def test_planner_plans_like_the_policy_and_survives_bad_input(tmp_path):
    log = tmp_path / "planner.log"
    bad_log = tmp_path / "bad.log"
    planner = launch("grasp_planner", "/ptest0", {"seed": SEED, "num_patches": PATCHES,
                                                  "debug_image": True, "terminal_wait": 0.5},
                     log)
    synced = launch("grasp_planner", "/ptest1", {"seed": SEED, "num_patches": PATCHES,
                                                "sync_weights": True,
                                                "episodes_per_iteration": 1}, tmp_path / "s.log")
    refused = launch("grasp_planner", "/bad", {"exploration": "sometimes"}, bad_log)
    try:
        with driver_node() as (node, executor):
            def cell_io(cell: str):
                pubs = {topic: node.create_publisher(t, f"{cell}/{topic}", qos)
                        for topic, t, qos in (
                            (contract.CAMERA_INFO, contract.CameraInfo, contract.LATCHED_QOS),
                            (contract.CAMERA_POSE, PoseStamped, contract.LATCHED_QOS),
                            (contract.EPISODE_STATE, Image, contract.EPISODE_QOS),
                            *((t, Header, contract.EPISODE_QOS)
                              for t in contract.TERMINAL_TOPICS))}
                grasps: dict[int, PoseStamped] = {}
                node.create_subscription(
                    PoseStamped, f"{cell}/grasp_command",
                    lambda m: grasps.setdefault(episode_key(m.header.stamp), m),
                    contract.EPISODE_QOS)
                return pubs, grasps

            pubs, grasps = cell_io("/ptest0")
            sync_pubs, sync_grasps = cell_io("/ptest1")
            weights = node.create_publisher(UInt8MultiArray, contract.WEIGHTS,
                                            contract.LATCHED_QOS)
            debug: list[Image] = []
            diagnostics: dict[str, str] = {}
            node.create_subscription(Image, "/ptest0/grasp_planner/debug_image", debug.append,
                                     contract.CAMERA_QOS)

            def on_diagnostics(msg: DiagnosticArray) -> None:
                for status in msg.status:
                    if status.name == "/ptest0/grasp_planner":
                        diagnostics.update({kv.key: kv.value for kv in status.values})

            node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 10)
            assert spin_until(executor, lambda: bool(diagnostics) and all(
                node.count_publishers(f"{cell}/grasp_command") >= 1
                for cell in ("/ptest0", "/ptest1")) and all(
                p[contract.EPISODE_STATE].get_subscription_count() >= 1
                for p in (pubs, sync_pubs)) and weights.get_subscription_count() >= 2, 30.0)
            for topic, msg in camera_messages():
                pubs[topic].publish(msg)
                sync_pubs[topic].publish(msg)

            reference = initial_net("", SEED)
            policy = GraspPolicy(reference, GraspPolicyConfig(num_patches=PATCHES))
            rng = np.random.default_rng(role_seeds(SEED)[1])
            sync_rng = np.random.default_rng(role_seeds(SEED)[1])
            episodes = _episodes(6, seed=3)

            def send(episode, cell_pubs=pubs) -> None:
                cell_pubs[contract.EPISODE_STATE].publish(
                    contract.image_to_msg(episode.state, stamp_from_key(episode.key)))

            def check(episode, previous_failed: bool, got=grasps, stream=rng) -> None:
                assert spin_until(executor, lambda: episode.key in got, 30.0)
                x, y, z, yaw = contract.pose_from_msg(got[episode.key])
                u, v = CAMERA.world_to_pixel(x, y, z)
                assert CAMERA.contains(u, v) and z == 0.02
                expected = policy.act(episode.state, stream, previous_failed)
                np.testing.assert_allclose([u, v, yaw], [expected.u, expected.v, expected.theta],
                                           atol=1e-6)

            def plan(episode, previous_failed: bool) -> None:
                send(episode)
                check(episode, previous_failed)

            def end(episode, topic: str, cell_pubs=pubs) -> None:
                cell_pubs[topic].publish(Header(stamp=stamp_from_key(episode.key)))

            # sync_weights (M = 1): episode e waits for the learner's iteration e weights.
            first, second = _episodes(2, seed=4)
            send(first, sync_pubs)
            assert not spin_until(executor, lambda: first.key in sync_grasps, 1.0)
            weights.publish(contract.weights_to_msg(weights_blob(reference, 0, "mixed", 0)))
            check(first, False, sync_grasps, sync_rng)
            end(first, contract.EPISODE_GRASP_FAILED, sync_pubs)
            send(second, sync_pubs)
            assert not spin_until(executor, lambda: second.key in sync_grasps, 1.0)
            weights.publish(contract.weights_to_msg(weights_blob(reference, 1, "mixed", 0)))
            check(second, True, sync_grasps, sync_rng)

            def wait_diagnostics(key: str, value: str) -> None:
                assert spin_until(executor, lambda: diagnostics.get(key) == value, 10.0), \
                    (key, value, diagnostics)

            plan(episodes[0], False)
            end(episodes[0], contract.EPISODE_GRASP_FAILED)
            plan(episodes[1], True)  # the exploration rule: a random grasp after a failure
            end(episodes[1], contract.EPISODE_WITHSTOOD)

            torch.manual_seed(99)
            swapped = GraspNet()
            blob = weights_blob(swapped, 3, "mixed", 0)
            weights.publish(contract.weights_to_msg(blob))
            wait_diagnostics("weights_iteration", "3")
            assert diagnostics["weights_taken"] == "3"  # iterations 0 and 1 (same W) too
            reference.load_state_dict(swapped.state_dict())
            plan(episodes[2], False)
            end(episodes[2], contract.EPISODE_SNATCHED)

            nan = bytearray(blob)
            nan[-4:] = np.array([np.nan], np.float32).tobytes()
            foreign = safetensors_save({"w": torch.zeros(3)}, metadata={"format": "other"})
            for count, bad in enumerate((blob[: len(blob) // 2], foreign, bytes(nan)), start=1):
                weights.publish(contract.weights_to_msg(bad))
                wait_diagnostics("weights_refused", str(count))
            plan(episodes[3], False)  # still planning, with the swapped weights
            end(episodes[3], contract.EPISODE_GRASP_FAILED)

            mono = contract.image_to_msg(episodes[4].state, stamp_from_key(episodes[4].key))
            mono.encoding = "mono8"
            pubs[contract.EPISODE_STATE].publish(mono)
            wait_diagnostics("states_dropped", "1")
            end(episodes[4], contract.EPISODE_ABORTED)
            plan(episodes[5], True)  # the abort left "previous failed" as it was
            assert spin_until(executor, lambda: {episode_key(d.header.stamp) for d in debug}
                              >= {episodes[5].key}, 5.0)
            assert debug[-1].encoding == "rgb8" and debug[-1].height == 285
            end(episodes[5], contract.EPISODE_WITHSTOOD)

            # Issue 9: one state stamped 100,000 s in the future (or past) is refused and
            # does not make the real states after it look stale.
            future, = _episodes(1, seed=8, first_key=_now() + 100_000 * NS)
            send(future)
            wait_diagnostics("states_dropped", "2")
            real, = _episodes(1, seed=9, first_key=episodes[5].key + NS)
            plan(real, False)
            end(real, contract.EPISODE_GRASP_FAILED)
            past, = _episodes(1, seed=10, first_key=_now() - 100_000 * NS)
            send(past)
            wait_diagnostics("states_dropped", "3")
            # The cell restarted with its clock 60 s back: followed, not dropped as stale.
            restarted, = _episodes(1, seed=11, first_key=real.key - 60 * NS)
            plan(restarted, True)
            wait_diagnostics("clock_jumps", "1")
            end(restarted, contract.EPISODE_WITHSTOOD)

            client = node.create_client(SetParameters, "/ptest0/grasp_planner/set_parameters")
            assert client.wait_for_service(timeout_sec=5.0)
            future = client.call_async(SetParameters.Request(
                parameters=[Parameter("num_patches", value=0).to_parameter_msg()]))
            assert spin_until(executor, future.done, 5.0)
            result = future.result().results[0]
            assert not result.successful and "num_patches" in result.reason
            wait_diagnostics("planned", "7")
        assert refused.wait(20) != 0
    finally:
        stop(planner, synced, refused)
    text = log.read_text()
    assert "refused weights" in text and "truncated" in text
    assert "foreign weights" in text and "non-finite" in text
    assert "encoding 'mono8'" in text and "keeping the current weights" in text
    # ~1e5 s ahead, rounded to 0.1 s: +99999.x, or +100000.0 within 50 ms of a whole second
    assert re.search(r"stamp \+(99\d{3}|100000)\.\d s from this node's clock", text)
    assert re.search(r"stamp -100\d{3}\.\d s from this node's clock", text)
    assert "clock jumped back" in text
    assert "Traceback" not in text
    assert "exploration must be one of" in bad_log.read_text()


def test_config_file_sets_every_parameter_at_its_default():
    import dataclasses

    import pytest
    import yaml
    from ros_harness import ROOT

    from mixadv_ros.nodes.grasp_planner import PlannerConfig

    values = yaml.safe_load((ROOT / "config" / "grasp_planner.yaml").read_text())
    values = values["/**/grasp_planner"]["ros__parameters"]
    defaults = PlannerConfig()
    assert values == {f.name: getattr(defaults, f.name) for f in dataclasses.fields(defaults)}
    assert PlannerConfig(**values) == defaults
    for bad, reason in (({"num_patches": 0}, "num_patches"),
                        ({"terminal_wait": -1.0}, "terminal_wait"),
                        ({"candidates": "all"}, "candidates must be one of"),
                        ({"max_clock_skew": 0.0}, "max_clock_skew"),
                        ({"patch_size": -1}, "patch_size")):
        with pytest.raises(ValueError, match=reason):
            PlannerConfig(**bad)
