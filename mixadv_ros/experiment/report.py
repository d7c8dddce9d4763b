"""The evaluation report: CSV data, a markdown report beside the paper's numbers, figures.

``write_report`` writes one folder per evaluation: ``results.csv`` (one row per test),
``classification.csv`` (one row per labelled force), ``report.md`` (Tables I-IV laid out
as in the paper with the paper's numbers beside the measured ones, the ANOVA, Tukey and
per-object comparisons) and the figures ``fig5_averages.png`` and ``fig6_per_test.png``.
``plot_reward_maps`` draws Fig. 4 (camera image, ground-truth and predicted reward maps).

Figures are drawn on ``matplotlib.figure.Figure`` directly, never through ``pyplot``, so
no GUI backend or global figure state is involved (PNG output uses Agg).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, astuple, dataclass, fields
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from mixadv_ros.experiment.stats import (
    ADVERSARIAL,
    ALL_OBJECTS,
    BASELINE,
    COLLABORATIVE,
    FORCE_LABELS,
    KNOWN_LEARNERS,
    LEARNER_TITLES,
    LEARNERS,
    MEASURES,
    MIXED,
    MIXED_FAR_HELP,
    MIXED_INTENT,
    MIXED_PRIOR_VOTE,
    MIXED_RANDOM,
    MIXED_RESCALED_VOTE,
    MIXED_TABLE_VOTE,
    MIXED_TRUTH,
    PRIOR,
    SHARED,
    ForceRecord,
    TestResult,
    check_results,
    classification_table,
    compare_learners,
    help_dilution,
    mean_interval,
    object_order,
    results_frame,
    seed_summary,
    snatch_table,
    tukey_hsd,
    two_way_anova,
)

logger = logging.getLogger(__name__)

# The paper's colours: blue with force classification, red without (Figs. 5, 6).
LEARNER_COLOURS: dict[str, str] = {MIXED: "tab:blue", BASELINE: "tab:red",
                                   MIXED_INTENT: "tab:cyan", MIXED_TRUTH: "tab:green",
                                   MIXED_RANDOM: "tab:olive", MIXED_PRIOR_VOTE: "tab:orange",
                                   MIXED_TABLE_VOTE: "tab:brown", MIXED_FAR_HELP: "tab:pink",
                                   MIXED_RESCALED_VOTE: "tab:gray",
                                   SHARED: "tab:purple", PRIOR: "0.6"}
# Short column labels, as in the paper's "with (left) and without (right)".
LEARNER_SHORT: dict[str, str] = {MIXED: "with", BASELINE: "without"}

#: The learners that vote (Table II is theirs), the printed vote first.
VOTING_LEARNERS = (MIXED, MIXED_PRIOR_VOTE, MIXED_TABLE_VOTE, MIXED_RESCALED_VOTE)

MISSING = "n/a"


@dataclass(frozen=True)
class PaperTables:
    """Numbers the paper reports, for the "paper" columns of the report.

    Parameters
    ----------
    pre_success_pct:
        Table I, pre-success rate (%) of the finetuned baseline, per object.
    classification:
        Table II, detected fraction per object and true force class.
    post_success:
        Table III, average post-successes per test (of 98), per object and learner.
    robust_rate:
        Table IV, average robust rate, per object and learner.
    """

    pre_success_pct: Mapping[str, float]
    classification: Mapping[str, Mapping[str, float]]
    post_success: Mapping[str, Mapping[str, float]]
    robust_rate: Mapping[str, Mapping[str, float]]


def _pair(first: float, second: float, keys: Sequence[str]) -> dict[str, float]:
    return dict(zip(keys, (first, second), strict=True))


# As printed in the paper (Table II's 0.876 for 21/24 included).
PAPER = PaperTables(
    pre_success_pct={
        "bottle": 80.36, "t_shape": 82.18, "bar": 83.38, "half_nut": 86.24, "round_nut": 91.86,
    },
    classification={
        "bottle": _pair(0.714, 0.760, FORCE_LABELS),
        "t_shape": _pair(0.870, 0.727, FORCE_LABELS),
        "bar": _pair(0.861, 0.828, FORCE_LABELS),
        "half_nut": _pair(0.876, 0.704, FORCE_LABELS),
        "round_nut": _pair(0.652, 0.886, FORCE_LABELS),
    },
    post_success={
        "bottle": _pair(49.4, 52.4, LEARNERS),
        "t_shape": _pair(71.6, 64.6, LEARNERS),
        "bar": _pair(80.0, 78.8, LEARNERS),
        "half_nut": _pair(87.4, 79.0, LEARNERS),
        "round_nut": _pair(73.0, 23.8, LEARNERS),
    },
    robust_rate={
        "bottle": _pair(0.808, 0.652, LEARNERS),
        "t_shape": _pair(0.827, 0.786, LEARNERS),
        "bar": _pair(0.926, 0.945, LEARNERS),
        "half_nut": _pair(0.967, 0.916, LEARNERS),
        "round_nut": _pair(0.869, 0.259, LEARNERS),
    },
)


@dataclass(frozen=True)
class ReportFiles:
    """Paths written by ``write_report``."""

    results_csv: Path
    classification_csv: Path
    report_md: Path
    fig5: Path
    fig6: Path

    def paths(self) -> tuple[Path, ...]:
        """All paths, in the order of the fields."""
        return (self.results_csv, self.classification_csv, self.report_md, self.fig5, self.fig6)


# --------------------------------------------------------------------------- CSV files

_RESULT_FIELDS = ("object", "learner", "test", "episodes", "pre_success", "post_success")
_RECORD_FIELDS = tuple(f.name for f in fields(ForceRecord))
# Columns added after runs were published: a CSV without them reads them as NaN.
_LATER_RECORD_FIELDS = ("lever_arm_cm",)


def write_results_csv(path: Path, results: Sequence[TestResult]) -> Path:
    """Write one row per test, with the derived rates; see ``results_frame``."""
    results_frame(results).to_csv(path, index=False)
    return path


def read_results_csv(path: Path) -> list[TestResult]:
    """Read ``results.csv`` back; derived columns are recomputed, not read."""
    frame = pd.read_csv(path, dtype={"object": str, "learner": str})
    missing = set(_RESULT_FIELDS) - set(frame.columns)
    if missing:
        raise ValueError(f"{path}: missing columns {sorted(missing)}")
    seeds = frame["seed"] if "seed" in frame.columns else pd.Series(0, index=frame.index)
    return [
        TestResult(
            object=row.object,
            learner=row.learner,
            test=int(row.test),
            episodes=int(row.episodes),
            pre_success=int(row.pre_success),
            post_success=int(row.post_success),
            seed=int(seed),
        )
        for row, seed in zip(frame.itertuples(index=False), seeds, strict=True)
    ]


def write_classification_csv(path: Path, records: Sequence[ForceRecord]) -> Path:
    """Write one row per applied force, every field of ``ForceRecord`` (header only when
    there are none)."""
    frame = pd.DataFrame([astuple(r) for r in records], columns=list(_RECORD_FIELDS))
    frame.to_csv(path, index=False)
    return path


def read_classification_csv(path: Path) -> list[ForceRecord]:
    """Read ``classification.csv`` back."""
    frame = pd.read_csv(path, dtype={"object": str, "learner": str, "intent": str,
                                     "label": str, "true_label": str})
    for name in _LATER_RECORD_FIELDS:
        if name not in frame.columns:
            frame[name] = float("nan")
    missing = set(_RECORD_FIELDS) - set(frame.columns)
    if missing:
        raise ValueError(f"{path}: missing columns {sorted(missing)}")
    records = []
    for row in frame[list(_RECORD_FIELDS)].to_dict("records"):
        row["true_label"] = None if pd.isna(row["true_label"]) else row["true_label"]
        row["snatched"] = bool(row["snatched"])
        for name in ("seed", "iteration", "votes_collaborative", "votes"):
            row[name] = int(row[name])
        records.append(ForceRecord(**row))
    return records


# --------------------------------------------------------------------------- markdown

def _fmt(value: float, digits: int) -> str:
    return MISSING if value is None or math.isnan(value) else f"{value:.{digits}f}"


def _fmt_p(value: float) -> str:
    return MISSING if math.isnan(value) else f"{value:.3g}"


def _fmt_ci(mean: float, low: float, high: float, digits: int) -> str:
    """``mean [low, high]``; the mean alone when the interval is undefined (one seed)."""
    if math.isnan(low):
        return _fmt(mean, digits)
    return f"{_fmt(mean, digits)} [{_fmt(low, digits)}, {_fmt(high, digits)}]"


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines + [""]


def _paper_value(table: Mapping[str, Mapping[str, float]], name: str, key: str) -> float:
    return table.get(name, {}).get(key, float("nan"))


def _summary(results: Sequence[TestResult], measure: str) -> dict[tuple[str, str], pd.Series]:
    frame = seed_summary(results, measure)
    return {(row.object, row.learner): row for row in frame.itertuples(index=False)}


def _learner_columns(learners: Sequence[str]) -> list[str]:
    return [LEARNER_TITLES[le] + f" ({le})" for le in learners]


def _summary_table(results: Sequence[TestResult], objects: list[str], learners: Sequence[str],
                   measure: str, digits: int, scale: float,
                   paper: Mapping[str, Mapping[str, float]] | None,
                   paper_columns: Sequence[str]) -> list[str]:
    """Objects as rows, learners as columns: mean over seeds [95 % CI], then the paper's."""
    if measure == "pre_success_rate":
        frame = results_frame(results)
        summary = {}
        for (name, learner), cell in frame.groupby(["object", "learner"], observed=True):
            per_seed = cell.groupby("seed")[measure].mean().to_numpy() * scale
            summary[(str(name), str(learner))] = mean_interval(per_seed)
    else:
        summary = {k: (row.mean * scale, row.low * scale, row.high * scale)
                   for k, row in _summary(results, measure).items()}
    rows = []
    for name in objects:
        row = [name]
        for learner in learners:
            values = summary.get((name, learner))
            row.append(MISSING if values is None else _fmt_ci(*values, digits))
        if paper is not None:
            row += [_fmt(_paper_value(paper, name, key), digits) for key in paper_columns]
        rows.append(row)
    header = ["object", *_learner_columns(learners)]
    if paper is not None:
        header += [f"paper: {LEARNER_SHORT.get(k, k)}" for k in paper_columns]
    return _md_table(header, rows)


