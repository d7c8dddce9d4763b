"""Algorithm 1 of the paper: learning from the second agent's forces, adversarial only.

``Learner.observe`` takes one episode (a ``Transition``: s, a^R, s+, a^A, s++) and
decides what is learned from it:

* failed grasp (s+ terminal): record (s, a^R, r = -1);
* held object, force applied: classify the force — the baseline (previous work) calls
  every force adversarial, the mixed learner votes with its own CNN (Sec. V,
  "Categorizing Forces") once the first ``unclassified_iterations`` are over;
  collaborative forces are ignored, adversarial ones recorded with r of Eq. 2
  (0 if snatched, +1 if held, for alpha = 1).

``Learner.update`` then trains W on everything recorded so far (the growing data set of
Algorithm 1, line 22), with the exact symmetries of a top-down view as augmentation.
The ROS learner node and the in-process experiment both call exactly this code.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
import torch

from mixadv_ros.learning.agents import Intent
from mixadv_ros.learning.force_classifier import (
    VOTE_VIEWS,
    AlwaysAdversarial,
    ForceClassification,
    ForceLabel,
    RewardPredictor,
    VotingForceClassifier,
    reward_predictor,
)
from mixadv_ros.learning.grasp_net import GraspNet, extract_patches, nearest_angle_index
from mixadv_ros.learning.policy import GraspPose
from mixadv_ros.learning.rewards import Reward, reward_to_target, robot_reward

log = logging.getLogger(__name__)

LEARNER_KINDS = ("mixed", "baseline")
FORCE_RULES = ("vote", "intent_oracle", "true_change_oracle", "random_keep", "far_help_oracle")
#: Whose predicted reward the vote compares (LearnerConfig.vote_weights).
VOTE_WEIGHTS = ("current", "prior")
#: Which of the net's outputs the vote compares (LearnerConfig.vote_head).
VOTE_HEADS = ("reward", "hold")
#: The stream of the "random_keep" rule's draws: (seed, this, episode) seeds each one, so
#: a draw depends on the episode alone, not on what the vote consumed before it.
RANDOM_KEEP_STREAM = 1_726


@dataclass(frozen=True)
class Transition:
    """One episode as the learner sees it (everything the robot observed).

    ``true_label`` is the simulator's ground truth for scoring the classifier; the
    learner never reads it.
    """

    episode: int
    image: np.ndarray  # s, uint8 H x W x 3
    grasp: GraspPose  # a^R executed in s
    pre_success: bool
    image_lifted: np.ndarray | None = None  # s+ (None when the grasp failed)
    held_before: GraspPose | None = None  # a^{R+} in s+
    force_applied: bool = False
    image_after: np.ndarray | None = None  # s++
    held_after: GraspPose | None = None  # a^{R+} in s++ (None if snatched)
    snatched: bool | None = None  # s++ terminal
    true_label: ForceLabel | None = None
    # The second agent's own label (what the paper's experimenter wrote down); like
    # true_label, only the oracle rules of the ablation read it, never the vote.
    intent: Intent | None = None
    # The grasp's lever arm (cm, the simulator's distance from the fingers to the object's
    # centre of mass when lifted); only the "far_help_oracle" ablation reads it.
    lever_arm_cm: float | None = None

    def __post_init__(self) -> None:
        if self.snatched and not self.pre_success:
            raise ValueError(f"episode {self.episode}: snatched without a successful grasp")
        if self.force_applied:
            missing = [n for n in ("held_before", "snatched") if getattr(self, n) is None]
            if missing:
                raise ValueError(f"episode {self.episode}: a force was applied but {missing} "
                                 "are missing")
            if not self.snatched and self.held_after is None:
                raise ValueError(f"episode {self.episode}: held after the force but no "
                                 "held_after configuration")
        for name in ("u", "v", "theta"):
            if not np.isfinite(getattr(self.grasp, name)):
                raise ValueError(f"episode {self.episode}: grasp {name} is not finite")


@dataclass(frozen=True)
class Decision:
    """What ``Learner.observe`` made of a transition."""

    label: ForceLabel | None  # None when no force was applied
    # The vote's evidence (votes, mean R(s+), R(s++)). Under an oracle force_rule the
    # vote is still taken (and reported) but the label comes from the oracle.
    classification: ForceClassification | None
    reward: Reward | None  # None when ignored
    recorded: bool
    rule: str | None = None  # which rule gave the label: "snatched", "baseline",
    # "unclassified" (prior phase), "vote", "intent_oracle", "true_change_oracle",
    # "random_keep"


@dataclass(frozen=True)
class LearnerConfig:
    """Settings of Algorithm 1 and of the updates of W."""

    kind: str = "mixed"  # "mixed" (force classification) or "baseline" (all adversarial)
    alpha: float = 1.0  # Eq. 2 trade-off between grasping and withstanding the force
    unclassified_iterations: int = 25  # first iterations treat every force as adversarial
    learning_rate: float = 1e-3
    weight_decay: float = 1e-4
    batch_size: int = 64
    updates_per_iteration: int = 12  # gradient steps after each batch of episodes
    vote_samples: int = 17  # grasp samples of the classification vote
    vote_sigma_px: float = 9.0  # sigma of N(0, Sigma) around the held configuration
    # None: a vote is collaborative if R(s++) >= R(s+) (Algorithm 1 as printed: a force
    # that moves nothing is ignored as collaborative); a number m: only if R(s++) > R(s+) + m.
    vote_min_gain: float | None = None
    # Magnification of the lifted views s+, s++ against the table's state image s (the
    # cell's camera_height and lift: (H - grasp_plane) / (H - grasp_plane - lift)). With a
    # value m the vote first shrinks s+ and s++ by 1/m about the principal point, so the
    # CNN sees the held object at the scale it learnt on; None or 1 = the paper's
    # unscaled lifted views. See force_classifier.rescale_lifted.
    vote_rescale: float | None = None
    # None: none. A number t: a vote is collaborative if R(s++) >= R(s+) - t, i.e. only a
    # fall of the predicted reward beyond the CNN's noise on an unchanged grasp is
    # adversarial (force_classifier.classify_force). Not with vote_min_gain.
    vote_tolerance: float | None = None
    # Which rule labels a force the object survived (snatched forces are adversarial by
    # rule in every variant): "vote" (Algorithm 1's vote with the vote_* options),
    # "intent_oracle" (collaborative iff the agent meant to help), "true_change_oracle"
    # (collaborative iff the true robustness did not go down, Transition.true_label),
    # "random_keep" (a control, not a classifier: adversarial with probability
    # random_keep_share, whatever the force did; tells the share of forces the vote keeps
    # from which forces it keeps), "far_help_oracle" (collaborative iff the agent meant to
    # help a grasp whose lever arm is at least far_help_lever_cm: leaves out only the
    # helps on the most fragile grasps, where a help moves the object furthest).
    force_rule: str = "vote"
    random_keep_share: float | None = None  # the "random_keep" rule's share, in [0, 1]
    far_help_lever_cm: float | None = None  # the "far_help_oracle" rule's lever arm, cm
    # Whose predicted reward R the vote compares: "current", the net being trained
    # (Algorithm 1 as printed), or "prior", a frozen copy of the R^R prior, the robot's
    # own network before it met the second agent (Learner.vote_with). Measured with the
    # second hand's helps (docs/results/reseat_vote_probe/): the prior's vote tells helps
    # from attacks on the bottle (0.85 / 0.89) where the trained net's does not (0.47 /
    # 0.58), but not on the bar (attacks 0.12) and less well on the T-shape. Not with a
    # factored prior and vote_head "hold": that prior never learns P(hold | lift)
    # (vote_with refuses a flat output; docs/results/vote_evidence/).
    vote_weights: str = "current"
    # Which output of the net the vote compares: "reward", R itself (Algorithm 1 as
    # printed), or "hold", a factored net's P(hold | lift) (GraspNetConfig.reward_model
    # "factored"): the part of R that a force on a lifted object can change; the lift is
    # done by then. Measured on random grasps (docs/results/label_probe/): the hold output
    # ranks held-out T-shape grasps' in-hand robustness at +0.68, the factored R at +0.43.
    vote_head: str = "reward"
    # Where the vote asks the CNN (force_classifier.VOTE_VIEWS): "lifted", on s+ and s++
    # at the held configuration (Algorithm 1 as printed), or "table", on the table image
    # s at the grasps that hold the object as s+ and s++ show it held (the object
    # registered between the views; force_classifier.table_configurations) — the view the
    # CNN learnt on (issue 7, item 2: the lifted views' predictions correlate with the
    # table's at 0.47). "table" needs lifted_magnification.
    vote_view: str = "lifted"
    # How much larger a lifted object looks than on the table (cell.lifted_magnification
    # of the cell's camera and lift); the robot knows it from its own hand height.
    lifted_magnification: float | None = None
    # False: the paper's data set, (s, a^R, r) only. True: a force's outcome is also
    # recorded on the lifted view it was applied in, (s+, a^{R+}, r), so the CNN learns
    # what the vote asks of it (the robustness of a held configuration seen lifted) and
    # not only of grasps on the table (issue 7, item 2: "the CNN never trains on lifted
    # views"). Only where the force is recorded at all: a collaborative one adds nothing.
    lifted_views: bool = False
    augment: bool = True  # mirror patches (exact symmetries of a top-down grasp)
    seed: int = 0
    # Arithmetic of the training steps (UPDATE_PRECISIONS): "float32", the arithmetic of
    # the reported runs, or "bfloat16" autocast (AMX; ~2x cheaper, outputs within 1e-4).
    update_precision: str = "float32"

    def __post_init__(self) -> None:
        if self.update_precision not in UPDATE_PRECISIONS:
            raise ValueError(f"update_precision must be one of {UPDATE_PRECISIONS}, got "
                             f"{self.update_precision!r}")
        if self.kind not in LEARNER_KINDS:
            raise ValueError(f"unknown learner kind {self.kind!r}: expected {LEARNER_KINDS}")
        for name in ("learning_rate", "batch_size", "updates_per_iteration", "vote_samples"):
            if not getattr(self, name) > 0:
                raise ValueError(f"LearnerConfig.{name} must be positive")
        if self.unclassified_iterations < 0 or self.vote_sigma_px < 0:
            raise ValueError("unclassified_iterations and vote_sigma_px must be >= 0")
        if self.vote_min_gain is not None and not self.vote_min_gain >= 0:
            raise ValueError(f"vote_min_gain must be None or >= 0, got {self.vote_min_gain}")
        if self.force_rule not in FORCE_RULES:
            raise ValueError(f"unknown force_rule {self.force_rule!r}: expected {FORCE_RULES}")
        if self.vote_view not in VOTE_VIEWS:
            raise ValueError(f"unknown vote_view {self.vote_view!r}: expected {VOTE_VIEWS}")
        m = self.lifted_magnification
        if m is not None and not (isinstance(m, (int, float)) and np.isfinite(m) and m > 0):
            raise ValueError(f"lifted_magnification must be None or > 0, got {m!r}")
        if self.vote_view == "table" and (m is None or self.vote_rescale is not None):
            raise ValueError("vote_view 'table' needs lifted_magnification, and no "
                             "vote_rescale (it brings s+ and s++ to the table's scale itself)")
        if self.vote_head not in VOTE_HEADS:
            raise ValueError(f"unknown vote_head {self.vote_head!r}: expected {VOTE_HEADS}")
        if self.vote_weights not in VOTE_WEIGHTS:
            raise ValueError(f"unknown vote_weights {self.vote_weights!r}: expected "
                             f"{VOTE_WEIGHTS}")
        share = self.random_keep_share
        if (self.force_rule == "random_keep") != (share is not None):
            raise ValueError("LearnerConfig: random_keep_share goes with force_rule "
                             f"'random_keep' (and only with it), got {share!r} with "
                             f"{self.force_rule!r}")
        if share is not None and not (isinstance(share, (int, float)) and 0 <= share <= 1):
            raise ValueError(f"random_keep_share must be in [0, 1], got {share!r}")
        far = self.far_help_lever_cm
        if (self.force_rule == "far_help_oracle") != (far is not None):
            raise ValueError("LearnerConfig: far_help_lever_cm goes with force_rule "
                             f"'far_help_oracle' (and only with it), got {far!r} with "
                             f"{self.force_rule!r}")
        if far is not None and not (isinstance(far, (int, float)) and np.isfinite(far)
                                    and far >= 0):
            raise ValueError(f"far_help_lever_cm must be a finite number >= 0, got {far!r}")
        if self.vote_rescale is not None and not (np.isfinite(self.vote_rescale)
                                                  and self.vote_rescale > 0):
            raise ValueError(f"vote_rescale must be None or > 0, got {self.vote_rescale}")
        if self.vote_tolerance is not None and not self.vote_tolerance >= 0:
            raise ValueError(f"vote_tolerance must be None or >= 0, got {self.vote_tolerance}")
        if self.vote_tolerance is not None and self.vote_min_gain is not None:
            raise ValueError("LearnerConfig: give vote_min_gain or vote_tolerance, not both")


class ReplayData:
    """The recorded (patch of s, angle index of a^R, training target) triples.

    Kept in arrays that grow by doubling, so a training step indexes them directly
    instead of stacking every recorded patch again at each update.
    """

    def __init__(self, patch_size: int) -> None:
        self.patch_size = patch_size
        self._size = 0
        self._patches = np.zeros((0, patch_size, patch_size, 3), np.uint8)
        self._angles = np.zeros(0, np.int64)
        self._targets = np.zeros(0, np.float32)

    def __len__(self) -> int:
        return self._size

    def add(self, patch: np.ndarray, angle_index: int, target: float) -> None:
        if self._size == len(self._targets):
            capacity = max(64, 2 * self._size)
            self._patches = _grown(self._patches, capacity)
            self._angles = _grown(self._angles, capacity)
            self._targets = _grown(self._targets, capacity)
        self._patches[self._size] = patch
        self._angles[self._size] = int(angle_index)
        self._targets[self._size] = float(target)
        self._size += 1

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of the recorded patches (N, P, P, 3) uint8, angle bins and targets."""
        n = self._size
        return self._patches[:n].copy(), self._angles[:n].copy(), self._targets[:n].copy()

    def targets(self) -> np.ndarray:
        return self._targets[: self._size].copy()

    def angle_bins(self) -> np.ndarray:
        """A read-only view of the recorded angle bins (no copy)."""
        view = self._angles[: self._size]
        view.flags.writeable = False
        return view


