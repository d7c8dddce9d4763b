"""The evaluation report: files written, markdown cells against the data and the paper,
CSV round trips, figures, refusals."""

import math

import numpy as np
import pytest
from matplotlib.image import imread

from mixadv_ros.experiment.report import (
    PAPER,
    plot_reward_maps,
    read_classification_csv,
    read_results_csv,
    write_report,
)
from mixadv_ros.experiment.stats import (
    BASELINE,
    LEARNERS,
    MIXED,
    OBJECT_ORDER,
    ForceRecord,
    TestResult,
    compare_learners,
    two_way_anova,
)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def make_results() -> list[TestResult]:
    rng = np.random.default_rng(3)
    results = []
    for name in OBJECT_ORDER:
        for learner in LEARNERS:
            for test in range(1, 6):
                pre = int(rng.binomial(98, 0.85))
                post = int(rng.binomial(pre, 0.85 if learner == MIXED else 0.6))
                results.append(TestResult(name, learner, test, 98, pre, post))
    return results


def make_records() -> list[ForceRecord]:
    adv, col = "adversarial", "collaborative"

    def held(obj, intent, label, true_label=None, seed=0):
        return ForceRecord(obj, MIXED, seed, 40, intent, False, label, true_label, 2.0, 0.1,
                           0.5, 0.52, 10, 17, 0.6, 0.7)

    records = [held("bottle", adv, adv, adv)] * 10 + [held("bottle", adv, col, adv)] * 4
    records += [held("bottle", col, col, col)] * 19 + [held("bottle", col, adv, adv)] * 6
    records += [held("bar", adv, adv), held("bar", col, adv)]
    records += [ForceRecord("bar", MIXED, 0, 41, adv, True, adv)] * 3  # snatched: apart
    records += [ForceRecord("bar", BASELINE, 0, 41, col, False, adv)]  # not scored
    return records


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    results, records = make_results(), make_records()
    files = write_report(
        out, results, records, seeds={"train": 11, "test": 12}, extra=["training took 42 s"]
    )
    return files, results, records, files.report_md.read_text(encoding="utf-8")


def table_after(markdown: str, heading: str) -> list[dict[str, str]]:
    """The first markdown table after ``heading``, as dicts from header to cell."""
    lines = markdown.splitlines()
    start = lines.index(heading)
    table = []
    for line in lines[start + 1:]:
        if line.startswith("|"):
            table.append([cell.strip() for cell in line.strip("|").split("|")])
        elif table:
            break
    header, _, *rows = table
    return [dict(zip(header, row, strict=True)) for row in rows]


def row_of(rows: list[dict[str, str]], column: str, value: str) -> dict[str, str]:
    matches = [row for row in rows if row[column] == value]
    assert len(matches) == 1, (value, rows)
    return matches[0]


def mean_of(results, name, learner, attribute):
    return np.mean([getattr(r, attribute) for r in results
                    if r.object == name and r.learner == learner])


def test_all_files_are_written(report):
    files, *_ = report
    names = {path.name for path in files.paths()}
    assert names == {
        "results.csv", "classification.csv", "report.md", "fig5_averages.png",
        "fig6_per_test.png",
    }
    assert all(path.is_file() and path.stat().st_size > 0 for path in files.paths())
    assert len({path.parent for path in files.paths()}) == 1


def test_table_one_holds_measured_and_paper_pre_success_rates(report):
    _, results, _, markdown = report
    rows = table_after(markdown, "## Table I: pre-success rate (%), mean over seeds [95 % CI]")
    assert [row["object"] for row in rows] == list(OBJECT_ORDER)
    bar = row_of(rows, "object", "bar")
    expected = 100 * mean_of(results, "bar", MIXED, "pre_success_rate")
    assert float(bar["with force classification (mixed)"]) == pytest.approx(expected, abs=0.005)
    expected = 100 * mean_of(results, "bar", BASELINE, "pre_success_rate")
    assert float(bar["without force classification (baseline)"]) == pytest.approx(
        expected, abs=0.005)
    assert bar["paper: finetuned baseline"] == "83.38"
    assert row_of(rows, "object", "round_nut")["paper: finetuned baseline"] == "91.86"