def _table_one(results: Sequence[TestResult], objects: list[str], learners: Sequence[str],
               paper: PaperTables) -> list[str]:
    return [
        "## Table I: pre-success rate (%), mean over seeds [95 % CI]",
        "",
        *_summary_table(results, objects, learners, "pre_success_rate", 2, 100.0,
                        {k: {"finetuned baseline": v} for k, v in paper.pre_success_pct.items()},
                        ["finetuned baseline"]),
    ]


def _table_two(records: Sequence[ForceRecord], paper: PaperTables) -> list[str]:
    lines = [
        "## Table II: force classification on the forces the object survived",
        "",
        "The vote's label (mixed learner) against the second agent's intent (what the "
        "paper's experimenter labelled) and against the true change of robustness "
        "(collaborative if the held configuration's ground-truth robustness did not go "
        "down). Snatched forces are adversarial by rule and counted apart below. "
        "Fractions pooled over seeds; [95 % CI] over seeds.",
        "",
    ]
    voted = [r for r in records if r.learner == MIXED]
    if len(voted) == 0:
        return lines + ["No force records were given.", ""]
    lines += _classification_rows(voted, paper)
    for learner in VOTING_LEARNERS[1:]:
        lines += _own_table_two(records, learner, paper, "###")
    snatches = snatch_table(voted)
    lines += ["### Snatched forces (adversarial by rule, no vote)", ""]
    lines += _md_table(["object", "agent's intent", "snatched / applied", "fraction"],
                       [[s.object, s.intent, f"{s.snatched}/{s.total}", _fmt(s.fraction, 3)]
                        for s in snatches])
    return lines


def _own_table_two(records: Sequence[ForceRecord], learner: str, paper: PaperTables,
                   level: str) -> list[str]:
    """A voting learner's own Table II under a heading of ``level`` ("##", "###"), or
    nothing where it has no forces."""
    own = [r for r in records if r.learner == learner]
    if not own:
        return []
    return [f"{level} Table II of {LEARNER_TITLES[learner]} ({learner})", "",
            *_classification_rows(own, paper, learner)]


