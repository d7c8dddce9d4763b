"""Statistics of the paper's evaluation (Sec. VI "Analysis", Tables I-IV).

Owns the measured data, one ``TestResult`` per test (98 test episodes after training,
5 tests per object and learner) and one ``ForceRecord`` per labelled external force,
and the analyses the paper reports on them:

* ``two_way_anova``: object x learner ANOVA with interaction, per dependent measure;
* ``tukey_hsd``: post-hoc Tukey HSD between the learners, overall (with the two-way
  model's error term) and per object;
* ``compare_learners``: per object, learner means over the tests and a Welch t-test,
  behind the claim "higher in four out of the five objects";
* ``seed_summary``: per object and learner, the mean over training seeds with its 95 %
  confidence interval (the seed is the unit of replication of a training run);
* ``classification_table``: on the forces the object survived, detected / total per
  object and reference class (Table II), against the second agent's intent (what the
  paper's experimenter labelled) or the true change of robustness; ``snatch_table``
  reports the snatched forces apart (they are adversarial by rule, no vote).

Learners are named ``"mixed"`` (Algorithm 1, with force classification by the vote) and
``"baseline"`` (every force treated as adversarial, as in the previous work [4]); the
oracle ablations ``"mixed_intent"`` (the agent's intent replaces the vote) and
``"mixed_truth"`` (the true change of robustness replaces it), the control
``"mixed_random"`` (a random share of the forces is kept), ``"mixed_prior_vote"``
(the vote compares the R^R prior's predicted reward instead of the trained net's),
``"mixed_table_vote"`` (the vote asks the CNN on the table view s at the held grasps),
``"mixed_far_help"`` (an oracle ablation: every held force is kept but the helps on
grasps with a long lever arm), ``"mixed_rescaled_vote"`` (the vote on the lifted views
shrunk by the lifted magnification),
``"shared"`` (the weights
after the shared, unclassified iterations that every learner starts from, tested
without further training) and ``"prior"`` (the R^R initialisation, tested without
training) may appear beside them. Every comparison is a
pair of learners, by default (mixed, baseline).
Degenerate data (no variance, no residual degrees of freedom) gives NaN statistics with
a note saying why, never an exception; malformed input raises ``ValueError``.
"""

from __future__ import annotations

import logging
import math
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from itertools import pairwise
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats as scipy_stats
from statsmodels.formula.api import ols
from statsmodels.stats.anova import anova_lm
from statsmodels.stats.multicomp import pairwise_tukeyhsd

logger = logging.getLogger(__name__)

MIXED = "mixed"
BASELINE = "baseline"
MIXED_INTENT = "mixed_intent"
MIXED_TRUTH = "mixed_truth"
MIXED_RANDOM = "mixed_random"
MIXED_PRIOR_VOTE = "mixed_prior_vote"
MIXED_TABLE_VOTE = "mixed_table_vote"
MIXED_FAR_HELP = "mixed_far_help"
MIXED_RESCALED_VOTE = "mixed_rescaled_vote"
SHARED = "shared"
PRIOR = "prior"
# The paper's comparison: with and without force classification.
LEARNERS: tuple[str, ...] = (MIXED, BASELINE)
# Every learner a result may name, in report order.
KNOWN_LEARNERS: tuple[str, ...] = (MIXED, BASELINE, MIXED_INTENT, MIXED_TRUTH, MIXED_RANDOM,
                                   MIXED_PRIOR_VOTE, MIXED_TABLE_VOTE, MIXED_FAR_HELP,
                                   MIXED_RESCALED_VOTE, SHARED, PRIOR)
# The paper's words for the two learners, as in its table captions, and the ablations'.
LEARNER_TITLES: dict[str, str] = {
    MIXED: "with force classification",
    BASELINE: "without force classification",
    MIXED_INTENT: "agent's intent instead of the vote",
    MIXED_TRUTH: "true change of robustness instead of the vote",
    MIXED_RANDOM: "a random share of forces instead of the vote",
    MIXED_PRIOR_VOTE: "the vote with the prior's predicted reward",
    MIXED_TABLE_VOTE: "the vote on the table view at the held grasps",
    MIXED_FAR_HELP: "every held force but the helps on long lever arms",
    MIXED_RESCALED_VOTE: "the vote on the lifted views at the table's scale",
    SHARED: "after the shared iterations only",
    PRIOR: "R^R prior, untrained",
}

MEASURES: tuple[str, ...] = ("post_success", "robust_rate")

ADVERSARIAL = "adversarial"
COLLABORATIVE = "collaborative"
FORCE_LABELS: tuple[str, ...] = (ADVERSARIAL, COLLABORATIVE)
UNKNOWN = "unknown"  # the random agent's intent
# What Table II scores the vote against.
REFERENCES: tuple[str, ...] = ("intent", "true_label")
REPLICATES: tuple[str, ...] = ("auto", "seed", "test")

# The paper's object order (same as ``mixadv_ros.cell.PAPER_OBJECTS``, repeated here so
# that the statistics need no MuJoCo).
OBJECT_ORDER: tuple[str, ...] = ("bottle", "t_shape", "bar", "half_nut", "round_nut")

# Scope name of the Tukey comparison that pools all objects.
ALL_OBJECTS = "all objects"

