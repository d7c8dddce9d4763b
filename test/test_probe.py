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
