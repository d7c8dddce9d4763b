"""Statistics of the evaluation (paper Sec. VI): ANOVA, Tukey HSD, per-object comparison,
Table II counts, and their refusals of malformed input."""

import dataclasses
import math
import warnings

import numpy as np
import pytest
from scipy import stats as scipy_stats

from mixadv_ros.experiment.stats import (
    ALL_OBJECTS,
    BASELINE,
    LEARNERS,
    MIXED,
    MIXED_INTENT,
    OBJECT_ORDER,
    ForceRecord,
    TestResult,
    classification_table,
    compare_learners,
    mean_interval,
    seed_summary,
    snatch_table,
    tukey_hsd,
    two_way_anova,
)

# The paper's Tables III (post-successes) and IV (robust rates): per test, per object the
# value with, then without force classification.
PAPER_POST = [
    [57, 57, 75, 60, 79, 79, 81, 76, 78, 20],
    [52, 52, 71, 66, 82, 81, 85, 81, 68, 19],
    [48, 52, 71, 66, 79, 79, 90, 75, 70, 30],
    [40, 53, 68, 63, 74, 79, 93, 78, 77, 20],
    [50, 48, 73, 68, 86, 76, 88, 85, 72, 30],
]
PAPER_ROBUST = [
    [0.904, 0.740, 0.815, 0.789, 0.929, 0.929, 0.952, 0.904, 0.896, 0.215],
    [0.800, 0.722, 0.816, 0.804, 0.891, 0.952, 0.965, 0.920, 0.829, 0.220],
    [0.827, 0.590, 0.865, 0.767, 0.929, 0.963, 0.989, 0.872, 0.886, 0.315],
    [0.727, 0.670, 0.809, 0.759, 0.913, 0.950, 0.989, 0.906, 0.846, 0.217],
    [0.781, 0.539, 0.829, 0.809, 0.966, 0.930, 0.942, 0.977, 0.888, 0.326],
]


