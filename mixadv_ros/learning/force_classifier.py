"""Classification of the second agent's force a^A (paper Sec. V, "Categorizing Forces").

If the force removed the object (s++ terminal) it was adversarial. Otherwise the robot
compares the reward that its CNN predicts for the grasp configuration it holds,
a^{R+}_{s+} = (x_g+, y_g+, theta_g+), before (s+) and after (s++) the force: a force
with R_{s++} - R_{s+} >= 0 belongs to A^Col, the collaborative set, and any other force
to A^Adv = A^A minus A^Col. For robustness the comparison is a vote over grasp samples
((x_g+, y_g+) + eps, theta_g+), eps ~ N(0, Sigma), drawn around the held configuration;
the majority wins.

The baseline (Duan et al. 2019) treats every force as adversarial:
:class:`AlwaysAdversarial` is that rule behind the same interface.
"""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass
from enum import Enum
from typing import Protocol

import numpy as np

from mixadv_ros.learning.grasp_net import GraspNet, check_image
from mixadv_ros.learning.policy import (
    Grasp,
    GraspPolicy,
    GraspPose,
    foreground_mask,
    predict_rewards,
)

_LOG = logging.getLogger(__name__)

#: Where the vote asks the CNN (classify_force's ``view``): the lifted views s+ and s++
#: (the paper) or the table view s at the equivalent grasps.
VOTE_VIEWS = ("lifted", "table")
#: Defaults from the authors' code: 17 votes, sigma ~ 9 px on the grasp centre.
DEFAULT_NUM_SAMPLES = 17
DEFAULT_SIGMA_PX = 9.0
#: The paper perturbs the grasp position only; theta_g+ is kept.
DEFAULT_SIGMA_THETA = 0.0


#: The grasp configuration a^{R+} the gripper holds: a GraspPose (u, v, theta) in image
#: coordinates (any (u, v, theta) tuple is one), or the policy's Grasp (its ``pose``).
HeldGrasp = GraspPose | Grasp


class ForceLabel(Enum):
    """Which set of the second agent's actions a force belongs to."""

    ADVERSARIAL = "adversarial"  # A^Adv: learnt from
    COLLABORATIVE = "collaborative"  # A^Col: ignored by the learner


class RewardPredictor(Protocol):
    """Batched predicted reward R_s(a) of grasp configurations (u, v, theta) in image s."""

    def __call__(
        self, image: np.ndarray, u: np.ndarray, v: np.ndarray, theta: np.ndarray
    ) -> np.ndarray:
        """Return an (N,) array of predicted rewards for (N,) arrays u, v, theta."""
        ...


@dataclass(frozen=True)
class ForceClassification:
    """A force label with the evidence behind it."""

    # The verdict.
    label: ForceLabel
    # The object left the gripper (s++ terminal): adversarial without a vote.
    dropped: bool
    # Samples with R_{s++} >= R_{s+}.
    votes_collaborative: int
    # Samples with R_{s++} < R_{s+}.
    votes_adversarial: int
    # Mean predicted reward R_{s+} over the samples (None when no vote was taken).
    mean_predicted_before: float | None
    # Mean predicted reward R_{s++} over the samples (None when no vote was taken).
    mean_predicted_after: float | None


class ForceClassifier(Protocol):
    """A rule that labels the force applied between s+ and s++."""

    def __call__(
        self,
        image_before: np.ndarray,
        image_after: np.ndarray,
        held_before: HeldGrasp,
        held_after: HeldGrasp,
        dropped: bool,
        rng: np.random.Generator,
        image_table: np.ndarray | None = None,
    ) -> ForceClassification:
        """Label the force; see :func:`classify_force` for the arguments."""
        ...


def _dropped_result() -> ForceClassification:
    return ForceClassification(ForceLabel.ADVERSARIAL, True, 0, 0, None, None)


def _as_pose(name: str, held: HeldGrasp) -> GraspPose:
    if isinstance(held, Grasp):
        held = held.pose
    try:
        pose = GraspPose(*(float(x) for x in held))
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be a (u, v, theta) grasp configuration, got {held!r}"
        ) from None
    if not all(np.isfinite(pose)):
        raise ValueError(f"{name} must be finite, got {held!r}")
    return pose