def test_table_two_holds_counts_and_paper_fractions(report):
    _, _, _, markdown = report
    rows = table_after(
        markdown, "## Table II: force classification on the forces the object survived"
    )
    bottle = [row for row in rows if row["object"] == "bottle"]
    cells = [(r["force"], r["vs intent: detected / total"], r["fraction (intent)"],
              r["paper (vs experimenter)"]) for r in bottle]
    assert cells == [("adversarial", "10/14", "0.714", "0.714"),
                     ("collaborative", "19/25", "0.760", "0.760")]
    # Against the true change: adversarial 10 + 6 labelled adv, 10 + 6 truly adv.
    assert [r["vs true change: detected / total"] for r in bottle] == ["16/20", "19/19"]
    bar = [row for row in rows if row["object"] == "bar"]
    bar_cells = [(r["vs intent: detected / total"], r["paper (vs experimenter)"]) for r in bar]
    assert bar_cells == [("1/1", "0.861"), ("0/1", "0.828")]
    snatched = table_after(markdown, "### Snatched forces (adversarial by rule, no vote)")
    bar_adv = [r for r in snatched if (r["object"], r["agent's intent"]) == ("bar", "adversarial")]
    assert [r["snatched / applied"] for r in bar_adv] == ["3/4"]


def test_tables_three_and_four_follow_the_papers_layout(report):
    _, results, _, markdown = report
    rows = table_after(markdown, "### Table III per test: post-successes (of 98 episodes)")
    assert [row["test #"] for row in rows] == ["1", "2", "3", "4", "5", "average", "paper average"]
    third = next(r for r in results if (r.object, r.learner, r.test) == ("half_nut", BASELINE, 3))
    assert row_of(rows, "test #", "3")["half_nut without"] == str(third.post_success)
    average = row_of(rows, "test #", "average")
    expected = mean_of(results, "round_nut", MIXED, "post_success")
    assert float(average["round_nut with"]) == pytest.approx(expected, abs=0.05)
    paper = row_of(rows, "test #", "paper average")
    assert (paper["round_nut with"], paper["round_nut without"]) == ("73.0", "23.8")
    assert (paper["t_shape with"], paper["t_shape without"]) == ("71.6", "64.6")

    rows = table_after(markdown, "### Table IV per test: robust rates")
    average = row_of(rows, "test #", "average")
    expected = mean_of(results, "bottle", BASELINE, "robust_rate")
    assert float(average["bottle without"]) == pytest.approx(expected, abs=5e-4)
    paper = row_of(rows, "test #", "paper average")
    assert (paper["bottle with"], paper["bottle without"]) == ("0.808", "0.652")
    assert paper["bar without"] == "0.945"


def test_statistics_sections_agree_with_the_statistics(report):
    _, results, _, markdown = report
    rows = table_after(markdown, "### post_success")  # first: the ANOVA section
    learner = row_of(rows, "term", "learner")
    assert float(learner["p"]) == pytest.approx(
        two_way_anova(results, "post_success").term("learner").p, rel=1e-2
    )
    tukey = table_after(markdown, "## Post-hoc Tukey HSD (with - without, FWER = 0.05)")
    assert len(tukey) == 2 * (2 + len(OBJECT_ORDER))
    overall = [row for row in tukey if row["scope"] == "all objects (two-way error)"]
    assert [row["measure"] for row in overall] == ["post_success", "robust_rate"]
    assert [row["reject"] for row in overall] == ["yes", "yes"]  # 0.85 vs 0.6 by construction
    assert float(overall[0]["mean diff"]) == pytest.approx(
        np.mean([r.post_success for r in results if r.learner == MIXED])
        - np.mean([r.post_success for r in results if r.learner == BASELINE]),
        abs=1e-4,
    )

    section = markdown[markdown.index("## Per-object comparison"):]
    rows = table_after(section, "### robust_rate")
    comparison = compare_learners(results, "robust_rate").for_object("t_shape")
    t_shape = row_of(rows, "object", "t_shape")
    assert float(t_shape["with"]) == pytest.approx(comparison.mean_mixed, abs=5e-4)
    assert float(t_shape["difference"]) == pytest.approx(comparison.difference, abs=5e-4)
    assert (t_shape["paper with"], t_shape["paper without"]) == ("0.827", "0.786")
    assert "paper: higher on 4 of 5" in section


def test_run_section_lists_seeds_and_extra_lines(report):
    *_, markdown = report
    assert "- seed train: 11" in markdown and "- seed test: 12" in markdown
    assert "- training took 42 s" in markdown


