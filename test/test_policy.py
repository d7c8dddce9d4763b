"""Grasp policy: object-biased sampling, greedy argmax, exploration, predicted reward."""

import math

import numpy as np
import pytest
import torch

from mixadv_ros.learning.grasp_net import GraspNet, extract_patches
from mixadv_ros.learning.policy import (
    CandidateMode,
    ExplorationRule,
    Grasp,
    GraspPolicy,
    GraspPolicyConfig,
    SamplingMode,
    dilate,
    foreground_mask,
    sample_centres,
    table_colour,
)

TABLE = (120, 110, 100)
OBJECT_ROWS, OBJECT_COLS = slice(100, 140), slice(80, 200)


@pytest.fixture(scope="module")
def net() -> GraspNet:
    torch.manual_seed(0)
    return GraspNet()


@pytest.fixture()
def scene() -> np.ndarray:
    image = np.full((285, 285, 3), TABLE, dtype=np.uint8)
    image[OBJECT_ROWS, OBJECT_COLS] = (200, 30, 30)
    return image


def test_table_colour_and_foreground_mask(scene: np.ndarray) -> None:
    assert tuple(table_colour(scene)) == TABLE
    expected = np.zeros(scene.shape[:2], dtype=bool)
    expected[OBJECT_ROWS, OBJECT_COLS] = True
    np.testing.assert_array_equal(foreground_mask(scene), expected)
    shaded = scene.copy()
    shaded[:50, :50] += 10  # mild shading of the table stays table
    np.testing.assert_array_equal(foreground_mask(shaded, tolerance=30), expected)


def test_table_colour_and_mask_match_the_plain_formulas() -> None:
    def plain_table_colour(image):
        border = np.concatenate([image[0], image[-1], image[:, 0], image[:, -1]])
        colours, counts = np.unique(border, axis=0, return_counts=True)
        return colours[np.argmax(counts)]  # the first of the most frequent on ties

    rng = np.random.default_rng(0)
    for k in range(40):
        # Few levels: many ties between border colours; many levels: all distinct.
        image = ((rng.integers(0, 4, (30, 33, 3)) * 60).astype(np.uint8) if k % 2 else
                 rng.integers(0, 256, (21, 25, 3), dtype=np.uint8))
        table = plain_table_colour(image)
        np.testing.assert_array_equal(table_colour(image), table)
        for tolerance in (0, 30, 255):
            expected = np.abs(image.astype(np.int16) - table.astype(np.int16)).max(axis=2)
            np.testing.assert_array_equal(foreground_mask(image, tolerance),
                                          expected > tolerance)


@pytest.mark.parametrize("radius", [1, 2, 3, 8, 13, 50])
def test_dilate_equals_a_square_binary_dilation(radius: int) -> None:
    from scipy.ndimage import binary_dilation

    rng = np.random.default_rng(radius)
    square = np.ones((2 * radius + 1, 2 * radius + 1), dtype=bool)
    for _ in range(10):
        mask = rng.random((int(rng.integers(1, 45)), int(rng.integers(1, 45)))) < 0.04
        np.testing.assert_array_equal(dilate(mask, radius),
                                      binary_dilation(mask, structure=square))


def test_dilate_grows_by_radius() -> None:
    mask = np.zeros((9, 9), dtype=bool)
    mask[4, 4] = True
    grown = dilate(mask, 2)
    assert grown.sum() == 25 and grown[2:7, 2:7].all()


def test_object_sampling_lands_on_or_near_object(scene: np.ndarray) -> None:
    centres = sample_centres(scene, 2000, np.random.default_rng(1), SamplingMode.OBJECT, 30, 8)
    u, v = centres[:, 0], centres[:, 1]
    assert u.min() >= 80 - 8 and u.max() <= 199 + 8
    assert v.min() >= 100 - 8 and v.max() <= 139 + 8
    uniform = sample_centres(scene, 2000, np.random.default_rng(1), SamplingMode.UNIFORM)
    assert uniform[:, 0].min() < 40 and uniform[:, 1].max() > 245


