"""Ground-truth robustness maps (paper Fig. 3)."""

import numpy as np
import pytest

from mixadv_ros.cell import ObjectPose
from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.cell.robustness import MapConfig, compute_map, interpolate_grid

POSE = ObjectPose(0.0, 0.0, 0.0, 0.0)


def test_small_map_has_structure_and_does_not_depend_on_worker_count():
    config = MapConfig(grid_step=20, trials=4, seed=3)
    one = compute_map("bar", POSE, config, workers=1, progress=False)
    two = compute_map("bar", POSE, config, workers=2, progress=False)
    assert np.array_equal(one.grid_scores, two.grid_scores)
    scores = one.grid_scores
    assert scores.shape == (15, 15)
    assert set(np.unique(scores * 8)) <= set(range(9))  # means of 4 scores in {0, .5, 1}
    assert scores.max() > 0.4  # grasps on the bar lift it ...
    assert scores[0].max() == 0.0 and scores[:, 0].max() == 0.0  # ... grasps on the table fail
    assert one.dense.shape == (285, 285)


def test_map_is_higher_at_the_bars_centre_than_at_its_ends():
    config = MapConfig(grid_step=10, trials=8, seed=0)
    result = compute_map("bar", POSE, config, workers=2, progress=False)
    row = result.grid_scores[14]  # v = 140 px: the bar's axis (image centre is 142)
    centre = row[13:16].mean()
    ends = np.r_[row[6:8], row[20:22]].mean()
    assert centre > ends + 0.1, (centre, ends)


def test_interpolation_passes_through_the_grid_points():
    grid = np.arange(0, 30, 10, dtype=float)
    scores = np.array([[0.0, 1.0, 0.5], [0.5, 0.5, 0.0], [1.0, 0.0, 0.25]])
    dense = interpolate_grid(grid, grid, scores, 30)
    assert dense[10, 20] == pytest.approx(0.0) and dense[0, 10] == pytest.approx(1.0)
    assert dense[0, 5] == pytest.approx(0.5)
    assert dense[29, 29] == pytest.approx(0.25)


def test_bad_map_parameters():
    with pytest.raises(ValueError, match="grid_step"):
        MapConfig(grid_step=0)
    with pytest.raises(ValueError, match="low <= high"):
        ForceRange(low=3.0, high=1.0)
    with pytest.raises(ValueError, match="unknown object"):
        compute_map("teapot", POSE, MapConfig(grid_step=100, trials=1), progress=False)
