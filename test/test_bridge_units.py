"""Plain tests (no DDS) of the sim bridge's and perturber's pieces: the wrench of
contract C2 from an agent's force to the bridge's application point, and the shipped
parameter files against the nodes' settings."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml
from ros_harness import ROOT

from mixadv_ros.graph import contract
from mixadv_ros.graph.contract import stamp_from_key
from mixadv_ros.learning.agents import AgentForce, Intent
from mixadv_ros.nodes.perturber import PerturberConfig
from mixadv_ros.nodes.sim_bridge import SimBridgeConfig, application_point, next_episode_key


def test_an_agents_push_off_the_centre_of_mass_reaches_the_bridge_on_its_line():
    """AgentForce (force, offset) -> wrench_command (force, torque.z) -> the point the
    bridge pushes at: on the push's line of action through com + offset."""
    push = AgentForce.push(np.array([3.0, -4.0]), Intent.ADVERSARIAL,
                           offset=np.array([0.02, 0.05]))
    msg = contract.wrench_to_msg(push.force, stamp_from_key(7), torque_z=push.torque)
    force, torque_z = contract.push_from_msg(msg)
    assert force == pytest.approx([3.0, -4.0, 0.0]) and torque_z == pytest.approx(push.torque)
    com = np.array([0.01, 0.0, 0.35])
    point = application_point(com, force, torque_z)
    through = com + np.array([0.02, 0.05, 0.0])
    assert np.cross(point - through, force) == pytest.approx(np.zeros(3), abs=1e-12)


@pytest.mark.parametrize("values, reason", [
    ({"torque": (0.0, 0.0, 60.0), "force": (100.0, 0.0, 0.0)}, "0.6 m from the centre"),
    ({"torque": (0.1, 0.0, 0.0), "force": (1.0, 0.0, 0.0)}, "torque.x and torque.y"),
    ({"torque": (0.0, 0.0, 0.1), "force": (0.0, 0.0, 0.0)}, "force is zero"),
    ({"torque": (0.0, 0.0, float("nan")), "force": (1.0, 0.0, 0.0)}, "non-finite"),
])
def test_push_from_msg_refuses_what_the_cell_cannot_apply(values, reason):
    msg = contract.wrench_to_msg(np.array(values["force"]), stamp_from_key(1))
    msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z = values["torque"]
    with pytest.raises(ValueError, match=reason):
        contract.push_from_msg(msg)


def test_the_second_hand_travels_in_its_own_frame_and_a_push_is_not_taken_for_it():
    help_ = AgentForce.push(np.array([0.0, -2.0]), Intent.COLLABORATIVE, reseat=True)
    msg = contract.wrench_to_msg(help_.force, stamp_from_key(3),
                                 frame_id=contract.HELPER_HAND_FRAME)
    assert contract.is_reseat(msg)
    assert contract.reseat_from_msg(msg) == pytest.approx([0.0, -2.0, 0.0])
    with pytest.raises(ValueError, match="frame"):
        contract.push_from_msg(msg)  # a push reader refuses the hand
    push = contract.wrench_to_msg(np.array([1.0, 0.0, 0.0]), stamp_from_key(3))
    assert not contract.is_reseat(push)
    with pytest.raises(ValueError, match="reseat frame"):
        contract.reseat_from_msg(push)
    for force, torque_z, reason in (((0.0, 0.0, 0.0), 0.0, "zero"),
                                    ((150.0, 0.0, 0.0), 0.0, "limit"),
                                    ((1.0, 0.0, 0.0), 0.2, "without torque"),
                                    ((float("nan"), 0.0, 0.0), 0.0, "non-finite")):
        bad = contract.wrench_to_msg(np.array(force), stamp_from_key(3),
                                     frame_id=contract.HELPER_HAND_FRAME, torque_z=torque_z)
        with pytest.raises(ValueError, match=reason):
            contract.reseat_from_msg(bad)
    # episode/wrench: the peak force the hand applied may be large or zero.
    peak = contract.wrench_to_msg(np.array([0.0, 150.0, 0.0]), stamp_from_key(3),
                                  frame_id=contract.HELPER_HAND_FRAME)
    assert contract.applied_from_msg(peak)[0] == pytest.approx([0.0, 150.0, 0.0])
    assert contract.applied_from_msg(push)[0] == pytest.approx([1.0, 0.0, 0.0])