def _classification_rows(voted: Sequence[ForceRecord], paper: PaperTables,
                         learner: str = MIXED) -> list[str]:
    """Table II's rows of one voting learner's forces."""
    by_intent = classification_table(voted, "intent", learner)
    by_truth = classification_table(voted, "true_label", learner)
    rows = []
    for row in by_intent.rows:
        truth = by_truth.row(row.object, row.true_label)
        rows.append([
            row.object, row.true_label,
            f"{row.detected}/{row.total}", _fmt_ci(row.fraction, *row.interval, 3),
            f"{truth.detected}/{truth.total}", _fmt_ci(truth.fraction, *truth.interval, 3),
            _fmt(_paper_value(paper.classification, row.object, row.true_label), 3),
        ])
    header = ["object", "force", "vs intent: detected / total", "fraction (intent)",
              "vs true change: detected / total", "fraction (true change)",
              "paper (vs experimenter)"]
    return _md_table(header, rows)


def _motion_table(records: Sequence[ForceRecord]) -> list[str]:
    """Per object and intent, what the held forces did: in-hand motion, true and
    predicted change (the evidence behind Table II)."""
    frame = pd.DataFrame([asdict(r) for r in records if r.learner == MIXED and not r.snatched])
    if frame.empty:
        return []
    frame["true_change"] = frame["robustness_after"] - frame["robustness_before"]
    frame["predicted_change"] = frame["predicted_after"] - frame["predicted_before"]
    rows = []
    for (name, intent), cell in frame.groupby(["object", "intent"], sort=False):
        rows.append([
            str(name), str(intent), str(len(cell)),
            _fmt(float(cell["displacement_px"].median()), 2),
            _fmt(float((cell["displacement_px"] > 3.0).mean()), 3),
            _fmt(float(cell["true_change"].mean()), 3),
            _fmt(float(cell["predicted_change"].mean()), 4),
            _fmt(float(cell["predicted_change"].std()), 4),
        ])
    objects = object_order(frame["object"])
    rows.sort(key=lambda r: (objects.index(r[0]), r[1]))
    return [
        "### Held forces: in-hand motion, true and predicted change (mixed learner)",
        "",
        "True change: mean of robustness after - before where it was measured (a force "
        "that moved nothing counts as no change and is not measured). Predicted change: "
        "the vote's mean R(s++) - R(s+).",
        "",
        *_md_table(["object", "intent", "forces", "median displacement (px)",
                    "moved > 3 px", "true change", "predicted change", "sd"], rows),
    ]


#: Lever-arm bands (cm) of the grasp when the force came: near the centre of mass,
#: between, far (fragile).
LEVER_BANDS = ((0.0, 2.0), (2.0, 4.0), (4.0, math.inf))


def _band(low: float, high: float) -> str:
    """A lever-arm band's name, in cm."""
    return f"≥ {low:g}" if math.isinf(high) else f"{low:g}–{high:g}"


def _band_table(records: Sequence[ForceRecord]) -> list[str]:
    """Table II against intent split by how far from the centre of mass the grasp was
    when the force came: the vote on the helps of fragile grasps (the ones a help can
    change) apart from those of grasps that are robust anyway."""
    frame = pd.DataFrame([asdict(r) for r in records
                          if r.learner in VOTING_LEARNERS
                          and not r.snatched and r.intent in FORCE_LABELS
                          and r.votes > 0])
    if frame.empty or frame["lever_arm_cm"].isna().all():
        return []
    frame["right"] = frame["label"] == frame["intent"]
    frame["predicted_change"] = frame["predicted_after"] - frame["predicted_before"]
    rows = []
    for (name, learner, intent), cell in frame.groupby(["object", "learner", "intent"],
                                                       sort=False):
        for low, high in LEVER_BANDS:
            part = cell[(cell["lever_arm_cm"] >= low) & (cell["lever_arm_cm"] < high)]
            if part.empty:
                continue
            rows.append([str(name), str(learner), str(intent), _band(low, high),
                         f"{int(part['right'].sum())}/{len(part)}",
                         _fmt(float(part["right"].mean()), 3),
                         _fmt(float(part["displacement_px"].median()), 2),
                         _fmt(float(part["predicted_change"].mean()), 4)])
    objects = object_order(frame["object"])
    rows.sort(key=lambda r: (objects.index(r[0]), KNOWN_LEARNERS.index(r[1]), r[2]))
    return [
        "### Table II by the grasp's lever arm when the force came (voting learners)",
        "",
        "Held forces that were voted on, against intent, pooled over seeds; lever arm: the "
        "grasp's distance from the centre of mass at the lift (cm). A help can only change "
        "a fragile grasp much; near the centre of mass it has little to change.",
        "",
        *_md_table(["object", "learner", "intent", "lever arm (cm)", "vote right / voted",
                    "fraction", "median displacement (px)", "predicted change (mean)"],
                   rows),
    ]


