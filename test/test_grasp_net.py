"""Grasp CNN: config validation, patch extraction, and dense mode == patch mode."""

import math

import numpy as np
import pytest
import torch

from mixadv_ros.learning.grasp_net import (
    GraspNet,
    GraspNetConfig,
    configure_cpu,
    extract_patches,
    grasp_angles,
    nearest_angle_index,
    preprocess,
)


@pytest.fixture(scope="module")
def net() -> GraspNet:
    torch.manual_seed(0)
    return GraspNet()


def _random_image(height: int, width: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (height, width, 3), dtype=np.uint8)


def _grid_centres(net: GraspNet, image: np.ndarray) -> np.ndarray:
    us, vs = net.dense_centres(*image.shape[:2])
    grid_u, grid_v = np.meshgrid(us, vs)  # (Hc, Wc), row-major like the dense output
    return np.stack([grid_u.ravel(), grid_v.ravel()], axis=1)


def test_default_config_geometry() -> None:
    config = GraspNetConfig()
    assert (config.patch_size, config.num_angles, config.stride) == (64, 18, 8)
    assert config.feature_size == 6
    assert GraspNetConfig.from_dict(config.to_dict()) == config


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"patch_size": 47}, "pool1 needs an even size"),
        ({"patch_size": 0}, "patch_size must be a positive int"),
        ({"num_angles": 0}, "num_angles"),
        ({"conv_kernel_sizes": (5, 3)}, "one kernel per stage"),
        ({"conv_channels": [16, 32, 64]}, "conv_channels must be a tuple"),
        ({"dropout": 1.0}, "dropout"),
        ({"patch_size": 128, "input_pool": 0}, "input_pool must be a positive int"),
        ({"patch_size": 130, "input_pool": 4}, "not a multiple of input_pool"),
    ],
)
def test_config_refuses_bad_values(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        GraspNetConfig(**kwargs)


def test_a_pooled_input_sees_a_wider_patch_at_the_small_net_s_cost() -> None:
    """``input_pool`` 2: a 128 px patch averaged to 64 px before conv1, so the net's
    layers (and weights) are those of the 64 px net, the dense grid twice as coarse."""
    wide = GraspNetConfig(patch_size=128, input_pool=2)
    assert (wide.stride, wide.feature_size) == (16, GraspNetConfig().feature_size)
    shapes = {k: v.shape for k, v in GraspNet(wide).state_dict().items()}
    assert shapes == {k: v.shape for k, v in GraspNet().state_dict().items()}
    torch.manual_seed(0)
    net = GraspNet(wide)
    patches = _random_image(128 * 2, 128, seed=5).reshape(2, 128, 128, 3)
    pooled = torch.nn.functional.avg_pool2d(preprocess(patches), 2)
    with torch.no_grad():
        by_hand = net.classifier(net.features[1:](pooled)).flatten(1)
    np.testing.assert_allclose(net.predict(patches), torch.sigmoid(by_hand).numpy(), atol=1e-6)
    # Checkpoints written before the key existed read as input_pool 1.
    old = {k: v for k, v in GraspNetConfig().to_dict().items() if k != "input_pool"}
    assert GraspNetConfig.from_dict(old) == GraspNetConfig()
    assert GraspNetConfig.from_dict(wide.to_dict()) == wide
    # resized: 0 keeps a field; a view the net cannot take is refused.
    assert GraspNetConfig().resized() == GraspNetConfig()
    assert GraspNetConfig().resized(128, 2) == wide
    assert wide.resized(input_pool=1).stride == 8
    with pytest.raises(ValueError, match="not a multiple of input_pool"):
        GraspNetConfig().resized(input_pool=3)


def test_dense_equals_patch_mode_with_a_pooled_input() -> None:
    torch.manual_seed(1)
    net = GraspNet(GraspNetConfig(patch_size=128, input_pool=2))
    image = _random_image(285, 285, seed=7)
    centres = _grid_centres(net, image)
    assert np.all(centres % 16 == 0) and centres.max() == 272
    dense = net.dense_scores(image).reshape(18, -1).T
    np.testing.assert_allclose(dense, net.predict(extract_patches(image, centres, 128)),
                               atol=1e-5)
    some = net.snap_to_grid(np.random.default_rng(2).integers(0, 285, (30, 2)), 285, 285)
    np.testing.assert_allclose(net.dense_scores_at(image, some),
                               net.predict(extract_patches(image, some, 128)), atol=1e-5)


def test_config_from_dict_refuses_unknown_keys() -> None:
    data = GraspNetConfig().to_dict() | {"colour": "red"}
    with pytest.raises(ValueError, match="unknown \\['colour'\\]"):
        GraspNetConfig.from_dict(data)


def test_patch_forward_gives_na_logits(net: GraspNet) -> None:
    size = net.patch_size
    patches = _random_image(size * 3, size).reshape(3, size, size, 3)
    probabilities = net.predict(patches)
    assert probabilities.shape == (3, 18)
    assert np.all((probabilities > 0) & (probabilities < 1))
    with pytest.raises(ValueError, match="patches must be"):
        net(torch.zeros(1, 3, 40, 40))


def test_preprocess_scales_to_unit_range_chw() -> None:
    image = np.zeros((2, 3, 3), dtype=np.uint8)
    image[0, 1] = (255, 0, 128)
    tensor = preprocess(image)
    assert tensor.shape == (1, 3, 2, 3)
    assert tensor[0, :, 0, 1].tolist() == pytest.approx([1.0, -1.0, 0.5 / 127.5])
    with pytest.raises(ValueError, match="uint8"):
        preprocess(image.astype(np.float32))


def test_extract_patches_centre_and_edge_padding() -> None:
    image = np.arange(10 * 12 * 3, dtype=np.uint8).reshape(10, 12, 3)
    patches = extract_patches(image, np.array([[5, 4], [0, 0], [11, 9]]), 6)
    assert patches.shape == (3, 6, 6, 3)
    # Centre pixel sits at index P//2: rows v - 3 .. v + 2, columns u - 3 .. u + 2.
    np.testing.assert_array_equal(patches[0], image[1:7, 2:8])
    # Top-left corner: the first row/column replicated.
    np.testing.assert_array_equal(patches[1][:3, :3], np.broadcast_to(image[0, 0], (3, 3, 3)))
    np.testing.assert_array_equal(patches[1][3:, 3:], image[:3, :3])
    # Bottom-right corner: the last pixel replicated.
    np.testing.assert_array_equal(patches[2][:3, :3], image[6:9, 8:11])
    np.testing.assert_array_equal(patches[2][3:, 3:], np.broadcast_to(image[9, 11], (3, 3, 3)))
    # v = 9.6 rounds to row 10, one past the last row.
    with pytest.raises(ValueError, match="outside the 12x10 image"):
        extract_patches(image, np.array([[11.4, 9.6]]), 6)


def test_extract_patches_rounds_half_up() -> None:
    image = np.arange(10 * 12 * 3, dtype=np.uint8).reshape(10, 12, 3)
    np.testing.assert_array_equal(
        extract_patches(image, np.array([[4.5, 3.49]]), 4), extract_patches(image, [[5, 3]], 4)
    )


@pytest.mark.parametrize(("height", "width"), [(285, 285), (61, 45), (48, 50)])
def test_dense_scores_equal_patch_scores_everywhere(net: GraspNet, height: int, width: int) -> None:
    image = _random_image(height, width, seed=height)
    centres = _grid_centres(net, image)
    dense_logits = net.dense_logits(image)
    hc, wc = math.ceil(height / 8), math.ceil(width / 8)
    assert dense_logits.shape == (18, hc, wc)
    with torch.no_grad():
        patch_logits = net(preprocess(extract_patches(image, centres, net.patch_size))).numpy()
    # Dense [k, i, j] <-> centre row i * Wc + j of the grid.
    np.testing.assert_allclose(dense_logits.reshape(18, -1).T, patch_logits, atol=1e-4, rtol=0)
    dense = net.dense_scores(image).reshape(18, -1).T
    np.testing.assert_allclose(dense, torch.sigmoid(torch.from_numpy(patch_logits)), atol=1e-5)


def test_dense_agrees_at_border_centres(net: GraspNet) -> None:
    # A table image with bright borders: wrong padding at the edges would show up here.
    image = np.full((285, 285, 3), 90, dtype=np.uint8)
    image[:3], image[:, -2:] = 250, 10
    image[100:140, 60:220] = (200, 30, 30)
    us, vs = net.dense_centres(285, 285)
    border = np.array([[us[0], vs[0]], [us[-1], vs[0]], [us[0], vs[-1]], [us[-1], vs[-1]]])
    assert border.max() == 280
    dense = net.dense_scores(image)
    patch = net.predict(extract_patches(image, border, net.patch_size))
    for row, (u, v) in enumerate(border):
        np.testing.assert_allclose(dense[:, v // 8, u // 8], patch[row], atol=1e-5)


def test_dense_and_predict_restore_training_mode(net: GraspNet) -> None:
    net.train()
    net.dense_scores(_random_image(60, 60))
    assert net.training
    net.eval()


def test_nearest_angle_index_wraps_modulo_pi() -> None:
    step = math.pi / 18
    assert nearest_angle_index(3 * step + 0.01, 18) == 3
    assert nearest_angle_index(3.6 * step, 18) == 4
    assert nearest_angle_index(math.pi - 0.01, 18) == 0
    assert nearest_angle_index(-step, 18) == 17
    np.testing.assert_array_equal(nearest_angle_index(grasp_angles(18), 18), np.arange(18))


def test_one_default_patch_size_for_every_constructor() -> None:
    # Issue 8 item 4: a node started without weights built a 48 px net, the experiment 64.
    from mixadv_ros.experiment.protocol import ExperimentConfig
    from mixadv_ros.learning.grasp_net import DEFAULT_PATCH_SIZE
    from mixadv_ros.learning.run import initial_net

    assert DEFAULT_PATCH_SIZE == 64
    assert GraspNet().patch_size == GraspNetConfig().patch_size == DEFAULT_PATCH_SIZE
    assert initial_net("", 0).config == GraspNetConfig()
    assert ExperimentConfig().net == GraspNetConfig()


def test_extract_patches_matches_a_plain_reference() -> None:
    image = _random_image(40, 33, seed=5)
    centres = np.array([[0, 0], [32, 39], [17, 3], [5, 30]])
    size, before = 10, 5
    padded = np.pad(image, ((before, size - 1 - before),) * 2 + ((0, 0),), mode="edge")
    expected = np.stack([padded[v:v + size, u:u + size] for u, v in centres])
    got = extract_patches(image, centres, size)
    assert got.flags.c_contiguous
    np.testing.assert_array_equal(got, expected)


def test_pool_before_relu_is_conv_relu_pool(net: GraspNet) -> None:
    # The net computes conv -> pool -> ReLU; the AlexNet order conv -> ReLU -> pool must
    # give the same outputs and the same gradients.
    x = preprocess(_random_image(net.patch_size * 2, net.patch_size, seed=9).reshape(
        2, net.patch_size, net.patch_size, 3))

    def alexnet_order(inp: torch.Tensor) -> torch.Tensor:
        for stage in range(1, 4):
            inp = getattr(net.features, f"conv{stage}")(inp)
            inp = torch.nn.functional.max_pool2d(torch.relu(inp), 2)
        return net.classifier(inp).flatten(1)

    net.zero_grad()
    net(x).sum().backward()
    ours = [p.grad.clone() for p in net.parameters()]
    net.zero_grad()
    alexnet_order(x).sum().backward()
    with torch.no_grad():
        np.testing.assert_allclose(net(x).numpy(), alexnet_order(x).numpy(), atol=1e-6)
    for mine, reference in zip(ours, (p.grad for p in net.parameters()), strict=True):
        torch.testing.assert_close(mine, reference, atol=1e-5, rtol=1e-4)
    net.zero_grad()


def test_dense_scores_at_equal_patch_scores(net: GraspNet) -> None:
    image = _random_image(285, 285, seed=3)
    rng = np.random.default_rng(1)
    centres = net.snap_to_grid(rng.integers(0, 285, (40, 2)), 285, 285)
    centres = np.concatenate([centres, [[0, 0], [280, 280], [0, 280]]])  # corners: padding
    assert np.all(centres % 8 == 0) and centres.max() == 280
    expected = net.predict(extract_patches(image, centres, net.patch_size))
    np.testing.assert_allclose(net.dense_scores_at(image, centres), expected, atol=1e-5)
    with pytest.raises(ValueError, match="dense-grid points"):
        net.dense_scores_at(image, np.array([[3, 8]]))


def test_snap_to_grid_moves_to_the_nearest_grid_point(net: GraspNet) -> None:
    snapped = net.snap_to_grid(np.array([[3, 4], [12, 11], [284, 284], [0, 283]]), 285, 285)
    np.testing.assert_array_equal(snapped, [[0, 8], [16, 8], [280, 280], [0, 280]])



def test_configure_cpu_flushes_subnormals_out_of_the_arithmetic() -> None:
    tiny = 1e-39  # below float32's smallest normal, 1.18e-38: trained weights hold such
    try:
        torch.set_flush_denormal(False)
        weights = torch.full((4,), tiny)
        assert (weights != 0).all() and (weights * 1.0 != 0).all()  # kept and computed on
        assert configure_cpu(1)
        assert torch.get_num_threads() == 1
        assert (weights * 1.0 == 0).all()  # read as zero ...
        assert (torch.tensor([tiny]) == 0).all()  # ... and never made
    finally:
        configure_cpu(1)
