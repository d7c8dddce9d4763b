"""Synthetic episodes on the topic contract, for the learner/recorder/planner tests: a
stand-in for the sim bridge that needs no MuJoCo (it does not import mixadv_ros.cell
beyond the camera model)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from rclpy.node import Node
from std_msgs.msg import Header

from mixadv_ros.cell.camera import TopCamera
from mixadv_ros.graph import contract
from mixadv_ros.graph.contract import stamp_from_key
from mixadv_ros.graph.transitions import ASSEMBLER_TOPICS, CAMERA_TYPES, cell_topic
from mixadv_ros.learning.algorithm import Learner, Transition
from mixadv_ros.learning.policy import GraspPose
from mixadv_ros.learning.run import RunConfig, initial_net

SIZE = 285
# 0.5 m of table across the image from 2 m up, like config/cell.yaml.
CAMERA = TopCamera(SIZE, SIZE, math.degrees(2 * math.atan(0.25 / 2.0)), 2.0)
GRASP_Z = 0.02
LIFT_Z = 0.34
TABLE = np.array([205, 190, 170], np.uint8)
OUTCOMES = ("grasp_failed", "withstood", "snatched")


def camera_messages(camera: TopCamera = CAMERA) -> list[tuple[str, object]]:
    stamp = stamp_from_key(1)
    return [(contract.CAMERA_INFO, contract.camera_info_msg(camera, stamp)),
            (contract.CAMERA_POSE, contract.camera_pose_msg(camera, stamp))]


def scene_image(rng: np.random.Generator, centre: tuple[int, int]) -> np.ndarray:
    """A table with one dark bar around ``centre`` and a little noise."""
    image = np.empty((SIZE, SIZE, 3), np.uint8)
    image[:] = TABLE
    u, v = centre
    half_u, half_v = int(rng.integers(10, 40)), int(rng.integers(4, 12))
    image[max(0, v - half_v): v + half_v, max(0, u - half_u): u + half_u] = (
        rng.integers(20, 90, size=3).astype(np.uint8))
    noise = rng.integers(0, 4, size=image.shape, dtype=np.uint8)
    return np.minimum(image.astype(np.int16) + noise, 255).astype(np.uint8)


@dataclass
class SyntheticEpisode:
    key: int
    outcome: str  # one of OUTCOMES or "aborted"
    state: np.ndarray
    grasp: tuple[int, int, float]  # (u, v, theta): integer pixel, angle bin centre
    lifted: np.ndarray
    held: tuple[int, int, float]
    force: tuple[float, float]
    after: np.ndarray
    held_after: tuple[int, int, float]

    def messages(self, camera: TopCamera = CAMERA) -> list[tuple[str, object]]:
        """(relative topic, message) in the order a sim bridge publishes them."""
        stamp = stamp_from_key(self.key)
        out: list[tuple[str, object]] = [
            (contract.EPISODE_STATE, contract.image_to_msg(self.state, stamp))]
        if self.outcome == "aborted":
            return out + [(contract.EPISODE_ABORTED, Header(stamp=stamp))]
        out.append((contract.EPISODE_GRASP, _pose(camera, self.grasp, GRASP_Z, stamp)))
        if self.outcome == "grasp_failed":
            return out + [(contract.EPISODE_GRASP_FAILED, Header(stamp=stamp))]
        out += [(contract.EPISODE_LIFTED, contract.image_to_msg(self.lifted, stamp)),
                (contract.EPISODE_HELD, _pose(camera, self.held, LIFT_Z, stamp)),
                (contract.EPISODE_WRENCH,
                 contract.wrench_to_msg(np.array([*self.force, 0.0]), stamp)),
                (contract.EPISODE_AFTER_FORCE, contract.image_to_msg(self.after, stamp))]
        if self.outcome == "snatched":
            return out + [(contract.EPISODE_SNATCHED, Header(stamp=stamp))]
        return out + [(contract.EPISODE_HELD_AFTER, _pose(camera, self.held_after, LIFT_Z, stamp)),
                      (contract.EPISODE_WITHSTOOD, Header(stamp=stamp))]

    def transition(self, index: int) -> Transition:
        """The transition the assembler must build, from the pixel values directly."""
        grasp = GraspPose(*map(float, self.grasp))
        if self.outcome == "grasp_failed":
            return Transition(index, self.state, grasp, False)
        snatched = self.outcome == "snatched"
        return Transition(index, self.state, grasp, True, self.lifted,
                          GraspPose(*map(float, self.held)), True, self.after,
                          None if snatched else GraspPose(*map(float, self.held_after)),
                          snatched)


def _pose(camera: TopCamera, grasp: tuple[int, int, float], z: float, stamp):
    x, y = camera.pixel_to_world(grasp[0], grasp[1], z)
    return contract.pose_to_msg(x, y, z, grasp[2], stamp)


def now_key() -> int:
    """This machine's clock as an episode key (ns), on a whole second."""
    return time.time_ns() // 1_000_000_000 * 1_000_000_000