def _drift_table(records: Sequence[ForceRecord]) -> list[str]:
    """Per object and learner, where the second agent's forces fell as training went on:
    the iterations in blocks (the shared, unclassified ones, then the classified ones in
    halves), the share the agent meant as help, the share snatched and the median lever
    arm of the grasps pushed. A learner whose policy moves to grasps the agent always
    helps shows as a help share rising towards 1: from then on a rule that ignores the
    helps learns nothing. The classified iterations of an object start at the first
    iteration in which one of its learners took a vote or ignored a force."""
    frame = pd.DataFrame([asdict(r) for r in records if r.intent in FORCE_LABELS])
    if frame.empty:
        return []
    rows = []
    for name, of_object in frame.groupby("object", sort=False):
        classified = of_object[(of_object["votes"] > 0) | (of_object["label"] != ADVERSARIAL)]
        first = int(classified["iteration"].min()) if len(classified) else 0
        last = int(of_object["iteration"].max())
        middle = first + (last + 1 - first) // 2
        blocks = [(0, first - 1, "shared"), (first, middle - 1, "classified, first half"),
                  (middle, last, "classified, second half")]
        for learner, cell in of_object.groupby("learner", sort=False):
            for low, high, what in blocks:
                part = cell[(cell["iteration"] >= low) & (cell["iteration"] <= high)]
                if part.empty:
                    continue
                rows.append([
                    str(name), str(learner), f"{low}-{high} ({what})", str(len(part)),
                    _fmt(float((part["intent"] == COLLABORATIVE).mean()), 3),
                    _fmt(float(part["snatched"].mean()), 3),
                    _fmt(float(part["lever_arm_cm"].median()), 2),
                ])
    objects = object_order(frame["object"])
    rows.sort(key=lambda r: (objects.index(r[0]), KNOWN_LEARNERS.index(r[1]),
                             int(r[2].split("-")[0])))
    return [
        "### Where the forces fell, by iteration",
        "",
        "Forces of an agent that states its intent, pooled over seeds. Help share: the "
        "agent's own label; lever arm: the grasp's distance from the centre of mass when "
        f"the force came (cm, median; {MISSING} for a CSV without the column).",
        "",
        *_md_table(["object", "learner", "iterations", "forces", "help share",
                    "snatched", "lever arm cm (median)"], rows),
    ]


def _kept_table(records: Sequence[ForceRecord]) -> list[str]:
    """Per object and learner with a rule (the vote, an oracle, the random control): the
    share of held forces it kept (labelled adversarial: a +1 target for the grasp) and
    what the kept and the ignored ones were (true robustness before the force, where
    measured; in-hand displacement). Tells how many forces a rule keeps from which."""
    frame = pd.DataFrame([asdict(r) for r in records
                          if r.learner != BASELINE and not r.snatched])
    if frame.empty:
        return []
    rows = []
    for (name, learner), cell in frame.groupby(["object", "learner"], sort=False):
        kept = cell["label"] == ADVERSARIAL
        rows.append([
            str(name), str(learner), str(len(cell)), _fmt(float(kept.mean()), 3),
            _fmt(float(cell.loc[kept, "robustness_before"].mean()), 3),
            _fmt(float(cell.loc[~kept, "robustness_before"].mean()), 3),
            _fmt(float(cell.loc[kept, "displacement_px"].mean()), 2),
            _fmt(float(cell.loc[~kept, "displacement_px"].mean()), 2),
        ])
    objects = object_order(frame["object"])  # ForceRecord admits only KNOWN_LEARNERS
    rows.sort(key=lambda r: (objects.index(r[0]), KNOWN_LEARNERS.index(r[1])))
    return [
        "### Held forces: what each rule keeps",
        "",
        "A kept force (labelled adversarial) is a +1 target for the grasp that withstood "
        "it; an ignored one adds nothing (the baseline keeps every one). True robustness "
        "before the force: mean where it was measured (not for a force that moved "
        "nothing). Pooled over seeds.",
        "",
        *_md_table(["object", "learner", "held forces", "kept", "robustness (kept)",
                    "robustness (ignored)", "displacement px (kept)",
                    "displacement px (ignored)"], rows),
    ]


def _dilution_table(records: Sequence[ForceRecord]) -> list[str]:
    """The baseline's hold target by the grasp's lever arm, with the helps kept (as it
    keeps them) and without them (as the intent oracle learns): whether the kept helps
    can mislead a greedy policy at all (``stats.help_dilution``)."""
    rows = [[row.object,
             _band(row.low_cm, row.high_cm),
             str(row.forces), _fmt(row.help_share, 3), str(row.attacks),
             _fmt(row.snatch_rate, 3), _fmt(row.kept_target, 3), _fmt(row.ignored_target, 3)]
            for row in help_dilution(records)]
    if not rows:
        return []
    return [
        "### Kept helps: the baseline's hold target by lever arm",
        "",
        "The baseline's forces of an agent that states its intent, pooled over seeds, by "
        "the grasp's distance from the centre of mass when the force came. Kept: the share "
        "of all forces the object survived, the hold target of a learner that keeps every "
        "force (helps count as held). Ignored: 1 − the attacks' snatch rate, the target of "
        "one that ignores exactly the helps. Where the kept column falls with the lever "
        "arm wherever the ignored one does, the two rank the grasps alike and ignoring the "
        "helps cannot change a greedy policy's picks much; where it rises, the kept helps "
        "make fragile grasps look robust.",
        "",
        *_md_table(["object", "lever arm (cm)", "forces", "help share", "attacks",
                    "snatched / attacks", "hold target, helps kept",
                    "hold target, helps ignored"], rows),
    ]


def _per_test_table(frame: pd.DataFrame, objects: list[str], pair: Sequence[str],
                    measure: str, digits: int, average_digits: int,
                    paper: Mapping[str, Mapping[str, float]]) -> list[str]:
    """Tests as rows (seed, test), (object, learner) pairs as columns, as in the paper's
    Tables III/IV."""
    cells = frame.set_index(["object", "learner", "seed", "test"])[measure]
    short = {pair[0]: "with", pair[1]: "without"} if tuple(pair) == LEARNERS else {
        le: le for le in pair}
    header = ["test #"] + [f"{name} {short[le]}" for name in objects for le in pair]
    rows = []
    keys = sorted(set(zip(frame["seed"], frame["test"], strict=True)))
    several = len({seed for seed, _ in keys}) > 1
    for seed, test in keys:
        row = [f"s{seed} t{test}" if several else str(test)]
        for name in objects:
            for learner in pair:
                key = (name, learner, seed, test)
                row.append(_fmt(cells[key], digits) if key in cells.index else MISSING)
        rows.append(row)
    means = frame.groupby(["object", "learner"])[measure].mean()
    rows.append(["average"] + [_fmt(means.get((n, le), float("nan")), average_digits)
                               for n in objects for le in pair])
    rows.append(["paper average"] + [_fmt(_paper_value(paper, n, le), average_digits)
                                     for n in objects for le in pair])
    return _md_table(header, rows)