def _grown(array: np.ndarray, capacity: int) -> np.ndarray:
    out = np.zeros((capacity, *array.shape[1:]), array.dtype)
    out[: len(array)] = array
    return out


#: Arithmetic of a training step: "float32" (the reported runs), or "bfloat16" autocast
#: (on CPUs with AMX: measured 1.5x cheaper than float32 per step, probabilities within
#: 1e-4 of float32: python -m mixadv_ros.learning.benchmark; on a CPU without native
#: bfloat16, e.g. an AVX2-only AMD EPYC, it is emulated and measured 9x dearer).
UPDATE_PRECISIONS = ("float32", "bfloat16")


def native_bfloat16() -> bool:
    """Whether this CPU computes bfloat16 natively (AMX tiles or AVX-512 BF16), so that
    the "bfloat16" autocast saves time instead of costing it."""
    cpu = torch.cpu
    try:
        return bool(cpu._is_amx_tile_supported() or cpu._is_avx512_bf16_supported())
    except AttributeError:  # a torch without these probes: assume no
        return False


def fastest_update_precision() -> str:
    """The cheaper of :data:`UPDATE_PRECISIONS` on this CPU: "bfloat16" where it is
    native, else "float32"."""
    return "bfloat16" if native_bfloat16() else "float32"


@dataclass
class LearnerStats:
    """Counters over the learner's life (for logs, diagnostics and reports)."""

    observed: int = 0
    recorded: int = 0
    ignored_collaborative: int = 0
    forces: int = 0
    labelled_adversarial: int = 0
    recorded_lifted: int = 0  # of ``recorded``: lifted views (LearnerConfig.lifted_views)
    # Lifts of a factored net's P(lift) from episodes whose force was ignored as
    # collaborative (the force tells nothing of the lift; not counted in ``recorded``).
    recorded_lift_only: int = 0
    losses: list[float] = field(default_factory=list)