def make_episodes(count: int, seed: int = 0, first_key: int | None = None,
                  outcomes: tuple[str, ...] | None = None, spacing: int = 1_000_000_000
                  ) -> list[SyntheticEpisode]:
    """``count`` episodes with stamps ``spacing`` ns apart from ``first_key`` (default:
    now, so that receivers' stamp gates admit them; outcomes cycle unless given)."""
    first_key = now_key() if first_key is None else first_key
    rng = np.random.default_rng(seed)
    episodes = []
    for i in range(count):
        centre = (int(rng.integers(60, 225)), int(rng.integers(60, 225)))
        state = scene_image(rng, centre)
        theta = int(rng.integers(18)) * math.pi / 18
        grasp = (centre[0] + int(rng.integers(-8, 9)), centre[1] + int(rng.integers(-4, 5)),
                 theta)
        held = (grasp[0] + int(rng.integers(-3, 4)), grasp[1] + int(rng.integers(-3, 4)), theta)
        shift = (int(rng.integers(-6, 7)), int(rng.integers(-6, 7)))
        held_after = (held[0] + shift[0], held[1] + shift[1], theta)
        lifted = scene_image(rng, (held[0], held[1]))
        after = scene_image(rng, (held_after[0], held_after[1]))
        direction = [(1, 0), (-1, 0), (0, 1), (0, -1)][int(rng.integers(4))]
        magnitude = float(rng.uniform(3.5, 10.0))
        outcome = outcomes[i % len(outcomes)] if outcomes else OUTCOMES[i % len(OUTCOMES)]
        episodes.append(SyntheticEpisode(
            first_key + i * spacing, outcome, state, grasp, lifted, held,
            (direction[0] * magnitude, direction[1] * magnitude), after, held_after))
    return episodes


class EpisodeDriver:
    """Publishers for every assembler topic of a cell, with the contract's QoS."""

    def __init__(self, node: Node, cell: str = "/cell0") -> None:
        self.cell = cell
        self.publishers = {
            topic: node.create_publisher(
                msg_type, cell_topic(cell, topic),
                contract.LATCHED_QOS if topic in CAMERA_TYPES else contract.EPISODE_QOS)
            for topic, msg_type in ASSEMBLER_TOPICS.items()}

    def matched(self, subscribers: int) -> bool:
        """Every episode topic has at least ``subscribers`` matched subscriptions."""
        return all(p.get_subscription_count() >= subscribers for p in self.publishers.values())

    def publish_camera(self) -> None:
        for topic, msg in camera_messages():
            self.publishers[topic].publish(msg)

    def publish(self, episode: SyntheticEpisode) -> None:
        for topic, msg in episode.messages():
            self.publishers[topic].publish(msg)


def reference_learner(config, transitions) -> Learner:
    """Algorithm 1 written out (observe each transition, update after every M), against
    which the shared loop (``learning.run.LearningRun``) is checked; ``config`` is a
    ``RunConfig`` or anything with ``run_config()`` (the learner node's settings)."""
    config: RunConfig = config if isinstance(config, RunConfig) else config.run_config()
    learner = Learner(initial_net(config.initial_weights, config.seed), config.learner)
    for count, t in enumerate(transitions, start=1):
        learner.observe(t)
        if count % config.episodes_per_iteration == 0:
            learner.update()
    return learner


def same_weights(a: dict, b: dict) -> bool:
    import torch

    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