def test_object_sampling_falls_back_to_uniform_on_empty_table() -> None:
    empty = np.full((64, 64, 3), TABLE, dtype=np.uint8)
    centres = sample_centres(empty, 500, np.random.default_rng(0), "object")
    assert centres.shape == (500, 2) and centres.min() >= 0 and centres.max() <= 63


def test_sampling_is_seeded(scene: np.ndarray) -> None:
    first = sample_centres(scene, 128, np.random.default_rng(7))
    np.testing.assert_array_equal(first, sample_centres(scene, 128, np.random.default_rng(7)))


def test_policy_picks_argmax_of_score_matrix(net: GraspNet, scene: np.ndarray) -> None:
    # The paper's patch mode (the default, sampled_dense, is checked against it in
    # test_dense_planner.py and below).
    policy = GraspPolicy(net, GraspPolicyConfig(exploration=ExplorationRule.OFF,
                                                candidates="sampled"))
    grasp = policy.act(scene, np.random.default_rng(3))
    # act() draws its Ng centres first, so the same seed reproduces the candidates.
    centres = sample_centres(scene, 128, np.random.default_rng(3))
    scores = net.predict(extract_patches(scene, centres, net.patch_size))
    patch, angle = np.unravel_index(np.argmax(scores), scores.shape)
    assert (grasp.u, grasp.v) == tuple(float(c) for c in centres[patch])
    assert grasp.angle_index == angle and grasp.theta == pytest.approx(angle * math.pi / 18)
    assert grasp.probability == pytest.approx(scores.max())
    assert not grasp.explored


def test_select_uses_the_designed_maximum(net: GraspNet) -> None:
    policy = GraspPolicy(net)
    centres = np.array([[10, 20], [30, 40], [50, 60]])
    scores = np.full((3, 18), 0.2, dtype=np.float32)
    scores[1, 7] = 0.9
    scores[2, 3] = 0.8
    grasp = policy.select(centres, scores)
    assert (grasp.u, grasp.v, grasp.angle_index) == (30.0, 40.0, 7)
    with pytest.raises(ValueError, match="scores must be"):
        policy.select(centres, scores[:, :17])


def test_exploration_after_failure_gives_seeded_random_grasp(
    net: GraspNet, scene: np.ndarray
) -> None:
    policy = GraspPolicy(net)  # default: explore after a failed pick-up
    greedy = policy.act(scene, np.random.default_rng(5))
    assert not greedy.explored
    explored = [policy.act(scene, np.random.default_rng(seed), True) for seed in range(20)]
    assert all(grasp.explored for grasp in explored)
    assert explored[0] == policy.act(scene, np.random.default_rng(0), previous_failed=True)
    assert len({grasp.angle_index for grasp in explored}) > 8  # uniform over 18 bins
    assert len({(grasp.u, grasp.v) for grasp in explored}) > 15
    assert any(grasp.angle_index != greedy.angle_index for grasp in explored)
    for grasp in explored:  # exploratory centres are drawn like the candidates
        assert 72 <= grasp.u <= 207 and 92 <= grasp.v <= 147


def test_exploration_off_and_epsilon(net: GraspNet, scene: np.ndarray) -> None:
    greedy = GraspPolicy(net, GraspPolicyConfig(exploration="off"))
    assert not greedy.act(scene, np.random.default_rng(0), previous_failed=True).explored
    always = GraspPolicy(net, GraspPolicyConfig(exploration="epsilon", epsilon=1.0))
    assert always.act(scene, np.random.default_rng(0)).explored
    never = GraspPolicy(net, GraspPolicyConfig(exploration="epsilon", epsilon=0.0))
    assert not never.act(scene, np.random.default_rng(0), previous_failed=True).explored


def test_dense_candidates_pick_best_grid_point_on_object(net: GraspNet, scene: np.ndarray) -> None:
    policy = GraspPolicy(net, GraspPolicyConfig(candidates=CandidateMode.DENSE))
    grasp = policy.act(scene, np.random.default_rng(0))
    scores = net.dense_scores(scene)
    us, vs = net.dense_centres(285, 285)
    on_object = dilate(foreground_mask(scene), 8)[np.ix_(vs, us)]
    masked = np.where(on_object[None], scores, -np.inf)
    angle, row, col = np.unravel_index(np.argmax(masked), masked.shape)
    assert (grasp.u, grasp.v, grasp.angle_index) == (us[col], vs[row], angle)
    assert grasp.probability == pytest.approx(scores[angle, row, col])