def _check_vote_settings(num_samples: int, sigma_px: float, sigma_theta: float) -> None:
    if isinstance(num_samples, bool) or not isinstance(num_samples, int) or num_samples < 1:
        raise ValueError(f"num_samples must be a positive int, got {num_samples!r}")
    for name, sigma in (("sigma_px", sigma_px), ("sigma_theta", sigma_theta)):
        if isinstance(sigma, bool) or not isinstance(sigma, (int, float)):
            raise ValueError(f"{name} must be a number, got {sigma!r}")
        if not np.isfinite(sigma) or sigma < 0.0:
            raise ValueError(f"{name} must be finite and >= 0, got {sigma!r}")


def _predict(
    predict: RewardPredictor, image: np.ndarray, samples: np.ndarray, name: str
) -> np.ndarray:
    height, width = image.shape[:2]
    # Samples that fall off the image are moved to its border pixel.
    u = np.clip(samples[:, 0], 0.0, width - 1.0)
    v = np.clip(samples[:, 1], 0.0, height - 1.0)
    rewards = np.asarray(predict(image, u, v, samples[:, 2]), dtype=np.float64)
    if rewards.shape != (len(samples),) or not np.all(np.isfinite(rewards)):
        raise ValueError(
            f"predict must return {len(samples)} finite rewards for {name}, got "
            f"shape {rewards.shape}"
        )
    return rewards