def _anova_section(results: Sequence[TestResult], pair: Sequence[str]) -> list[str]:
    lines = [f"## Two-way ANOVA (object x learner, type II): {pair[0]} vs {pair[1]}", ""]
    for measure in MEASURES:
        table = two_way_anova(results, measure, pair)
        rows = [
            [t.term, _fmt(t.df, 0), _fmt(t.sum_sq, 4), _fmt(t.F, 3), _fmt_p(t.p)]
            for t in table.terms
        ]
        unit = "training seeds (mean over tests)" if table.replicate == "seed" else "tests"
        lines += [f"### {measure}", "", f"Replicates: {unit}.", "",
                  *_md_table(["term", "df", "sum sq", "F", "p"], rows)]
        if table.note:
            lines += [f"Note: {table.note}.", ""]
    return lines


def _tukey_section(results: Sequence[TestResult], alpha: float, pair: Sequence[str]) -> list[str]:
    rows = []
    for measure in MEASURES:
        result = tukey_hsd(results, measure, alpha, pair)
        scoped = [
            (f"{ALL_OBJECTS} (two-way error)", result.overall),
            (f"{ALL_OBJECTS} (one-way)", result.overall_one_way),
            *((c.scope, c) for c in result.per_object),
        ]
        for scope, c in scoped:
            rows.append(
                [
                    measure, scope, _fmt(c.mean_diff, 4), _fmt_p(c.p_adj),
                    _fmt(c.lower, 4), _fmt(c.upper, 4), "yes" if c.reject else "no", c.note,
                ]
            )
    header = ["measure", "scope", "mean diff", "p-adj", "lower", "upper", "reject", "note"]
    title = "with - without" if tuple(pair) == LEARNERS else f"{pair[0]} - {pair[1]}"
    return [
        f"## Post-hoc Tukey HSD ({title}, FWER = {alpha})",
        "",
        *_md_table(header, rows),
    ]


def _comparison_section(results: Sequence[TestResult], paper: PaperTables, alpha: float,
                        pair: Sequence[str]) -> list[str]:
    paper_pair = tuple(pair) == LEARNERS
    lines = [f"## Per-object comparison: {pair[0]} vs {pair[1]} (Welch t-test over seeds x "
             "tests, two-sided)", ""]
    papers = {"post_success": paper.post_success, "robust_rate": paper.robust_rate}
    for measure in MEASURES:
        comparison = compare_learners(results, measure, alpha, pair)
        digits = 2 if measure == "post_success" else 3
        rows = []
        for c in comparison.objects:
            row = [c.object, _fmt(c.mean_mixed, digits)]
            if paper_pair:
                row.append(_fmt(_paper_value(papers[measure], c.object, MIXED), digits))
            row.append(_fmt(c.mean_baseline, digits))
            if paper_pair:
                row.append(_fmt(_paper_value(papers[measure], c.object, BASELINE), digits))
            row += [_fmt(c.difference, digits), _fmt(c.t, 3), _fmt_p(c.p),
                    "yes" if c.mixed_above(alpha) else "no", c.note]
            rows.append(row)
        first, second = ("with", "without") if paper_pair else pair
        header = ["object", first] + (["paper with"] if paper_pair else []) + [second]
        header += (["paper without"] if paper_pair else [])
        header += ["difference", "t", "p", f"{first} > {second} (p < {alpha})", "note"]
        higher = sum(c.difference > 0.0 for c in comparison.objects)
        summary = (f"{pair[0]} higher than {pair[1]} on {higher} of {len(comparison.objects)} "
                   f"objects, significantly (p < {alpha}) on {len(comparison.mixed_above)}")
        if paper_pair:
            paper_higher = sum(
                _paper_value(papers[measure], name, MIXED)
                > _paper_value(papers[measure], name, BASELINE)
                for name in papers[measure]
            )
            summary += f" (paper: higher on {paper_higher} of {len(papers[measure])})"
        lines += [f"### {measure}", "", *_md_table(header, rows), summary + ".", ""]
    return lines


def _targets_section(results: Sequence[TestResult], records: Sequence[ForceRecord],
                     objects: list[str], alpha: float) -> list[str]:
    """Issue 7's targets, met or missed, from the numbers above."""
    lines = ["## Targets (issue 7)", ""]
    present = {r.learner for r in results}
    summary = _summary(results, "robust_rate")
    if {MIXED, BASELINE} <= present:
        comparison = compare_learners(results, "robust_rate", alpha)
        above = comparison.mixed_above
        need = min(4, len(objects))
        lines.append(f"- mixed beats the baseline in robust rate on >= {need} of "
                     f"{len(objects)} objects (p < {alpha}, seeds x tests): "
                     f"{'MET' if len(above) >= need else 'MISSED'} ({len(above)}: "
                     f"{', '.join(above) or 'none'})")
        low = [o for o in objects if summary[(o, MIXED)].mean < 0.90]
        lines.append(f"- mixed robust rate >= 0.90 on every object: "
                     f"{'MET' if not low else 'MISSED'}"
                     + (f" (below on {', '.join(low)})" if low else ""))
    if PRIOR in present:
        high = [o for o in objects if (o, PRIOR) in summary and summary[(o, PRIOR)].mean > 0.85]
        lines.append(f"- the R^R prior's robust rate <= 0.85 on each object (tests that "
                     f"separate policies): {'MET' if not high else 'MISSED'}"
                     + (f" (above on {', '.join(high)})" if high else ""))
    voted = [r for r in records if r.learner == MIXED]
    if voted:
        table = classification_table(voted, "intent")
        if all(row.total == 0 for row in table.rows):
            # The paper's random forces carry no intent: there is nothing to score against.
            lines.append("- Table II on held forces against intent >= 0.80 for both classes "
                         "on every object: NOT SCORED (the second agent states no intent; "
                         "Table II has the vote against the true change)")
        else:
            low = [f"{row.object} {row.true_label} {_fmt(row.fraction, 3)}"
                   for row in table.rows if not row.fraction >= 0.80]
            lines.append(f"- Table II on held forces against intent >= 0.80 for both classes "
                         f"on every object: {'MET' if not low else 'MISSED'}"
                         + (f" ({'; '.join(low)})" if low else ""))
    return lines + [""]


