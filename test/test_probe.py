"""The probe command writes its tables and one CSV row per force."""

import csv

import torch

from mixadv_ros.experiment.probe import VARIANTS, main
from mixadv_ros.learning.checkpoints import save_checkpoint
from mixadv_ros.learning.grasp_net import GraspNet


def test_probe_writes_tables_and_a_row_per_force(tmp_path):
    torch.manual_seed(0)
    weights = save_checkpoint(tmp_path / "w.safetensors", GraspNet(), iteration=0,
                              learner_kind="prior", seed=0)
    out = tmp_path / "probe"
    assert main(["--weights", str(weights), "--object", "bar", "--episodes", "12",
                 "--agents", "person", "adversarial", "--label-trials", "1",
                 "--out", str(out)]) == 0
    text = (out / "probe.md").read_text()
    for heading in ("Same configuration on the table", "Agents", "Vote on held forces"):
        assert heading in text
    rows = list(csv.DictReader(open(out / "forces.csv")))
    assert rows and {r["agent"] for r in rows} <= {"person", "adversarial"}
    held = [r for r in rows if r["snatched"] == "False"]
    for r in held:
        assert r["v0_label"] in ("collaborative", "adversarial")
        assert 0 <= int(r[f"v{len(VARIANTS) - 1}_votes"]) <= 17


def test_probe_without_the_null_push_has_no_noise_table(tmp_path):
    torch.manual_seed(0)
    weights = save_checkpoint(tmp_path / "w.safetensors", GraspNet(), iteration=0,
                              learner_kind="prior", seed=0)
    out = tmp_path / "probe"
    assert main(["--weights", str(weights), "--object", "bar", "--episodes", "12",
                 "--agents", "adversarial", "--label-trials", "0", "--no-null-push",
                 "--out", str(out)]) == 0
    text = (out / "probe.md").read_text()
    assert "Agents" in text and "Noise of an unchanged grasp" not in text
    assert list(csv.DictReader(open(out / "forces.csv")))


def test_settle_noise_measures_the_vote_on_an_unchanged_grasp(tmp_path, capsys):
    from mixadv_ros.experiment.probe import settle_noise

    torch.manual_seed(0)
    weights = save_checkpoint(tmp_path / "w.safetensors", GraspNet(), iteration=0,
                              learner_kind="prior", seed=0)
    rows = settle_noise(weights, "bar", [0.15, 1.0], episodes=12, seed=1)
    assert [r["settle_time"] for r in rows] == [0.15, 1.0]
    for row in rows:
        assert row["lifted"] > 0  # random grasps on the bar lift some of the time
        assert row["sd"] >= 0 and 0 <= row["share_ge"] <= 1
    # The object keeps moving in the fingers: a longer wait changes the image less.
    assert rows[1]["pixel_change"] < rows[0]["pixel_change"]
    assert main(["--weights", str(weights), "--episodes", "3", "--settle-noise", "0.5"]) == 0
    assert "sd of R(s+') - R(s+)" in capsys.readouterr().out