def test_csv_files_round_trip(report):
    files, results, records, _ = report
    assert sorted(read_results_csv(files.results_csv), key=repr) == sorted(results, key=repr)
    # repr: NaN fields (no vote, not measured) compare equal as text.
    assert [repr(r) for r in read_classification_csv(files.classification_csv)] == [
        repr(r) for r in records]
    header = files.results_csv.read_text().splitlines()[0].split(",")
    assert header[:7] == ["object", "learner", "seed", "test", "episodes", "pre_success",
                          "post_success"]
    assert "robust_rate" in header


def test_figures_are_non_empty_pngs(report):
    files, *_ = report
    for path in (files.fig5, files.fig6):
        assert path.read_bytes()[:8] == PNG_MAGIC
        pixels = imread(path)
        assert pixels.shape[0] > 200 and pixels.shape[1] > 400
        assert pixels[..., :3].std() > 0.05  # something was drawn


def test_reward_maps_plot_and_its_refusals(tmp_path):
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (40, 50, 3), dtype=np.uint8)
    truth = rng.random((40, 50))
    predicted = np.clip(truth + 0.1, 0.0, 1.0)
    path = plot_reward_maps(tmp_path / "fig4.png", image, truth, predicted, title="bottle")
    assert path.read_bytes()[:8] == PNG_MAGIC and imread(path)[..., :3].std() > 0.05
    with pytest.raises(ValueError, match="uint8"):
        plot_reward_maps(tmp_path / "x.png", image.astype(float), truth, predicted)
    with pytest.raises(ValueError, match="ground_truth map has shape"):
        plot_reward_maps(tmp_path / "x.png", image, truth[:, :10], predicted)
    with pytest.raises(ValueError, match=r"predicted map must hold finite values in \[0, 1\]"):
        plot_reward_maps(tmp_path / "x.png", image, truth, predicted + 1.0)
    assert not (tmp_path / "x.png").exists()


def test_report_without_force_records(tmp_path):
    results = make_results()
    files = write_report(tmp_path, results)
    markdown = files.report_md.read_text(encoding="utf-8")
    assert "No force records were given." in markdown and "- seeds: none" in markdown
    assert read_classification_csv(files.classification_csv) == []


def test_bad_results_are_refused_before_anything_is_written(tmp_path):
    out = tmp_path / "out"
    only_mixed = [r for r in make_results() if r.learner == MIXED]
    with pytest.raises(ValueError, match="needs both 'mixed' and 'baseline'"):
        write_report(out, only_mixed, make_records())
    assert not out.exists()
    with pytest.raises(ValueError, match="no test results"):
        write_report(out, [])


def test_paper_constant_holds_the_papers_numbers():
    assert PAPER.robust_rate["round_nut"] == {MIXED: 0.869, BASELINE: 0.259}
    assert PAPER.post_success["bottle"] == {MIXED: 49.4, BASELINE: 52.4}
    assert PAPER.classification["half_nut"] == {"adversarial": 0.876, "collaborative": 0.704}
    assert PAPER.pre_success_pct["t_shape"] == 82.18
    for table in (PAPER.robust_rate, PAPER.post_success, PAPER.classification):
        assert list(table) == list(OBJECT_ORDER)
    assert not any(math.isnan(v) for v in PAPER.pre_success_pct.values())