_ANOVA_TERMS = {
    "C(object)": "object",
    "C(learner)": "learner",
    "C(object):C(learner)": "object:learner",
    "Residual": "residual",
}


@dataclass(frozen=True)
class TestResult:
    """One test of a trained policy: ``episodes`` greedy grasps, no parameter updates.

    Parameters
    ----------
    object:
        Object name, e.g. ``"bottle"``.
    learner:
        ``"mixed"`` (with force classification) or ``"baseline"`` (without).
    test:
        Test number, from 1.
    episodes:
        Test episodes (98 in the paper).
    pre_success:
        Episodes in which the robot grasped and lifted the object.
    post_success:
        Episodes in which it also withstood the external force.
    seed:
        Training seed of the policy (the unit of replication over training runs).
    """

    __test__ = False  # a data class, not a pytest test class

    object: str
    learner: str
    test: int
    episodes: int
    pre_success: int
    post_success: int
    seed: int = 0

    def __post_init__(self) -> None:
        if not self.object:
            raise ValueError("object name must not be empty")
        if self.learner not in KNOWN_LEARNERS:
            raise ValueError(
                f"unknown learner {self.learner!r}; expected one of {KNOWN_LEARNERS}"
            )
        if self.seed < 0:
            raise ValueError(f"seed must be >= 0, got {self.seed}")
        if self.test < 1:
            raise ValueError(f"test number must be >= 1, got {self.test}")
        if self.episodes < 1:
            raise ValueError(f"episodes must be >= 1, got {self.episodes}")
        if not 0 <= self.pre_success <= self.episodes:
            raise ValueError(
                f"pre_success must be in [0, episodes={self.episodes}], got {self.pre_success}"
            )
        if not 0 <= self.post_success <= self.pre_success:
            raise ValueError(
                "post_success must be in [0, pre_success] (a post-success is a pre-success "
                f"that withstood the force), got {self.post_success} > {self.pre_success}"
            )

    @property
    def robust_rate(self) -> float:
        """Post-successes per pre-success (0 when there was no pre-success)."""
        return self.post_success / self.pre_success if self.pre_success else 0.0

    @property
    def pre_success_rate(self) -> float:
        """Pre-successes per test episode (Table I, as a fraction)."""
        return self.pre_success / self.episodes

    @property
    def post_success_rate(self) -> float:
        """Post-successes per test episode (Fig. 5, left)."""
        return self.post_success / self.episodes


def _nan(value: float | None) -> float:
    return float("nan") if value is None else float(value)


@dataclass(frozen=True)
class ForceRecord:
    """One external force applied during training (the classification CSV, Table II).

    Parameters
    ----------
    object:
        Object name.
    learner:
        The learner that was training (``KNOWN_LEARNERS`` less ``"prior"``).
    seed:
        Training seed.
    iteration:
        Iteration of Algorithm 1 in which the force was applied.
    intent:
        The second agent's own label (what the paper's experimenter wrote down):
        ``"adversarial"``, ``"collaborative"`` or ``"unknown"`` (random agent).
    snatched:
        The force removed the object from the gripper (s++ terminal).
    label:
        The learner's label of the force, ``"adversarial"`` or ``"collaborative"``.
    true_label:
        The true change of robustness as a label (``"collaborative"`` if the held
        configuration's ground-truth robustness did not go down), or ``None`` when the
        force was not labelled.
    displacement_px, rotation_rad:
        In-hand motion of the held configuration s+ -> s++ (px on the table image, rad);
        NaN if unknown or snatched.
    predicted_before, predicted_after:
        Mean predicted reward R(s+) and R(s++) over the vote's samples (NaN: no vote).
    votes_collaborative, votes:
        Collaborative votes and samples of the vote (0, 0: no vote taken).
    robustness_before, robustness_after:
        Ground-truth robustness of the held configuration before and after (NaN: not
        measured).
    lever_arm_cm:
        Ground truth: the grasp's distance from the centre of mass (world x-y, cm) when
        the force came (NaN: unknown, e.g. a CSV written before the column existed).
    """

    object: str
    learner: str
    seed: int
    iteration: int
    intent: str
    snatched: bool
    label: str
    true_label: str | None = None
    displacement_px: float = float("nan")
    rotation_rad: float = float("nan")
    predicted_before: float = float("nan")
    predicted_after: float = float("nan")
    votes_collaborative: int = 0
    votes: int = 0
    robustness_before: float = float("nan")
    robustness_after: float = float("nan")
    lever_arm_cm: float = float("nan")

    def __post_init__(self) -> None:
        if not self.object:
            raise ValueError("object name must not be empty")
        if self.learner not in KNOWN_LEARNERS or self.learner == PRIOR:
            raise ValueError(f"unknown learner {self.learner!r} of a force record")
        if self.intent not in (*FORCE_LABELS, UNKNOWN):
            raise ValueError(
                f"unknown intent {self.intent!r}; expected one of {(*FORCE_LABELS, UNKNOWN)}"
            )
        if self.label not in FORCE_LABELS:
            raise ValueError(f"unknown label {self.label!r}; expected one of {FORCE_LABELS}")
        if self.true_label is not None and self.true_label not in FORCE_LABELS:
            raise ValueError(
                f"unknown true_label {self.true_label!r}; expected one of {FORCE_LABELS}"
            )
        if not 0 <= self.votes_collaborative <= self.votes:
            raise ValueError(
                f"votes_collaborative must be in [0, votes={self.votes}], got "
                f"{self.votes_collaborative}"
            )

    def reference(self, name: str) -> str | None:
        """The label Table II scores against: ``"intent"`` (None for an unknown intent)
        or ``"true_label"``."""
        if name == "intent":
            return self.intent if self.intent in FORCE_LABELS else None
        if name == "true_label":
            return self.true_label
        raise ValueError(f"unknown reference {name!r}; expected one of {REFERENCES}")