def test_picks_replay_the_protocol_tests_and_say_where_each_learner_grasps(tmp_path,
                                                                          monkeypatch):
    import dataclasses
    import json

    import pytest

    from mixadv_ros.experiment import probe as probe_module
    from mixadv_ros.experiment.probe import PICK_BANDS, picks_table, run_checkpoints
    from mixadv_ros.experiment.protocol import PROFILES, run_object
    from mixadv_ros.learning.grasp_net import GraspNetConfig

    config = dataclasses.replace(
        PROFILES["quick"], objects=("bar",), pretrain_episodes=30, pretrain_updates=10,
        iterations=2, unclassified_iterations=1, episodes_per_iteration=3,
        updates_per_iteration=2, tests=1, test_episodes=6, label_trials=0, num_patches=16,
        map_trials=0, net=GraspNetConfig(patch_size=48), agent="person",
        learners=("baseline",), seeds=(0,), test_force_scales=(("bar", 2.0),))
    run = run_object("bar", config, tmp_path)
    names = [(name, seed) for name, seed, _ in run_checkpoints([tmp_path], "bar")]
    assert names == [("prior", 0), ("person_baseline", 0)]
    table, rows = picks_table([tmp_path], "bar")
    assert "| prior | 0 |" in table and "| person_baseline | 0 |" in table
    # Each checkpoint's test 1, replayed, gives the protocol's own post-successes.
    tested = {(t.learner, t.seed): t for t in [*(t for p in run.priors for t in p.tests),
                                               *(t for b in run.branches for t in b.tests)]}
    for row, learner in zip(rows, ("prior", "baseline"), strict=True):
        test = tested[(learner, 0)]
        assert row["lifted"] == test.pre_success
        assert sum(r["held"] for r in row["rows"]) == test.post_success
        arms = [r["lever_arm_cm"] for r in row["rows"] if r["lifted"]]
        assert all(a is not None and a >= 0 for a in arms)
        assert all(r["lever_arm_cm"] is None for r in row["rows"] if not r["lifted"])
        assert len(row["bands"]) == len(PICK_BANDS)
        if row["lifted"]:
            assert abs(sum(b["share"] for b in row["bands"]) - 1) < 1e-9
    # A run still going has no runs.json yet: its calibration file gives the test scales
    # and the paper profile the sizes (98 episodes a test).
    (tmp_path / "runs.json").unlink()
    with pytest.raises(ValueError, match="calibration"):
        picks_table([tmp_path], "bar")
    calibration = tmp_path / "calibration.yaml"
    calibration.write_text("test_force_scale:\n  bar: 2.5\n")
    seen = []

    def replay(weights, obj, seed, config, test=1):
        seen.append((weights.name, config.test_episodes, config.test_scale(obj)))
        return [{"lifted": False, "lever_arm_cm": None, "held": False}]

    monkeypatch.setattr(probe_module, "policy_picks", replay)
    assert main(["--picks", str(tmp_path), "--object", "bar", "--calibration",
                 str(calibration), "--out", str(tmp_path / "picks")]) == 0
    assert seen == [("bar_seed0_prior.safetensors", 98, 2.5),
                    ("bar_seed0_person_baseline.safetensors", 98, 2.5)]
    picks = json.loads((tmp_path / "picks" / "picks_bar.json").read_text())
    assert [p["weights"] for p in picks] == ["prior", "person_baseline"]


def test_picks_summary_bands_the_lifted_grasps_by_lever_arm():
    from mixadv_ros.experiment.probe import picks_summary

    rows = [{"lifted": False, "lever_arm_cm": None, "held": False},
            {"lifted": True, "lever_arm_cm": 1.0, "held": True},
            {"lifted": True, "lever_arm_cm": 3.0, "held": False},
            {"lifted": True, "lever_arm_cm": 7.0, "held": True},
            {"lifted": True, "lever_arm_cm": 9.0, "held": False}]
    summary = picks_summary(rows)
    assert summary["lifted"] == 4 and summary["robust_rate"] == 0.5
    assert [b["share"] for b in summary["bands"]] == [0.25, 0.25, 0.5]
    assert [b["robust_rate"] for b in summary["bands"]] == [1.0, 0.0, 0.5]


def test_picks_refuse_a_folder_that_is_not_a_protocol_run(tmp_path):
    import pytest

    with pytest.raises(SystemExit):
        main(["--picks", str(tmp_path), "--object", "bar"])


def test_probe_reads_the_hold_output_of_a_factored_net_and_refuses_it_elsewhere(tmp_path):
    import pytest

    from mixadv_ros.experiment.probe import probe
    from mixadv_ros.learning.grasp_net import GraspNetConfig

    torch.manual_seed(0)
    factored = save_checkpoint(tmp_path / "f.safetensors",
                               GraspNet(GraspNetConfig(reward_model="factored")),
                               iteration=0, learner_kind="prior", seed=0)
    runs = {}
    for head in ("reward", "hold"):
        out = tmp_path / head
        assert main(["--weights", str(factored), "--object", "bar", "--episodes", "8",
                     "--agents", "adversarial", "--label-trials", "0", "--no-null-push",
                     "--vote-head", head, "--out", str(out)]) == 0
        assert f"the net's '{head}' output" in (out / "probe.md").read_text()
        runs[head] = list(csv.DictReader(open(out / "forces.csv")))
    # The same episodes (grasps are chosen on R either way), other predictions.
    assert [r["episode"] for r in runs["reward"]] == [r["episode"] for r in runs["hold"]]
    assert [r["r_lift"] for r in runs["reward"]] != [r["r_lift"] for r in runs["hold"]]
    direct = save_checkpoint(tmp_path / "d.safetensors", GraspNet(), iteration=0,
                             learner_kind="prior", seed=0)
    with pytest.raises(ValueError, match="needs a factored net"):
        probe(direct, "bar", 2, ["adversarial"], 0, 0, tmp_path / "x", null_push=False,
              vote_head="hold")
    with pytest.raises(ValueError, match="unknown vote_head"):
        probe(factored, "bar", 2, ["adversarial"], 0, 0, tmp_path / "x", vote_head="lift")


