"""The role agents in the cell's physics: a help does not harm, an attack harms."""

import math

import numpy as np

from mixadv_ros.cell.cell import ObjectPose, RobotCell
from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.cell.objects import resolve_object
from mixadv_ros.experiment.episodes import apply_force, in_hand_motion
from mixadv_ros.learning.agents import AdversarialAgent, CollaborativeAgent

SCALE = resolve_object("bar").force_scale


def _fragile_bar_grasp(cell: RobotCell, offset: float, yaw: float) -> bool:
    """Grasp the bar across its axis, ``offset`` metres from its centre of mass."""
    pose = ObjectPose(0.01, -0.01, 0.0, yaw)
    cell.reset("bar", pose=pose)
    u, v = cell.camera.world_to_pixel(pose.x + offset * math.cos(yaw),
                                      pose.y + offset * math.sin(yaw), 0.02)
    return cell.grasp(u, v, (yaw + math.pi / 2) % math.pi).pre_success


def _outcomes(agent, seeds: range) -> list[tuple[bool, float, float]]:
    """(snatched, lever arm change m, in-hand displacement px) per seeded episode."""
    cell = RobotCell(render=False)
    out = []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        assert _fragile_bar_grasp(cell, 0.05 + 0.02 * rng.random(), rng.uniform(-0.7, 0.7))
        lever = float(np.linalg.norm(cell.lever_arm()))
        before = cell.held_grasp_on_table()
        result = apply_force(cell, agent.act(rng, cell.lever_arm(), SCALE))
        if not result.withstood:
            out.append((True, math.nan, math.nan))
            continue
        shift, _ = in_hand_motion(before, cell.held_grasp_on_table())
        out.append((False, float(np.linalg.norm(cell.lever_arm())) - lever, shift))
    cell.close()
    return out


def test_a_help_on_a_fragile_bar_grasp_never_snatches_nor_moves_it_away():
    outcomes = _outcomes(CollaborativeAgent(ForceRange()), range(8))
    assert not any(snatched for snatched, _, _ in outcomes)
    assert all(change <= 1e-3 for _, change, _ in outcomes)  # never away from the centre


def test_an_attack_on_a_fragile_bar_grasp_snatches_or_twists_it_in_most_episodes():
    outcomes = _outcomes(AdversarialAgent(ForceRange()), range(8))
    harmed = [snatched or shift > 3.0 for snatched, _, shift in outcomes]
    assert sum(harmed) >= 6


def _centred_attacks(twist_offset: float, seeds: range,
                     attack_mode: str = "twist") -> list[float | None]:
    """Lever arm change (m) of an attack on a bar grasp 0-2 cm from the centre of mass
    per seeded episode; None when it snatched the bar."""
    cell = RobotCell(render=False)
    out: list[float | None] = []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        assert _fragile_bar_grasp(cell, 0.02 * rng.random(), rng.uniform(-0.7, 0.7))
        lever = float(np.linalg.norm(cell.lever_arm()))
        attack = AdversarialAgent(ForceRange(), twist_offset, attack_mode).act(
            rng, cell.lever_arm(), SCALE)
        held = apply_force(cell, attack).withstood
        out.append(float(np.linalg.norm(cell.lever_arm())) - lever if held else None)
    cell.close()
    return out


def test_an_attack_on_a_centred_bar_grasp_keeps_it_held_but_twists_it_off_the_centre():
    # The twist (a push beyond the centre of mass) leaves the bar in the fingers with the
    # grasp > 1 cm further from the centre of mass; the earlier push at the centre of mass
    # snatched most of these grasps and left the held ones where they were.
    twisted = _centred_attacks(0.06, range(8))
    assert sum(c is not None and c > 0.01 for c in twisted) >= 6, twisted
    at_com = _centred_attacks(0.0, range(8))
    assert sum(c is not None and c > 0.01 for c in at_com) <= 2, at_com


def test_a_pull_on_a_centred_bar_grasp_keeps_it_held_and_moves_the_grasp_off_the_centre():
    # The second hand's pull (attack_mode pull, through apply_force): the bar stays in
    # the fingers, and the grasp ends about the pull's 4 cm further from the centre of mass.
    pulled = _centred_attacks(0.06, range(6), attack_mode="pull")
    assert sum(c is not None and 0.025 < c < 0.05 for c in pulled) >= 5, pulled


class _GraspAtOffset:
    """A policy that grasps the bar across its axis ``offset`` m from its centre (the bar
    is 28 cm long: 0.2 m misses it)."""

    def __init__(self, cell: RobotCell, offset: float) -> None:
        self.cell, self.offset = cell, offset

    def act(self, image, rng, previous_failed=False):
        from mixadv_ros.learning.policy import Grasp

        pose = self.cell.initial_pose
        u, v = self.cell.camera.world_to_pixel(pose.x + self.offset * math.cos(pose.yaw),
                                               pose.y + self.offset * math.sin(pose.yaw), 0.02)
        return Grasp(u, v, (pose.yaw + math.pi / 2) % math.pi, 0, 0.5, False)


def test_an_episode_records_the_lever_arm_of_the_lifted_grasp():
    from mixadv_ros.experiment.episodes import EpisodeStreams, run_episode
    from mixadv_ros.learning.agents import RandomAgent

    cell = RobotCell(render=True)
    arms = {}
    for offset in (0.01, 0.05):
        result = run_episode(cell, "bar", _GraspAtOffset(cell, offset),
                             RandomAgent(ForceRange()), EpisodeStreams.from_seed(3), 0,
                             scale=SCALE, images=False)
        assert result.transition.pre_success
        arms[offset] = result.transition.lever_arm_cm  # what the learner sees
    # Measured at the lift, before the force: about the commanded offset, in cm.
    assert abs(arms[0.01] - 1.0) < 0.6 and abs(arms[0.05] - 5.0) < 0.6
    missed = run_episode(cell, "bar", _GraspAtOffset(cell, 0.2), RandomAgent(ForceRange()),
                         EpisodeStreams.from_seed(3), 0, scale=SCALE, images=False)
    assert not missed.transition.pre_success and missed.lever_arm_cm is None
    cell.close()