def object_order(names: Iterable[str]) -> list[str]:
    """Distinct object names, the paper's objects first in its order, then the rest sorted."""
    present = set(names)
    known = [name for name in OBJECT_ORDER if name in present]
    return known + sorted(present - set(OBJECT_ORDER))


def results_frame(results: Sequence[TestResult]) -> pd.DataFrame:
    """One row per test: the ``TestResult`` fields plus the derived rates.

    Parameters
    ----------
    results:
        Test results, in any order.

    Returns
    -------
    pandas.DataFrame
        Columns ``object, learner, seed, test, episodes, pre_success, post_success,
        pre_success_rate, post_success_rate, robust_rate``, sorted by object (paper
        order), learner (``KNOWN_LEARNERS`` order), seed and test.
    """
    rows = [
        {
            **asdict(result),
            "pre_success_rate": result.pre_success_rate,
            "post_success_rate": result.post_success_rate,
            "robust_rate": result.robust_rate,
        }
        for result in results
    ]
    columns = [
        "object", "learner", "seed", "test", "episodes", "pre_success", "post_success",
        "pre_success_rate", "post_success_rate", "robust_rate",
    ]
    frame = pd.DataFrame(rows, columns=columns)
    frame["object"] = pd.Categorical(frame["object"], categories=object_order(frame["object"]))
    frame["learner"] = pd.Categorical(frame["learner"], categories=list(KNOWN_LEARNERS))
    frame = frame.sort_values(["object", "learner", "seed", "test"]).reset_index(drop=True)
    frame["object"] = frame["object"].astype(str)
    frame["learner"] = frame["learner"].astype(str)
    return frame


def _check_pair(pair: Sequence[str]) -> tuple[str, str]:
    pair = tuple(pair)
    if len(pair) != 2 or pair[0] == pair[1] or not set(pair) <= set(KNOWN_LEARNERS):
        raise ValueError(f"a comparison needs two different learners of {KNOWN_LEARNERS}, "
                         f"got {pair!r}")
    return pair  # type: ignore[return-value]


def check_results(results: Sequence[TestResult],
                  pair: Sequence[str] = LEARNERS) -> pd.DataFrame:
    """Check that results form a comparison of the learners ``pair`` and return
    ``results_frame`` (every learner present, not only the pair).

    Raises
    ------
    ValueError
        If there are no results, a learner of the pair is missing, objects were tested
        with one learner of the pair but not the other, or the same (object, learner,
        seed, test) appears twice.
    """
    first, second = _check_pair(pair)
    if len(results) == 0:
        raise ValueError("no test results given")
    frame = results_frame(results)
    learners = set(frame["learner"])
    if not {first, second} <= learners:
        raise ValueError(
            f"results hold {', '.join(sorted(learners))}; comparing learners needs both "
            f"{first!r} and {second!r}"
        )
    objects = {
        learner: set(frame.loc[frame["learner"] == learner, "object"])
        for learner in (first, second)
    }
    if objects[first] != objects[second]:
        raise ValueError(
            f"mismatched objects between learners: only {first}: "
            f"{sorted(objects[first] - objects[second])}, only {second}: "
            f"{sorted(objects[second] - objects[first])}"
        )
    duplicated = frame.duplicated(["object", "learner", "seed", "test"])
    if duplicated.any():
        row = frame.loc[duplicated].iloc[0]
        raise ValueError(
            f"duplicate test {row['test']} of {row['object']!r} with {row['learner']!r}, "
            f"seed {row['seed']}"
        )
    return frame


def _pair_view(frame: pd.DataFrame, pair: Sequence[str]) -> pd.DataFrame:
    """The rows of the pair's learners, renamed to the roles (MIXED, BASELINE) that the
    statistics below compare: the first of the pair minus the second."""
    first, second = pair
    rows = frame[frame["learner"].isin([first, second])].copy()
    rows["learner"] = rows["learner"].map({first: MIXED, second: BASELINE})
    return rows.reset_index(drop=True)


def _replicates(frame: pd.DataFrame, replicate: str) -> tuple[pd.DataFrame, str]:
    """The rows an ANOVA or Tukey test treats as replicates: tests, or the seed means
    (mean over a seed's tests). ``"auto"`` takes seeds where any (object, learner) has
    more than one seed."""
    if replicate not in REPLICATES:
        raise ValueError(f"unknown replicate {replicate!r}; expected one of {REPLICATES}")
    if replicate == "auto":
        seeds = frame.groupby(["object", "learner"])["seed"].nunique()
        replicate = "seed" if len(seeds) and int(seeds.max()) > 1 else "test"
    if replicate == "test":
        return frame, replicate
    means = (frame.groupby(["object", "learner", "seed"], observed=True)[list(MEASURES)]
             .mean().reset_index())
    means["object"] = means["object"].astype(str)
    means["learner"] = means["learner"].astype(str)
    return means, replicate


