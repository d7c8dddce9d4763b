"""The main job end to end at a tiny size: the node graph trains a baseline and a mixed
learner as processes, one after the other, then the tests and the classification probe."""

from pathlib import Path

from rosbags.rosbag2 import Reader

from mixadv_ros.learning.checkpoints import load_checkpoint
from mixadv_ros.tools.bringup import BringupConfig, run


def test_bringup_trains_both_learners_through_the_graph_and_compares_them(tmp_path: Path):
    config = BringupConfig(minutes=0.45, prior_episodes=30, prior_updates=10, tests=1,
                           test_episodes=4, episodes_per_iteration=4,
                           unclassified_iterations=1, probe_episodes=6, out=tmp_path / "run")
    assert config.learner_kinds == ("baseline", "mixed") and config.agent == "person"
    assert run(config) == 0
    out = config.out
    text = (out / "results.md").read_text()
    assert text.startswith("# mixadv_ros run: t_shape, 1 cell(s), agent person (help_cap "
                           "0.9) (helps: reseat), learners baseline, mixed")
    assert load_checkpoint(out / "prior.safetensors").config.factored  # make run's prior
    for kind in ("baseline", "mixed"):
        checkpoint = load_checkpoint(out / f"learner_{kind}.safetensors")
        assert checkpoint.learner_kind == kind and checkpoint.iteration >= 2
        assert f"| {kind} (trained) | 1 |" in text
        with Reader(out / f"bag_{kind}") as bag:
            topics = {c.topic for c in bag.connections}
            terminals = sum(1 for c, _, _ in bag.messages() if c.topic.endswith(
                ("grasp_failed", "withstood", "snatched")))
        assert {"/cell0/episode/state", "/cell0/grasp_command", "/weights"} <= topics
        assert terminals >= checkpoint.iteration * config.episodes_per_iteration
        # The monitor's line counts the cell's episodes from the bridge's diagnostics.
        assert f"- {kind}: " in text and " episodes (grasp_failed " in text
    assert "random forces at force scale 2.521, no updates" in text  # calibrated, T-shape
    assert "| prior (R^R only) | 1 |" in text
    assert "Classification probe of the mixed learner: 6 fresh episodes" in text
    assert "| adversarial |" in text and "| collaborative |" in text
    assert (out / "results.png").stat().st_size > 1000


def test_bringup_refuses_a_bad_help_setting():
    import pytest

    assert BringupConfig(help_cap=0.5, help_mode="reseat").help_mode == "reseat"
    with pytest.raises(ValueError, match="help_mode"):
        BringupConfig(help_mode="shove")
    with pytest.raises(ValueError, match="help_cap"):
        BringupConfig(help_cap=2.0)
    assert BringupConfig(attack_mode="pull").attack_mode == "pull"
    with pytest.raises(ValueError, match="attack_mode"):
        BringupConfig(attack_mode="shove")


def test_bringup_tests_at_the_calibrated_force_scale_unless_told_otherwise(monkeypatch,
                                                                          tmp_path):
    """The tests' forces: the protocol's calibrated scale (config/experiment.yaml), so that
    they separate policies on every object (at its training scale the T-shape's prior
    scores about 0.97); a given scale wins; an unlisted object is tested at its own
    force_scale; without a source tree the installed share's calibration is read (a
    colcon install); a bad scale is refused."""
    import pytest

    from mixadv_ros import paths
    from mixadv_ros.cell.objects import resolve_object
    from mixadv_ros.experiment import protocol

    calibrated = dict(protocol.load_test_force_scales())
    for obj in ("t_shape", "bar", "round_nut"):
        assert BringupConfig(object=obj).test_scale == calibrated[obj]
    assert BringupConfig(object="t_shape").test_scale != resolve_object("t_shape").force_scale
    assert BringupConfig(object="t_shape", test_force_scale=1.3).test_scale == 1.3
    # An install without the source tree: the share directory's config/experiment.yaml.
    (tmp_path / "config").mkdir()
    (tmp_path / "config" / "experiment.yaml").write_text("test_force_scale:\n  t_shape: 2.25\n")
    monkeypatch.setattr(protocol, "CALIBRATION_FILE", tmp_path / "no_source_tree.yaml")
    monkeypatch.setattr(paths, "share_dir", lambda: tmp_path)
    assert protocol.installed_calibration_file() == tmp_path / "config" / "experiment.yaml"
    assert BringupConfig(object="t_shape").test_scale == 2.25
    # Neither: the object's own force_scale.
    (tmp_path / "config" / "experiment.yaml").unlink()
    assert protocol.installed_calibration_file() is None
    assert BringupConfig(object="t_shape").test_scale == resolve_object("t_shape").force_scale
    monkeypatch.setattr(protocol, "installed_calibration_file", lambda: tmp_path / "x.yaml")
    monkeypatch.setattr(protocol, "load_test_force_scales", lambda path: (("bar", 1.7),))
    assert BringupConfig(object="t_shape").test_scale == resolve_object("t_shape").force_scale
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="test_force_scale"):
            BringupConfig(test_force_scale=bad)


def test_bringup_refuses_a_patch_its_prior_or_the_net_cannot_take(tmp_path, capsys):
    import pytest

    from mixadv_ros.learning.checkpoints import save_checkpoint
    from mixadv_ros.learning.run import initial_net
    from mixadv_ros.tools.bringup import main

    assert BringupConfig(patch_size=128).patch_size == 128
    with pytest.raises(ValueError, match="does not fit the net"):
        BringupConfig(patch_size=100)
    prior = tmp_path / "prior.safetensors"
    save_checkpoint(prior, initial_net("", 0), iteration=0, learner_kind="prior", seed=0)
    assert main(["--prior", str(prior), "--patch-size", "128", "--out",
                 str(tmp_path / "run")]) == 1
    assert (f"--prior: {prior}: a net of 64 px patches, but patch_size is 128"
            in capsys.readouterr().err)
    assert not (tmp_path / "run").exists()  # refused before anything started
    # A pooled input: a size the pool must divide, and a prior of another pool refused.
    assert BringupConfig(patch_size=128, input_pool=2).input_pool == 2
    with pytest.raises(ValueError, match="not a multiple of input_pool"):
        BringupConfig(patch_size=128, input_pool=3)
    assert main(["--prior", str(prior), "--input-pool", "2", "--out",
                 str(tmp_path / "run")]) == 1
    assert (f"--prior: {prior}: a net of input_pool 1, but input_pool is 2"
            in capsys.readouterr().err)
    assert not (tmp_path / "run").exists()
    # A factored R: named, and a prior of the other model refused.
    assert BringupConfig(reward_model="factored").reward_model == "factored"
    with pytest.raises(ValueError, match="reward_model"):
        BringupConfig(reward_model="product")
    assert main(["--prior", str(prior), "--reward-model", "factored", "--out",
                 str(tmp_path / "run")]) == 1
    assert (f"--prior: {prior}: a net of reward_model 'direct', but reward_model is "
            "'factored'" in capsys.readouterr().err)
    assert not (tmp_path / "run").exists()
