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
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from mixadv_ros.experiment.stats import (
    ALL_OBJECTS,
    BASELINE,
    FORCE_LABELS,
    LEARNER_TITLES,
    LEARNERS,
    MEASURES,
    MIXED,
    ForceRecord,
    TestResult,
    check_results,
    classification_table,
    compare_learners,
    object_order,
    results_frame,
    tukey_hsd,
    two_way_anova,
)

logger = logging.getLogger(__name__)

# The paper's colours: blue with force classification, red without (Figs. 5, 6).
LEARNER_COLOURS: dict[str, str] = {MIXED: "tab:blue", BASELINE: "tab:red"}
# Short column labels, as in the paper's "with (left) and without (right)".
LEARNER_SHORT: dict[str, str] = {MIXED: "with", BASELINE: "without"}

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
_RECORD_FIELDS = ("object", "true_label", "predicted_label")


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
    return [
        TestResult(
            object=row.object,
            learner=row.learner,
            test=int(row.test),
            episodes=int(row.episodes),
            pre_success=int(row.pre_success),
            post_success=int(row.post_success),
        )
        for row in frame.itertuples(index=False)
    ]


def write_classification_csv(path: Path, records: Sequence[ForceRecord]) -> Path:
    """Write one row per labelled force (header only when there are none)."""
    frame = pd.DataFrame(
        [[r.object, r.true_label, r.predicted_label] for r in records],
        columns=list(_RECORD_FIELDS),
    )
    frame.to_csv(path, index=False)
    return path


def read_classification_csv(path: Path) -> list[ForceRecord]:
    """Read ``classification.csv`` back."""
    frame = pd.read_csv(path, dtype=str)
    missing = set(_RECORD_FIELDS) - set(frame.columns)
    if missing:
        raise ValueError(f"{path}: missing columns {sorted(missing)}")
    return [ForceRecord(*row) for row in frame[list(_RECORD_FIELDS)].itertuples(index=False)]


# --------------------------------------------------------------------------- markdown

def _fmt(value: float, digits: int) -> str:
    return MISSING if math.isnan(value) else f"{value:.{digits}f}"


def _fmt_p(value: float) -> str:
    return MISSING if math.isnan(value) else f"{value:.3g}"


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines + [""]


def _paper_value(table: Mapping[str, Mapping[str, float]], name: str, key: str) -> float:
    return table.get(name, {}).get(key, float("nan"))


def _table_one(frame: pd.DataFrame, objects: list[str], paper: PaperTables) -> list[str]:
    means = frame.groupby(["object", "learner"])["pre_success_rate"].mean() * 100.0
    rows = [
        [name]
        + [_fmt(means[(name, learner)], 2) for learner in LEARNERS]
        + [_fmt(paper.pre_success_pct.get(name, float("nan")), 2)]
        for name in objects
    ]
    header = ["object", *(LEARNER_TITLES[le] for le in LEARNERS), "paper: finetuned baseline"]
    return [
        "## Table I: pre-success rate (%), mean over tests",
        "",
        *_md_table(header, rows),
    ]


def _table_two(records: Sequence[ForceRecord], paper: PaperTables) -> list[str]:
    lines = ["## Table II: force classification (detected / total per true class)", ""]
    if len(records) == 0:
        return lines + ["No force records were given.", ""]
    table = classification_table(records)
    rows = [
        [
            row.object,
            row.true_label,
            f"{row.detected}/{row.total}",
            _fmt(row.fraction, 3),
            _fmt(_paper_value(paper.classification, row.object, row.true_label), 3),
        ]
        for row in table.rows
    ]
    return lines + _md_table(["object", "force", "detected / total", "fraction", "paper"], rows)