def _check_measure(measure: str) -> None:
    if measure not in MEASURES:
        raise ValueError(f"unknown measure {measure!r}; expected one of {MEASURES}")


def _constant(values: pd.Series | np.ndarray) -> bool:
    # max == min is exact, unlike a variance of equal floats.
    return len(values) == 0 or float(np.ptp(np.asarray(values, dtype=float))) == 0.0


@dataclass(frozen=True)
class AnovaTerm:
    """One row of an ANOVA table.

    Parameters
    ----------
    term:
        ``"object"``, ``"learner"``, ``"object:learner"`` (interaction) or ``"residual"``.
    df:
        Degrees of freedom.
    sum_sq:
        Type-II sum of squares.
    F:
        F statistic (NaN for the residual and for degenerate data).
    p:
        p-value of the F test (NaN likewise).
    """

    term: str
    df: float
    sum_sq: float
    F: float  # noqa: N815  (the statistic's usual symbol)
    p: float


@dataclass(frozen=True)
class AnovaTable:
    """Two-way ANOVA of one dependent measure.

    Parameters
    ----------
    measure:
        ``"post_success"`` or ``"robust_rate"``.
    terms:
        Rows in the order object, learner, object:learner, residual.
    note:
        Why F and p are NaN or the model is reduced; empty when nothing to say.
    replicate:
        What the model's replicates are: ``"seed"`` (one mean per training seed) or
        ``"test"`` (one row per test).
    """

    measure: str
    terms: tuple[AnovaTerm, ...]
    note: str = ""
    replicate: str = "test"

    def term(self, name: str) -> AnovaTerm:
        """The row of term ``name`` (e.g. ``"learner"``)."""
        for term in self.terms:
            if term.term == name:
                return term
        raise ValueError(f"no term {name!r}; terms are {[t.term for t in self.terms]}")

    def to_frame(self) -> pd.DataFrame:
        """The table as a DataFrame indexed by term."""
        return pd.DataFrame([asdict(t) for t in self.terms]).set_index("term")


def _fit_two_way(frame: pd.DataFrame, measure: str) -> tuple[Any, str]:
    """OLS fit of ``measure ~ C(object) * C(learner)``, and why its error term is
    unusable (empty string when it is usable)."""
    if frame["object"].nunique() > 1:
        formula = f"{measure} ~ C(object) * C(learner)"
    else:
        formula = f"{measure} ~ C(learner)"
    model = ols(formula, data=frame).fit()
    if model.df_resid <= 0:
        return model, "no residual degrees of freedom (one test per object and learner)"
    cells = frame.groupby(["object", "learner"])[measure]
    if all(_constant(values) for _, values in cells):
        return model, "no variance within object x learner cells: F and p undefined"
    return model, ""


def _terms_without_residual(frame: pd.DataFrame) -> tuple[AnovaTerm, ...]:
    # anova_lm cannot run without residual degrees of freedom; only the dfs are known.
    nan = float("nan")
    objects = frame["object"].nunique()
    dfs = {"learner": len(LEARNERS) - 1.0, "residual": 0.0}
    if objects > 1:
        dfs = {"object": objects - 1.0, **dfs, "object:learner": (objects - 1.0) * dfs["learner"]}
    order = ["object", "learner", "object:learner", "residual"]
    return tuple(AnovaTerm(t, dfs[t], nan, nan, nan) for t in order if t in dfs)


def _checked_frame(results: Sequence[TestResult], measure: str, alpha: float,
                   pair: Sequence[str] = LEARNERS) -> pd.DataFrame:
    """The pair's results as a frame (roles MIXED, BASELINE), after checking the measure,
    ``alpha`` and the results."""
    _check_measure(measure)
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    return _pair_view(check_results(results, pair), pair)


def two_way_anova(results: Sequence[TestResult], measure: str,
                  pair: Sequence[str] = LEARNERS, replicate: str = "auto") -> AnovaTable:
    """Two-way ANOVA with object and learner as factors and their interaction.

    Fits ``measure ~ C(object) * C(learner)`` by OLS and takes type-II sums of squares
    (``statsmodels`` ``anova_lm(typ=2)``). The paper reports a multivariate ANOVA over
    both measures; this is its univariate counterpart, one measure at a time. With a
    single object the model reduces to a one-way ANOVA on the learner.

    Parameters
    ----------
    results:
        Test results of both learners on the same objects.
    measure:
        ``"post_success"`` (count per test) or ``"robust_rate"``.
    pair:
        The two learners compared (first minus second).
    replicate:
        ``"seed"``: each training seed's mean over its tests is one replicate (tests of
        one trained policy are not independent training runs); ``"test"``: every test is
        one; ``"auto"``: seeds when there are several, else tests.

    Returns
    -------
    AnovaTable
        F, p and df per term. If the values do not vary within object x learner cells,
        or there are no residual degrees of freedom, F and p are NaN and ``note`` says why.

    Raises
    ------
    ValueError
        On an unknown measure or results that ``check_results`` refuses.
    """
    _check_measure(measure)
    frame, replicate = _replicates(_pair_view(check_results(results, pair), pair), replicate)
    model, degenerate = _fit_two_way(frame, measure)
    notes = [] if frame["object"].nunique() > 1 else ["a single object: one-way ANOVA"]
    if degenerate:
        notes.append(degenerate)
    if model.df_resid <= 0:
        return AnovaTable(measure, _terms_without_residual(frame), note="; ".join(notes),
                          replicate=replicate)
    with warnings.catch_warnings():
        # A perfect fit divides by a zero residual mean square; handled below.
        warnings.simplefilter("ignore", RuntimeWarning)
        table = anova_lm(model, typ=2)
    terms = []
    for index, row in table.iterrows():
        name = _ANOVA_TERMS[str(index)]
        undefined = bool(degenerate) or name == "residual"
        terms.append(
            AnovaTerm(
                term=name,
                df=float(row["df"]),
                sum_sq=float(row["sum_sq"]),
                F=float("nan") if undefined else float(row["F"]),
                p=float("nan") if undefined else float(row["PR(>F)"]),
            )
        )
    note = "; ".join(notes)
    if note:
        logger.info("ANOVA of %s: %s", measure, note)
    return AnovaTable(measure=measure, terms=tuple(terms), note=note, replicate=replicate)