def test_the_pull_travels_in_a_frame_of_its_own():
    attack = AgentForce.push(np.array([3.0, 4.0]), Intent.ADVERSARIAL, pull=True)
    msg = contract.wrench_to_msg(attack.force, stamp_from_key(4),
                                 frame_id=contract.PULLING_HAND_FRAME)
    assert contract.is_pull(msg) and not contract.is_reseat(msg)
    assert contract.pull_from_msg(msg) == pytest.approx([3.0, 4.0, 0.0])
    with pytest.raises(ValueError, match="frame"):
        contract.push_from_msg(msg)
    with pytest.raises(ValueError, match="reseat frame"):
        contract.reseat_from_msg(msg)  # a help reader refuses the pull
    with pytest.raises(ValueError, match="pull frame"):
        contract.pull_from_msg(contract.wrench_to_msg(np.array([1.0, 0.0, 0.0]),
                                                      stamp_from_key(4)))
    for force, reason in (((0.0, 0.0, 0.0), "zero"), ((150.0, 0.0, 0.0), "limit"),
                          ((float("inf"), 0.0, 0.0), "non-finite")):
        with pytest.raises(ValueError, match=reason):
            contract.pull_from_msg(contract.wrench_to_msg(
                np.array(force), stamp_from_key(4), frame_id=contract.PULLING_HAND_FRAME))
    peak = contract.wrench_to_msg(np.array([0.0, 0.0, 0.0]), stamp_from_key(4),
                                  frame_id=contract.PULLING_HAND_FRAME)
    assert contract.applied_from_msg(peak) == (pytest.approx([0.0, 0.0, 0.0]), 0.0)


@pytest.mark.parametrize("name, settings", [("sim_bridge", SimBridgeConfig),
                                            ("perturber", PerturberConfig)])
def test_the_shipped_parameter_file_matches_the_settings(name, settings):
    document = yaml.safe_load((ROOT / "config" / f"{name}.yaml").read_text())
    (params,) = [v["ros__parameters"] for v in document.values()]
    fields = {f.name for f in dataclasses.fields(settings)}
    assert set(params) <= fields, set(params) - fields
    built = settings(**{k: tuple(v) if isinstance(v, list) else v for k, v in params.items()})
    defaults = settings()
    assert all(getattr(built, k) == getattr(defaults, k) for k in params)  # the defaults


def test_bad_settings_name_the_setting():
    with pytest.raises(ValueError, match="max_unlearned_episodes"):
        SimBridgeConfig(max_unlearned_episodes=-1)
    with pytest.raises(ValueError, match="pace_timeout"):
        SimBridgeConfig(pace_timeout=0.0)
    with pytest.raises(ValueError, match="object: object 'missing'|object: unknown object"):
        SimBridgeConfig(object="missing.xml")
    with pytest.raises(ValueError, match="lever_arm_timeout"):
        PerturberConfig(lever_arm_timeout=-1.0)
    with pytest.raises(ValueError, match="help_band"):
        PerturberConfig(help_band=(1.0,))


def test_episode_keys_are_unique_and_follow_a_clock_that_jumps_back():
    second = 1_000_000_000
    assert next_episode_key(100 * second, 50 * second) == 100 * second
    assert next_episode_key(100 * second, 100 * second) == 100 * second + 1  # same tick
    assert next_episode_key(100 * second - 5, 100 * second) == 100 * second + 1  # jitter
    # A restarted simulation: the clock is 1000 s back; the keys follow it.
    assert next_episode_key(second, 1001 * second) == second