class Learner:
    """Algorithm 1 around a grasp CNN W.

    Parameters
    ----------
    net:
        The grasp CNN; trained in place.
    config:
        See ``LearnerConfig``.
    predictor:
        Predicted reward R_s(a) used by the vote; default: the net's own
        (``reward_predictor(net, config.vote_head)``).

    With a factored net (``GraspNetConfig.reward_model`` "factored") the learner records
    the two parts of Eq. 2 apart: every grasp's R^R as P(lift)'s target (1 lifted, 0
    failed), and each recorded force's outcome as P(hold | lift)'s (1 held, 0 snatched).
    A force labelled collaborative is ignored as in Algorithm 1, but the lift it followed
    is still recorded: the second agent's intent says nothing about whether the robot
    lifted the object.
    """

    def __init__(self, net: GraspNet, config: LearnerConfig | None = None,
                 predictor: RewardPredictor | None = None) -> None:
        self.net = net
        self.config = config or LearnerConfig()
        self.iteration = 0
        self.data = ReplayData(net.patch_size)
        self.stats = LearnerStats()
        self.rng = np.random.default_rng(self.config.seed)
        self.torch_generator = torch.Generator().manual_seed(self.config.seed)
        self.optimizer = torch.optim.Adam(net.parameters(), lr=self.config.learning_rate,
                                          weight_decay=self.config.weight_decay)
        # The vote's R; its classifier is built from ``config`` at each vote, so a config
        # replaced after construction (the protocol's learner variants) takes effect.
        self._predictor = predictor
        self._check_net()
        self._always = AlwaysAdversarial()
        self._vote_net: GraspNet | None = None  # the frozen net of Learner.vote_with
        self._hold_checked = False  # see _warn_if_hold_untrained

    def _check_net(self) -> None:
        cfg, net = self.config, self.net.config
        if cfg.vote_head == "hold" and not net.factored:
            raise ValueError("vote_head 'hold' needs a factored net (GraspNetConfig."
                             "reward_model 'factored'); this net predicts R directly")
        if net.factored and cfg.alpha != net.factored_alpha:
            raise ValueError(f"the factored net combines its outputs with alpha "
                             f"{net.factored_alpha:g} but the learner's alpha is "
                             f"{cfg.alpha:g}; give both the same Eq. 2 alpha")

    def _vote_predictor(self) -> RewardPredictor:
        """The R the vote compares: the frozen prior's (vote_weights "prior"), the one
        given to the constructor, or the trained net's, at ``config.vote_head``."""
        if self.config.vote_weights == "prior":
            if self._vote_net is None:
                raise ValueError("vote_weights 'prior' needs the prior's net: call "
                                 "Learner.vote_with(prior) before classifying")
            return reward_predictor(self._vote_net, self.config.vote_head)
        if self._predictor is not None:
            return self._predictor
        return reward_predictor(self.net, self.config.vote_head)

    def _warn_if_hold_untrained(self) -> None:
        """Log when the vote asks a P(hold | lift) that no recorded force has taught (a
        factored prior's is 0.5 everywhere, so every vote ties and the printed rule calls
        every held force collaborative). Checked at the first vote only: the recorded data
        only grow, so a hold taught then stays taught."""
        if self._hold_checked or self.config.vote_head != "hold" \
                or self.config.vote_weights == "prior":
            return
        self._hold_checked = True
        if not np.any(self.data.angle_bins() >= self.net.num_angles):
            log.warning("the vote compares P(hold | lift), but no recorded force has taught "
                        "it yet: keep unclassified_iterations > 0 so that the first forces "
                        "are recorded before the vote starts")

    def _vote_classifier(self, predict: RewardPredictor) -> VotingForceClassifier:
        return VotingForceClassifier(predict, self.config.vote_samples,
                                     self.config.vote_sigma_px,
                                     min_gain=self.config.vote_min_gain,
                                     rescale=self.config.vote_rescale,
                                     tolerance=self.config.vote_tolerance,
                                     view=self.config.vote_view,
                                     magnification=self.config.lifted_magnification)

    @property
    def vote_net(self) -> GraspNet | None:
        """The frozen net of :meth:`vote_with`, or ``None``."""
        return self._vote_net

    def vote_with(self, net: GraspNet) -> None:
        """Keep a frozen copy of ``net`` (e.g. the R^R prior) for the vote: with
        ``config.vote_weights == "prior"`` the vote compares that net's predicted reward,
        not the trained one's. Forks share the copy; training never changes it."""
        import copy

        if self.config.vote_head == "hold" and net.factored and net.output_is_flat("hold"):
            raise ValueError(
                "vote_weights 'prior' with vote_head 'hold': the frozen net's P(hold | lift) "
                "output is flat (a factored R^R prior learns P(lift) only), so its vote would "
                "tie on every held force and call it collaborative; vote with the trained "
                "net (vote_weights 'current') or a prior that predicts R directly")
        frozen = copy.deepcopy(net).eval()
        for parameter in frozen.parameters():
            parameter.requires_grad_(False)
        self._vote_net = frozen

    def fork(self, kind: str) -> Learner:
        """An independent copy (net, optimizer, data, iteration) that continues as
        ``kind``: both learners of the paper share the prior and the first iterations."""
        import copy
        import dataclasses

        net = copy.deepcopy(self.net)
        child = Learner(net, dataclasses.replace(self.config, kind=kind))
        # A copy of the state: load_state_dict keeps the given tensors (Adam's step,
        # exp_avg, exp_avg_sq), and a parent sent to worker processes holds them in
        # shared memory, so forks running side by side would step one Adam state.
        child.optimizer.load_state_dict(copy.deepcopy(self.optimizer.state_dict()))
        child.iteration = self.iteration
        child.data = copy.deepcopy(self.data)
        child.stats = copy.deepcopy(self.stats)
        child.rng = copy.deepcopy(self.rng)
        child._vote_net = self._vote_net  # frozen: shared, never trained
        return child

    # ------------------------------------------------------------- Algorithm 1
    @property
    def classifying(self) -> bool:
        """Whether forces are classified now (mixed learner, past the prior phase)."""
        return (self.config.kind == "mixed"
                and self.iteration >= self.config.unclassified_iterations)

    def classify(self, t: Transition) -> ForceClassification:
        """The evidence on the force of ``t``: the vote (Algorithm 1, lines 9-17) while
        classifying, else the baseline's "adversarial"."""
        classifier = self._always
        if self.classifying:
            classifier = self._vote_classifier(self._vote_predictor())
            self._warn_if_hold_untrained()
        if self.classifying and not t.snatched and (t.image_lifted is None
                                                    or t.image_after is None):
            raise ValueError(f"episode {t.episode}: classifying a force needs the images "
                             "s+ and s++")
        held_after = t.held_after if t.held_after is not None else t.held_before
        return classifier(t.image_lifted, t.image_after, t.held_before, held_after,
                          bool(t.snatched), self.rng, image_table=t.image)

    def label(self, t: Transition, classification: ForceClassification
              ) -> tuple[ForceLabel, str]:
        """The label of the force of ``t`` under ``config.force_rule``, and the rule that
        gave it. Snatched forces are adversarial by rule (Algorithm 1, lines 16-17)."""
        if t.snatched:
            return ForceLabel.ADVERSARIAL, "snatched"
        if not self.classifying:
            kind = "baseline" if self.config.kind == "baseline" else "unclassified"
            return ForceLabel.ADVERSARIAL, kind
        rule = self.config.force_rule
        if rule == "intent_oracle":
            if t.intent is None:
                raise ValueError(f"episode {t.episode}: force_rule 'intent_oracle' needs "
                                 "Transition.intent")
            helped = t.intent is Intent.COLLABORATIVE
            return (ForceLabel.COLLABORATIVE if helped else ForceLabel.ADVERSARIAL), rule
        if rule == "true_change_oracle":
            if t.true_label is None:
                raise ValueError(f"episode {t.episode}: force_rule 'true_change_oracle' "
                                 "needs Transition.true_label (label_trials > 0)")
            return t.true_label, rule
        if rule == "far_help_oracle":
            if t.intent is None or t.lever_arm_cm is None or not np.isfinite(t.lever_arm_cm):
                raise ValueError(f"episode {t.episode}: force_rule 'far_help_oracle' needs "
                                 "Transition.intent and a finite Transition.lever_arm_cm")
            far_help = (t.intent is Intent.COLLABORATIVE
                        and t.lever_arm_cm >= self.config.far_help_lever_cm)
            return (ForceLabel.COLLABORATIVE if far_help else ForceLabel.ADVERSARIAL), rule
        if rule == "random_keep":
            draw = np.random.default_rng([self.config.seed, RANDOM_KEEP_STREAM, t.episode])
            kept = draw.random() < self.config.random_keep_share
            return (ForceLabel.ADVERSARIAL if kept else ForceLabel.COLLABORATIVE), rule
        return classification.label, rule

    def observe(self, t: Transition) -> Decision:
        """Decide what to learn from one episode and record it (lines 6-21)."""
        self.stats.observed += 1
        if not t.pre_success:
            reward = robot_reward(False, None, self.config.alpha)
            self.record(t.image, t.grasp, reward)
            return Decision(None, None, reward, True)
        if not t.force_applied:
            # Grasp-only data (the initialisation on R^R): held = +1.
            reward = robot_reward(True, None, self.config.alpha)
            self.record(t.image, t.grasp, reward)
            return Decision(None, None, reward, True)
        if self.config.lifted_views and t.image_lifted is None:
            # Refused before anything is counted or recorded: no half-learned episode.
            raise ValueError(f"episode {t.episode}: lifted_views needs the image s+")
        self.stats.forces += 1
        classification = self.classify(t)
        label, rule = self.label(t, classification)
        if label is ForceLabel.COLLABORATIVE:
            self.stats.ignored_collaborative += 1
            if self.net.factored:
                self._add(t.image, t.grasp, 0, 1.0)  # the lift, not the force
                self.stats.recorded_lift_only += 1
            return Decision(label, classification, None, False, rule)
        self.stats.labelled_adversarial += 1
        reward = robot_reward(True, bool(t.snatched), self.config.alpha)
        self.record(t.image, t.grasp, reward, force_met=True)
        if self.config.lifted_views:
            self.record(t.image_lifted, t.held_before, reward, force_met=True,
                        lifted_view=True)
            self.stats.recorded_lifted += 1
        return Decision(label, classification, reward, True, rule)

    def record(self, image: np.ndarray, grasp: GraspPose, reward: Reward,
               force_met: bool = False, lifted_view: bool = False) -> None:
        """Record (s, a^R, r) (line 21), or (s+, a^{R+}, r) with ``lifted_views``.

        ``force_met``: r includes a second agent's force (R^A). A factored net learns
        r's parts apart: R^R as P(lift)'s target, and R^A, where a force met the grasp,
        as P(hold | lift)'s; a lifted view (``lifted_view``) only the latter.
        """
        if not self.net.factored:
            self._add(image, grasp, 0, reward_to_target(reward.total))
        else:
            if not lifted_view:
                self._add(image, grasp, 0, float(reward.grasp_term > 0))
            if force_met:
                self._add(image, grasp, 1, 1.0 - reward.adversary_term)
        self.stats.recorded += 1

    def _add(self, image: np.ndarray, grasp: GraspPose, head: int, target: float) -> None:
        """One example of output set ``head`` (0: R or P(lift); 1: P(hold | lift)): the
        replay data's angle bin is head * Na + the grasp's bin."""
        patch = extract_patches(image, np.array([[grasp.u, grasp.v]]), self.net.patch_size)[0]
        angle = nearest_angle_index(grasp.theta, self.net.num_angles)
        self.data.add(patch, head * self.net.num_angles + angle, target)

    def update(self, steps: int | None = None, *, precision: str | None = None) -> float:
        """Train W on the recorded data (line 22); returns the mean loss. Ends an iteration.

        ``precision`` is one of :data:`UPDATE_PRECISIONS` (default: the config's
        ``update_precision``); "float32" is the arithmetic of the reported runs. The same
        seed gives the same weights.
        """
        precision = self.config.update_precision if precision is None else precision
        if precision not in UPDATE_PRECISIONS:
            raise ValueError(f"precision must be one of {UPDATE_PRECISIONS}, got {precision!r}")
        steps = self.config.updates_per_iteration if steps is None else steps
        self.iteration += 1
        count = len(self.data)
        if count == 0 or steps == 0:
            return float("nan")
        # Views of the recorded arrays: a step gathers only its batch.
        data = self.data
        patches, angles = data._patches[:count], data._angles[:count]
        targets = torch.from_numpy(data._targets[:count])
        batch_size = min(self.config.batch_size, count)
        rows = torch.arange(batch_size)
        bf16 = precision == "bfloat16"
        self.net.train()
        losses = torch.zeros(steps)
        for step in range(steps):
            index = torch.randint(count, (batch_size,), generator=self.torch_generator)
            idx = index.numpy()
            batch, batch_angles = self._augment(patches[idx], angles[idx])
            x = _to_input(batch)  # channels-last float32, the layout oneDNN runs fastest
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                logits = self.net(x)
            chosen = logits[rows, torch.from_numpy(batch_angles)].float()
            loss = torch.nn.functional.binary_cross_entropy_with_logits(chosen,
                                                                        targets[index])
            self.optimizer.zero_grad()
            loss.backward()
            self.optimizer.step()
            losses[step] = loss.detach()
        self.net.eval()
        mean = float(losses.double().mean())
        self.stats.losses.append(mean)
        return mean

    def _augment(self, patches: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mirror patches at random: a mirror image maps a grasp at theta to pi - theta
        (angle bin k -> (Na - k) mod Na) and keeps its outcome, since the physics and
        the force distribution are mirror-symmetric."""
        if not self.config.augment:
            return patches, angles
        flip_u = self.rng.random(len(angles)) < 0.5
        flip_v = self.rng.random(len(angles)) < 0.5
        out = patches.copy()
        out[flip_u] = out[flip_u][:, :, ::-1]
        out[flip_v] = out[flip_v][:, ::-1, :]
        # The patch centre sits at index P//2: mirroring an even-sized patch moves it by
        # one pixel, which the grasp's own pixel rounding already allows.
        mirrored = flip_u ^ flip_v
        return out, np.where(mirrored, self._mirrored_angles(angles), angles)

    def _mirrored_angles(self, angles: np.ndarray) -> np.ndarray:
        """The output bins of the mirror images of grasps in bins ``angles`` (each set of
        Na outputs of a factored net mirrored within itself)."""
        na = self.net.num_angles
        head, k = np.divmod(angles, na)
        return head * na + (na - k) % na


def _to_input(patches: np.ndarray) -> torch.Tensor:
    from mixadv_ros.learning.grasp_net import preprocess

    return preprocess(np.ascontiguousarray(patches))