@dataclass(frozen=True)
class TukeyComparison:
    """Tukey HSD comparison of the two learners on one scope.

    Parameters
    ----------
    scope:
        An object name, or ``ALL_OBJECTS`` for the comparison pooling all objects.
    mean_diff:
        Mean of the mixed learner minus mean of the baseline.
    p_adj:
        Family-wise adjusted p-value (NaN for degenerate data).
    lower, upper:
        Confidence interval of ``mean_diff`` at level ``1 - alpha`` (NaN likewise).
    reject:
        Whether the null hypothesis of equal means is rejected at ``alpha``.
    note:
        Why the statistics are NaN; empty otherwise.
    """

    scope: str
    mean_diff: float
    p_adj: float
    lower: float
    upper: float
    reject: bool
    note: str = ""


@dataclass(frozen=True)
class TukeyResult:
    """Post-hoc Tukey HSD tests between the learners for one measure.

    Parameters
    ----------
    measure:
        The dependent measure.
    alpha:
        Family-wise error rate.
    overall:
        Learner comparison over all objects with the error term of the two-way
        object x learner model (as R's ``TukeyHSD(aov(...))``; the paper's post-hoc test).
    overall_one_way:
        The same comparison as a one-way Tukey HSD over all tests (statsmodels
        ``pairwise_tukeyhsd``): object differences then count as error, so it is weaker.
    per_object:
        One-way comparison per object, in the paper's object order.
    replicate:
        ``"seed"`` or ``"test"``, as in ``two_way_anova``.
    """

    measure: str
    alpha: float
    overall: TukeyComparison
    overall_one_way: TukeyComparison
    per_object: tuple[TukeyComparison, ...]
    replicate: str = "test"

    def for_object(self, name: str) -> TukeyComparison:
        """The comparison on object ``name``."""
        for comparison in self.per_object:
            if comparison.scope == name:
                return comparison
        raise ValueError(f"no Tukey comparison for object {name!r}")


def _tukey(frame: pd.DataFrame, measure: str, alpha: float, scope: str) -> TukeyComparison:
    values = frame[measure].to_numpy(dtype=float)
    groups = frame["learner"].to_numpy(dtype=str)
    mean_diff = float(values[groups == MIXED].mean() - values[groups == BASELINE].mean())
    note = ""
    if len(values) - len(LEARNERS) <= 0:
        note = "no degrees of freedom (one test per learner)"
    elif all(_constant(values[groups == learner]) for learner in LEARNERS):
        note = "no variance within learners: p undefined"
    if note:
        nan = float("nan")
        return TukeyComparison(scope, mean_diff, nan, nan, nan, reject=False, note=note)
    result = pairwise_tukeyhsd(values, groups, alpha=alpha)
    # statsmodels orders the pair by group name; the interval is symmetric about the
    # difference, so centre it on mixed - baseline whatever that order.
    lower, upper = (float(bound) for bound in result.confint[0])
    half_width = (upper - lower) / 2.0
    return TukeyComparison(
        scope=scope,
        mean_diff=mean_diff,
        p_adj=float(result.pvalues[0]),
        lower=mean_diff - half_width,
        upper=mean_diff + half_width,
        reject=bool(result.reject[0]),
    )


def _tukey_in_model(frame: pd.DataFrame, measure: str, alpha: float) -> TukeyComparison:
    values = frame[measure].to_numpy(dtype=float)
    groups = frame["learner"].to_numpy(dtype=str)
    mean_diff = float(values[groups == MIXED].mean() - values[groups == BASELINE].mean())
    model, degenerate = _fit_two_way(frame, measure)
    if degenerate:
        nan = float("nan")
        return TukeyComparison(ALL_OBJECTS, mean_diff, nan, nan, nan, False, note=degenerate)
    # Two groups: the studentized range of their difference, with the model's error.
    counts = [int((groups == learner).sum()) for learner in LEARNERS]
    std_error = float(np.sqrt(model.mse_resid / 2.0 * sum(1.0 / n for n in counts)))
    k, df = len(LEARNERS), float(model.df_resid)
    p_adj = float(scipy_stats.studentized_range.sf(abs(mean_diff) / std_error, k, df))
    half_width = float(scipy_stats.studentized_range.ppf(1.0 - alpha, k, df)) * std_error
    return TukeyComparison(
        scope=ALL_OBJECTS,
        mean_diff=mean_diff,
        p_adj=p_adj,
        lower=mean_diff - half_width,
        upper=mean_diff + half_width,
        reject=p_adj < alpha,
    )