@pytest.mark.parametrize("seed", range(6))
def test_sampled_dense_chooses_what_patch_mode_chooses_on_grid_centres(
    net: GraspNet, seed: int
) -> None:
    # A textured object on a textured table: many distinct scores to choose among.
    rng = np.random.default_rng(100 + seed)
    image = rng.integers(90, 130, (285, 285, 3), dtype=np.uint8)
    image[0, :], image[-1, :], image[:, 0], image[:, -1] = TABLE, TABLE, TABLE, TABLE
    image[60 + seed * 10: 200, 40: 250 - seed * 15] = rng.integers(
        150, 256, (140 - seed * 10, 210 - seed * 15, 3), dtype=np.uint8)
    patch = GraspPolicy(net, GraspPolicyConfig(exploration="off"))
    dense = GraspPolicy(net, GraspPolicyConfig(exploration="off", candidates="sampled_dense"))
    patch_rng, dense_rng = np.random.default_rng(seed), np.random.default_rng(seed)
    grasp = dense.act(image, dense_rng)
    centres = net.snap_to_grid(patch._sample(image, 128, patch_rng), 285, 285)
    expected = patch.select(centres, patch.score(image, centres))
    assert (grasp.u, grasp.v, grasp.angle_index) == (expected.u, expected.v,
                                                     expected.angle_index)
    assert grasp.probability == pytest.approx(expected.probability, abs=1e-5)
    assert grasp.u % 8 == 0 and grasp.v % 8 == 0
    # The same random numbers were drawn: the episode streams stay in step.
    assert dense_rng.random() == patch_rng.random()


def test_dense_candidates_on_an_empty_table_score_the_whole_grid(net: GraspNet) -> None:
    table = np.full((100, 90, 3), TABLE, dtype=np.uint8)
    table[40:60, 30:50] = (121, 111, 101)  # within the table tolerance: no object
    grasp = GraspPolicy(net, GraspPolicyConfig(candidates="dense")).act(
        table, np.random.default_rng(0))
    scores = net.dense_scores(table)
    angle, row, col = np.unravel_index(np.argmax(scores), scores.shape)
    assert (grasp.u, grasp.v, grasp.angle_index) == (col * 8, row * 8, angle)


def test_predict_reward_uses_nearest_angle_bin(net: GraspNet, scene: np.ndarray) -> None:
    policy = GraspPolicy(net)
    probabilities = net.predict(
        extract_patches(scene, np.array([[150, 120]]), net.patch_size))[0]
    step = math.pi / 18
    for theta, k in [(5 * step + 0.02, 5), (math.pi - 0.01, 0), (-2 * step, 16)]:
        expected = 2.0 * probabilities[k] - 1.0
        assert policy.predict_reward(scene, (150.3, 119.8, theta)) == pytest.approx(expected)
    grasp = Grasp(150.0, 120.0, 5 * step, 5, 0.0, False)
    assert policy.predict_reward(scene, grasp) == pytest.approx(2.0 * probabilities[5] - 1.0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"num_patches": 0}, "num_patches"),
        ({"epsilon": 1.5}, "epsilon"),
        ({"sampling": "everywhere"}, "sampling must be one of"),
    ],
)
def test_policy_config_refuses_bad_values(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        GraspPolicyConfig(**kwargs)


def test_policy_refuses_bad_image_and_rng(net: GraspNet, scene: np.ndarray) -> None:
    policy = GraspPolicy(net)
    with pytest.raises(ValueError, match="uint8 H x W x 3"):
        policy.act(scene.astype(np.float32), np.random.default_rng(0))
    with pytest.raises(TypeError, match=r"numpy\.random\.Generator"):
        policy.act(scene, 0)
