"""The grasp CNN W (paper Sec. V, "Grasping Prediction").

The network follows the AlexNet family used by Pinto & Gupta and by the paper: stacks of
convolution -> ReLU -> 2x2 max-pool (computed as conv -> pool -> ReLU, the same function),
then "fc" layers, and one output per grasp angle,
squashed to (0, 1) by a sigmoid. It is much smaller than AlexNet so that it trains on two
CPU cores.

The fc layers are convolutions: the first one's kernel covers the whole feature map of a
patch and the others are 1x1. The same module therefore runs in two modes that give the
same numbers:

* patch mode: a batch of ``patch_size`` x ``patch_size`` RGB patches -> (N, Na) scores;
* dense mode: one fully convolutional pass over the (edge-padded) whole image -> an
  (Na, Hc, Wc) map that scores a grasp centred at every point of a grid with the net's
  total stride; or over the bounding box of chosen grid points only
  (:meth:`GraspNet.dense_scores_at`).

Geometry conventions (shared with the cell):

* an image is ``uint8`` H x W x 3 RGB; pixel (u, v) is column u, row v, with pixel
  centres at integer coordinates;
* the patch of a grasp centred at integer pixel (u, v) covers columns
  ``u - P//2 .. u - P//2 + P - 1`` and rows ``v - P//2 .. v - P//2 + P - 1`` (P is the
  patch size; the centre pixel sits at index ``P//2`` of the patch). Non-integer centres
  are rounded half up to the nearest pixel. Pixels outside the image are filled by edge
  replication (``numpy.pad(mode="edge")``), in both modes;
* dense index ``[k, i, j]`` scores angle theta_k at pixel centre
  ``(u, v) = (j * stride, i * stride)``, for ``i < ceil(H / stride)``,
  ``j < ceil(W / stride)`` (see :meth:`GraspNet.dense_centres`);
* angle bin k means theta_k = k * pi / Na, the finger-closing axis measured
  counter-clockwise as displayed (from +u toward -v), modulo pi.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
from collections import OrderedDict
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

_LOG = logging.getLogger(__name__)

#: Input scaling shared by both modes: uint8 [0, 255] -> float32 [-1, 1].
_PIXEL_OFFSET = 127.5
_PIXEL_SCALE = 1.0 / 127.5
_POOL = 2

#: The one default patch side P, px, of every GraspNet a constructor builds without a
#: config (nodes, experiment, tools): 64 px, the size the reported runs used.
DEFAULT_PATCH_SIZE = 64



def configure_cpu(threads: int | None = 1) -> bool:
    """Process-wide torch settings for the CNN on CPU; every entry point that runs it
    calls this first.

    ``threads``: intra-op threads (several nodes or workers share a few cores; None
    leaves torch's default). Subnormal floats are flushed to zero: training leaves
    tens of thousands of weights below 1.2e-38 (a paper-size checkpoint: 74,971 of
    338,226), and this CPU computes on such values many times slower; its dense pass
    took 438 ms instead of 20 ms (``python -m mixadv_ros.learning.benchmark --subnormal
    CHECKPOINT``). Flushed values are far below float32's resolution of any output.
    Returns whether the CPU supports flushing (x86 with SSE3 does).
    """
    if threads is not None:
        torch.set_num_threads(threads)
    return bool(torch.set_flush_denormal(True))

@dataclass(frozen=True)
class GraspNetConfig:
    """Architecture of the grasp CNN.

    The patch geometry is checked when the config is built: every convolution must leave
    an even, non-empty feature map so that the 2x2 pools tile it exactly, which is what
    makes the dense mode agree with the patch mode.
    """

    # Side of the square RGB input patch, px. The grasp centre is the patch's pixel P//2.
    patch_size: int = DEFAULT_PATCH_SIZE
    # Na, the number of discrete grasp angles theta_k = k * pi / Na (paper: 18, 10 deg).
    num_angles: int = 18
    # Output channels of each conv -> ReLU -> 2x2 max-pool stage.
    conv_channels: tuple[int, ...] = (16, 32, 64)
    # Kernel size of each stage's (valid, stride 1) convolution; same length as above.
    conv_kernel_sizes: tuple[int, ...] = (5, 3, 3)
    # Widths of the hidden fc layers (fc6, fc7, ...) before the Na-way output layer.
    fc_channels: tuple[int, ...] = (128, 128)
    # Dropout after each hidden fc layer, training only (AlexNet used 0.5).
    dropout: float = 0.0
    # The patch is average-pooled by this factor before conv1, so the net sees
    # patch_size / input_pool px of it: a wider view at the cost of a smaller patch (Pinto
    # and Gupta, whose CNN the paper follows, resize their 380 px patches to 224 px). The
    # dense grid's spacing grows by the same factor. 1: no pooling.
    input_pool: int = 1
    # How the net predicts the reward R (REWARD_MODELS). "direct": one output per angle,
    # trained on Eq. 2's target (-1 / 0 / +1 as 0 / 0.5 / 1 at alpha 1; the paper's).
    # "factored": two per angle on one trunk, P(lift) learnt from every grasp and
    # P(hold | lift) from the lifted grasps whose force was recorded; R's response is the
    # expected Eq. 2 target of the two, P(lift) (1 - a/2 + a/2 P(hold | lift)) with
    # a = factored_alpha (at a = 1: P(lift) (0.5 + 0.5 P(hold | lift))), so the policy
    # ranks grasps as a direct net of the same data would, and the vote can ask the part
    # of R that a force can change (LearnerConfig.vote_head "hold"). Measured on random
    # grasps (docs/results/label_probe/): the hold output ranks held-out T-shape grasps'
    # in-hand robustness at +0.68 where Eq. 4's one output gives +0.39.
    reward_model: str = "direct"
    # alpha of Eq. 2 that a factored net combines its outputs with (the learner's alpha);
    # a direct net does not read it.
    factored_alpha: float = 1.0

    def __post_init__(self) -> None:
        _check_positive_int("patch_size", self.patch_size)
        _check_positive_int("num_angles", self.num_angles)
        for name in ("conv_channels", "conv_kernel_sizes", "fc_channels"):
            value = getattr(self, name)
            if not isinstance(value, tuple):
                raise ValueError(f"{name} must be a tuple of ints, got {value!r}")
            for item in value:
                _check_positive_int(f"{name} entry", item)
        if not self.conv_channels:
            raise ValueError("conv_channels must name at least one conv stage")
        if len(self.conv_kernel_sizes) != len(self.conv_channels):
            raise ValueError(
                f"conv_kernel_sizes has {len(self.conv_kernel_sizes)} entries but "
                f"conv_channels has {len(self.conv_channels)}; give one kernel per stage"
            )
        if not isinstance(self.dropout, (int, float)) or not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {self.dropout!r}")
        _check_positive_int("input_pool", self.input_pool)
        if self.patch_size % self.input_pool:
            raise ValueError(f"patch_size {self.patch_size} is not a multiple of input_pool "
                             f"{self.input_pool}")
        if self.reward_model not in REWARD_MODELS:
            raise ValueError(f"reward_model must be one of {REWARD_MODELS}, got "
                             f"{self.reward_model!r}")
        a = self.factored_alpha
        if isinstance(a, bool) or not isinstance(a, (int, float)) or not 0.0 <= a <= 2.0:
            raise ValueError(f"factored_alpha must be a number in [0, 2] (Eq. 2's alpha), "
                             f"got {a!r}")
        self._feature_sizes()  # raises on a patch size the pools cannot tile

    @property
    def factored(self) -> bool:
        """Whether R is factored into P(lift) and P(hold | lift) outputs."""
        return self.reward_model == "factored"

    @property
    def heads(self) -> int:
        """Sets of Na outputs: 1 (direct R) or 2 (lift, then hold)."""
        return 2 if self.factored else 1

    @property
    def stride(self) -> int:
        """Total downsampling of the net: the spacing of the dense grid, px."""
        return self.input_pool * _POOL ** len(self.conv_channels)

    @property
    def feature_size(self) -> int:
        """Side of a patch's feature map after the last pool (the fc6 kernel size)."""
        return self._feature_sizes()[-1]

    def _feature_sizes(self) -> list[int]:
        sizes = [self.patch_size // self.input_pool]
        for stage, kernel in enumerate(self.conv_kernel_sizes, start=1):
            after_conv = sizes[-1] - kernel + 1
            if after_conv < _POOL or after_conv % _POOL:
                raise ValueError(
                    f"patch_size {self.patch_size} (input_pool {self.input_pool}) does not "
                    f"fit the net: conv{stage} "
                    f"(kernel {kernel}) leaves a {after_conv} px map, but pool{stage} needs "
                    f"an even size >= {_POOL}; pick another patch_size or kernels"
                )
            sizes.append(after_conv // _POOL)
        return sizes

    def resized(self, patch_size: int = 0, input_pool: int = 0) -> GraspNetConfig:
        """This config with the patch side and the input pool given (0 keeps this one's);
        raises ValueError on a view the net cannot take."""
        changes = {k: v for k, v in (("patch_size", patch_size), ("input_pool", input_pool))
                   if v}
        return dataclasses.replace(self, **changes) if changes else self

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (tuples become lists)."""
        data = dataclasses.asdict(self)
        return {
            key: list(value) if isinstance(value, tuple) else value for key, value in data.items()
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> GraspNetConfig:
        """Build a config from :meth:`to_dict` output, refusing unknown or missing keys."""
        if not isinstance(data, Mapping):
            raise ValueError(f"a GraspNetConfig needs a mapping, got {type(data).__name__}")
        names = {field.name for field in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        # Keys added after checkpoints were first written take their default when absent.
        missing = sorted(names - set(data) - _ADDED_KEYS)
        if unknown or missing:
            raise ValueError(f"GraspNetConfig keys: unknown {unknown}, missing {missing}")
        values = {
            key: tuple(value) if isinstance(value, list) else value for key, value in data.items()
        }
        return cls(**values)


#: GraspNetConfig keys that older checkpoints do not have (their default applies).
_ADDED_KEYS = frozenset({"input_pool", "reward_model", "factored_alpha"})
#: GraspNetConfig.reward_model values.
REWARD_MODELS = ("direct", "factored")
#: What GraspNet.predict returns: "reward", R's response (the policy's score); "lift"
#: and "hold", a factored net's P(lift) and P(hold | lift).
NET_OUTPUTS = ("reward", "lift", "hold")


def _check_positive_int(name: str, value: object) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} must be a positive int, got {value!r}")


def grasp_angles(num_angles: int) -> np.ndarray:
    """The discrete grasp angles theta_k = k * pi / Na, k = 0 .. Na-1, in radians."""
    _check_positive_int("num_angles", num_angles)
    return np.arange(num_angles) * (math.pi / num_angles)


def nearest_angle_index(theta: float | np.ndarray, num_angles: int) -> int | np.ndarray:
    """Index k of the angle bin nearest to theta (radians, any value; taken modulo pi).

    Returns an int for a scalar theta and an int64 array for an array.
    """
    _check_positive_int("num_angles", num_angles)
    theta_arr = np.asarray(theta, dtype=np.float64)
    if not np.all(np.isfinite(theta_arr)):
        raise ValueError(f"theta must be finite, got {theta!r}")
    bins = np.floor(np.mod(theta_arr, math.pi) / (math.pi / num_angles) + 0.5)
    index = np.mod(bins.astype(np.int64), num_angles)
    return int(index) if index.ndim == 0 else index


def check_image(image: np.ndarray, name: str = "image") -> None:
    """Raise ValueError unless ``image`` is a uint8 H x W x 3 RGB array."""
    if not isinstance(image, np.ndarray):
        raise ValueError(f"{name} must be a numpy array, got {type(image).__name__}")
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(
            f"{name} must be a uint8 H x W x 3 RGB array, got dtype {image.dtype} "
            f"shape {image.shape}"
        )
    if image.shape[0] < 1 or image.shape[1] < 1:
        raise ValueError(f"{name} is empty: shape {image.shape}")


def preprocess(images: np.ndarray) -> torch.Tensor:
    """Convert uint8 RGB images (H, W, 3) or (N, H, W, 3) to the net's float input.

    This is the only place pixels are normalised, and both modes go through it.

    Returns
    -------
    torch.Tensor
        float32 (N, 3, H, W) in channels-last memory layout (the layout oneDNN's
        convolutions run fastest on, and the one the HWC pixels already have, so no
        transpose is copied), values ``(x - 127.5) / 127.5`` in [-1, 1].
    """
    if not isinstance(images, np.ndarray) or images.dtype != np.uint8:
        raise ValueError(
            f"images must be a uint8 numpy array, got {getattr(images, 'dtype', type(images))}"
        )
    if images.ndim == 3:
        images = images[np.newaxis]
    if images.ndim != 4 or images.shape[3] != 3:
        raise ValueError(f"images must be (H, W, 3) or (N, H, W, 3) RGB, got {images.shape}")
    tensor = torch.from_numpy(np.ascontiguousarray(images)).permute(0, 3, 1, 2)
    scaled = (tensor.to(torch.float32) - _PIXEL_OFFSET) * _PIXEL_SCALE
    return scaled.contiguous(memory_format=torch.channels_last)


def round_centres(centres: np.ndarray) -> np.ndarray:
    """Round (N, 2) (u, v) centres half up to integer pixels (int64)."""
    centres = np.asarray(centres, dtype=np.float64)
    if centres.ndim != 2 or centres.shape[1] != 2:
        raise ValueError(f"centres must be an (N, 2) array of (u, v), got shape {centres.shape}")
    if not np.all(np.isfinite(centres)):
        raise ValueError("centres must be finite")
    return np.floor(centres + 0.5).astype(np.int64)


def extract_patches(image: np.ndarray, centres: np.ndarray, patch_size: int) -> np.ndarray:
    """Cut the square patch of each grasp centre out of the image.

    Parameters
    ----------
    image
        uint8 H x W x 3 RGB state image s.
    centres
        (N, 2) grasp centres (u, v) in pixels; rounded half up to integer pixels, and
        they must lie inside the image.
    patch_size
        Side P of the patch, px. The centre pixel is at patch index P//2; pixels beyond
        the image border are edge-replicated.

    Returns
    -------
    numpy.ndarray
        uint8 (N, P, P, 3).
    """
    check_image(image)
    _check_positive_int("patch_size", patch_size)
    pixels = round_centres(centres)
    height, width = image.shape[:2]
    outside = (
        (pixels[:, 0] < 0) | (pixels[:, 0] >= width) | (pixels[:, 1] < 0) | (pixels[:, 1] >= height)
    )
    if np.any(outside):
        first = np.asarray(centres)[np.flatnonzero(outside)[0]]
        raise ValueError(
            f"{int(outside.sum())} centre(s) lie outside the {width}x{height} image, "
            f"e.g. (u, v) = {tuple(first)}"
        )
    before = patch_size // 2
    after = patch_size - 1 - before
    padded = np.pad(image, ((before, after), (before, after), (0, 0)), mode="edge")
    # Patch of centre (u, v) starts at padded (row v, column u). A strided view of every
    # window costs nothing; indexing it copies only the N patches (an index gather of
    # N x P x P pixels was 20x slower).
    windows = np.lib.stride_tricks.sliding_window_view(padded, (patch_size, patch_size),
                                                       axis=(0, 1))
    return np.ascontiguousarray(windows[pixels[:, 1], pixels[:, 0]].transpose(0, 2, 3, 1))


class GraspNet(nn.Module):
    """AlexNet-style grasp CNN W: RGB patch -> Na angle logits (fc layers as convs).

    Parameters
    ----------
    config
        Architecture; the default (``GraspNetConfig()``) is a small net with a
        :data:`DEFAULT_PATCH_SIZE` (64) px patch and Na = 18.

    Notes
    -----
    ``forward`` takes preprocessed patches and returns logits, for training (e.g. with
    ``BCEWithLogitsLoss`` on the executed angle). ``predict`` and ``dense_scores`` are
    inference helpers: they run without gradients and in eval mode (the previous mode is
    restored afterwards) and return the sigmoid response in (0, 1).
    """

    def __init__(self, config: GraspNetConfig | None = None) -> None:
        super().__init__()
        self.config = config if config is not None else GraspNetConfig()
        if not isinstance(self.config, GraspNetConfig):
            raise ValueError(f"config must be a GraspNetConfig, got {type(config).__name__}")
        cfg = self.config
        features: OrderedDict[str, nn.Module] = OrderedDict()
        in_channels = 3
        if cfg.input_pool > 1:
            features["pool0"] = nn.AvgPool2d(cfg.input_pool, cfg.input_pool)
        for stage, (width, kernel) in enumerate(
            zip(cfg.conv_channels, cfg.conv_kernel_sizes, strict=True), start=1
        ):
            features[f"conv{stage}"] = nn.Conv2d(in_channels, width, kernel)
            # conv -> pool -> ReLU computes exactly conv -> ReLU -> pool (max and ReLU
            # commute, gradients included) on a quarter of the elements: the ReLU and its
            # backward pass on the full-size conv map took a fifth of a training step.
            features[f"pool{stage}"] = nn.MaxPool2d(_POOL, _POOL)
            features[f"relu{stage}"] = nn.ReLU(inplace=True)
            in_channels = width
        classifier: OrderedDict[str, nn.Module] = OrderedDict()
        kernel = cfg.feature_size
        layer = 6  # AlexNet's names: fc6, fc7, ... whatever the number of conv stages
        for width in cfg.fc_channels:
            classifier[f"fc{layer}"] = nn.Conv2d(in_channels, width, kernel)
            classifier[f"relu{layer}"] = nn.ReLU(inplace=True)
            if cfg.dropout > 0.0:
                classifier[f"drop{layer}"] = nn.Dropout(cfg.dropout)
            in_channels, kernel, layer = width, 1, layer + 1
        classifier[f"fc{layer}"] = nn.Conv2d(in_channels, cfg.heads * cfg.num_angles, kernel)
        self.features = nn.Sequential(features)
        self.classifier = nn.Sequential(classifier)

    @property
    def patch_size(self) -> int:
        """Side P of the input patch, px."""
        return self.config.patch_size

    @property
    def num_angles(self) -> int:
        """Na, the number of angle outputs."""
        return self.config.num_angles

    @property
    def stride(self) -> int:
        """Spacing of the dense grid, px (total downsampling of the net)."""
        return self.config.stride

    @property
    def factored(self) -> bool:
        """Whether R is factored (GraspNetConfig.reward_model "factored")."""
        return self.config.factored

    def forward(self, patches: torch.Tensor) -> torch.Tensor:
        """Logits of preprocessed patches: (N, 3, P, P) float -> (N, Na), or for a
        factored net (N, 2 Na): bins 0..Na-1 P(lift), Na..2Na-1 P(hold | lift)."""
        size = self.patch_size
        if patches.ndim != 4 or patches.shape[1] != 3 or patches.shape[2:] != (size, size):
            raise ValueError(f"patches must be (N, 3, {size}, {size}), got {tuple(patches.shape)}")
        return self.score_map(patches).flatten(1)

    def score_map(self, images: torch.Tensor) -> torch.Tensor:
        """Fully convolutional logits: (N, 3, H, W) -> (N, C, (H-P)//s + 1, (W-P)//s + 1),
        C = Na (2 Na for a factored net, as :meth:`forward`).

        Output ``[n, k, i, j]`` is the logit of the input window whose top-left pixel is
        ``(i * s, j * s)`` (s = :attr:`stride`).
        """
        if images.ndim != 4 or images.shape[1] != 3:
            raise ValueError(f"images must be (N, 3, H, W), got {tuple(images.shape)}")
        if min(images.shape[2:]) < self.patch_size:
            raise ValueError(
                f"images of {tuple(images.shape[2:])} px are smaller than the "
                f"{self.patch_size} px patch"
            )
        # Channels-last is what oneDNN's convolutions run fastest on (3x on these CPUs);
        # a no-op for the output of preprocess().
        images = images.contiguous(memory_format=torch.channels_last)
        return self.classifier(self.features(images))

    def predict(self, patches: np.ndarray, batch_size: int = 256,
                output: str = "reward") -> np.ndarray:
        """Grasp success probabilities of uint8 patches.

        Parameters
        ----------
        patches
            uint8 (N, P, P, 3) RGB patches, e.g. from :func:`extract_patches`.
        batch_size
            Patches per forward pass (bounds memory).
        output
            One of :data:`NET_OUTPUTS`: "reward", R's response (a factored net's
            combination of its outputs); "lift" or "hold", one output of a factored net.

        Returns
        -------
        numpy.ndarray
            float32 (N, Na): the sigmoid response of each angle, the Ng x Na grasp
            probability matrix of the paper.
        """
        _check_positive_int("batch_size", batch_size)
        self.check_output(output)
        if not isinstance(patches, np.ndarray) or patches.ndim != 4:
            raise ValueError(
                f"patches must be a (N, P, P, 3) uint8 array, got {getattr(patches, 'shape', None)}"
            )
        out = np.empty((patches.shape[0], self.num_angles), dtype=np.float32)
        with self._inference():
            for start in range(0, patches.shape[0], batch_size):
                chunk = preprocess(patches[start : start + batch_size])
                out[start : start + chunk.shape[0]] = self.response(self(chunk), output).numpy()
        return out

    def response(self, logits: torch.Tensor, output: str = "reward") -> torch.Tensor:
        """The (0, 1) response of logits with their channels on dim 1 ((N, C, ...), as
        :meth:`forward` or :meth:`score_map` give them) -> (N, Na, ...).

        A direct net: the sigmoid. A factored net: "lift" and "hold" are the sigmoids of
        its two sets of Na channels; "reward" is R's response, the expected Eq. 2 target
        P(lift) (1 - a/2 + a/2 P(hold | lift)), a = ``config.factored_alpha``.
        """
        self.check_output(output)
        p = torch.sigmoid(logits)
        if not self.factored:
            return p
        na = self.num_angles
        lift, hold = p.narrow(1, 0, na), p.narrow(1, na, na)
        if output == "lift":
            return lift
        if output == "hold":
            return hold
        half = 0.5 * float(self.config.factored_alpha)
        return lift * (1.0 - half + half * hold)

    def output_scale(self, output: str) -> float:
        """The largest absolute weight or bias of the last layer's rows of one output of a
        factored net ("lift" or "hold")."""
        self.check_output(output)
        if output == "reward":
            raise ValueError("output_scale takes one output of a factored net: 'lift' or "
                             "'hold'")
        last = list(self.classifier.children())[-1]
        na = self.num_angles
        rows = slice(0, na) if output == "lift" else slice(na, 2 * na)
        with torch.no_grad():
            return max(float(last.weight[rows].abs().max()),
                       float(last.bias[rows].abs().max()))

    def output_is_flat(self, output: str, tolerance: float = 1e-6) -> bool:
        """Whether one output of a factored net ("lift" or "hold") is the same for every
        patch: its rows of the last layer (weights and biases) all within ``tolerance`` of
        zero (:meth:`output_scale`), so it answers 0.5 everywhere. A factored R^R prior
        never learns P(hold | lift) (no force is applied while it trains), and weight
        decay takes that output there (``docs/results/vote_evidence/prior_hold.py``)."""
        return self.output_scale(output) <= tolerance

    def check_output(self, output: str) -> None:
        if output not in NET_OUTPUTS:
            raise ValueError(f"output must be one of {NET_OUTPUTS}, got {output!r}")
        if output != "reward" and not self.factored:
            raise ValueError(f"output {output!r} needs a factored net (GraspNetConfig."
                             "reward_model 'factored'); this net predicts R directly")

    def dense_centres(self, height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
        """Pixel centres of the dense grid for an image of ``height`` x ``width``.

        Returns
        -------
        (u, v)
            int64 arrays of shape (Wc,) and (Hc,): ``dense_scores(image)[k, i, j]`` scores
            a grasp at angle theta_k centred at pixel ``(u[j], v[i])``.
        """
        _check_positive_int("height", height)
        _check_positive_int("width", width)
        step = self.stride
        return np.arange(0, width, step, dtype=np.int64), np.arange(0, height, step, dtype=np.int64)

    def dense_logits(self, image: np.ndarray) -> np.ndarray:
        """Logits of every dense-grid grasp of the image: float32 (C, Hc, Wc), C = Na
        (2 Na for a factored net).

        The image is edge-padded exactly as :func:`extract_patches` pads it, so a grid
        centre near the border sees the same pixels as its patch.
        """
        check_image(image)
        height, width = image.shape[:2]
        us, vs = self.dense_centres(height, width)
        padded = self._pad_for_grid(image, len(vs), len(us))
        with self._inference():
            logits = self.score_map(preprocess(padded))[0]
        if logits.shape[1:] != (len(vs), len(us)):
            raise RuntimeError(  # geometry invariant of __init__; a failure is a bug here
                f"dense pass gave a {tuple(logits.shape[1:])} grid, expected {(len(vs), len(us))}"
            )
        return logits.numpy()

    def dense_scores(self, image: np.ndarray) -> np.ndarray:
        """Grasp success probabilities on the dense grid: float32 (Na, Hc, Wc).

        Index ``[k, i, j]`` is angle theta_k at pixel centre ``(j * stride, i * stride)``;
        see :meth:`dense_centres`. Equal (to float32 rounding) to :meth:`predict` on the
        patches at those centres.
        """
        logits = torch.from_numpy(self.dense_logits(image))
        return self.response(logits[None])[0].numpy()

    def dense_scores_at(self, image: np.ndarray, centres: np.ndarray) -> np.ndarray:
        """Grasp probabilities of grid centres, from one dense pass over their bounding box.

        Parameters
        ----------
        image
            uint8 H x W x 3 state image s.
        centres
            (N, 2) integer (u, v) centres on the dense grid (multiples of :attr:`stride`)
            inside the image, e.g. snapped by :meth:`snap_to_grid`.

        Returns
        -------
        numpy.ndarray
            float32 (N, Na), equal (to float32 rounding) to :meth:`predict` on the
            patches at ``centres``: the pass covers only the box of pixels the N
            patches see, cut from the image edge-padded as :func:`extract_patches` pads it.
        """
        check_image(image)
        pixels = round_centres(centres)
        if len(pixels) == 0:
            return np.zeros((0, self.num_angles), np.float32)
        step, size = self.stride, self.patch_size
        height, width = image.shape[:2]
        if np.any(pixels % step) or np.any(pixels < 0) or np.any(pixels[:, 0] >= width) \
                or np.any(pixels[:, 1] >= height):
            raise ValueError(f"centres must be dense-grid points (multiples of {step} px) "
                             f"inside the {width}x{height} image")
        (u0, v0), (u1, v1) = pixels.min(axis=0), pixels.max(axis=0)
        before = size // 2
        # The patch of grid centre (u, v) is padded[v : v + P, u : u + P] (see
        # extract_patches): pad just enough around the box, then cut it out.
        top, left = max(before - v0, 0), max(before - u0, 0)
        bottom = max(v1 - before + size - height, 0)
        right = max(u1 - before + size - width, 0)
        region = image[max(v0 - before, 0): v1 - before + size,
                       max(u0 - before, 0): u1 - before + size]
        region = np.pad(region, ((top, bottom), (left, right), (0, 0)), mode="edge")
        with self._inference():
            logits = self.score_map(preprocess(region))[0]
        rows, cols = (pixels[:, 1] - v0) // step, (pixels[:, 0] - u0) // step
        return self.response(logits[:, rows, cols].T).numpy()

    def snap_to_grid(self, centres: np.ndarray, height: int, width: int) -> np.ndarray:
        """Each (u, v) centre moved to the nearest dense-grid point of an image of
        ``height`` x ``width`` (int64 (N, 2); at most stride/2 px per axis)."""
        pixels = round_centres(centres)
        step = self.stride
        last = np.array([(width - 1) // step * step, (height - 1) // step * step])
        snapped = np.floor(pixels / step + 0.5).astype(np.int64) * step
        return np.clip(snapped, 0, last)

    def _pad_for_grid(self, image: np.ndarray, rows: int, cols: int) -> np.ndarray:
        # The grid's first centre (0, 0) needs P//2 pixels before it; the last one,
        # ((n-1) * s), needs the window to end at (n-1) * s - P//2 + P - 1.
        size, step, before = self.patch_size, self.stride, self.patch_size // 2

        def after(extent: int, count: int) -> int:
            return (count - 1) * step + size - before - extent

        pad_rows, pad_cols = after(image.shape[0], rows), after(image.shape[1], cols)
        padded = np.pad(
            image,
            ((before, max(pad_rows, 0)), (before, max(pad_cols, 0)), (0, 0)),
            mode="edge",
        )
        return padded[: (rows - 1) * step + size, : (cols - 1) * step + size]

    @contextlib.contextmanager
    def _inference(self) -> Iterator[None]:
        was_training = self.training
        self.eval()
        try:
            with torch.no_grad():
                yield
        finally:
            self.train(was_training)
