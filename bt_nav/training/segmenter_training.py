"""Fitting road segmenters to rendered frames: the ENet-style network's training loop, the baseline's grid."""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from torch.nn import functional

from bt_nav.policies.segmentation import (
    ColourThresholdSegmenter,
    ENet,
    Image,
    Mask,
    RoadSegmenter,
    SegmenterConfig,
    colour_features,
    iou,
    to_tensor,
)
from bt_nav.training.render_data import augment


@dataclass(frozen=True, slots=True)
class SegmenterStep:
    """Progress of segmenter training.

    Args:
        iteration: Gradient steps taken.
        loss: Training loss of this step (binary cross-entropy plus soft Dice).
    """

    iteration: int
    loss: float


def train_segmenter(
    images: Image,
    masks: Mask,
    iterations: int,
    seed: int = 0,
    config: SegmenterConfig | None = None,
    batch_size: int = 16,
    learning_rate: float = 3e-3,
    on_step: Callable[[SegmenterStep], object] | None = None,
) -> RoadSegmenter:
    """Train a segmenter on rendered frames, augmenting every sample.

    Args:
        images: Training frames (N, H, W, 3) uint8.
        masks: Their road masks (N, H, W) bool.
        iterations: Gradient steps.
        seed: Seed of torch's weights and of batch sampling and augmentation.
        config: Network sizes (defaults if None).
        batch_size: Frames per step.
        learning_rate: Peak Adam learning rate (cosine-annealed to zero).
        on_step: Called after each step.

    Returns:
        The trained segmenter, in eval mode.
    """
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    config = config or SegmenterConfig()
    net = ENet(config)
    net.train()
    optimiser = torch.optim.Adam(net.parameters(), lr=learning_rate)
    schedule = torch.optim.lr_scheduler.OneCycleLR(optimiser, learning_rate, total_steps=max(iterations, 1))
    for iteration in range(1, iterations + 1):
        pairs = [augment(images[i], masks[i], rng) for i in rng.integers(0, len(images), size=batch_size)]
        x = to_tensor(np.stack([p[0] for p in pairs]))
        y = torch.from_numpy(np.stack([p[1] for p in pairs])).float()[:, None]
        logits = net(x)
        prob = torch.sigmoid(logits)
        dice = 1.0 - (2.0 * (prob * y).sum() + 1.0) / (prob.sum() + y.sum() + 1.0)
        loss = functional.binary_cross_entropy_with_logits(logits, y) + dice
        optimiser.zero_grad(set_to_none=True)
        torch.autograd.backward(loss)
        optimiser.step()
        schedule.step()
        if on_step is not None:
            on_step(SegmenterStep(iteration, float(loss.item())))
    return RoadSegmenter(config, net)


THRESHOLD_GRID = {
    "max_saturation": (30, 50, 70, 90, 120, 160, 255),
    "min_value": (0, 30, 50, 70, 100),
    "max_blue_excess": (0, 15, 40, 255),
    "max_texture": (6.0, 10.0, 15.0, 25.0, 80.0),
}
"""The thresholds `tune_threshold` tries, every combination (700), with a 5x5 kernel; then the kernel."""
KERNELS = (3, 5, 7, 9)


def tune_threshold(images: Image, masks: Mask, frames: int = 300) -> ColourThresholdSegmenter:
    """The colour-threshold baseline with the thresholds that score the best IoU on training frames.

    A search on the first `frames` frames: every combination of `THRESHOLD_GRID` with a 5 x 5 kernel,
    then each of `KERNELS` with the best thresholds. The baseline gets the same training park the
    network learns from, so the comparison on a held-out park is fair.
    """
    features, truth = colour_features(images[:frames]), masks[:frames]

    def score(candidate: ColourThresholdSegmenter) -> float:
        return iou(candidate.decide(features), truth)

    grid = [
        dict(zip(THRESHOLD_GRID, values, strict=True))
        for values in itertools.product(*THRESHOLD_GRID.values())
    ]
    thresholds = max(grid, key=lambda values: score(ColourThresholdSegmenter(**values, kernel=5)))  # type: ignore[arg-type]
    return max((ColourThresholdSegmenter(**thresholds, kernel=k) for k in KERNELS), key=score)  # type: ignore[arg-type]
