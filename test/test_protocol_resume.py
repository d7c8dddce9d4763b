"""A protocol run cut off anywhere — between jobs, in a prior's updates, while a learner
trains — and resumed gives the numbers of the same run uninterrupted; and so does one run
in two worker processes. Every test compares with one uninterrupted run (``whole``)."""

import dataclasses
import json
import logging
import shutil

import pytest
import torch
from test_protocol import TINY, _numbers

from mixadv_ros.experiment import protocol
from mixadv_ros.experiment.protocol import Setting, run_experiment
from mixadv_ros.learning.algorithm import Learner
from mixadv_ros.learning.checkpoints import load_checkpoint

# M = 5: with TINY's 3 the branches of seed 0 meet no force (nothing lifted), and the
# forces (the mixed learner's vote) are what two branches running side by side differ in.
CONFIG = dataclasses.replace(TINY, seeds=(0,), map_trials=0, pretrain_episodes=60,
                             pretrain_updates=30, episodes_per_iteration=5)
SETTINGS = (Setting("person", "person", 0.5, ("bar",), ("mixed", "baseline")),)
CHUNK = 10  # the prior's 30 updates in 3 chunks, so that a prior can be cut between two


def _stopping(original, counted, at, seen):
    """``original`` that records ``counted(*args)`` in ``seen`` where it is not None, and
    raises "stopped" when that is ``at`` (a run cut off there)."""
    def wrapped(*args, **kwargs):
        key = counted(*args, **kwargs)
        if key is not None:
            seen.append(key)
            if key == at:
                raise RuntimeError("stopped")
        return original(*args, **kwargs)
    return wrapped


@pytest.fixture(autouse=True)
def _chunks(monkeypatch):
    monkeypatch.setattr(protocol, "PRIOR_UPDATE_CHUNK", CHUNK)


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    """The run uninterrupted, in one worker process, keeping nothing: (run, its folder)."""
    out = tmp_path_factory.mktemp("whole")
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(protocol, "PRIOR_UPDATE_CHUNK", CHUNK)
        run = run_experiment(CONFIG, out, workers=1, settings=SETTINGS, report=False,
                             keep_seconds=None)
    assert _numbers(run)[1], "no force was recorded"
    return run, out


def test_the_same_seed_gives_the_same_numbers_in_one_or_two_worker_processes(tmp_path, whole):
    second = run_experiment(CONFIG, tmp_path, workers=2, settings=SETTINGS, report=False)
    assert _numbers(whole[0]) == _numbers(second)


def test_an_interrupted_run_resumes_without_rerunning_its_finished_learners(
        tmp_path, monkeypatch, caplog, whole):
    config, settings = CONFIG, SETTINGS
    whole, whole_dir = whole
    # Cut off after the mixed learner: progress.json holds the prior and that learner.
    cut = tmp_path / "cut"
    cut.mkdir()
    data = json.loads((whole_dir / "progress.json").read_text())
    data["branches"] = [b for b in data["branches"] if b["learner"] == "mixed"]
    (cut / "progress.json").write_text(json.dumps(data))
    branches = []
    branch_job = protocol.branch_job

    def counted(stage, setting, variant, *args):
        branches.append(variant)
        return branch_job(stage, setting, variant, *args)

    monkeypatch.setattr(protocol, "branch_job", counted)
    resumed = run_experiment(config, cut, workers=1, settings=settings, report=False,
                             resume=True)
    assert branches == ["baseline"]
    assert len(resumed.priors) == 1
    assert _numbers(resumed) == _numbers(whole)
    assert resumed.wall_seconds > data["wall_seconds"]
    # A finished run resumed runs nothing and keeps every row.
    again = run_experiment(config, cut, workers=1, settings=settings, report=False,
                           resume=True)
    assert branches == ["baseline"] and _numbers(again) == _numbers(whole)
    assert (cut / "runs.json").is_file()
    # A finished run keeps no shared iterations on disk.
    assert not list((whole_dir / "stages").iterdir())

    # Stopped by a failing branch: the shared iterations stay on disk, and the resumed
    # run forks the branches left from them without the prior or the shared stage.
    def failing(stage, setting, variant, *args):
        if variant == "baseline":
            raise RuntimeError("stopped")
        return branch_job(stage, setting, variant, *args)

    stop = tmp_path / "stop"
    monkeypatch.setattr(protocol, "branch_job", failing)
    with pytest.raises(RuntimeError, match="stopped"):
        run_experiment(config, stop, workers=1, settings=settings, report=False)
    kept = sorted(p.name for p in (stop / "stages").iterdir())
    assert kept == [f"bar_seed0_person{suffix}" for suffix in
                    (".data.safetensors", ".json", ".pending.safetensors", ".safetensors")]
    finished = {b["learner"] for b in json.loads((stop / "progress.json").read_text())
                ["branches"]}
    assert "baseline" not in finished
    broken = tmp_path / "broken"
    shutil.copytree(stop, broken)
    stages = []

    def counting(job):
        def counted_job(*args):
            stages.append(job.__name__)
            return job(*args)
        return counted_job

    branches.clear()
    monkeypatch.setattr(protocol, "branch_job", counted)
    monkeypatch.setattr(protocol, "prior_job", counting(protocol.prior_job))
    monkeypatch.setattr(protocol, "shared_job", counting(protocol.shared_job))
    resumed = run_experiment(config, stop, workers=1, settings=settings, report=False,
                             resume=True)
    assert stages == [] and sorted(branches) == sorted({"mixed", "baseline"} - finished)
    assert _numbers(resumed) == _numbers(whole)
    assert not list((stop / "stages").iterdir())
    # A kept stage that is corrupt is named in the log and played again, to the same end.
    data_file = broken / "stages" / "bar_seed0_person.data.safetensors"
    data_file.write_bytes(data_file.read_bytes()[:100])
    with caplog.at_level(logging.WARNING, logger="mixadv_ros.experiment.protocol"):
        replayed = run_experiment(config, broken, workers=1, settings=settings, report=False,
                                  resume=True)
    assert stages == ["prior_job", "shared_job"]
    assert any(str(data_file) in r.getMessage() and "played again" in r.getMessage()
               for r in caplog.records)
    assert _numbers(replayed) == _numbers(whole)
    # A run started afresh in a folder removes the stages an earlier run kept there.
    for suffix in (".json", ".safetensors", ".data.safetensors"):
        (stop / "stages" / f"bar_seed0_person{suffix}").write_text("earlier")
    save_stage = protocol.save_stage
    monkeypatch.setattr(protocol, "save_stage", lambda *args: None)
    monkeypatch.setattr(protocol, "branch_job", failing)
    with pytest.raises(RuntimeError, match="stopped"):
        run_experiment(config, stop, workers=1, settings=settings, report=False)
    assert not list((stop / "stages").iterdir())
    monkeypatch.setattr(protocol, "save_stage", save_stage)