def test_probe_passes_the_persons_help_cap_and_refuses_one_outside_0_1(tmp_path, capsys):
    import pytest

    torch.manual_seed(0)
    weights = save_checkpoint(tmp_path / "w.safetensors", GraspNet(), iteration=0,
                              learner_kind="prior", seed=0)
    out = tmp_path / "cap0"
    # help_cap 0: the person never helps, however long the lever arm.
    assert main(["--weights", str(weights), "--object", "bar", "--episodes", "10",
                 "--agents", "person", "--help-cap", "0", "--label-trials", "0",
                 "--no-null-push", "--out", str(out)]) == 0
    assert "the person's help_cap 0," in (out / "probe.md").read_text()
    rows = list(csv.DictReader(open(out / "forces.csv")))
    assert rows and {r["intent"] for r in rows} == {"adversarial"}
    with pytest.raises(SystemExit):
        main(["--weights", str(weights), "--episodes", "2", "--help-cap", "1.5"])
    assert "--help-cap takes a probability in [0, 1], got 1.5" in capsys.readouterr().err


def test_probe_passes_the_persons_attack_mode(tmp_path):
    torch.manual_seed(0)
    weights = save_checkpoint(tmp_path / "w.safetensors", GraspNet(), iteration=0,
                              learner_kind="prior", seed=0)
    out = tmp_path / "pull"
    # help_cap 0 with the pull: every force is the second hand's pull, away from the grasp.
    assert main(["--weights", str(weights), "--object", "bar", "--episodes", "40",
                 "--agents", "person", "--help-cap", "0", "--attack-mode", "pull",
                 "--label-trials", "0", "--no-null-push", "--out", str(out)]) == 0
    assert "attacks: pull," in (out / "probe.md").read_text()
    held = [r for r in csv.DictReader(open(out / "forces.csv")) if r["snatched"] == "False"]
    assert len(held) >= 2  # an untrained net lifts the bar in about one episode of ten
    assert all(float(r["lever_after_m"]) > float(r["lever_arm_m"]) + 0.02 for r in held)


def test_probe_adds_a_truth_at_the_test_scale_and_changes_nothing_else(tmp_path):
    torch.manual_seed(0)
    weights = save_checkpoint(tmp_path / "w.safetensors", GraspNet(), iteration=0,
                              learner_kind="prior", seed=0)
    runs = {}
    for name, extra in (("plain", []), ("test", ["--test-truth-scale", "4.0"])):
        out = tmp_path / name
        assert main(["--weights", str(weights), "--object", "bar", "--episodes", "12",
                     "--agents", "adversarial", "--label-trials", "2", "--no-null-push",
                     "--out", str(out), *extra]) == 0
        runs[name] = list(csv.DictReader(open(out / "forces.csv")))
    plain, test = runs["plain"], runs["test"]
    assert "test_true_label" not in plain[0] and "test_true_label" in test[0]
    # Same episodes, same training-scale truth and votes: the flag only adds columns.
    assert [{k: r[k] for k in plain[0]} for r in test] == plain
    held = [r for r in test if r["snatched"] == "False"]
    assert held
    for r in held:
        assert r["test_true_label"] in ("collaborative", "adversarial")
        if r["robustness_before"] != "nan":  # moved: both truths were measured
            assert 0.0 <= float(r["test_robustness_before"]) <= 1.0
            assert 0.0 <= float(r["test_robustness_after"]) <= 1.0
        else:
            assert r["test_robustness_before"] == "nan"
            assert r["test_true_label"] == "collaborative"