def test_runs_on_the_same_seeds_combine_into_one_report_and_disagreeing_ones_are_refused(
        tmp_path):
    import dataclasses

    from mixadv_ros.experiment.report import (
        combine_runs,
        main,
        write_classification_csv,
        write_results_csv,
    )
    from mixadv_ros.experiment.stats import MIXED_RANDOM, PRIOR

    results, records = make_results(), make_records()
    prior = [dataclasses.replace(r, learner=PRIOR) for r in results if r.learner == MIXED]
    control = [dataclasses.replace(r, learner=MIXED_RANDOM) for r in results
               if r.learner == BASELINE]
    first, second = tmp_path / "oracles", tmp_path / "control"
    write_report(first, results + prior, records)
    second.mkdir()
    write_results_csv(second / "results.csv", control + prior)  # the prior re-tested
    write_classification_csv(second / "classification.csv",
                             [dataclasses.replace(r, learner=MIXED_RANDOM) for r in records])
    files = combine_runs([first, second], tmp_path / "both")
    combined = read_results_csv(files.results_csv)
    assert sorted(map(dataclasses.astuple, combined)) == sorted(
        map(dataclasses.astuple, results + prior + control))  # the prior once
    assert len(read_classification_csv(files.classification_csv)) == 2 * len(records)
    markdown = files.report_md.read_text(encoding="utf-8")
    assert "mixed_random" in markdown and "Combined from" in markdown
    # The control is compared with the baseline and with the vote.
    assert "## Two-way ANOVA (object x learner, type II): mixed_random vs baseline" in markdown
    assert "## Two-way ANOVA (object x learner, type II): mixed vs mixed_random" in markdown
    # A shared test that differs: not the same seeds or code.
    changed = [dataclasses.replace(prior[0], post_success=prior[0].post_success - 1),
               *prior[1:]]
    write_results_csv(second / "results.csv", control + changed)
    with pytest.raises(ValueError, match="differs"):
        combine_runs([first, second], tmp_path / "refused")
    with pytest.raises(SystemExit) as stopped:
        main([str(first), str(second), "--out", str(tmp_path / "cli")])
    assert stopped.value.code == 1


def test_the_kept_table_says_what_share_of_held_forces_each_rule_kept(report):
    _, _, _, markdown = report
    rows = {(r["object"], r["learner"]): r
            for r in table_after(markdown, "### Held forces: what each rule keeps")}
    # make_records: the bottle's 39 held forces, 16 labelled adversarial; the baseline
    # keeps every force and has no row.
    bottle = rows[("bottle", "mixed")]
    assert bottle["held forces"] == "39" and bottle["kept"] == "0.410"
    assert bottle["robustness (kept)"] == "0.600" and bottle["displacement px (kept)"] == "2.00"
    assert not any(learner == "baseline" for _, learner in rows)


def test_forces_without_intent_are_not_scored_against_intent(tmp_path):
    """The paper's random agent states no intent: the target line says so instead of
    calling the target missed, and Table II still scores the vote against the true
    change."""
    adv, col = "adversarial", "collaborative"
    records = [ForceRecord("bar", MIXED, 0, 40, "unknown", False, adv, adv, 2.0, 0.1,
                           0.5, 0.4, 5, 17, 0.9, 0.7)] * 3
    records += [ForceRecord("bar", MIXED, 0, 40, "unknown", False, col, col, 0.0, 0.0,
                            0.5, 0.5, 12, 17, 0.9, 0.9)] * 2
    markdown = write_report(tmp_path, make_results(), records).report_md.read_text("utf-8")
    line = next(x for x in markdown.splitlines() if x.startswith("- Table II on held forces"))
    assert "NOT SCORED" in line and "MISSED" not in line
    rows = table_after(markdown,
                       "## Table II: force classification on the forces the object survived")
    adversarial = next(r for r in rows if r["object"] == "bar" and r["force"] == adv)
    assert adversarial["vs true change: detected / total"] == "3/3"
    assert adversarial["vs intent: detected / total"] == "0/0"


def test_the_drift_table_shows_the_help_share_rising_where_the_policy_moved(tmp_path):
    """A learner whose policy moves to grasps the agent always helps: the help share of
    its forces rises from the first classified half to the second, the lever arm with it.
    The shared iterations (no vote, nothing ignored) come first in their own block."""
    adv, col = "adversarial", "collaborative"

    def force(iteration, intent, label, arm, votes=0):
        return ForceRecord("bottle", MIXED, 0, iteration, intent, False, label,
                           votes_collaborative=0, votes=votes, lever_arm_cm=arm)

    records = [force(i, adv, adv, 1.0) for i in range(0, 4)]  # shared: no vote
    records += [force(i, adv, adv, 1.5, votes=17) for i in range(4, 7)]
    records += [force(7, col, col, 6.0, votes=17)]  # 4-7: one help in four
    records += [force(i, col, col, 7.0, votes=17) for i in range(8, 12)]  # 8-11: all helps
    markdown = write_report(tmp_path, make_results(), records).report_md.read_text("utf-8")
    rows = table_after(markdown, "### Where the forces fell, by iteration")
    assert [r["iterations"] for r in rows] == [
        "0-3 (shared)", "4-7 (classified, first half)", "8-11 (classified, second half)"]
    assert [r["help share"] for r in rows] == ["0.000", "0.250", "1.000"]
    assert [r["lever arm cm (median)"] for r in rows] == ["1.00", "1.50", "7.00"]
    assert [r["forces"] for r in rows] == ["4", "4", "4"]