def _phase_section(phases: Sequence[tuple]) -> list[str]:
    if not phases:
        return []
    rows = [[row[0], f"{row[1]:.0f}", _fmt(row[2], 0) if len(row) > 2 else MISSING]
            for row in phases]
    return ["## Time by phase (seconds, summed over the worker processes' jobs)", "",
            "CPU: the jobs' own CPU time (one thread each), which the machine's other "
            "load does not inflate.", "",
            *_md_table(["phase", "wall s", "CPU s"], rows)]


def _paired_results(results: Sequence[TestResult], pair: Sequence[str]) -> list[TestResult]:
    """The pair's tests on the (object, seed) pairs where both learners were tested."""
    seen: dict[tuple[str, int], set[str]] = {}
    for r in results:
        if r.learner in pair:
            seen.setdefault((r.object, r.seed), set()).add(r.learner)
    both = {key for key, kinds in seen.items() if kinds == set(pair)}
    return [r for r in results if r.learner in pair and (r.object, r.seed) in both]


def _pairs(learners: Sequence[str]) -> list[tuple[str, str]]:
    """The comparisons the report makes: every trained learner against the baseline, the
    vote against the random control (same share of forces kept, chosen at random) and
    the prior's, the table view's and the rescaled views' votes against the printed one."""
    if BASELINE not in learners:
        return []
    pairs = [(le, BASELINE) for le in learners if le not in (BASELINE, PRIOR)]
    if MIXED in learners and MIXED_RANDOM in learners:
        pairs.append((MIXED, MIXED_RANDOM))
    for other in (MIXED_PRIOR_VOTE, MIXED_TABLE_VOTE, MIXED_RESCALED_VOTE):
        if MIXED in learners and other in learners:
            pairs.append((other, MIXED))
    return pairs


def _markdown(
    frame: pd.DataFrame,
    results: Sequence[TestResult],
    records: Sequence[ForceRecord],
    paper: PaperTables,
    seeds: Mapping[str, int],
    extra: Sequence[str],
    figures: Sequence[Path],
    alpha: float,
    learners: Sequence[str],
    phases: Sequence[tuple],
) -> str:
    objects = object_order(frame["object"])
    episodes = ", ".join(str(e) for e in sorted(frame["episodes"].unique()))
    n_seeds = frame["seed"].nunique()
    titles = "; ".join(f"{le} = {LEARNER_TITLES[le]}" for le in learners)
    lines = [
        "# Evaluation: learning in mixed adversarial and collaborative settings",
        "",
        f"{len(frame)} tests; objects: {', '.join(objects)}; {n_seeds} training seed(s); "
        f"episodes per test: {episodes}. Learners: {titles}. \"with\" = mixed, "
        "\"without\" = baseline.",
        "",
        "## Run",
        "",
    ]
    lines += [f"- seed {name}: {value}" for name, value in seeds.items()] or ["- seeds: none"]
    lines += [f"- {line}" for line in extra]
    lines += [""]
    lines += _targets_section(results, records, objects, alpha)
    lines += _table_one(results, objects, learners, paper)
    lines += _table_two(records, paper)
    lines += _motion_table(records)
    lines += _band_table(records)
    lines += _kept_table(records)
    lines += _dilution_table(records)
    lines += _drift_table(records)
    lines += ["## Table III: post-successes per test, mean over seeds [95 % CI]", ""]
    lines += _summary_table(results, objects, learners, "post_success", 1, 1.0,
                            paper.post_success, LEARNERS)
    lines += ["## Table IV: robust rate, mean over seeds [95 % CI]", ""]
    lines += _summary_table(results, objects, learners, "robust_rate", 3, 1.0,
                            paper.robust_rate, LEARNERS)
    pair_frame = frame[frame["learner"].isin(LEARNERS)]
    lines += [f"### Table III per test: post-successes (of {episodes} episodes)", ""]
    lines += _per_test_table(pair_frame, objects, LEARNERS, "post_success", 0, 1,
                             paper.post_success)
    lines += ["### Table IV per test: robust rates", ""]
    lines += _per_test_table(pair_frame, objects, LEARNERS, "robust_rate", 3, 3,
                             paper.robust_rate)
    for pair in _pairs(learners):
        paired = _paired_results(results, pair)
        if not paired:
            continue
        lines += _anova_section(paired, pair)
        lines += _tukey_section(paired, alpha, pair)
        lines += _comparison_section(paired, paper, alpha, pair)
    lines += _phase_section(phases)
    lines += ["## Figures", ""]
    lines += [f"![{path.stem}]({path.name})" for path in figures]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- figures

def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, format="png", dpi=100)
    logger.debug("wrote %s", path)
    return path


def plot_averages(path: Path, results: Sequence[TestResult],
                  learners: Sequence[str] | None = None) -> Path:
    """Fig. 5: per object, mean post-success rate and robust rate of every learner.

    Error bars: the 95 % interval over training seeds, or with a single seed the sample
    standard deviation over tests.

    Parameters
    ----------
    path:
        PNG file to write.
    results:
        Test results of both learners on the same objects.
    learners:
        Learners to draw, in order (default: those present, in report order).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    frame = check_results(results)
    learners = list(learners or _present(frame))
    objects = object_order(frame["object"])
    fig = Figure(figsize=(2.0 + 0.45 * len(learners) * len(objects), 4.4), layout="constrained")
    axes = fig.subplots(1, 2)
    x = np.arange(len(objects))
    width = 0.8 / len(learners)
    panels = (("post_success_rate", "average post-success rate"), ("robust_rate", "robust rate"))
    several = frame["seed"].nunique() > 1
    for ax, (column, label) in zip(axes, panels, strict=True):
        for k, learner in enumerate(learners):
            means, errors = [], []
            for name in objects:
                cell = frame[(frame["object"] == name) & (frame["learner"] == learner)]
                if several:
                    mean, low, _ = mean_interval(cell.groupby("seed")[column].mean().to_numpy())
                    error = 0.0 if math.isnan(low) else mean - low
                else:
                    mean = float(cell[column].mean()) if len(cell) else float("nan")
                    error = float(cell[column].std(ddof=1)) if len(cell) > 1 else 0.0
                means.append(mean)
                errors.append(error)
            ax.bar(x - 0.4 + width * (k + 0.5), means, width, yerr=errors, capsize=3,
                   color=LEARNER_COLOURS[learner], label=LEARNER_TITLES[learner])
        ax.set_xticks(x, objects)
        ax.set_ylim(bottom=0.0)
        ax.set_ylabel(label)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center",
               ncols=min(3, len(learners)))
    return _save(fig, path)


def _present(frame: pd.DataFrame) -> list[str]:
    present = set(frame["learner"])
    return [le for le in KNOWN_LEARNERS if le in present]


def plot_per_test(path: Path, results: Sequence[TestResult]) -> Path:
    """Fig. 6: per object, post-successes (top) and robust rate (bottom) per test, for
    the paper's two learners (tests of every seed in a row: seed s, test k at
    s * tests + k).

    Parameters
    ----------
    path:
        PNG file to write.
    results:
        Test results of both learners on the same objects.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    frame = check_results(results)
    objects = object_order(frame["object"])
    fig = Figure(figsize=(0.5 + 2.6 * len(objects), 6.0), layout="constrained")
    axes = fig.subplots(2, len(objects), squeeze=False)
    rows = (("post_success", "post-successes"), ("robust_rate", "robust rate"))
    for col, name in enumerate(objects):
        for row, (column, label) in enumerate(rows):
            ax = axes[row, col]
            for learner in LEARNERS:
                tests = frame[(frame["object"] == name) & (frame["learner"] == learner)]
                order = np.arange(1, len(tests) + 1)
                ax.plot(
                    order, tests[column], marker="o",
                    color=LEARNER_COLOURS[learner], label=LEARNER_TITLES[learner],
                )
            ax.set_xlabel("test # (seeds in a row)")
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
            if col == 0:
                ax.set_ylabel(label)
            if row == 0:
                ax.set_title(name)
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center", ncols=2)
    return _save(fig, path)