def test_a_learner_cut_off_while_it_trains_goes_on_from_its_kept_state(
        tmp_path, monkeypatch, caplog, whole):
    config, settings = CONFIG, SETTINGS
    whole = whole[0]
    train_iteration, calls = protocol.train_iteration, []

    def cut_at(iteration):  # counts the mixed learner's iterations after the fork
        return _stopping(train_iteration, lambda learner, *args: learner.iteration
                         if learner.config.kind == "mixed" and learner.iteration >= 1
                         else None, iteration, calls)

    # Kept after every iteration (0 s); the mixed learner is stopped in its second.
    cut = tmp_path / "cut"
    monkeypatch.setattr(protocol, "train_iteration", cut_at(2))
    with pytest.raises(RuntimeError, match="stopped"):
        run_experiment(config, cut, workers=1, settings=settings, report=False,
                       keep_seconds=0.0)
    kept = json.loads((cut / "stages" / "bar_seed0_person_mixed.json").read_text())
    assert kept["iteration"] == 2 and kept["seconds"]["train"] > 0
    broken = tmp_path / "broken"
    shutil.copytree(cut, broken)
    calls.clear()
    monkeypatch.setattr(protocol, "train_iteration", cut_at(None))
    with caplog.at_level(logging.INFO, logger="mixadv_ros.experiment.protocol"):
        resumed = run_experiment(config, cut, workers=1, settings=settings, report=False,
                                 resume=True, keep_seconds=0.0)
    assert calls == [2]  # only the iteration it had left
    assert any("mixed: goes on from its state kept at iteration 2" in r.getMessage()
               for r in caplog.records)
    assert _numbers(resumed) == _numbers(whole)
    assert not list((cut / "stages").iterdir())
    # A kept state that is corrupt is named in the log; the learner starts from the fork.
    data_file = broken / "stages" / "bar_seed0_person_mixed.data.safetensors"
    data_file.write_bytes(data_file.read_bytes()[:100])
    calls.clear()
    with caplog.at_level(logging.WARNING, logger="mixadv_ros.experiment.protocol"):
        replayed = run_experiment(config, broken, workers=1, settings=settings, report=False,
                                  resume=True, keep_seconds=0.0)
    assert calls == [1, 2]
    assert any(str(data_file) in r.getMessage() and "starts again from the fork" in
               r.getMessage() for r in caplog.records)
    assert _numbers(replayed) == _numbers(whole)


def test_a_prior_cut_off_in_its_updates_goes_on_from_its_kept_learner(tmp_path, monkeypatch,
                                                                      caplog, whole):
    whole, whole_dir = whole
    update, chunks = Learner.update, []

    def cut_at(k):  # counts the chunks of the prior's updates
        return _stopping(update, lambda self, steps=None: self.iteration
                         if steps == CHUNK else None, k, chunks)

    cut = tmp_path / "cut"
    monkeypatch.setattr(Learner, "update", cut_at(2))
    with pytest.raises(RuntimeError, match="stopped"):
        run_experiment(CONFIG, cut, workers=1, settings=SETTINGS, report=False,
                       keep_seconds=0.0)
    assert json.loads((cut / "stages" / "bar_seed0_prior.json").read_text())["iteration"] == 2
    chunks.clear()
    monkeypatch.setattr(Learner, "update", cut_at(None))
    with caplog.at_level(logging.INFO, logger="mixadv_ros.experiment.protocol"):
        resumed = run_experiment(CONFIG, cut, workers=1, settings=SETTINGS, report=False,
                                 resume=True, keep_seconds=0.0)
    assert chunks == [2]  # only the chunk it had left, and no random grasps again
    assert any("the prior goes on from its learner kept after 2 of 3 chunks" in r.getMessage()
               for r in caplog.records)
    assert _numbers(resumed) == _numbers(whole)
    assert resumed.priors[0].lifted == whole.priors[0].lifted
    assert not list((cut / "stages").iterdir())
    for name in ("prior", "person_mixed", "person_baseline"):
        a = load_checkpoint(cut / f"bar_seed0_{name}.safetensors").build_net().state_dict()
        b = load_checkpoint(whole_dir / f"bar_seed0_{name}.safetensors").build_net().state_dict()
        assert all(torch.equal(a[key], b[key]) for key in a), name