def paper_results() -> list[TestResult]:
    """The paper's tests, pre-successes recovered as round(post / robust rate)."""
    results = []
    for test, (posts, rates) in enumerate(zip(PAPER_POST, PAPER_ROBUST, strict=True), 1):
        for column, (post, rate) in enumerate(zip(posts, rates, strict=True)):
            name, learner = OBJECT_ORDER[column // 2], LEARNERS[column % 2]
            results.append(TestResult(name, learner, test, 98, round(post / rate), post))
    return results


def synthetic(
    p_post: dict[str, float], seed: int, objects=OBJECT_ORDER, tests: int = 5
) -> list[TestResult]:
    """Binomial tests: pre ~ B(98, 0.85) and post ~ B(pre, p_post[learner]) on every object."""
    rng = np.random.default_rng(seed)
    results = []
    for name in objects:
        for learner in LEARNERS:
            for test in range(1, tests + 1):
                pre = int(rng.binomial(98, 0.85))
                post = int(rng.binomial(pre, p_post[learner]))
                results.append(TestResult(name, learner, test, 98, pre, post))
    return results


def from_values(values: dict[tuple[str, str], list[int]], pre: int = 90) -> list[TestResult]:
    """Tests with the given post-successes per (object, learner), all with ``pre``."""
    return [
        TestResult(name, learner, test, 98, pre, post)
        for (name, learner), posts in values.items()
        for test, post in enumerate(posts, 1)
    ]


def test_robust_rate_and_rates():
    result = TestResult("bar", MIXED, 1, 98, 80, 60)
    assert result.robust_rate == pytest.approx(0.75)
    assert result.pre_success_rate == pytest.approx(80 / 98)
    assert result.post_success_rate == pytest.approx(60 / 98)
    assert TestResult("bar", MIXED, 1, 98, 0, 0).robust_rate == 0.0


def test_anova_finds_a_strong_learner_effect_and_no_object_effect():
    results = synthetic({MIXED: 0.85, BASELINE: 0.55}, seed=7)
    for measure in ("post_success", "robust_rate"):
        table = two_way_anova(results, measure)
        assert [t.term for t in table.terms] == ["object", "learner", "object:learner", "residual"]
        assert table.term("learner").p < 0.001, table
        assert table.term("object").p > 0.2, table  # objects are identical by construction
        assert table.term("learner").df == 1 and table.term("object").df == 4
        assert table.term("residual").df == 50 - 10
        assert table.note == ""


def test_anova_sums_of_squares_match_a_hand_computation():
    results = synthetic({MIXED: 0.7, BASELINE: 0.6}, seed=1, objects=("bottle", "bar"))
    table = two_way_anova(results, "post_success")
    y = {(r.object, r.learner): [] for r in results}
    for r in results:
        y[(r.object, r.learner)].append(r.post_success)
    values = np.array([r.post_success for r in results], dtype=float)
    learner_means = {le: np.mean([r.post_success for r in results if r.learner == le])
                     for le in LEARNERS}
    # Balanced design: type-II equals the textbook sums of squares.
    ss_learner = sum(len(values) / 2 * (m - values.mean()) ** 2 for m in learner_means.values())
    ss_residual = sum(((np.array(v) - np.mean(v)) ** 2).sum() for v in y.values())
    assert table.term("learner").sum_sq == pytest.approx(ss_learner)
    assert table.term("residual").sum_sq == pytest.approx(ss_residual)
    f = ss_learner / (ss_residual / (len(values) - 4))
    assert table.term("learner").F == pytest.approx(f)
    assert table.term("learner").p == pytest.approx(scipy_stats.f.sf(f, 1, len(values) - 4))


def _rss(design: np.ndarray, y: np.ndarray) -> float:
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    return float(((y - design @ coef) ** 2).sum())


def test_anova_uses_type_two_sums_of_squares_on_unbalanced_data():
    results = synthetic({MIXED: 0.8, BASELINE: 0.6}, seed=4, objects=("bottle", "bar", "t_shape"))
    results = [r for r in results if not (r.learner == MIXED and r.object == "bar" and r.test > 2)]
    results = [r for r in results if not (r.learner == BASELINE and r.object == "bottle"
                                          and r.test > 3)]
    table = two_way_anova(results, "post_success")
    y = np.array([r.post_success for r in results], dtype=float)
    ones = np.ones((len(y), 1))
    objects = np.array([[r.object == name for name in ("bar", "t_shape")] for r in results])
    learner = np.array([[r.learner == MIXED] for r in results])
    # Type II: each main effect adjusted for the other, not for the interaction.
    ss_learner = _rss(np.hstack([ones, objects]), y) - _rss(np.hstack([ones, objects, learner]), y)
    ss_object = _rss(np.hstack([ones, learner]), y) - _rss(np.hstack([ones, objects, learner]), y)
    assert table.term("learner").sum_sq == pytest.approx(ss_learner)
    assert table.term("object").sum_sq == pytest.approx(ss_object)


def test_the_papers_own_numbers_give_its_analysis():
    # Sec. VI: significant object x learner interaction on both measures (p < 0.001), and
    # post-hoc Tukey tests favouring force classification (p < 0.001).
    results = paper_results()
    for measure in ("post_success", "robust_rate"):
        anova = two_way_anova(results, measure)
        assert anova.term("object:learner").p < 0.001
        tukey = tukey_hsd(results, measure)
        assert tukey.overall.reject and tukey.overall.mean_diff > 0
        assert tukey.overall.p_adj < 0.001
        # Two learners: Tukey with the model's error is the learner main-effect F test.
        assert tukey.overall.p_adj == pytest.approx(anova.term("learner").p, rel=1e-6)
        # Ignoring the objects leaves their differences in the error term.
        assert tukey.overall_one_way.p_adj > tukey.overall.p_adj
        assert tukey.overall_one_way.mean_diff == pytest.approx(tukey.overall.mean_diff)
    # "the average post-success score is higher in four out of the five objects"
    comparison = compare_learners(results, "post_success")
    assert sum(c.difference > 0 for c in comparison.objects) == 4
    assert comparison.for_object("bottle").difference == pytest.approx(49.4 - 52.4)


def test_degenerate_variance_gives_nan_with_a_note_and_no_warning():
    cells = [(name, learner) for name in ("bottle", "bar") for learner in LEARNERS]
    results = from_values({cell: [60, 60, 60] for cell in cells})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        table = two_way_anova(results, "robust_rate")
        tukey = tukey_hsd(results, "post_success")
        comparison = compare_learners(results, "post_success")
    assert all(math.isnan(t.p) and math.isnan(t.F) for t in table.terms)
    assert "no variance" in table.note
    for overall in (tukey.overall, tukey.overall_one_way):
        assert math.isnan(overall.p_adj) and not overall.reject
        assert "no variance" in overall.note
    row = comparison.for_object("bar")
    assert math.isnan(row.p) and "no variance" in row.note and row.difference == 0.0
    assert comparison.mixed_above == ()


def test_one_test_per_cell_gives_nan_with_a_note():
    cells = [(name, learner) for name in ("bottle", "bar") for learner in LEARNERS]
    results = from_values({cell: [60 + (cell[1] == MIXED)] for cell in cells})
    table = two_way_anova(results, "post_success")
    assert "degrees of freedom" in table.note
    assert table.term("residual").df == 0 and math.isnan(table.term("learner").p)
    tukey = tukey_hsd(results, "post_success")
    assert "degrees of freedom" in tukey.for_object("bar").note
    assert "degrees of freedom" in tukey.overall.note and math.isnan(tukey.overall.p_adj)
    assert "fewer than two" in compare_learners(results, "post_success").for_object("bar").note


def test_single_object_reduces_to_one_way_anova():
    results = from_values({("bar", MIXED): [70, 72, 74], ("bar", BASELINE): [60, 62, 61]})
    table = two_way_anova(results, "post_success")
    assert [t.term for t in table.terms] == ["learner", "residual"]
    assert "one-way" in table.note
    welch = compare_learners(results, "post_success").for_object("bar")
    # Two groups: the one-way F is the square of the pooled t statistic.
    pooled = scipy_stats.ttest_ind([70, 72, 74], [60, 62, 61])
    assert table.term("learner").F == pytest.approx(pooled.statistic**2)
    assert table.term("learner").p == pytest.approx(pooled.pvalue)
    assert welch.mixed_above(0.05)


def test_tukey_rejects_a_clear_difference_and_not_none():
    values = {
        ("bottle", MIXED): [80, 82, 79, 81, 83], ("bottle", BASELINE): [60, 61, 59, 62, 58],
        ("bar", MIXED): [70, 71, 69, 72, 73], ("bar", BASELINE): [72, 69, 73, 70, 71],
    }
    result = tukey_hsd(from_values(values), "post_success")
    bottle, bar = result.for_object("bottle"), result.for_object("bar")
    assert bottle.reject and bottle.p_adj < 0.001
    assert bottle.mean_diff == pytest.approx(81 - 60)
    assert bottle.lower < bottle.mean_diff < bottle.upper and bottle.lower > 0
    assert not bar.reject and bar.mean_diff == 0.0 and bar.p_adj == pytest.approx(1.0)
    assert result.overall.scope == ALL_OBJECTS and result.overall.reject
    assert result.overall.mean_diff == pytest.approx((81 + 71 - 60 - 71) / 2)
    assert result.overall.lower < result.overall.mean_diff < result.overall.upper
    # With two groups Tukey HSD is the pooled two-sample t-test.
    pooled = scipy_stats.ttest_ind(values[("bottle", MIXED)], values[("bottle", BASELINE)])
    assert bottle.p_adj == pytest.approx(pooled.pvalue, rel=1e-4)


def test_tukey_difference_has_the_sign_of_mixed_minus_baseline():
    values = {("bar", MIXED): [50, 52, 51], ("bar", BASELINE): [70, 71, 72]}
    comparison = tukey_hsd(from_values(values), "post_success").for_object("bar")
    assert comparison.mean_diff == pytest.approx(-20)
    assert comparison.lower < comparison.upper < 0 and comparison.reject


def test_compare_learners_counts_objects_where_mixed_is_significantly_above():
    values = {}
    for name in OBJECT_ORDER:
        values[(name, BASELINE)] = [60, 62, 58, 61, 59]
        values[(name, MIXED)] = [70, 72, 68, 71, 69]
    values[("bottle", MIXED)] = [50, 52, 48, 51, 49]  # baseline above, as in the paper
    values[("bar", MIXED)] = [75, 45, 80, 50, 60]  # above on average, but too noisy
    comparison = compare_learners(from_values(values), "post_success")
    assert comparison.mixed_above == ("t_shape", "half_nut", "round_nut")
    assert not comparison.claim_holds(4) and comparison.claim_holds(3)
    bar = comparison.for_object("bar")
    assert bar.mean_mixed == pytest.approx(62.0) and bar.difference == pytest.approx(2.0)
    welch = scipy_stats.ttest_ind(values[("bar", MIXED)], values[("bar", BASELINE)],
                                  equal_var=False)
    assert bar.p == pytest.approx(welch.pvalue) and bar.t == pytest.approx(welch.statistic)
    assert bar.std_mixed == pytest.approx(np.std(values[("bar", MIXED)], ddof=1))
    assert [c.object for c in comparison.objects] == list(OBJECT_ORDER)

    values[("bar", MIXED)] = [70, 72, 68, 71, 69]
    assert compare_learners(from_values(values), "post_success").claim_holds(4)


def force(obj: str, intent: str, label: str, true_label: str | None = None,
          snatched: bool = False, seed: int = 0, learner: str = MIXED) -> ForceRecord:
    return ForceRecord(obj, learner, seed, 30, intent, snatched,
                       "adversarial" if snatched else label, true_label)


def test_classification_table_scores_held_forces_against_intent_or_true_change():
    adv, col = "adversarial", "collaborative"
    records = [
        force("bar", adv, col),
        force("bottle", adv, adv, true_label=col),
        force("bottle", adv, adv, true_label=adv, seed=1),
        force("bottle", adv, col, true_label=col, seed=1),
        force("bottle", col, col, true_label=col),
        force("bottle", col, adv, true_label=col),
        force("bottle", adv, adv, snatched=True),  # snatches are left out of Table II
        force("bottle", col, adv, snatched=True),
        force("bottle", col, adv, learner=BASELINE),  # only the vote is scored
        force("bottle", "unknown", adv),  # the random agent has no intent
        force("teapot", col, col),
    ]
    table = classification_table(records)
    assert table.objects == ("bottle", "bar", "teapot")  # paper order, then the rest
    bottle_adv = table.row("bottle", adv)
    assert (bottle_adv.detected, bottle_adv.total) == (2, 3)
    assert bottle_adv.fraction == pytest.approx(2 / 3)
    assert bottle_adv.seed_fractions == (1.0, 0.5)
    low, high = bottle_adv.interval
    assert low < 0.75 < high
    assert (table.row("bottle", col).detected, table.row("bottle", col).total) == (1, 2)
    assert (table.row("bar", adv).detected, table.row("bar", adv).total) == (0, 1)
    assert table.row("bar", col).total == 0 and math.isnan(table.row("bar", col).fraction)
    assert table.row("teapot", col).fraction == 1.0
    assert len(table.rows) == 6
    truth = classification_table(records, "true_label")
    assert (truth.row("bottle", col).detected, truth.row("bottle", col).total) == (2, 4)
    assert (truth.row("bottle", adv).detected, truth.row("bottle", adv).total) == (1, 1)
    assert truth.row("bar", adv).total == 0  # not labelled
    snatches = {(s.object, s.intent): (s.snatched, s.total) for s in snatch_table(records)}
    assert snatches[("bottle", adv)] == (1, 4) and snatches[("bottle", col)] == (1, 3)


def test_seed_summary_and_anova_use_training_seeds_as_replicates():
    results = []
    for seed, (m, b) in enumerate([(80, 60), (84, 62), (82, 58)]):
        for name in ("bar", "bottle"):
            for test in (1, 2):
                results.append(TestResult(name, MIXED, test, 98, 90, m + test, seed=seed))
                results.append(TestResult(name, BASELINE, test, 98, 90, b + test, seed=seed))
    summary = seed_summary(results, "post_success").set_index(["object", "learner"])
    bar = summary.loc[("bar", MIXED)]
    assert bar["seeds"] == 3 and bar["tests"] == 6
    assert bar["mean"] == pytest.approx(83.5)
    half = scipy_stats.t.ppf(0.975, 2) * np.std([81.5, 85.5, 83.5], ddof=1) / np.sqrt(3)
    assert (bar["low"], bar["high"]) == pytest.approx((83.5 - half, 83.5 + half))
    anova = two_way_anova(results, "post_success")
    assert anova.replicate == "seed" and anova.term("residual").df == 12 - 4
    assert two_way_anova(results, "post_success", replicate="test").term("residual").df == 24 - 4
    # The per-object Welch test pools seeds x tests.
    assert compare_learners(results, "post_success").for_object("bar").n_mixed == 6
    # Any pair of learners can be compared; the first minus the second.
    ablation = [dataclasses.replace(r, learner=MIXED_INTENT) for r in results
                if r.learner == MIXED]
    pair = compare_learners(results + ablation, "post_success", pair=(MIXED_INTENT, BASELINE))
    assert pair.for_object("bar").difference == pytest.approx(22.0)
    assert mean_interval([1.0])[0] == 1.0 and math.isnan(mean_interval([1.0])[1])


def test_bad_inputs_are_refused_with_the_reason():
    good = synthetic({MIXED: 0.8, BASELINE: 0.6}, seed=0, objects=("bottle", "bar"), tests=2)
    with pytest.raises(ValueError, match="no test results"):
        two_way_anova([], "post_success")
    with pytest.raises(ValueError, match="needs both 'mixed' and 'baseline'"):
        tukey_hsd([r for r in good if r.learner == MIXED], "post_success")
    with pytest.raises(ValueError, match="mismatched objects.*'bar'"):
        compare_learners([r for r in good if r.learner == MIXED or r.object == "bottle"],
                         "robust_rate")
    with pytest.raises(ValueError, match="duplicate test 1 of 'bar'"):
        two_way_anova(good + [TestResult("bar", MIXED, 1, 98, 80, 60)], "post_success")
    with pytest.raises(ValueError, match="unknown measure 'pre_success'"):
        two_way_anova(good, "pre_success")
    with pytest.raises(ValueError, match="alpha"):
        tukey_hsd(good, "post_success", alpha=1.5)
    with pytest.raises(ValueError, match="post_success"):
        TestResult("bar", MIXED, 1, 98, pre_success=50, post_success=60)
    with pytest.raises(ValueError, match="pre_success"):
        TestResult("bar", MIXED, 1, 98, pre_success=99, post_success=60)
    with pytest.raises(ValueError, match="unknown learner 'random'"):
        TestResult("bar", "random", 1, 98, 80, 60)
    with pytest.raises(ValueError, match="test number"):
        TestResult("bar", MIXED, 0, 98, 80, 60)
    with pytest.raises(ValueError, match="unknown intent 'helpful'"):
        ForceRecord("bar", MIXED, 0, 1, "helpful", False, "adversarial")
    with pytest.raises(ValueError, match="true_label"):
        ForceRecord("bar", MIXED, 0, 1, "adversarial", False, "adversarial", "helpful")
    with pytest.raises(ValueError, match="learner 'prior'"):
        ForceRecord("bar", "prior", 0, 1, "adversarial", False, "adversarial")
    with pytest.raises(ValueError, match="reference"):
        classification_table([force("bar", "adversarial", "adversarial")], "votes")
    with pytest.raises(ValueError, match="no force records"):
        classification_table([])