def rescale_lifted(image: np.ndarray, held: np.ndarray, magnification: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Undo the lifted view's magnification: shrink ``image`` by 1 / ``magnification``
    about the principal point (the image centre of the top camera) and map the held
    configuration (u, v, theta) with it.

    A lifted object is nearer the camera and looks ``magnification`` times larger than
    on the table, where the CNN learnt; the robot knows how high it lifted (its own hand
    height) and so the factor. The uncovered border is filled with the nearest edge
    pixels (the table).
    """
    import cv2

    if not magnification > 0:
        raise ValueError(f"magnification must be > 0, got {magnification}")
    height, width = image.shape[:2]
    cu, cv_ = (width - 1) / 2.0, (height - 1) / 2.0
    k = 1.0 / magnification
    matrix = np.array([[k, 0.0, cu * (1 - k)], [0.0, k, cv_ * (1 - k)]])
    warped = cv2.warpAffine(image, matrix, (width, height), flags=cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_REPLICATE)
    held = np.asarray(held, dtype=np.float64).copy()
    held[0] = cu + (held[0] - cu) * k
    held[1] = cv_ + (held[1] - cv_) * k
    return warped, held


#: Registration of the object between two views (``register_object``): the iterations and
#: the tolerance of OpenCV's ECC, and the smoothing of the foreground masks it aligns.
_ECC_ITERATIONS, _ECC_EPS, _MASK_BLUR_PX = 100, 1e-5, 5
#: A mask with a second-moment eccentricity under this is treated as round: its
#: orientation is not read from the moments (the ECC alone finds the turn, if any).
_ROUND_ECCENTRICITY = 0.15


def _mask_moments(mask: np.ndarray) -> tuple[float, float, float | None]:
    """Centroid (u, v) and principal-axis angle (rad, or None when the mask is round)."""
    ys, xs = np.nonzero(mask)
    if len(xs) < 3:
        raise ValueError("no object in the view: the foreground mask has under 3 pixels")
    cu, cv_ = float(xs.mean()), float(ys.mean())
    du, dv = xs - cu, ys - cv_
    a, b, c = float(np.mean(du * du)), float(np.mean(du * dv)), float(np.mean(dv * dv))
    spread = np.hypot(a - c, 2 * b)
    if spread < _ROUND_ECCENTRICITY * (a + c):
        return cu, cv_, None
    return cu, cv_, 0.5 * float(np.arctan2(2 * b, a - c))


def register_object(reference: np.ndarray, moving: np.ndarray, tolerance: int = 30
                    ) -> np.ndarray:
    """The rigid image motion of the object from ``reference`` to ``moving``.

    Both are uint8 H x W x 3 views of one object on the cell's uniform table colour
    (the top camera renders no gripper). The object's foreground masks are aligned:
    first by their centroids and principal axes, then by OpenCV's ECC (Euclidean motion)
    on the smoothed masks. Returns the 2 x 3 matrix W that maps a pixel (u, v, 1) of
    ``moving`` to the pixel of ``reference`` on the same point of the object.
    """
    import cv2

    check_image(reference, "reference")
    check_image(moving, "moving")
    masks = [foreground_mask(image, tolerance) for image in (reference, moving)]
    (ru, rv, ra), (mu, mv, ma) = (_mask_moments(m) for m in masks)
    turn = 0.0 if ra is None or ma is None else (ra - ma + np.pi / 2) % np.pi - np.pi / 2
    c, s = np.cos(turn), np.sin(turn)
    # moving -> reference: rotate about the moving centroid, then put it on the reference's.
    warp = np.array([[c, -s, ru - (c * mu - s * mv)], [s, c, rv - (s * mu + c * mv)]],
                    dtype=np.float32)
    blurred = [cv2.GaussianBlur(m.astype(np.float32), (0, 0), _MASK_BLUR_PX) for m in masks]
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, _ECC_ITERATIONS, _ECC_EPS)
    try:
        # ECC finds W with reference(W(x)) ~ moving(x): template = moving, input = reference.
        _, warp = cv2.findTransformECC(blurred[1], blurred[0], warp, cv2.MOTION_EUCLIDEAN,
                                       criteria, None, 1)
    except cv2.error as error:
        _LOG.warning("object registration: ECC did not converge (%s); using the mask "
                     "moments alone", str(error).strip().splitlines()[-1])
    return warp.astype(np.float64)


def _carry(warp: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """A grasp (u, v, theta) carried by a rigid 2 x 3 image motion."""
    u, v = warp @ np.array([pose[0], pose[1], 1.0])
    return np.array([u, v, pose[2] - np.arctan2(warp[1, 0], warp[0, 0])])


def table_configurations(image_table: np.ndarray, image_before: np.ndarray,
                         image_after: np.ndarray, held_before: HeldGrasp,
                         held_after: HeldGrasp, magnification: float
                         ) -> tuple[GraspPose, GraspPose]:
    """The grasps on the table view s that hold the object as s+ and s++ show it held.

    "As if the robot were to grasp the object from these configurations" (paper Sec. V):
    the configurations a^{R+} held in the lifted views, expressed on the table image s,
    where the CNN learnt. Both lifted views are shrunk by 1 / ``magnification``
    (:func:`rescale_lifted`, the robot knows how high it lifted); s+ is registered onto s
    and s++ onto s+ (:func:`register_object`: the small in-hand motion of the force is
    measured between two like lifted views), and the held configurations are carried
    with the object. Uses only the robot's images and its own hand pose.
    """
    before = np.asarray(_as_pose("held_before", held_before), dtype=np.float64)
    after = np.asarray(_as_pose("held_after", held_after), dtype=np.float64)
    lifted, before = rescale_lifted(image_before, before, magnification)
    moved, after = rescale_lifted(image_after, after, magnification)
    onto_table = register_object(image_table, lifted)  # s+ -> s
    onto_lifted = register_object(lifted, moved)  # s++ -> s+
    table_before = _carry(onto_table, before)
    table_after = _carry(onto_table, _carry(onto_lifted, after))
    return GraspPose(*map(float, table_before)), GraspPose(*map(float, table_after))


def classify_force(
    image_before: np.ndarray,
    image_after: np.ndarray,
    held_before: HeldGrasp,
    held_after: HeldGrasp,
    predict: RewardPredictor,
    dropped: bool,
    rng: np.random.Generator,
    num_samples: int = DEFAULT_NUM_SAMPLES,
    sigma_px: float = DEFAULT_SIGMA_PX,
    sigma_theta: float = DEFAULT_SIGMA_THETA,
    min_gain: float | None = None,
    rescale: float | None = None,
    tolerance: float | None = None,
    view: str = "lifted",
    image_table: np.ndarray | None = None,
    magnification: float | None = None,
) -> ForceClassification:
    """Label the second agent's force as adversarial or collaborative (Algorithm 1, l. 9-17).

    Parameters
    ----------
    image_before, image_after
        uint8 H x W x 3 top-camera images of s+ (object lifted, before the force) and
        s++ (after the force).
    held_before, held_after
        The grasp configuration (u, v, theta) the gripper holds in s+ and in s++, in
        image coordinates (usually the same pose: the hand stays, the object moves); a
        :class:`~mixadv_ros.learning.policy.Grasp` is accepted too.
    predict
        Predicted reward R_s(a) of grasp configurations, batched; see
        :func:`reward_predictor` for the CNN adapter.
    dropped
        s++ is terminal: the force removed the object from the gripper.
    rng
        Source of the N(0, Sigma) perturbations.
    num_samples
        Number of votes; odd avoids ties.
    sigma_px, sigma_theta
        Sigma = diag(sigma_px^2, sigma_px^2, sigma_theta^2): standard deviation of the
        perturbation of the grasp centre (px, each axis) and of theta (rad).
    min_gain
        ``None``: a sample votes collaborative if R_{s++} >= R_{s+} (Algorithm 1 as
        printed, so a force that changes nothing is collaborative). A number m >= 0: it
        votes collaborative only if R_{s++} > R_{s+} + m, i.e. the force must raise the
        predicted quality (the paper's wording, "if the reward has increased"); a grasp
        that withstands a force without moving is then evidence of robustness, not an
        ignored sample.
    rescale
        ``None`` (the paper): the CNN sees s+ and s++ as the camera took them. A
        magnification m > 0: both are first shrunk by 1/m about the principal point
        (:func:`rescale_lifted`), so the held object appears at the scale of the table
        views the CNN learnt on; sigma_px is then in those table-scale pixels.

    tolerance
        ``None``: no tolerance. A number t >= 0: a sample votes collaborative if
        R_{s++} >= R_{s+} - t: a force counts as adversarial only if it lowered the
        predicted reward by more than the CNN's own noise on an unchanged grasp (without
        it, a force that changes nothing is a coin toss between rendering noise of either
        sign). Cannot be combined with ``min_gain``.
    view
        Where the CNN is asked (``VOTE_VIEWS``). ``"lifted"`` (Algorithm 1 as printed): on
        s+ and s++ at the held configurations. ``"table"``: on the table image s
        (``image_table``) at the grasps that hold the object as s+ and s++ show it held
        (:func:`table_configurations`, with the lifted views' ``magnification``), "as if
        the robot were to grasp the object from these configurations" in the view the CNN
        learnt on. Not with ``rescale``.
    image_table, magnification
        s (uint8 H x W x 3) and the lifted views' magnification; ``view="table"`` only.

    Returns
    -------
    ForceClassification
        Sample i adds one perturbation eps_i (the same draw in s+ and s++) to the held
        configuration and votes collaborative if R_{s++}(a_i) >= R_{s+}(a_i), else
        adversarial. The label is collaborative when collaborative votes are a strict
        majority; a tie (even ``num_samples``) is adversarial, the baseline's default.
        Perturbed centres off the image are clipped to its border.
    """
    if not isinstance(dropped, (bool, np.bool_)):
        raise ValueError(f"dropped must be a bool, got {dropped!r}")
    if dropped:
        return _dropped_result()
    check_image(image_before, "image_before")
    check_image(image_after, "image_after")
    _check_vote_settings(num_samples, sigma_px, sigma_theta)
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    if view not in VOTE_VIEWS:
        raise ValueError(f"view must be one of {VOTE_VIEWS}, got {view!r}")
    before = np.asarray(_as_pose("held_before", held_before))
    after = np.asarray(_as_pose("held_after", held_after))
    if view == "table":
        if image_table is None or magnification is None:
            raise ValueError("view 'table' needs image_table (s) and magnification")
        if rescale is not None:
            raise ValueError("view 'table' already brings s+ and s++ to the table's scale: "
                             "give no rescale")
        if not (np.isfinite(magnification) and magnification > 0):
            raise ValueError(f"magnification must be a finite number > 0, got {magnification!r}")
        check_image(image_table, "image_table")
        on_table = table_configurations(image_table, image_before, image_after, before,
                                        after, magnification)
        before, after = (np.asarray(pose) for pose in on_table)
        image_before = image_after = image_table
    elif rescale is not None and rescale != 1.0:
        image_before, before = rescale_lifted(image_before, before, rescale)
        image_after, after = rescale_lifted(image_after, after, rescale)
    noise = rng.standard_normal((num_samples, 3)) * np.array([sigma_px, sigma_px, sigma_theta])
    rewards_before = _predict(predict, image_before, before + noise, "s+")
    rewards_after = _predict(predict, image_after, after + noise, "s++")
    if tolerance is not None and min_gain is not None:
        raise ValueError("give min_gain or tolerance, not both")
    if tolerance is not None:
        raised = rewards_after >= rewards_before - tolerance
    elif min_gain is None:
        raised = rewards_after >= rewards_before
    else:
        raised = rewards_after > rewards_before + min_gain
    collaborative = int(np.count_nonzero(raised))
    adversarial = num_samples - collaborative
    label = ForceLabel.COLLABORATIVE if collaborative > adversarial else ForceLabel.ADVERSARIAL
    result = ForceClassification(
        label=label,
        dropped=False,
        votes_collaborative=collaborative,
        votes_adversarial=adversarial,
        mean_predicted_before=float(rewards_before.mean()),
        mean_predicted_after=float(rewards_after.mean()),
    )
    _LOG.debug("force classified: %s", result)
    return result


def reward_predictor(model: GraspNet | GraspPolicy, output: str = "reward"
                     ) -> RewardPredictor:
    """The CNN's predicted reward as a :class:`RewardPredictor` (see
    :func:`mixadv_ros.learning.policy.predict_rewards`); ``output`` "hold" asks a
    factored net's P(hold | lift) instead of R."""
    if isinstance(model, GraspPolicy):
        if output == "reward":
            return model.predict_rewards
        model = model.net
    if isinstance(model, GraspNet):
        model.check_output(output)  # refused here, not at the first vote
        return functools.partial(predict_rewards, model, output=output)
    raise TypeError(f"model must be a GraspNet or GraspPolicy, got {type(model).__name__}")


class VotingForceClassifier:
    """The paper's force classification (:func:`classify_force`) as a :class:`ForceClassifier`.

    Parameters
    ----------
    predict
        Predicted reward R_s(a), e.g. ``reward_predictor(policy)``.
    num_samples, sigma_px, sigma_theta, min_gain, rescale, tolerance, view, magnification
        See :func:`classify_force`; with ``view="table"`` each call gives ``image_table``.
    """

    def __init__(
        self,
        predict: RewardPredictor,
        num_samples: int = DEFAULT_NUM_SAMPLES,
        sigma_px: float = DEFAULT_SIGMA_PX,
        sigma_theta: float = DEFAULT_SIGMA_THETA,
        min_gain: float | None = None,
        rescale: float | None = None,
        tolerance: float | None = None,
        view: str = "lifted",
        magnification: float | None = None,
    ) -> None:
        if not callable(predict):
            raise TypeError(f"predict must be callable, got {type(predict).__name__}")
        _check_vote_settings(num_samples, sigma_px, sigma_theta)
        self.predict = predict
        self.num_samples = num_samples
        self.sigma_px = sigma_px
        self.sigma_theta = sigma_theta
        if min_gain is not None and not (np.isfinite(min_gain) and min_gain >= 0):
            raise ValueError(f"min_gain must be None or a finite number >= 0, got {min_gain!r}")
        self.min_gain = min_gain
        if rescale is not None and not (np.isfinite(rescale) and rescale > 0):
            raise ValueError(f"rescale must be None or a finite number > 0, got {rescale!r}")
        self.rescale = rescale
        if tolerance is not None and not (np.isfinite(tolerance) and tolerance >= 0):
            raise ValueError(f"tolerance must be None or a finite number >= 0, got {tolerance!r}")
        if tolerance is not None and min_gain is not None:
            raise ValueError("give min_gain or tolerance, not both")
        self.tolerance = tolerance
        if view not in VOTE_VIEWS:
            raise ValueError(f"view must be one of {VOTE_VIEWS}, got {view!r}")
        if view == "table" and (magnification is None or rescale is not None):
            raise ValueError("view 'table' needs a magnification and no rescale")
        self.view = view
        self.magnification = magnification

    def __call__(
        self,
        image_before: np.ndarray,
        image_after: np.ndarray,
        held_before: HeldGrasp,
        held_after: HeldGrasp,
        dropped: bool,
        rng: np.random.Generator,
        image_table: np.ndarray | None = None,
    ) -> ForceClassification:
        """Label the force; see :func:`classify_force`."""
        if self.view == "table" and image_table is None and not dropped:
            raise ValueError("the table-view vote needs image_table, the table image s")
        return classify_force(
            image_before,
            image_after,
            held_before,
            held_after,
            self.predict,
            dropped,
            rng,
            num_samples=self.num_samples,
            sigma_px=self.sigma_px,
            sigma_theta=self.sigma_theta,
            min_gain=self.min_gain,
            rescale=self.rescale,
            tolerance=self.tolerance,
            view=self.view,
            image_table=image_table if self.view == "table" else None,
            magnification=self.magnification if self.view == "table" else None,
        )


class AlwaysAdversarial:
    """The baseline rule (Duan et al. 2019): every force is adversarial; no vote is taken."""

    def __call__(
        self,
        image_before: np.ndarray,
        image_after: np.ndarray,
        held_before: HeldGrasp,
        held_after: HeldGrasp,
        dropped: bool,
        rng: np.random.Generator,
        image_table: np.ndarray | None = None,
    ) -> ForceClassification:
        """Return ADVERSARIAL; ``dropped`` is recorded, the other arguments are unused."""
        if not isinstance(dropped, (bool, np.bool_)):
            raise ValueError(f"dropped must be a bool, got {dropped!r}")
        return ForceClassification(ForceLabel.ADVERSARIAL, bool(dropped), 0, 0, None, None)
