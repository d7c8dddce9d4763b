"""Statistics of the paper's evaluation (Sec. VI "Analysis", Tables I-IV).

Owns the measured data, one ``TestResult`` per test (98 test episodes after training,
5 tests per object and learner) and one ``ForceRecord`` per labelled external force,
and the analyses the paper reports on them:

* ``two_way_anova``: object x learner ANOVA with interaction, per dependent measure;
* ``tukey_hsd``: post-hoc Tukey HSD between the learners, overall (with the two-way
  model's error term) and per object;
* ``compare_learners``: per object, learner means over the tests and a Welch t-test,
  behind the claim "higher in four out of the five objects";
* ``classification_table``: detected / total per object and true force class (Table II).

Learners are named ``"mixed"`` (Algorithm 1, with force classification) and
``"baseline"`` (every force treated as adversarial, as in the previous work [4]).
Degenerate data (no variance, no residual degrees of freedom) gives NaN statistics with
a note saying why, never an exception; malformed input raises ``ValueError``.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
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
LEARNERS: tuple[str, ...] = (MIXED, BASELINE)
# The paper's words for the two learners, as in its table captions.
LEARNER_TITLES: dict[str, str] = {
    MIXED: "with force classification",
    BASELINE: "without force classification",
}

MEASURES: tuple[str, ...] = ("post_success", "robust_rate")

ADVERSARIAL = "adversarial"
COLLABORATIVE = "collaborative"
FORCE_LABELS: tuple[str, ...] = (ADVERSARIAL, COLLABORATIVE)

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
    """

    __test__ = False  # a data class, not a pytest test class

    object: str
    learner: str
    test: int
    episodes: int
    pre_success: int
    post_success: int

    def __post_init__(self) -> None:
        if not self.object:
            raise ValueError("object name must not be empty")
        if self.learner not in LEARNERS:
            raise ValueError(f"unknown learner {self.learner!r}; expected one of {LEARNERS}")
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


@dataclass(frozen=True)
class ForceRecord:
    """One labelled external force that left the object in the gripper (Table II).

    Parameters
    ----------
    object:
        Object name.
    true_label:
        The experimenter's label, ``"adversarial"`` or ``"collaborative"``.
    predicted_label:
        The force classifier's label, same strings.
    """

    object: str
    true_label: str
    predicted_label: str

    def __post_init__(self) -> None:
        if not self.object:
            raise ValueError("object name must not be empty")
        for name in ("true_label", "predicted_label"):
            label = getattr(self, name)
            if label not in FORCE_LABELS:
                raise ValueError(f"unknown {name} {label!r}; expected one of {FORCE_LABELS}")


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
        Columns ``object, learner, test, episodes, pre_success, post_success,
        pre_success_rate, post_success_rate, robust_rate``, sorted by object (paper
        order), learner (mixed first) and test.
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
        "object", "learner", "test", "episodes", "pre_success", "post_success",
        "pre_success_rate", "post_success_rate", "robust_rate",
    ]
    frame = pd.DataFrame(rows, columns=columns)
    frame["object"] = pd.Categorical(frame["object"], categories=object_order(frame["object"]))
    frame["learner"] = pd.Categorical(frame["learner"], categories=list(LEARNERS))
    frame = frame.sort_values(["object", "learner", "test"]).reset_index(drop=True)
    frame["object"] = frame["object"].astype(str)
    frame["learner"] = frame["learner"].astype(str)
    return frame