def plot_reward_maps(
    path: Path,
    image: np.ndarray,
    ground_truth: np.ndarray,
    predicted: np.ndarray,
    title: str = "",
) -> Path:
    """Fig. 4: camera image, ground-truth robustness map and predicted reward map.

    Parameters
    ----------
    path:
        PNG file to write.
    image:
        Top-camera image, H x W x 3 ``uint8``.
    ground_truth:
        Ground-truth robustness scores (Fig. 3), H x W floats in [0, 1].
    predicted:
        Reward predicted by the grasp network, H x W floats in [0, 1].
    title:
        Figure title, e.g. the object's name.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ValueError
        If the image is not H x W x 3 ``uint8``, the maps' shapes differ from H x W, or a
        map holds values outside [0, 1] or non-finite values.
    """
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(
            f"image must be H x W x 3 uint8, got shape {image.shape} dtype {image.dtype}"
        )
    maps = {"ground_truth": ground_truth, "predicted": predicted}
    for name, values in maps.items():
        values = np.asarray(values, dtype=float)
        if values.shape != image.shape[:2]:
            raise ValueError(f"{name} map has shape {values.shape}, image is {image.shape[:2]}")
        if not np.all(np.isfinite(values)) or values.min() < 0.0 or values.max() > 1.0:
            raise ValueError(f"{name} map must hold finite values in [0, 1]")
        maps[name] = values
    fig = Figure(figsize=(11.0, 3.8), layout="constrained")
    axes = fig.subplots(1, 3)
    axes[0].imshow(image)
    axes[0].set_title("camera image")
    panels = zip(axes[1:], maps.values(), ("ground truth", "predicted reward"), strict=True)
    for ax, values, label in panels:
        # Yellow = more robust, as in the paper's Figs. 3 and 4.
        shown = ax.imshow(values, cmap="viridis", vmin=0.0, vmax=1.0)
        ax.set_title(label)
    for ax in axes:
        ax.set_axis_off()
    fig.colorbar(shown, ax=axes[1:], shrink=0.8, label="robustness score")
    if title:
        fig.suptitle(title)
    return _save(fig, path)


# --------------------------------------------------------------------------- entry point

def write_report(
    out_dir: Path | str,
    results: Sequence[TestResult],
    records: Sequence[ForceRecord] = (),
    paper_tables: PaperTables = PAPER,
    seeds: Mapping[str, int | str] | None = None,
    extra: Sequence[str] = (),
    alpha: float = 0.05,
    phases: Sequence[tuple] = (),
    learners: Sequence[str] | None = None,
) -> ReportFiles:
    """Write the CSV data, the markdown report and Figs. 5 and 6 to ``out_dir``.

    Parameters
    ----------
    out_dir:
        Folder to write into (created if missing; files there are overwritten).
    results:
        Test results of both learners (and optionally the ablations and the prior) on
        the same objects, any number of training seeds.
    records:
        Applied forces for Table II and the classification CSV; may be empty (the table
        then says so).
    paper_tables:
        The paper's numbers for the "paper" columns.
    seeds:
        Seeds of the run, by name (e.g. ``{"training": "0,1,2"}``).
    extra:
        Free-form lines for the report's "Run" section (sizes, versions, ...).
    alpha:
        Significance level of the Tukey and per-object tests.
    phases:
        (phase, wall seconds[, CPU seconds]) rows of the time table.
    learners:
        Learners of the tables, in order (default: those present, in report order;
        the prior is always added when present).

    Returns
    -------
    ReportFiles
        The paths written.

    Raises
    ------
    ValueError
        On results that ``check_results`` refuses.
    """
    frame = check_results(results)
    present = _present(frame)
    learners = [le for le in (learners or present) if le in present]
    if PRIOR in present and PRIOR not in learners:
        learners.append(PRIOR)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig5 = plot_averages(out / "fig5_averages.png", results, learners)
    fig6 = plot_per_test(out / "fig6_per_test.png", results)
    report_md = out / "report.md"
    report_md.write_text(
        _markdown(
            frame, results, records, paper_tables, seeds or {}, extra, (fig5, fig6), alpha,
            learners, phases,
        ),
        encoding="utf-8",
    )
    files = ReportFiles(
        results_csv=write_results_csv(out / "results.csv", results),
        classification_csv=write_classification_csv(out / "classification.csv", records),
        report_md=report_md,
        fig5=fig5,
        fig6=fig6,
    )
    logger.info("wrote the evaluation report %s", report_md)
    return files