def tukey_hsd(results: Sequence[TestResult], measure: str, alpha: float = 0.05,
              pair: Sequence[str] = LEARNERS, replicate: str = "auto") -> TukeyResult:
    """Post-hoc Tukey HSD between the learners, over all objects and per object.

    The comparison over all objects uses the error term of the two-way model, as a
    post-hoc test after ``two_way_anova`` does (the paper's test); with a significant
    interaction it is to be read with caution, as the paper notes, which is what the
    per-object comparisons (one-way, statsmodels ``pairwise_tukeyhsd``) are for.

    Parameters
    ----------
    results:
        Test results of both learners on the same objects.
    measure:
        ``"post_success"`` or ``"robust_rate"``.
    alpha:
        Family-wise error rate, in (0, 1).
    pair, replicate:
        As in ``two_way_anova``.

    Returns
    -------
    TukeyResult
        Mean difference (mixed - baseline), adjusted p and reject, overall and per object.

    Raises
    ------
    ValueError
        On an unknown measure, ``alpha`` outside (0, 1), or results that
        ``check_results`` refuses.
    """
    frame, replicate = _replicates(_checked_frame(results, measure, alpha, pair), replicate)
    per_object = tuple(
        _tukey(frame[frame["object"] == name], measure, alpha, name)
        for name in object_order(frame["object"])
    )
    return TukeyResult(
        measure=measure,
        alpha=alpha,
        overall=_tukey_in_model(frame, measure, alpha),
        overall_one_way=_tukey(frame, measure, alpha, ALL_OBJECTS),
        per_object=per_object,
        replicate=replicate,
    )


@dataclass(frozen=True)
class ObjectComparison:
    """The learners' mean over tests on one object, and a Welch t-test between them.

    Parameters
    ----------
    object:
        Object name.
    mean_mixed, mean_baseline:
        Mean of the measure over each learner's tests.
    std_mixed, std_baseline:
        Sample standard deviation over the tests (NaN with a single test).
    n_mixed, n_baseline:
        Number of tests.
    t:
        Welch's t statistic, mixed minus baseline (NaN for degenerate data).
    p:
        Two-sided p-value (NaN likewise).
    note:
        Why ``t`` and ``p`` are NaN; empty otherwise.
    """

    object: str
    mean_mixed: float
    mean_baseline: float
    std_mixed: float
    std_baseline: float
    n_mixed: int
    n_baseline: int
    t: float
    p: float
    note: str = ""

    @property
    def difference(self) -> float:
        """``mean_mixed - mean_baseline``."""
        return self.mean_mixed - self.mean_baseline

    def mixed_above(self, alpha: float) -> bool:
        """Whether the mixed learner's mean is higher with ``p < alpha``."""
        return self.difference > 0.0 and bool(self.p < alpha)  # NaN p compares False


@dataclass(frozen=True)
class LearnerComparison:
    """Per-object learner comparison of one measure.

    Parameters
    ----------
    measure:
        The dependent measure.
    alpha:
        Significance level of the per-object tests.
    objects:
        One comparison per object, in the paper's object order.
    """

    measure: str
    alpha: float
    objects: tuple[ObjectComparison, ...]

    @property
    def mixed_above(self) -> tuple[str, ...]:
        """Objects on which the mixed learner is higher with ``p < alpha``."""
        return tuple(c.object for c in self.objects if c.mixed_above(self.alpha))

    def claim_holds(self, min_objects: int = 4) -> bool:
        """Whether the mixed learner is significantly higher on ``min_objects`` or more."""
        return len(self.mixed_above) >= min_objects

    def for_object(self, name: str) -> ObjectComparison:
        """The comparison on object ``name``."""
        for comparison in self.objects:
            if comparison.object == name:
                return comparison
        raise ValueError(f"no comparison for object {name!r}")


def _std(values: np.ndarray) -> float:
    return float(values.std(ddof=1)) if len(values) > 1 else float("nan")


def _welch(mixed: np.ndarray, baseline: np.ndarray) -> tuple[float, float, str]:
    if min(len(mixed), len(baseline)) < 2:
        return float("nan"), float("nan"), "fewer than two tests per learner"
    if _constant(mixed) and _constant(baseline):
        return float("nan"), float("nan"), "no variance across tests: p undefined"
    with warnings.catch_warnings():
        # Near-identical values warn of precision loss; the statistic is still defined.
        warnings.simplefilter("ignore", RuntimeWarning)
        test = scipy_stats.ttest_ind(mixed, baseline, equal_var=False)
    return float(test.statistic), float(test.pvalue), ""