def check_results(results: Sequence[TestResult]) -> pd.DataFrame:
    """Check that results form a learner comparison and return ``results_frame``.

    Raises
    ------
    ValueError
        If there are no results, only one learner, objects tested with one learner but
        not the other, or the same (object, learner, test) twice.
    """
    if len(results) == 0:
        raise ValueError("no test results given")
    frame = results_frame(results)
    learners = set(frame["learner"])
    if learners != set(LEARNERS):
        raise ValueError(
            f"results hold a single learner ({', '.join(sorted(learners))}); comparing "
            f"learners needs both {MIXED!r} and {BASELINE!r}"
        )
    objects = {
        learner: set(frame.loc[frame["learner"] == learner, "object"]) for learner in LEARNERS
    }
    if objects[MIXED] != objects[BASELINE]:
        raise ValueError(
            "mismatched objects between learners: only mixed: "
            f"{sorted(objects[MIXED] - objects[BASELINE])}, only baseline: "
            f"{sorted(objects[BASELINE] - objects[MIXED])}"
        )
    duplicated = frame.duplicated(["object", "learner", "test"])
    if duplicated.any():
        first = frame.loc[duplicated].iloc[0]
        raise ValueError(
            f"duplicate test {first['test']} of {first['object']!r} with {first['learner']!r}"
        )
    return frame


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
    """

    measure: str
    terms: tuple[AnovaTerm, ...]
    note: str = ""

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


def _checked_frame(results: Sequence[TestResult], measure: str, alpha: float) -> pd.DataFrame:
    """The results as a frame, after checking the measure, ``alpha`` and the results."""
    _check_measure(measure)
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    return check_results(results)


def two_way_anova(results: Sequence[TestResult], measure: str) -> AnovaTable:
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
    frame = check_results(results)
    model, degenerate = _fit_two_way(frame, measure)
    notes = [] if frame["object"].nunique() > 1 else ["a single object: one-way ANOVA"]
    if degenerate:
        notes.append(degenerate)
    if model.df_resid <= 0:
        return AnovaTable(measure, _terms_without_residual(frame), note="; ".join(notes))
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
    return AnovaTable(measure=measure, terms=tuple(terms), note=note)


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
    """

    measure: str
    alpha: float
    overall: TukeyComparison
    overall_one_way: TukeyComparison
    per_object: tuple[TukeyComparison, ...]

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


def tukey_hsd(results: Sequence[TestResult], measure: str, alpha: float = 0.05) -> TukeyResult:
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
    frame = _checked_frame(results, measure, alpha)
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
    results: Sequence[TestResult], measure: str, alpha: float = 0.05
) -> LearnerComparison:
    """Per object: each learner's mean over its tests and a Welch t-test between them.

    Parameters
    ----------
    results:
        Test results of both learners on the same objects.
    measure:
        ``"post_success"`` or ``"robust_rate"``.
    alpha:
        Significance level used by ``mixed_above`` and ``claim_holds``, in (0, 1).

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
    frame = _checked_frame(results, measure, alpha)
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
    """Forces of one true class on one object, and how many the classifier detected.

    Parameters
    ----------
    object:
        Object name.
    true_label:
        ``"adversarial"`` or ``"collaborative"``.
    detected:
        Forces of this class that the classifier labelled as this class.
    total:
        Forces of this class.
    """

    object: str
    true_label: str
    detected: int
    total: int

    @property
    def fraction(self) -> float:
        """``detected / total`` (NaN when there were no forces of this class)."""
        return self.detected / self.total if self.total else float("nan")


@dataclass(frozen=True)
class ClassificationTable:
    """Force classification performance (Table II).

    Parameters
    ----------
    rows:
        Per object (paper order) the adversarial row, then the collaborative row.
    """

    rows: tuple[ClassificationRow, ...]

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


def classification_table(records: Sequence[ForceRecord]) -> ClassificationTable:
    """Detected / total per object and true force class (paper Table II).

    Parameters
    ----------
    records:
        Labelled forces.

    Returns
    -------
    ClassificationTable
        Both classes for every object present; a class with no forces has total 0 and a
        NaN fraction.

    Raises
    ------
    ValueError
        If ``records`` is empty.
    """
    if len(records) == 0:
        raise ValueError("no force records given")
    rows = []
    for name in object_order(record.object for record in records):
        for label in FORCE_LABELS:
            of_class = [r for r in records if r.object == name and r.true_label == label]
            detected = sum(r.predicted_label == label for r in of_class)
            rows.append(ClassificationRow(name, label, detected=detected, total=len(of_class)))
    return ClassificationTable(rows=tuple(rows))