def test_table_two_by_lever_arm_scores_the_helps_of_fragile_grasps_apart(tmp_path):
    """The vote right on the helps far from the centre of mass and wrong near it: the
    band table shows both, against intent; snatched and unvoted forces are left out."""
    adv, col = "adversarial", "collaborative"

    def force(intent, label, arm, snatched=False, votes=17):
        return ForceRecord("bar", MIXED, 0, 40, intent, snatched, label, None, 3.0, 0.0,
                           0.5, 0.6 if label == col else 0.4, min(9, votes), votes,
                           lever_arm_cm=arm)

    records = [force(col, col, 5.0)] * 3 + [force(col, adv, 5.0)]  # far: 3 of 4 right
    records += [force(col, adv, 1.0)] * 2  # near: 0 of 2
    records += [force(adv, adv, 1.0)] * 2 + [force(adv, adv, 3.0, snatched=True)]
    records += [force(adv, adv, 3.0, votes=0)]  # shared stage: not voted on
    markdown = write_report(tmp_path, make_results(), records).report_md.read_text("utf-8")
    rows = {(r["intent"], r["lever arm (cm)"]): r for r in table_after(
        markdown, "### Table II by the grasp's lever arm when the force came (voting learners)")}
    assert rows[(col, "≥ 4")]["vote right / voted"] == "3/4"
    assert rows[(col, "0–2")]["vote right / voted"] == "0/2"
    assert rows[(adv, "0–2")]["fraction"] == "1.000"
    assert (adv, "2–4") not in rows  # snatched or not voted on


def test_the_dilution_table_shows_kept_helps_making_fragile_grasps_look_robust(tmp_path):
    """Near the centre of mass one attack in four snatches and nothing is helped; far from
    it every attack snatches but four forces in five are helps. Ignoring the helps ranks
    the far grasps worst (hold target 0 against 0.75); keeping them, as the baseline does,
    ranks them best (0.8). Forces of other learners, of the random agent and without a
    lever arm are left out."""
    from mixadv_ros.experiment.stats import help_dilution

    adv, col = "adversarial", "collaborative"

    def force(intent, arm, snatched=False, learner=BASELINE):
        return ForceRecord("bottle", learner, 0, 40, intent, snatched,
                           adv if intent == adv else col, lever_arm_cm=arm)

    records = [force(adv, 0.5, snatched=True)] + [force(adv, 0.5)] * 3
    records += [force(adv, 7.0, snatched=True)] + [force(col, 7.0)] * 4
    records += [force(adv, 7.0, learner=MIXED), force("unknown", 7.0, True),
                force(adv, math.nan, True)]
    near, far = help_dilution(records)
    assert (near.low_cm, near.high_cm, far.low_cm, far.high_cm) == (0.0, 1.0, 6.0, math.inf)
    assert (near.forces, near.attacks, near.helps) == (4, 4, 0)
    assert near.kept_target == near.ignored_target == 0.75
    assert (far.forces, far.attacks, far.helps, far.help_share) == (5, 1, 4, 0.8)
    assert (far.snatch_rate, far.ignored_target) == (1.0, 0.0)
    assert far.kept_target == pytest.approx(0.8)
    assert (near.mean_lever_arm_cm, far.mean_lever_arm_cm) == (0.5, 7.0)
    with pytest.raises(ValueError, match="rise strictly"):
        help_dilution(records, bins_cm=(0.0, 2.0, 1.0))

    markdown = write_report(tmp_path, make_results(), records).report_md.read_text("utf-8")
    rows = table_after(markdown, "### Kept helps: the baseline's hold target by lever arm")
    assert [(r["lever arm (cm)"], r["hold target, helps kept"],
             r["hold target, helps ignored"]) for r in rows] == [
        ("0–1", "0.750", "0.750"), ("≥ 6", "0.800", "0.000")]