def _per_test_table(
    frame: pd.DataFrame,
    objects: list[str],
    measure: str,
    digits: int,
    average_digits: int,
    paper: Mapping[str, Mapping[str, float]],
) -> list[str]:
    """Tests as rows, (object, learner) pairs as columns, as in the paper's Tables III/IV."""
    cells = frame.set_index(["object", "learner", "test"])[measure]
    header = ["test #"] + [f"{name} {LEARNER_SHORT[le]}" for name in objects for le in LEARNERS]
    rows = []
    for test in sorted(frame["test"].unique()):
        row = [str(test)]
        for name in objects:
            for learner in LEARNERS:
                key = (name, learner, test)
                row.append(_fmt(cells[key], digits) if key in cells.index else MISSING)
        rows.append(row)
    means = frame.groupby(["object", "learner"])[measure].mean()
    rows.append(
        ["average"] + [_fmt(means[(n, le)], average_digits) for n in objects for le in LEARNERS]
    )
    rows.append(
        ["paper average"]
        + [_fmt(_paper_value(paper, n, le), average_digits) for n in objects for le in LEARNERS]
    )
    return _md_table(header, rows)


def _anova_section(results: Sequence[TestResult]) -> list[str]:
    lines = ["## Two-way ANOVA (object x learner, type II)", ""]
    for measure in MEASURES:
        table = two_way_anova(results, measure)
        rows = [
            [t.term, _fmt(t.df, 0), _fmt(t.sum_sq, 4), _fmt(t.F, 3), _fmt_p(t.p)]
            for t in table.terms
        ]
        lines += [f"### {measure}", "", *_md_table(["term", "df", "sum sq", "F", "p"], rows)]
        if table.note:
            lines += [f"Note: {table.note}.", ""]
    return lines


def _tukey_section(results: Sequence[TestResult], alpha: float) -> list[str]:
    rows = []
    for measure in MEASURES:
        result = tukey_hsd(results, measure, alpha)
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
    return [
        f"## Post-hoc Tukey HSD (with - without, FWER = {alpha})",
        "",
        *_md_table(header, rows),
    ]


def _comparison_section(
    results: Sequence[TestResult], paper: PaperTables, alpha: float
) -> list[str]:
    lines = ["## Per-object comparison (Welch t-test over tests, two-sided)", ""]
    papers = {"post_success": paper.post_success, "robust_rate": paper.robust_rate}
    for measure in MEASURES:
        comparison = compare_learners(results, measure, alpha)
        digits = 2 if measure == "post_success" else 3
        rows = []
        for c in comparison.objects:
            rows.append(
                [
                    c.object,
                    _fmt(c.mean_mixed, digits),
                    _fmt(_paper_value(papers[measure], c.object, MIXED), digits),
                    _fmt(c.mean_baseline, digits),
                    _fmt(_paper_value(papers[measure], c.object, BASELINE), digits),
                    _fmt(c.difference, digits),
                    _fmt(c.t, 3),
                    _fmt_p(c.p),
                    "yes" if c.mixed_above(alpha) else "no",
                    c.note,
                ]
            )
        header = [
            "object", "with", "paper with", "without", "paper without", "difference",
            "t", "p", f"with > without (p < {alpha})", "note",
        ]
        paper_higher = sum(
            _paper_value(papers[measure], name, MIXED)
            > _paper_value(papers[measure], name, BASELINE)
            for name in papers[measure]
        )
        higher = sum(c.difference > 0.0 for c in comparison.objects)
        lines += [
            f"### {measure}",
            "",
            *_md_table(header, rows),
            f"With force classification higher than without on {higher} of "
            f"{len(comparison.objects)} objects, significantly (p < {alpha}) on "
            f"{len(comparison.mixed_above)} (paper: higher on {paper_higher} of "
            f"{len(papers[measure])}).",
            "",
        ]
    return lines


