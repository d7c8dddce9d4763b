"""One episode of the paper's game in the in-process cell, and the ground-truth label of
the second agent's force.

The ROS graph runs the same steps across nodes (sim_bridge executes, grasp_planner
chooses, perturber pushes, learner observes); here they run in one process.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mixadv_ros.cell.cell import GraspPose, PerturbOutcome, RobotCell, SimulationError
from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.learning.agents import AgentForce, Intent, SecondAgent
from mixadv_ros.learning.algorithm import Transition
from mixadv_ros.learning.force_classifier import ForceLabel
from mixadv_ros.learning.policy import Grasp, GraspPolicy, foreground_mask
from mixadv_ros.seeding import EpisodeStreams, role_seeds  # noqa: F401 (re-exported)


@dataclass(frozen=True)
class EpisodeResult:
    """An episode's transition plus what only the simulator knows."""

    transition: Transition
    grasp: Grasp
    force: AgentForce | None
    robustness_before: float | None  # ground-truth robustness of the held configuration
    robustness_after: float | None
    # In-hand motion of the force (s+ -> s++): the held configuration expressed on the
    # object at its reset pose (RobotCell.held_grasp_on_table), before and after; the
    # displacement of its centre in state-image pixels and its rotation in rad (signed,
    # wrapped to (-pi/2, pi/2]). None when no force was applied or the object was snatched.
    held_on_table_before: GraspPose | None = None
    held_on_table_after: GraspPose | None = None
    displacement_px: float | None = None
    rotation_rad: float | None = None

    @property
    def lever_arm_cm(self) -> float | None:
        """Ground truth: |lever arm| (centre of mass to grasp centre, world x-y) in cm when
        the object was lifted, before any force; None when the grasp did not lift it. Kept
        on the transition (``Transition.lever_arm_cm``), where the far-help ablation reads
        it."""
        return self.transition.lever_arm_cm

    @property
    def intent(self) -> Intent | None:
        """The second agent's own label of its force (None without a force)."""
        return None if self.force is None else self.force.intent


def configuration_robustness(judge: RobotCell, obj: str, cell: RobotCell,
                             grasp: GraspPose, forces: ForceRange, scale: float,
                             trials: int, seed: int) -> float:
    """Ground-truth robustness of a grasp on the object at the episode's reset pose: the
    paper's score (0 / 0.5 / 1) averaged over ``trials`` random forces. The same seed
    gives the same forces (common random numbers), so two configurations compare with
    little noise.

    Each trial is ``robustness.score_grasp`` (reset, grasp, push). Reset and grasp are
    the same in every trial (deterministic physics, same pose and grasp), so the judge
    grasps once and each trial restores that instant (``RobotCell.snapshot``) before
    its push: the same scores as simulating every trial in full, for about half the
    cost (``test_episodes.py`` checks it).
    """
    from mixadv_ros.cell.robustness import SCORE_FAILED

    judge.reset(obj, pose=cell.initial_pose)
    if not judge.grasp(grasp.u, grasp.v, grasp.theta).pre_success:
        return SCORE_FAILED
    return _pushes_from(judge, judge.snapshot(), forces, scale, trials, seed)


def in_hand_robustness(cell: RobotCell, forces: ForceRange, scale: float, trials: int,
                       seed: int) -> float:
    """Ground-truth robustness of the grasp as the cell holds it now, in the hand: the
    paper's score (0.5 snatched, 1 held) averaged over ``trials`` random forces, each
    applied from this very instant (``RobotCell.snapshot``, push, restore); 0 when
    nothing is held. Unlike :func:`configuration_robustness` (a fresh grasp on the table
    at the same object-relative configuration), it keeps what the hand's history left:
    the object's tilt in the fingers, the contact state, the squeeze. The same seed gives
    the same forces (common random numbers). The cell is left as it was."""
    from mixadv_ros.cell.robustness import SCORE_FAILED

    if cell.held_configuration() is None:
        return SCORE_FAILED
    now = cell.snapshot()
    score = _pushes_from(cell, now, forces, scale, trials, seed)
    cell.restore(now)
    return score


def _pushes_from(cell: RobotCell, start, forces: ForceRange, scale: float, trials: int,
                 seed: int) -> float:
    """The mean score of ``trials`` random pushes (``robustness.score_push``, the forces
    drawn from ``seed``), each from the snapshot ``start``; the cell is left after the
    last push."""
    from mixadv_ros.cell.robustness import score_push

    rng = np.random.default_rng(seed)
    total = 0.0
    for _ in range(trials):
        cell.restore(start)
        total += score_push(cell, forces, rng, scale)
    return total / trials


def lifting_object_grasps(cell: RobotCell, obj: str, pose, rng: np.random.Generator,
                          count: int, accept=None, max_tries: int | None = None
                          ) -> list[tuple[float, float, float]]:
    """``count`` random grasps (u, v, θ) on the object's pixels at ``pose`` that lift it
    (and pass ``accept(cell)``, checked while the object is held), drawn from ``rng``; at
    most ``max_tries`` (default 50 × count) draws. ``cell`` must render."""
    found: list[tuple[float, float, float]] = []
    for _ in range(max_tries or 50 * count):
        ys, xs = np.nonzero(foreground_mask(cell.reset(obj, pose=pose)))
        k = int(rng.integers(len(xs)))
        grasp = (float(xs[k]), float(ys[k]), float(rng.uniform(0.0, math.pi)))
        try:
            if cell.grasp(*grasp).pre_success and (accept is None or accept(cell)):
                found.append(grasp)
        except SimulationError:
            continue
        if len(found) == count:
            break
    return found