def test_the_prior_vote_has_a_table_two_of_its_own(tmp_path):
    from mixadv_ros.experiment.stats import MIXED_PRIOR_VOTE

    adv, col = "adversarial", "collaborative"
    records = [ForceRecord("bar", MIXED, 0, 40, col, False, adv, None, 3.0, 0.0, 0.5, 0.4,
                           2, 17, lever_arm_cm=5.0)]
    records += [ForceRecord("bar", MIXED_PRIOR_VOTE, 0, 40, col, False, col, None, 3.0, 0.0,
                            0.5, 0.6, 12, 17, lever_arm_cm=5.0)] * 3
    markdown = write_report(tmp_path, make_results(), records).report_md.read_text("utf-8")
    rows = table_after(markdown, "### Table II of the vote with the prior's predicted reward "
                                 "(mixed_prior_vote)")
    (help_row,) = [r for r in rows if r["force"] == col]
    assert help_row["vs intent: detected / total"] == "3/3"


def test_a_classification_csv_from_before_the_lever_arm_column_still_reads(tmp_path):
    import pandas as pd

    path = tmp_path / "classification.csv"
    write_report(tmp_path, make_results(), make_records())
    frame = pd.read_csv(path)
    assert "lever_arm_cm" in frame.columns
    frame.drop(columns=["lever_arm_cm"]).to_csv(path, index=False)
    records = read_classification_csv(path)
    assert len(records) == len(make_records())
    assert all(math.isnan(r.lever_arm_cm) for r in records)


def test_a_stopped_run_reports_whole_comparisons_only(tmp_path):
    """A run stopped while it went: on one object only the prior and the baseline had
    finished. The combined report leaves that object out and says so."""
    import json

    from mixadv_ros.experiment.report import combine_runs

    results = [r for r in make_results() if r.object in ("bottle", "bar")]
    results += [r for r in make_results() if r.object == "t_shape" and r.learner != MIXED]
    jobs = {"priors": [], "branches": []}
    for r in results:
        job = {"object": r.object, "seed": r.seed, "learner": r.learner,
               "tests": [{"object": r.object, "learner": r.learner, "test": r.test,
                          "episodes": r.episodes, "pre_success": r.pre_success,
                          "post_success": r.post_success, "seed": r.seed}], "forces": []}
        jobs["branches"].append(job)
    run = tmp_path / "run"
    run.mkdir()
    (run / "progress.json").write_text(json.dumps({"wall_seconds": 1.0, "workers": 1, **jobs}))
    files = combine_runs([run], tmp_path / "out")
    markdown = files.report_md.read_text("utf-8")
    left_out = "left out, not finished in the runs (a run stopped or still going): t_shape seed 0"
    assert left_out in markdown
    assert {r.object for r in read_results_csv(files.results_csv)} == {"bottle", "bar"}


def test_a_run_without_the_pair_gets_a_summary_with_its_rates_and_table_two(tmp_path):
    """A control or an ablation run on its own (no mixed and baseline) cannot be
    compared, but its rates and its voting learner's Table II are written."""
    from mixadv_ros.experiment.report import write_summary
    from mixadv_ros.experiment.stats import MIXED_RESCALED_VOTE, PRIOR

    adv, col = "adversarial", "collaborative"
    results = [TestResult("bar", learner, test, 98, 90, post, seed)
               for seed in (0, 1) for test in (1, 2)
               for learner, post in ((MIXED_RESCALED_VOTE, 80 + seed), (PRIOR, 50 + test))]
    records = [ForceRecord("bar", MIXED_RESCALED_VOTE, 0, 40, col, False, col, None, 3.0,
                           0.0, 0.5, 0.6, 12, 17)] * 3
    records += [ForceRecord("bar", MIXED_RESCALED_VOTE, 0, 40, adv, False, col, None, 3.0,
                            0.0, 0.5, 0.6, 12, 17)]
    with pytest.raises(ValueError, match="comparing learners needs"):
        write_report(tmp_path / "report", results, records)
    markdown = write_summary(tmp_path, results, records).read_text("utf-8")
    assert "nothing here is compared" in markdown
    (rates,) = table_after(markdown, "## Robust rate, mean over seeds [95 % CI]")
    rescaled = [v for k, v in rates.items() if k.endswith(f"({MIXED_RESCALED_VOTE})")][0]
    assert rescaled.startswith(f"{(80.5 / 90):.3f}")
    rows = table_after(markdown, f"## Table II of the vote on the lifted views at the table's "
                                 f"scale ({MIXED_RESCALED_VOTE})")
    by_force = {r["force"]: r["vs intent: detected / total"] for r in rows}
    assert by_force == {col: "3/3", adv: "0/1"}
    with pytest.raises(ValueError, match="no test results"):
        write_summary(tmp_path, [])