def write_summary(out_dir: Path | str, results: Sequence[TestResult],
                  records: Sequence[ForceRecord] = (), extra: Sequence[str] = ()) -> Path:
    """``summary.md`` of a run without the paired learners (a control or an ablation on
    its own: no "mixed" and "baseline" to compare): per object and learner the robust
    rate and the post-successes, mean over seeds [95 % CI], and the Table II of each
    voting learner. No comparison: :func:`combine_runs` with a run of the same seeds
    that has the pair gives those.

    Raises
    ------
    ValueError
        If there are no results.
    """
    if len(results) == 0:
        raise ValueError("no test results given")
    frame = results_frame(results)
    objects = object_order(frame["object"])
    present = set(frame["learner"])
    learners = [le for le in KNOWN_LEARNERS if le in present]
    episodes = ", ".join(str(e) for e in sorted(frame["episodes"].unique()))
    titles = "; ".join(f"{le} = {LEARNER_TITLES[le]}" for le in learners)
    lines = ["# Summary of a run without a comparison", "",
             f"{len(frame)} tests; objects: {', '.join(objects)}; "
             f"{frame['seed'].nunique()} training seed(s); episodes per test: {episodes}. "
             f"Learners: {titles}.", "",
             "The run has no mixed and baseline pair, so nothing here is compared. For the "
             "tests against other learners of the same seeds, combine it with their run: "
             "`python -m mixadv_ros.experiment.report THIS_RUN OTHER_RUN... --out DIR`.", ""]
    lines += [f"- {line}" for line in extra] + ([""] if extra else [])
    lines += ["## Robust rate, mean over seeds [95 % CI]", ""]
    lines += _summary_table(results, objects, learners, "robust_rate", 3, 1.0, None, ())
    lines += [f"## Post-successes per test (of {episodes} episodes), mean over seeds "
              "[95 % CI]", ""]
    lines += _summary_table(results, objects, learners, "post_success", 1, 1.0, None, ())
    for learner in VOTING_LEARNERS:
        lines += _own_table_two(records, learner, PAPER, "##")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "summary.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    logger.info("wrote the summary %s (no comparison)", path)
    return path


# ----------------------------------------------------------------------- combined runs

def combine_runs(run_dirs: Sequence[Path | str], out_dir: Path | str,
                 extra: Sequence[str] = ()) -> ReportFiles:
    """One report of several protocol runs on the same seeds (e.g. the oracle ablations
    and a control run later): their ``results.csv`` and ``classification.csv[.gz]`` (or
    ``progress.json``) together. A test that two runs both hold (the prior, re-tested by
    every run) must be the same in both — else the runs are not comparable and this
    raises — and is kept once.

    Raises
    ------
    ValueError
        If a run has neither ``results.csv`` nor ``progress.json``, or two runs disagree
        on a shared test.
    """
    results: dict[tuple, TestResult] = {}
    records: list[ForceRecord] = []
    trained: set[tuple[str, str, int]] = set()  # (object, learner, seed) with forces
    for run in map(Path, run_dirs):
        run_results, forces = _run_tables(run)
        for result in run_results:
            key = (result.object, result.learner, result.seed, result.test)
            if key in results and results[key] != result:
                raise ValueError(f"{run}: test {key} differs from the same test of an "
                                 f"earlier run ({results[key]} vs {result}): not the same "
                                 "seeds and code")
            results[key] = result
        # A learner that two runs both trained keeps the forces of the first.
        records += [r for r in forces if (r.object, r.learner, r.seed) not in trained]
        trained |= {(r.object, r.learner, r.seed) for r in forces}
    lines = [f"Combined from {', '.join(str(r) for r in run_dirs)} "
             f"(`python -m mixadv_ros.experiment.report`).", *extra]
    kept, partial = whole_comparisons(list(results.values()))
    if partial:
        lines.append("left out, not finished in the runs (a run stopped or still going): "
                     + ", ".join(f"{o} seed {s}" for o, s in partial))
    records = [r for r in records if (r.object, r.seed) not in set(partial)]
    seeds = sorted({r.seed for r in kept})
    return write_report(out_dir, kept, records,
                        seeds={"training": ",".join(map(str, seeds))}, extra=lines)


def whole_comparisons(results: Sequence[TestResult]
                      ) -> tuple[list[TestResult], list[tuple[str, int]]]:
    """The tests of the (object, seed) pairs on which every learner of the runs has
    finished its tests, and the pairs left out (sorted): a run that stopped, or is still
    going, reports whole comparisons only."""
    learners = {r.learner for r in results}
    done: dict[tuple[str, int], set[str]] = {}
    for r in results:
        done.setdefault((r.object, r.seed), set()).add(r.learner)
    partial = sorted(key for key, kinds in done.items() if kinds != learners)
    return [r for r in results if (r.object, r.seed) not in set(partial)], partial


def _run_tables(run: Path) -> tuple[list[TestResult], list[ForceRecord]]:
    """A protocol run's tests and forces: ``results.csv`` and ``classification.csv[.gz]``,
    or, for a run that wrote neither (stopped, or from before they were written for a
    run without a comparison), its ``progress.json``."""
    import json

    if (run / "results.csv").is_file():
        csvs = [p for p in (run / "classification.csv", run / "classification.csv.gz")
                if p.is_file()]
        return (read_results_csv(run / "results.csv"),
                read_classification_csv(csvs[0]) if csvs else [])
    if not (run / "progress.json").is_file():
        raise ValueError(f"{run}: no results.csv or progress.json")
    data = json.loads((run / "progress.json").read_text(encoding="utf-8"))
    jobs = [*data["priors"], *data["branches"]]
    return ([TestResult(**row) for job in jobs for row in job["tests"]],
            [ForceRecord(**row) for job in data["branches"] for row in job["forces"]])


def main(argv: list[str] | None = None) -> int:
    """``python -m mixadv_ros.experiment.report RUN_DIR... --out DIR``: one report of
    several protocol runs on the same seeds."""
    import argparse

    parser = argparse.ArgumentParser(description=main.__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="protocol output folders")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        files = combine_runs(args.runs, args.out)
    except ValueError as error:
        parser.exit(1, f"report: {error}\n")
    print(f"wrote {files.report_md}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