def in_hand_motion(before: GraspPose, after: GraspPose
                   ) -> tuple[float, float]:
    """(displacement px, signed rotation rad in [-pi/2, pi/2)) between two grasps."""
    turn = (after.theta - before.theta + math.pi / 2) % math.pi - math.pi / 2
    return math.hypot(after.u - before.u, after.v - before.v), turn


def _moved(before: GraspPose, after: GraspPose,
           position_px: float = 0.5, angle_rad: float = math.radians(0.5)) -> bool:
    """Whether the held configuration changed by more than half a pixel or half a degree."""
    shift, turn = in_hand_motion(before, after)
    return shift > position_px or abs(turn) > angle_rad


def apply_force(cell: RobotCell, force: AgentForce) -> PerturbOutcome:
    """Push the held object with the agent's force: at the centre of mass, or at the
    material point com + offset (contract C1); or, for ``force.reseat``, the second
    hand's help (``RobotCell.reseat``), for ``force.pull`` its attack
    (``RobotCell.pull_through`` along the force)."""
    if force.reseat:
        return cell.reseat()
    if force.pull:
        return cell.pull_through(force.force[:2])
    point = None
    if force.offset is not None:
        com = cell.centre_of_mass()
        point = com + np.array([force.offset[0], force.offset[1], 0.0])
    return cell.perturb(force.force[:2], None, point=point)


_push = apply_force


def run_episode(cell: RobotCell, obj: str, policy: GraspPolicy, agent: SecondAgent,
                streams: EpisodeStreams, episode: int, previous_failed: bool = False,
                scale: float = 1.0, apply_force: bool = True, judge: RobotCell | None = None,
                label_trials: int = 0, forces: ForceRange | None = None,
                images: bool = True) -> EpisodeResult:
    """Reset, grasp with the policy, let the agent push, and package the transition.

    Parameters
    ----------
    images:
        Whether to render s+ and s++ (the learner needs them; evaluation does not).
    judge, label_trials:
        With a second (non-rendering) cell and ``label_trials > 0``, the force gets a
        ground-truth label: collaborative if the true robustness of the held
        configuration did not go down (the paper's rule A^Col = {R(s++) - R(s+) >= 0},
        applied to the truth), else adversarial; a snatch is adversarial.

    Raises
    ------
    SimulationError
        If MuJoCo went unstable; the caller discards the episode.
    """
    rendering = cell.render_enabled
    cell.render_enabled = True
    image = cell.reset(obj, seed=streams.cell)
    grasp = policy.act(image, streams.policy, previous_failed=previous_failed)
    cell.render_enabled = rendering and images
    try:
        return _play(cell, obj, image, grasp, agent, streams, episode, scale, apply_force,
                     judge, label_trials, forces)
    finally:
        cell.render_enabled = rendering


def _play(cell, obj, image, grasp, agent, streams, episode, scale, apply_force, judge,
          label_trials, forces) -> EpisodeResult:
    outcome = cell.grasp(grasp.u, grasp.v, grasp.theta)
    pose = GraspPose(grasp.u, grasp.v, grasp.theta)
    if not outcome.pre_success:
        return EpisodeResult(Transition(episode, image, pose, False), grasp, None, None, None)
    lever_arm_cm = 100.0 * float(np.hypot(*cell.lever_arm()))
    if not apply_force:
        t = Transition(episode, image, pose, True, outcome.image, outcome.held_configuration,
                       lever_arm_cm=lever_arm_cm)
        return EpisodeResult(t, grasp, None, None, None)
    held_on_table = cell.held_grasp_on_table()
    force = agent.act(streams.agent, cell.lever_arm(), scale)
    # The parameter apply_force (bool) shadows the function here: call it by alias.
    perturbed = _push(cell, force)
    held_on_table_after = cell.held_grasp_on_table()
    shift = turn = None
    if held_on_table_after is not None:
        shift, turn = in_hand_motion(held_on_table, held_on_table_after)
    before = after = None
    label = None
    if judge is not None and label_trials > 0:
        if not perturbed.withstood:
            label = ForceLabel.ADVERSARIAL
        elif not _moved(held_on_table, held_on_table_after):
            # The object did not move in the fingers: the configuration, hence its true
            # robustness, is unchanged; like the vote's R(s++) >= R(s+), that counts as
            # collaborative.
            label = ForceLabel.COLLABORATIVE
        else:
            seed = int(streams.judge.integers(2**31))
            forces = forces or ForceRange()
            before = configuration_robustness(judge, obj, cell, held_on_table, forces, scale,
                                              label_trials, seed)
            after = configuration_robustness(judge, obj, cell, held_on_table_after, forces,
                                             scale, label_trials, seed)
            label = ForceLabel.COLLABORATIVE if after >= before else ForceLabel.ADVERSARIAL
    t = Transition(
        episode, image, pose, True, outcome.image, outcome.held_configuration, True,
        perturbed.image, perturbed.held_configuration, not perturbed.withstood, label,
        force.intent, lever_arm_cm,
    )
    return EpisodeResult(t, grasp, force, before, after, held_on_table,
                         held_on_table_after, shift, turn)


def safe_episode(*args, **kwargs) -> EpisodeResult | None:
    """``run_episode``, or ``None`` for an episode in which MuJoCo went unstable."""
    try:
        return run_episode(*args, **kwargs)
    except SimulationError:
        return None
