"""The seeded study: settings, test-force calibration on the prior, the p_help figure."""

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest
import yaml

from mixadv_ros.experiment.protocol import (
    BranchRun,
    ExperimentRun,
    PriorRun,
    load_test_force_scales,
)
from mixadv_ros.experiment.stats import TestResult
from mixadv_ros.experiment.study import (
    STUDY,
    calibrate,
    calibration_from_log,
    crossing,
    study_settings,
    write_study,
)
from mixadv_ros.learning.grasp_net import GraspNetConfig


def test_crossing_interpolates_where_the_prior_falls_to_the_target():
    assert crossing([1.0, 2.0, 3.0], [0.95, 0.85, 0.65], 0.75) == pytest.approx(2.5)
    assert crossing([1.0, 2.0], [0.6, 0.5], 0.75) == 1.0  # already below: the smallest
    assert crossing([1.0, 2.0], [0.99, 0.9], 0.75) == 2.0  # never reached: the largest
    assert crossing([1.0, 2.0, 3.0], [0.9, float("nan"), 0.7], 0.8) == pytest.approx(2.0)
    with pytest.raises(ValueError):
        crossing([1.0], [float("nan")], 0.7)


def test_study_settings_share_the_main_agent_with_the_ablations_and_sweep_p_help():
    main, *sweep = study_settings(("bar", "bottle"), ("bar",), ("bar",), (0.0, 0.9))
    assert (main.agent, main.objects, main.learners) == ("person", ("bar", "bottle"),
                                                         ("mixed", "baseline"))
    assert [k for k, _ in main.learners_for("bar")] == ["mixed", "baseline", "mixed_intent",
                                                        "mixed_truth"]
    assert [k for k, _ in main.learners_for("bottle")] == ["mixed", "baseline"]
    assert [(s.name, s.agent, s.p_help, s.group) for s in sweep] == [
        ("p_help_0", "mixed", 0.0, 1), ("p_help_0.9", "mixed", 0.9, 1)]
    assert STUDY.run_seeds == (0, 1, 2)


def test_calibration_tests_only_the_prior_and_writes_the_scales(tmp_path):
    tiny = dataclasses.replace(STUDY, pretrain_episodes=30, pretrain_updates=10, tests=1,
                               test_episodes=4, num_patches=16,
                               net=GraspNetConfig(patch_size=48))
    path = tmp_path / "experiment.yaml"
    frame = calibrate(tiny, tmp_path / "cal", ["bar"], workers=1, target=0.7,
                      grid=(1.0, 3.0), write=path, command="calibrate --test")
    assert list(frame["multiple"]) == [1.0, 3.0]
    assert (tmp_path / "cal" / "calibration.csv").is_file()
    scales = dict(load_test_force_scales(path))
    assert 1.6 <= scales["bar"] <= 4.8  # within the grid x the bar's force scale 1.6
    text = path.read_text()
    assert "calibrate --test" in text and "prior" in text
    assert set(yaml.safe_load(text)) == {"test_force_scale"}


def _tests(obj, learner, seed, post):
    return [TestResult(obj, learner, k, 50, 40, post + k, seed=seed) for k in (1, 2)]


def test_write_study_draws_robust_rate_against_p_help_with_intervals(tmp_path):
    settings = study_settings(("bar",), (), ("bar",), (0.0, 0.9))
    priors = [PriorRun("bar", s, _tests("bar", "prior", s, 20), 10, {"prior_episodes": 1.0})
              for s in (0, 1, 2)]
    branches = []
    for setting in settings:
        for seed in (0, 1, 2):
            for learner, post in (("mixed", 30 + seed), ("baseline", 25 + seed)):
                post += 5 if setting.p_help > 0.5 else 0
                branches.append(BranchRun(setting.name, "bar", seed, learner,
                                          _tests("bar", learner, seed, post), [],
                                          {"train": 2.0}, {}))
    run = ExperimentRun(STUDY, settings, priors, branches, 10.0, 2)
    write_study(run, tmp_path)
    frame = pd.read_csv(tmp_path / "p_help.csv")
    mixed = frame[frame["learner"] == "mixed"].set_index("p_help")
    assert list(mixed.index) == [0.0, 0.9]
    assert mixed.loc[0.9, "mean"] == pytest.approx(np.mean([36.5, 37.5, 38.5]) / 40)
    assert mixed.loc[0.0, "low"] < mixed.loc[0.0, "mean"] < mixed.loc[0.0, "high"]
    assert (tmp_path / "fig_p_help.png").stat().st_size > 5000
    report = (tmp_path / "main" / "report.md").read_text()
    assert "## Targets (issue 7)" in report and "R^R prior" in report
    assert "Time by phase" in report
    # A pair missing one learner on a seed is left out of the setting's results.
    del run.branches[0]
    assert {t.seed for t in run.results("main") if t.learner == "baseline"} == {1, 2}
    assert not math.isnan(mixed.loc[0.9, "high"])


def test_calibration_is_read_back_from_a_runs_log(tmp_path):
    log = tmp_path / "log.txt"
    lines = [f"2026 bar: test force scale {1.6 * m:.2f} -> prior robust rate 0.5 (40 / {p})"
             for m, p in zip((1.0, 1.5, 2.0, 2.5, 3.0, 3.5), (42, 50, 60, 70, 80, 90),
                             strict=True)]
    lines.append("2026 bottle: test force scale 2.00 -> prior robust rate 0.9 (9 / 10)")
    log.write_text("\n".join(lines) + "\n")
    frame = calibration_from_log(log, STUDY)
    assert set(frame["object"]) == {"bar"}  # bottle's grid is incomplete
    assert list(frame["test_force_scale"]) == pytest.approx([1.6, 2.4, 3.2, 4.0, 4.8, 5.6])
    assert frame["robust_rate"].iloc[0] == pytest.approx(40 / 42)


def test_a_study_run_resumes_its_progress_or_says_why_it_cannot(tmp_path, monkeypatch, capsys):
    from mixadv_ros.experiment import study

    with pytest.raises(SystemExit) as exit_:
        study.main(["run", "--resume", "--out", str(tmp_path / "none")])
    assert exit_.value.code == 2
    assert "cannot resume" in capsys.readouterr().err
    seen = []

    def fake_run(config, out, workers, settings, report, resume):
        seen.append(resume)
        return ExperimentRun(config, settings, [], [], 0.0, workers)

    monkeypatch.setattr(study, "run_experiment", fake_run)
    monkeypatch.setattr(study, "write_study", lambda *a, **k: None)
    for argv, resume in ((["run", "--resume"], True), (["run"], False)):
        study.main([*argv, "--out", str(tmp_path / "fake")])
        assert seen[-1] is resume