def compare_learners(
    results: Sequence[TestResult], measure: str, alpha: float = 0.05,
    pair: Sequence[str] = LEARNERS,
) -> LearnerComparison:
    """Per object: each learner's mean over its tests and a Welch t-test between them.

    With several training seeds the tests of every seed are pooled (seeds x tests
    values per learner); ``seed_summary`` gives the interval over seeds.

    Parameters
    ----------
    results:
        Test results of both learners on the same objects.
    measure:
        ``"post_success"`` or ``"robust_rate"``.
    alpha:
        Significance level used by ``mixed_above`` and ``claim_holds``, in (0, 1).
    pair:
        The two learners compared; ``mean_mixed`` is the first's, ``mean_baseline`` the
        second's.

    Returns
    -------
    LearnerComparison
        Means, standard deviations, difference and two-sided Welch p per object.

    Raises
    ------
    ValueError
        On an unknown measure, ``alpha`` outside (0, 1), or results that
        ``check_results`` refuses.
    """
    frame = _checked_frame(results, measure, alpha, pair)
    comparisons = []
    for name in object_order(frame["object"]):
        rows = frame[frame["object"] == name]
        mixed = rows.loc[rows["learner"] == MIXED, measure].to_numpy(dtype=float)
        baseline = rows.loc[rows["learner"] == BASELINE, measure].to_numpy(dtype=float)
        t, p, note = _welch(mixed, baseline)
        comparisons.append(
            ObjectComparison(
                object=name,
                mean_mixed=float(mixed.mean()),
                mean_baseline=float(baseline.mean()),
                std_mixed=_std(mixed),
                std_baseline=_std(baseline),
                n_mixed=len(mixed),
                n_baseline=len(baseline),
                t=t,
                p=p,
                note=note,
            )
        )
    return LearnerComparison(measure=measure, alpha=alpha, objects=tuple(comparisons))


@dataclass(frozen=True)
class ClassificationRow:
    """Held forces of one reference class on one object, and how many the classifier
    labelled as that class.

    Parameters
    ----------
    object:
        Object name.
    true_label:
        The reference class, ``"adversarial"`` or ``"collaborative"``.
    detected:
        Forces of this class that the classifier labelled as this class.
    total:
        Forces of this class.
    seed_fractions:
        ``detected / total`` per training seed (seeds with no force of the class left
        out), for the interval over seeds.
    """

    object: str
    true_label: str
    detected: int
    total: int
    seed_fractions: tuple[float, ...] = ()

    @property
    def fraction(self) -> float:
        """``detected / total`` (NaN when there were no forces of this class)."""
        return self.detected / self.total if self.total else float("nan")

    @property
    def interval(self) -> tuple[float, float]:
        """95 % t-interval of the mean of ``seed_fractions`` (NaN with < 2 seeds)."""
        return mean_interval(self.seed_fractions)[1:]


@dataclass(frozen=True)
class ClassificationTable:
    """Force classification performance (Table II).

    Parameters
    ----------
    rows:
        Per object (paper order) the adversarial row, then the collaborative row.
    reference:
        What the classifier was scored against: ``"intent"`` or ``"true_label"``.
    """

    rows: tuple[ClassificationRow, ...]
    reference: str = "intent"

    @property
    def objects(self) -> tuple[str, ...]:
        """Objects in table order."""
        return tuple(dict.fromkeys(row.object for row in self.rows))

    def row(self, name: str, true_label: str) -> ClassificationRow:
        """The row of object ``name`` and class ``true_label``."""
        for row in self.rows:
            if row.object == name and row.true_label == true_label:
                return row
        raise ValueError(f"no classification row for {name!r}, {true_label!r}")


def classification_table(records: Sequence[ForceRecord], reference: str = "intent",
                         learner: str = MIXED) -> ClassificationTable:
    """Detected / total per object and reference class on the forces the object
    survived (the paper's Table II, "ineffective adversarial forces" and the helps).

    Snatched forces are left out: they are adversarial by rule (Algorithm 1, lines
    16-17) and need no vote; ``snatch_table`` counts them.

    Parameters
    ----------
    records:
        Forces applied during training.
    reference:
        ``"intent"``: the second agent's own label (the paper's experimenter's);
        ``"true_label"``: the true change of robustness.
    learner:
        Whose labels are scored (the vote's: ``"mixed"``).

    Returns
    -------
    ClassificationTable
        Both classes for every object present; a class with no forces has total 0 and a
        NaN fraction.

    Raises
    ------
    ValueError
        If ``records`` is empty or ``reference`` unknown.
    """
    if len(records) == 0:
        raise ValueError("no force records given")
    if reference not in REFERENCES:
        raise ValueError(f"unknown reference {reference!r}; expected one of {REFERENCES}")
    held = [r for r in records if r.learner == learner and not r.snatched
            and r.reference(reference) is not None]
    rows = []
    for name in object_order(record.object for record in records):
        for label in FORCE_LABELS:
            of_class = [r for r in held if r.object == name and r.reference(reference) == label]
            detected = sum(r.label == label for r in of_class)
            per_seed = []
            for seed in sorted({r.seed for r in of_class}):
                mine = [r for r in of_class if r.seed == seed]
                per_seed.append(sum(r.label == label for r in mine) / len(mine))
            rows.append(ClassificationRow(name, label, detected=detected, total=len(of_class),
                                          seed_fractions=tuple(per_seed)))
    return ClassificationTable(rows=tuple(rows), reference=reference)


@dataclass(frozen=True)
class SnatchRow:
    """Forces of one intent on one object and how many snatched the object."""

    object: str
    intent: str
    snatched: int
    total: int

    @property
    def fraction(self) -> float:
        """``snatched / total`` (NaN without forces)."""
        return self.snatched / self.total if self.total else float("nan")


