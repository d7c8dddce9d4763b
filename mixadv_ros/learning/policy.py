"""The robot's grasp policy pi^R: I -> (x_g, y_g, theta_g) (paper Sec. V, "Grasping Prediction").

The policy samples Ng image patches, scores each with the grasp CNN for each of the Na
angles (an Ng x Na probability matrix) and executes the best (patch, angle). Patch
centres are drawn uniformly over the image or, by default, on and near the object, found
as the pixels that differ from the table colour. The exploration rule of the paper
replaces the greedy choice by a random grasp after a failed pick-up.

This module also owns the predicted reward of an arbitrary grasp configuration,
R_s(a) = 2 p - 1 with p the CNN's response at the nearest angle bin, which the force
classifier compares between s+ and s++.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from enum import Enum

import numpy as np

from mixadv_ros.cell.camera import GraspPose  # noqa: F401 (the package's one (u, v, theta))
from mixadv_ros.learning.grasp_net import (
    GraspNet,
    check_image,
    extract_patches,
    grasp_angles,
    nearest_angle_index,
)
from mixadv_ros.learning.rewards import target_to_reward

_LOG = logging.getLogger(__name__)


class SamplingMode(Enum):
    """Where the Ng candidate patch centres are drawn."""

    UNIFORM = "uniform"  # uniformly over the whole image
    OBJECT = "object"  # uniformly over the object's pixels, dilated by a margin


class CandidateMode(Enum):
    """Which grasp centres the greedy policy scores, and how.

    SAMPLED_DENSE (the default) draws the paper's Ng centres (the same random numbers as
    SAMPLED) and moves each to the nearest point of the net's dense grid (at most
    stride/2 = 4 px per axis), then scores them all with one fully convolutional pass
    over their bounding box; it chooses exactly what SAMPLED would choose among those
    grid centres, at a fraction of the cost. SAMPLED is the paper's policy, patch by
    patch (the runs published before the default changed used it).
    """

    SAMPLED = "sampled"  # Ng sampled patches, scored in patch mode (the paper)
    SAMPLED_DENSE = "sampled_dense"  # Ng sampled centres on the dense grid, one dense pass
    DENSE = "dense"  # every point of the net's dense grid (on the object when OBJECT)


class ExplorationRule(Enum):
    """When the policy executes a random grasp instead of the best one."""

    OFF = "off"  # always greedy (evaluation)
    AFTER_FAILURE = "after_failure"  # the paper's rule: random after a failed pick-up
    EPSILON = "epsilon"  # random with probability epsilon, regardless of the last outcome


@dataclass(frozen=True)
class Grasp:
    """The robot action a^R = (x_g, y_g, theta_g) chosen by the policy."""

    # Grasp centre, image column (px, right).
    u: float
    # Grasp centre, image row (px, down).
    v: float
    # theta_g = angle_index * pi / Na: finger-closing axis, CCW as displayed, mod pi.
    theta: float
    # k, the CNN's angle bin.
    angle_index: int
    # The CNN's (0, 1) response for this (patch, angle).
    probability: float
    # True when the exploration rule chose a random grasp.
    explored: bool

    @property
    def pose(self) -> GraspPose:
        """The grasp configuration (u, v, theta)."""
        return GraspPose(self.u, self.v, self.theta)


@dataclass(frozen=True)
class GraspPolicyConfig:
    """Settings of :class:`GraspPolicy`. Enum fields also accept their string values."""

    # Ng, the number of candidate patches scored per decision (paper family: 128).
    num_patches: int = 128
    # Where candidate centres (and exploratory grasps) are drawn.
    sampling: SamplingMode = SamplingMode.OBJECT
    # Sampled grid centres in one dense pass (the default), the paper's sampled patches
    # one by one, or the whole grid.
    candidates: CandidateMode = CandidateMode.SAMPLED_DENSE
    # When to replace the best grasp by a random one.
    exploration: ExplorationRule = ExplorationRule.AFTER_FAILURE
    # Probability of a random grasp under ExplorationRule.EPSILON.
    epsilon: float = 0.1
    # A pixel is object when a channel differs from the table colour by more than this.
    table_tolerance: int = 30
    # Object-biased sampling also covers pixels within this many px of the object.
    object_margin_px: int = 8

    def __post_init__(self) -> None:
        for name, enum in (
            ("sampling", SamplingMode),
            ("candidates", CandidateMode),
            ("exploration", ExplorationRule),
        ):
            object.__setattr__(self, name, _as_enum(name, enum, getattr(self, name)))
        _check_int_at_least("num_patches", self.num_patches, 1)
        _check_int_at_least("table_tolerance", self.table_tolerance, 0)
        _check_int_at_least("object_margin_px", self.object_margin_px, 0)
        if isinstance(self.epsilon, bool) or not isinstance(self.epsilon, (int, float)):
            raise ValueError(f"epsilon must be a number in [0, 1], got {self.epsilon!r}")
        if not 0.0 <= self.epsilon <= 1.0:
            raise ValueError(f"epsilon must be in [0, 1], got {self.epsilon!r}")


def _as_enum(name: str, enum: type[Enum], value: object) -> Enum:
    if isinstance(value, enum):
        return value
    try:
        return enum(value)
    except ValueError:
        choices = ", ".join(repr(member.value) for member in enum)
        raise ValueError(f"{name} must be one of {choices}, got {value!r}") from None


def _check_int_at_least(name: str, value: object, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an int >= {minimum}, got {value!r}")


def _check_rng(rng: object) -> None:
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")


def table_colour(image: np.ndarray) -> np.ndarray:
    """The table's RGB colour: the most frequent colour of the image's border pixels."""
    check_image(image)
    border = np.concatenate([image[0], image[-1], image[:, 0], image[:, -1]]).astype(np.int64)
    # One integer per colour (ordered like the RGB triples): a 1-D unique is ~20x faster
    # than np.unique(axis=0), with the same first-most-frequent choice on ties.
    codes = (border[:, 0] << 16) | (border[:, 1] << 8) | border[:, 2]
    values, counts = np.unique(codes, return_counts=True)
    code = int(values[np.argmax(counts)])
    return np.array([code >> 16, (code >> 8) & 255, code & 255], dtype=np.uint8)


def dilate(mask: np.ndarray, radius: int) -> np.ndarray:
    """Binary dilation of a 2-D mask by a (2 radius + 1)^2 square."""
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 2:
        raise ValueError(f"mask must be 2-D, got shape {mask.shape}")
    _check_int_at_least("radius", radius, 0)
    if radius == 0 or not mask.any():
        return mask.copy()
    # A square is separable: dilate along rows, then along columns. Each pass ORs the
    # mask with itself shifted by 1, 1, 2, 4, ... px (the reach doubles), so radius 8
    # takes 4 shifts per axis (8x faster than a box sum through an integral image).
    out = mask.copy()
    for axis in (0, 1):
        reach = 0
        while reach < radius:
            step = min(max(reach, 1), radius - reach)
            shifted = np.zeros_like(out)
            ahead = [slice(None)] * 2
            behind = [slice(None)] * 2
            ahead[axis], behind[axis] = slice(step, None), slice(None, -step)
            shifted[tuple(ahead)] = out[tuple(behind)]
            shifted[tuple(behind)] |= out[tuple(ahead)]
            out |= shifted
            reach += step
    return out


def foreground_mask(image: np.ndarray, tolerance: int = 30) -> np.ndarray:
    """Pixels of the state image that are not table (the object, roughly).

    The table is a uniform colour (:func:`table_colour`); a pixel is foreground when any
    channel differs from it by more than ``tolerance``.

    Returns
    -------
    numpy.ndarray
        bool H x W.
    """
    _check_int_at_least("tolerance", tolerance, 0)
    table = table_colour(image).astype(np.int16)
    # Per channel, a 256-entry table "differs by more than tolerance": three lookups
    # instead of an int16 copy and a max over the 3-wide last axis (10x faster).
    levels = np.arange(256, dtype=np.int16)
    mask = np.zeros(image.shape[:2], dtype=bool)
    for channel in range(3):
        far = np.abs(levels - table[channel]) > tolerance
        mask |= far[image[:, :, channel]]
    return mask


def sample_centres(
    image: np.ndarray,
    num_patches: int,
    rng: np.random.Generator,
    mode: SamplingMode | str = SamplingMode.OBJECT,
    tolerance: int = 30,
    margin_px: int = 8,
) -> np.ndarray:
    """Draw Ng candidate grasp centres.

    Parameters
    ----------
    image
        uint8 H x W x 3 state image s.
    num_patches
        Ng.
    rng
        Source of randomness.
    mode
        UNIFORM: pixels uniformly over the image. OBJECT: pixels uniformly over the
        foreground mask dilated by ``margin_px``; falls back to UNIFORM (with a warning)
        when the image shows no object.
    tolerance, margin_px
        Foreground threshold and dilation, see :func:`foreground_mask` and :func:`dilate`.

    Returns
    -------
    numpy.ndarray
        int64 (Ng, 2) integer pixel centres (u, v).
    """
    check_image(image)
    _check_int_at_least("num_patches", num_patches, 1)
    _check_rng(rng)
    mode = _as_enum("mode", SamplingMode, mode)
    height, width = image.shape[:2]
    if mode is SamplingMode.OBJECT:
        region = np.flatnonzero(dilate(foreground_mask(image, tolerance), margin_px))
        if region.size:
            rows, cols = np.divmod(rng.choice(region, size=num_patches), width)
            return np.stack([cols, rows], axis=1).astype(np.int64)
        _LOG.warning("no object pixels in the image: sampling grasp centres uniformly")
    cols = rng.integers(0, width, size=num_patches)
    rows = rng.integers(0, height, size=num_patches)
    return np.stack([cols, rows], axis=1).astype(np.int64)


def predict_rewards(
    net: GraspNet, image: np.ndarray, u: np.ndarray, v: np.ndarray, theta: np.ndarray,
    output: str = "reward",
) -> np.ndarray:
    """Predicted reward R_s(a) = 2 p - 1 of grasp configurations a = (u, v, theta) in s.

    p is the CNN's response for the patch at the (rounded) centre and the angle bin
    nearest to theta (modulo pi). Centres must lie inside the image. ``output`` (see
    :meth:`GraspNet.predict`): "reward", R itself; "hold", a factored net's
    P(hold | lift) read as the reward of a lifted grasp, +1 held, -1 snatched.

    Returns
    -------
    numpy.ndarray
        float64 (N,) predicted rewards in (-1, 1).
    """
    u, v, theta = (np.atleast_1d(np.asarray(x, dtype=np.float64)) for x in (u, v, theta))
    if not u.shape == v.shape == theta.shape or u.ndim != 1:
        raise ValueError(
            f"u, v, theta must be 1-D of one length, got {u.shape}, {v.shape}, {theta.shape}"
        )
    patches = extract_patches(image, np.stack([u, v], axis=1), net.patch_size)
    probabilities = net.predict(patches, output=output)
    angle_index = nearest_angle_index(theta, net.num_angles)
    chosen = probabilities[np.arange(len(u)), angle_index].astype(np.float64)
    return np.asarray(target_to_reward(chosen))


class GraspPolicy:
    """Greedy CNN grasp policy pi^R with the paper's exploration rule.

    Parameters
    ----------
    net
        The grasp CNN W (used, not copied: weight updates take effect at once).
    config
        Sampling, candidate and exploration settings.
    """

    def __init__(self, net: GraspNet, config: GraspPolicyConfig | None = None) -> None:
        if not isinstance(net, GraspNet):
            raise TypeError(f"net must be a GraspNet, got {type(net).__name__}")
        self.net = net
        self.config = config if config is not None else GraspPolicyConfig()
        if not isinstance(self.config, GraspPolicyConfig):
            raise TypeError(f"config must be a GraspPolicyConfig, got {type(config).__name__}")
        self._angles = grasp_angles(net.num_angles)

    def act(
        self, image: np.ndarray, rng: np.random.Generator, previous_failed: bool = False
    ) -> Grasp:
        """Choose the grasp a^R for state image s.

        Parameters
        ----------
        image
            uint8 H x W x 3 state image s.
        rng
            Source of randomness (centre sampling and exploration).
        previous_failed
            The previous pick-up failed; under ``ExplorationRule.AFTER_FAILURE`` the
            grasp is then random: a centre drawn like the candidates and a uniform angle.

        Returns
        -------
        Grasp
            The chosen grasp with the CNN's probability for it.
        """
        check_image(image)
        _check_rng(rng)
        if self._explore(rng, previous_failed):
            return self._random_grasp(image, rng)
        if self.config.candidates is CandidateMode.DENSE:
            return self._best_dense(image)
        centres = self._sample(image, self.config.num_patches, rng)
        if self.config.candidates is CandidateMode.SAMPLED_DENSE:
            centres = self.net.snap_to_grid(centres, *image.shape[:2])
            return self.select(centres, self.net.dense_scores_at(image, centres))
        return self.select(centres, self.score(image, centres))

    def score(self, image: np.ndarray, centres: np.ndarray) -> np.ndarray:
        """The Ng x Na grasp probability matrix of the patches at ``centres`` (N, 2)."""
        return self.net.predict(extract_patches(image, centres, self.net.patch_size))

    def select(self, centres: np.ndarray, scores: np.ndarray) -> Grasp:
        """The best (patch, angle) of an Ng x Na score matrix (first one on ties)."""
        centres = np.asarray(centres)
        if scores.ndim != 2 or scores.shape != (len(centres), self.net.num_angles):
            raise ValueError(
                f"scores must be ({len(centres)}, {self.net.num_angles}), got {scores.shape}"
            )
        patch, angle = np.unravel_index(int(np.argmax(scores)), scores.shape)
        grasp = self._grasp(centres[patch], int(angle), float(scores[patch, angle]), False)
        _LOG.debug("greedy grasp %s of %d candidates", grasp, len(centres))
        return grasp

    def predict_reward(self, image: np.ndarray, grasp: GraspPose | Grasp) -> float:
        """Predicted reward R_s(a) in (-1, 1) of one grasp configuration; see
        :func:`predict_rewards`."""
        pose = grasp.pose if isinstance(grasp, Grasp) else GraspPose(*grasp)
        return float(self.predict_rewards(image, pose.u, pose.v, pose.theta)[0])

    def predict_rewards(
        self, image: np.ndarray, u: np.ndarray, v: np.ndarray, theta: np.ndarray
    ) -> np.ndarray:
        """Batched :meth:`predict_reward`; a :class:`RewardPredictor` for the classifier."""
        return predict_rewards(self.net, image, u, v, theta)

    def _explore(self, rng: np.random.Generator, previous_failed: bool) -> bool:
        rule = self.config.exploration
        if rule is ExplorationRule.AFTER_FAILURE:
            return bool(previous_failed)
        if rule is ExplorationRule.EPSILON:
            return bool(rng.random() < self.config.epsilon)
        return False

    def _sample(self, image: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
        cfg = self.config
        return sample_centres(
            image, count, rng, cfg.sampling, cfg.table_tolerance, cfg.object_margin_px
        )

    def _random_grasp(self, image: np.ndarray, rng: np.random.Generator) -> Grasp:
        centre = self._sample(image, 1, rng)
        angle = int(rng.integers(self.net.num_angles))
        probability = float(self.score(image, centre)[0, angle])
        grasp = self._grasp(centre[0], angle, probability, True)
        _LOG.debug("exploratory grasp %s", grasp)
        return grasp

    def _best_dense(self, image: np.ndarray) -> Grasp:
        us, vs = self.net.dense_centres(*image.shape[:2])
        if self.config.sampling is SamplingMode.OBJECT:
            region = dilate(
                foreground_mask(image, self.config.table_tolerance), self.config.object_margin_px
            )
            on_object = region[np.ix_(vs, us)]
            if on_object.any():
                # One dense pass over the object's box only, not the whole image.
                rows, cols = np.nonzero(on_object)
                centres = np.stack([us[cols], vs[rows]], axis=1)
                return self.select(centres, self.net.dense_scores_at(image, centres))
            _LOG.warning("no object pixels in the image: scoring the whole dense grid")
        scores = self.net.dense_scores(image)
        rows, cols = np.nonzero(np.ones(scores.shape[1:], dtype=bool))
        centres = np.stack([us[cols], vs[rows]], axis=1)
        return self.select(centres, scores[:, rows, cols].T)

    def _grasp(self, centre: np.ndarray, angle: int, probability: float, explored: bool) -> Grasp:
        return Grasp(
            u=float(centre[0]),
            v=float(centre[1]),
            theta=float(self._angles[angle]),
            angle_index=angle,
            probability=probability,
            explored=explored,
        )