def _markdown(
    frame: pd.DataFrame,
    results: Sequence[TestResult],
    records: Sequence[ForceRecord],
    paper: PaperTables,
    seeds: Mapping[str, int],
    extra: Sequence[str],
    figures: Sequence[Path],
    alpha: float,
) -> str:
    objects = object_order(frame["object"])
    episodes = ", ".join(str(e) for e in sorted(frame["episodes"].unique()))
    lines = [
        "# Evaluation: learning in mixed adversarial and collaborative settings",
        "",
        f"{len(frame)} tests; objects: {', '.join(objects)}; episodes per test: {episodes}. "
        f"\"with\" = {LEARNER_TITLES[MIXED]} ({MIXED}), "
        f"\"without\" = {LEARNER_TITLES[BASELINE]} ({BASELINE}).",
        "",
        "## Run",
        "",
    ]
    lines += [f"- seed {name}: {value}" for name, value in seeds.items()] or ["- seeds: none"]
    lines += [f"- {line}" for line in extra]
    lines += [""]
    lines += _table_one(frame, objects, paper)
    lines += _table_two(records, paper)
    lines += [f"## Table III: post-successes per test (of {episodes} episodes)", ""]
    lines += _per_test_table(frame, objects, "post_success", 0, 1, paper.post_success)
    lines += ["## Table IV: robust rates per test", ""]
    lines += _per_test_table(frame, objects, "robust_rate", 3, 3, paper.robust_rate)
    lines += _anova_section(results)
    lines += _tukey_section(results, alpha)
    lines += _comparison_section(results, paper, alpha)
    lines += ["## Figures", ""]
    lines += [f"![{path.stem}]({path.name})" for path in figures]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- figures

def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, format="png", dpi=100)
    logger.debug("wrote %s", path)
    return path


def plot_averages(path: Path, results: Sequence[TestResult]) -> Path:
    """Fig. 5: per object, mean post-success rate and robust rate of both learners.

    Error bars are the sample standard deviation over tests.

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
    grouped = frame.groupby(["object", "learner"])
    fig = Figure(figsize=(2.0 + 1.6 * len(objects), 4.4), layout="constrained")
    axes = fig.subplots(1, 2)
    x = np.arange(len(objects))
    width = 0.38
    panels = (("post_success_rate", "average post-success rate"), ("robust_rate", "robust rate"))
    for ax, (column, label) in zip(axes, panels, strict=True):
        means = grouped[column].mean()
        stds = grouped[column].std(ddof=1).fillna(0.0)
        for offset, learner in zip((-width / 2, width / 2), LEARNERS, strict=True):
            ax.bar(
                x + offset,
                [means[(name, learner)] for name in objects],
                width,
                yerr=[stds[(name, learner)] for name in objects],
                capsize=3,
                color=LEARNER_COLOURS[learner],
                label=LEARNER_TITLES[learner],
            )
        ax.set_xticks(x, objects)
        ax.set_ylim(bottom=0.0)
        ax.set_ylabel(label)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncols=2)
    return _save(fig, path)


def plot_per_test(path: Path, results: Sequence[TestResult]) -> Path:
    """Fig. 6: per object, post-successes (top) and robust rate (bottom) per test.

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
                ax.plot(
                    tests["test"], tests[column], marker="o",
                    color=LEARNER_COLOURS[learner], label=LEARNER_TITLES[learner],
                )
            ax.set_xlabel("test #")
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
    seeds: Mapping[str, int] | None = None,
    extra: Sequence[str] = (),
    alpha: float = 0.05,
) -> ReportFiles:
    """Write the CSV data, the markdown report and Figs. 5 and 6 to ``out_dir``.

    Parameters
    ----------
    out_dir:
        Folder to write into (created if missing; files there are overwritten).
    results:
        Test results of both learners on the same objects.
    records:
        Labelled forces for Table II; may be empty (the table then says so).
    paper_tables:
        The paper's numbers for the "paper" columns.
    seeds:
        Seeds of the run, by name (e.g. ``{"train": 0, "test": 1}``).
    extra:
        Free-form lines for the report's "Run" section (timings, versions, ...).
    alpha:
        Significance level of the Tukey and per-object tests.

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
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig5 = plot_averages(out / "fig5_averages.png", results)
    fig6 = plot_per_test(out / "fig6_per_test.png", results)
    report_md = out / "report.md"
    report_md.write_text(
        _markdown(
            frame, results, records, paper_tables, seeds or {}, extra, (fig5, fig6), alpha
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
    logger.info("wrote the evaluation report to %s", out)
    return files

