"""A protocol stage kept on disk comes back as it was, or is refused with a reason."""

import dataclasses
import json

import numpy as np
import pytest
import torch

from mixadv_ros.experiment.stages import (
    StageError,
    StageState,
    load_stage,
    remove_stage,
    save_stage,
    stage_paths,
)
from mixadv_ros.learning.algorithm import Learner, LearnerConfig
from mixadv_ros.learning.checkpoints import save_checkpoint
from mixadv_ros.learning.grasp_net import GraspNet, GraspNetConfig
from mixadv_ros.seeding import EpisodeStreams

NET = GraspNetConfig(patch_size=32)
CONFIG = LearnerConfig(kind="baseline", seed=3, unclassified_iterations=2,
                       updates_per_iteration=2, batch_size=4)


def _stage() -> StageState:
    torch.manual_seed(0)
    learner = Learner(GraspNet(NET), CONFIG)
    rng = np.random.default_rng(0)
    for i in range(12):
        learner.data.add(rng.integers(0, 255, (32, 32, 3), dtype=np.uint8), i % 18, i % 2)
    for _ in range(2):
        learner.update()
    streams = EpisodeStreams.from_seed([3, 1])
    for role in EpisodeStreams.ROLES:
        getattr(streams, role).random(5)  # the streams are part-way through
    return StageState("bar", 3, learner, streams, {"episode": 57, "failed": True})


def test_a_kept_stage_comes_back_as_it_was_and_goes_on_the_same(tmp_path):
    stage, path = _stage(), tmp_path / "stages" / "bar_seed3_person.safetensors"
    prior = tmp_path / "prior.safetensors"
    save_checkpoint(prior, stage.learner.net, iteration=0, learner_kind="prior", seed=3)
    save_stage(path, stage, {"shared": 12.5})
    assert all(p.is_file() for p in stage_paths(path))
    back, seconds = load_stage(path, "bar", 3, CONFIG, stage.learner.iteration, NET,
                                vote_net=prior)
    assert seconds == {"shared": 12.5} and back.state == {"episode": 57, "failed": True}
    for role in EpisodeStreams.ROLES:
        assert getattr(back.streams, role).random() == getattr(stage.streams, role).random()
    assert back.learner.vote_net is not None
    assert dataclasses.asdict(back.learner.stats) == dataclasses.asdict(stage.learner.stats)
    # Forked and updated, the kept stage's learner and the original take the same step.
    a, b = stage.learner.fork("mixed"), back.learner.fork("mixed")
    a.update()
    b.update()
    for (name, x), (_, y) in zip(a.net.state_dict().items(), b.net.state_dict().items(),
                                 strict=True):
        assert torch.equal(x, y), name
    remove_stage(path)
    assert not any(p.exists() for p in stage_paths(path))


def test_a_stage_that_is_not_the_one_asked_for_or_is_broken_is_refused(tmp_path):
    stage, path = _stage(), tmp_path / "bar_seed3_person.safetensors"
    save_stage(path, stage, {})
    iteration = stage.learner.iteration
    with pytest.raises(StageError, match="not of 'bar' seed 4"):
        load_stage(path, "bar", 4, CONFIG, iteration, NET)
    with pytest.raises(StageError, match="at iteration 2, not of 'bar' seed 3 at iteration 5"):
        load_stage(path, "bar", 3, CONFIG, 5, NET)
    with pytest.raises(StageError, match="another learner config"):
        load_stage(path, "bar", 3, dataclasses.replace(CONFIG, lifted_views=True), iteration, NET)
    with pytest.raises(StageError, match="a net of .*patch_size=48"):
        load_stage(path, "bar", 3, CONFIG, iteration, GraspNetConfig(patch_size=48))
    sidecar = path.with_suffix(".json")
    record = json.loads(sidecar.read_text())
    record["streams"]["agent"]["bit_generator"] = "MT19937"
    sidecar.write_text(json.dumps(record))
    with pytest.raises(StageError, match="malformed entry.*not a PCG64 state"):
        load_stage(path, "bar", 3, CONFIG, iteration, NET)
    sidecar.write_text(json.dumps({"format": "something else"}))
    with pytest.raises(StageError, match="not a protocol stage"):
        load_stage(path, "bar", 3, CONFIG, iteration, NET)
    sidecar.write_text("{")
    with pytest.raises(StageError, match="not readable JSON"):
        load_stage(path, "bar", 3, CONFIG, iteration, NET)
    save_stage(path, stage, {})
    path.write_bytes(b"not safetensors")
    with pytest.raises(StageError, match=str(path)):
        load_stage(path, "bar", 3, CONFIG, iteration, NET)
    sidecar.unlink()
    with pytest.raises(StageError, match="not written whole"):
        load_stage(path, "bar", 3, CONFIG, iteration, NET)


def test_a_branchs_kept_state_comes_back_with_its_force_records_at_an_iteration_of_a_range(
        tmp_path):
    stage, path = _stage(), tmp_path / "bar_seed3_person_mixed.safetensors"
    rows = [{"object": "bar", "iteration": 2, "predicted_before": float("nan")},
            {"object": "bar", "iteration": 2, "predicted_before": 0.25}]
    save_stage(path, dataclasses.replace(stage, forces=rows), {"train": 3.0})
    back, seconds = load_stage(path, "bar", 3, CONFIG, range(1, 6), NET)
    assert back.learner.iteration == 2 and seconds == {"train": 3.0}
    assert back.forces[1] == rows[1] and np.isnan(back.forces[0]["predicted_before"])
    with pytest.raises(StageError, match="at iteration 2, not of 'bar' seed 3 at an iteration "
                                         r"in 3\.\.5"):
        load_stage(path, "bar", 3, CONFIG, range(3, 6), NET)
    record = json.loads(path.with_suffix(".json").read_text())
    record["forces"] = ["not a record"]
    path.with_suffix(".json").write_text(json.dumps(record))
    with pytest.raises(StageError, match="malformed entry.*forces"):
        load_stage(path, "bar", 3, CONFIG, range(1, 6), NET)