def snatch_table(records: Sequence[ForceRecord], learner: str = MIXED) -> tuple[SnatchRow, ...]:
    """Per object and intent of the second agent: snatched / applied forces."""
    mine = [r for r in records if r.learner == learner]
    rows = []
    for name in object_order(r.object for r in mine):
        for intent in (*FORCE_LABELS, UNKNOWN):
            of_intent = [r for r in mine if r.object == name and r.intent == intent]
            if of_intent:
                rows.append(SnatchRow(name, intent, sum(r.snatched for r in of_intent),
                                      len(of_intent)))
    return tuple(rows)


#: Lever-arm bins (cm, lower bound included) of the help-dilution table: from grasps at
#: the centre of mass to the most fragile.
DILUTION_BINS_CM: tuple[float, ...] = (0.0, 1.0, 2.0, 3.0, 4.0, 6.0, math.inf)


@dataclass(frozen=True)
class DilutionRow:
    """Forces of an agent that states its intent on grasps of one lever-arm bin, and the
    hold target they teach a learner that keeps every force (the baseline) against one
    that ignores exactly the helps (the intent oracle; a vote that is right).

    ``kept_target`` = 1 − (1 − ``help_share``) × ``snatch_rate``: the share of all forces
    the object survived, helps included. ``ignored_target`` = 1 − ``snatch_rate``.
    """

    object: str
    low_cm: float
    high_cm: float
    forces: int
    helps: int
    attacks: int
    snatched_attacks: int
    snatched_helps: int
    mean_lever_arm_cm: float  # over the bin's forces

    @property
    def help_share(self) -> float:
        return self.helps / self.forces

    @property
    def snatch_rate(self) -> float:
        """Snatched attacks / attacks (NaN without attacks)."""
        return self.snatched_attacks / self.attacks if self.attacks else float("nan")

    @property
    def kept_target(self) -> float:
        return 1.0 - (self.snatched_attacks + self.snatched_helps) / self.forces

    @property
    def ignored_target(self) -> float:
        return 1.0 - self.snatch_rate


def help_dilution(records: Sequence[ForceRecord], learner: str = BASELINE,
                  bins_cm: Sequence[float] = DILUTION_BINS_CM) -> tuple[DilutionRow, ...]:
    """Per object and lever-arm bin, ``learner``'s forces of an agent that states its
    intent (the random agent's are left out, as are forces without a lever arm).

    The baseline records a help as a force the object survived, so where the agent helps
    fragile grasps its hold target there is diluted towards 1. While that diluted target
    still falls with the lever arm wherever the undiluted one does, the two rank the
    grasps alike and a greedy policy picks as the intent oracle would: the kept helps
    then change only how much the hold weighs against the lift.
    """
    edges = [float(edge) for edge in bins_cm]
    if len(edges) < 2 or any(b <= a for a, b in pairwise(edges)):
        raise ValueError(f"bins_cm must rise strictly, got {tuple(bins_cm)}")
    mine = [r for r in records if r.learner == learner and r.intent in FORCE_LABELS
            and math.isfinite(r.lever_arm_cm)]
    rows = []
    for name in object_order(r.object for r in mine):
        for low, high in pairwise(edges):
            cell = [r for r in mine if r.object == name and low <= r.lever_arm_cm < high]
            if not cell:
                continue
            attacks = [r for r in cell if r.intent == ADVERSARIAL]
            helps = [r for r in cell if r.intent == COLLABORATIVE]
            rows.append(DilutionRow(name, low, high, len(cell), len(helps), len(attacks),
                                    sum(r.snatched for r in attacks),
                                    sum(r.snatched for r in helps),
                                    sum(r.lever_arm_cm for r in cell) / len(cell)))
    return tuple(rows)


def mean_interval(values: Sequence[float], level: float = 0.95) -> tuple[float, float, float]:
    """Mean and two-sided t-interval of the mean at ``level`` (NaN bounds for < 2
    values; NaN everything for none)."""
    data = np.asarray([v for v in values if not np.isnan(v)], dtype=float)
    nan = float("nan")
    if len(data) == 0:
        return nan, nan, nan
    mean = float(data.mean())
    if len(data) < 2:
        return mean, nan, nan
    half = float(scipy_stats.t.ppf(0.5 + level / 2.0, len(data) - 1)
                 * data.std(ddof=1) / np.sqrt(len(data)))
    return mean, mean - half, mean + half


def seed_summary(results: Sequence[TestResult], measure: str,
                 level: float = 0.95) -> pd.DataFrame:
    """Per object and learner: the mean of ``measure`` over training seeds (each seed's
    mean over its tests) with its t-interval at ``level``.

    Returns
    -------
    pandas.DataFrame
        Columns ``object, learner, seeds, tests, mean, low, high`` in report order.
    """
    _check_measure(measure)
    frame = results_frame(results)
    rows = []
    for (name, learner), cell in frame.groupby(["object", "learner"], observed=True, sort=False):
        per_seed = cell.groupby("seed")[measure].mean().to_numpy(dtype=float)
        mean, low, high = mean_interval(per_seed, level)
        rows.append({"object": str(name), "learner": str(learner), "seeds": len(per_seed),
                     "tests": len(cell), "mean": mean, "low": low, "high": high})
    return pd.DataFrame(rows, columns=["object", "learner", "seeds", "tests", "mean", "low",
                                       "high"])
