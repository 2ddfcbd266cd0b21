"""Road segmentation: the ENet-style network's shapes, the baseline, IoU, training and checkpoints."""

from __future__ import annotations

import itertools
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch

from bt_nav.behaviours.follow_sidewalk import shipped_model
from bt_nav.errors import ConfigError
from bt_nav.policies import segmentation
from bt_nav.policies.segmentation import (
    ColourThresholdSegmenter,
    ENet,
    RoadSegmenter,
    SegmenterConfig,
    evaluate,
    iou,
    load_segmenter,
)
from bt_nav.sim.world import load_world
from bt_nav.training.render_data import augment, render_dataset
from bt_nav.training.segmenter_training import KERNELS, THRESHOLD_GRID, train_segmenter, tune_threshold

torch.set_num_threads(1)
warnings.filterwarnings("ignore", message="max_unpooling2d_forward_out does not have a deterministic")
SMALL = SegmenterConfig(width=80, height=56, channels=(8, 16, 16), dropout=0.0)


@pytest.fixture(scope="module")
def held_out() -> tuple[np.ndarray, np.ndarray]:
    return render_dataset(load_world("aldrich"), 24, seed=5)


def test_enet_keeps_the_frame_size_and_gives_one_logit_per_pixel() -> None:
    net = ENet(SegmenterConfig()).eval()
    with torch.no_grad():
        out = net(torch.zeros(2, 3, 120, 160))
    assert out.shape == (2, 1, 120, 160)
    assert sum(p.numel() for p in net.parameters()) < 100_000


def test_the_initial_blocks_pooling_gives_what_torchs_max_pool_gives() -> None:
    frames = torch.from_numpy(np.random.default_rng(0).integers(0, 4, (2, 3, 120, 160)).astype(np.float32))
    pooled = segmentation.max_pool_2x2(frames)  # few levels: most windows hold a tied maximum
    assert torch.equal(pooled, torch.nn.functional.max_pool2d(frames, 2))


def test_the_inference_copy_gives_the_networks_logits_and_leaves_it_trainable() -> None:
    net = load_segmenter(shipped_model("segmenter.pt")).net
    frames = torch.from_numpy(
        np.random.default_rng(1).uniform(-0.5, 0.5, (2, 3, 120, 160)).astype(np.float32)
    )
    fast = segmentation.inference_network(net)
    with torch.inference_mode():
        expected, got = net(frames), fast(frames.contiguous(memory_format=torch.channels_last))
    assert torch.allclose(got, expected, atol=1e-4)
    norms = [m for m in fast.modules() if isinstance(m, torch.nn.BatchNorm2d | torch.nn.Dropout2d)]
    assert len(norms) == 1  # the initial block's, which follows a concatenation, not a convolution
    assert sum(isinstance(m, torch.nn.BatchNorm2d) for m in net.modules()) > 20  # the original is intact


def test_frame_sides_must_be_divisible_by_8() -> None:
    with pytest.raises(ConfigError, match="divisible by 8"):
        SegmenterConfig(width=100, height=120)
    with pytest.raises(ConfigError, match="Expected frames of 120 x 160 x 3"):
        RoadSegmenter().predict(np.zeros((1, 60, 80, 3), np.uint8))


def test_iou() -> None:
    a = np.array([[True, True, False, False]])
    b = np.array([[True, False, True, False]])
    assert iou(a, b) == pytest.approx(1 / 3)
    assert iou(a, a) == 1.0
    assert iou(np.zeros((2, 2), bool), np.zeros((2, 2), bool)) == 1.0


def test_augment_keeps_shape_and_flips_image_and_mask_together() -> None:
    image = np.zeros((4, 6, 3), np.uint8)
    image[:, :3] = 200
    mask = np.zeros((4, 6), bool)
    mask[:, :3] = True
    for seed in range(8):
        out, out_mask = augment(image, mask, np.random.default_rng(seed))
        assert out.shape == image.shape and out.dtype == np.uint8
        assert out[out_mask].mean() > out[~out_mask].mean() + 50


def test_baseline_finds_the_sidewalk_in_held_out_renders(held_out: tuple[np.ndarray, np.ndarray]) -> None:
    everything = evaluate(lambda image: np.ones(image.shape[:2], bool), *held_out)  # IoU of "all road"
    assert evaluate(segmentation.ColourThresholdSegmenter(), *held_out) > everything + 0.1


def test_baseline_batch_and_single_frame_masks_agree(held_out: tuple[np.ndarray, np.ndarray]) -> None:
    baseline = segmentation.ColourThresholdSegmenter()
    batch = baseline.decide(segmentation.colour_features(held_out[0][:3]))
    np.testing.assert_array_equal(batch, np.stack([baseline(image) for image in held_out[0][:3]]))


def test_tuning_the_baseline_does_at_least_as_well_as_its_defaults_on_the_tuning_frames() -> None:
    images, masks = render_dataset(load_world("encinitas"), 6, seed=2)
    tuned = tune_threshold(images, masks)
    assert tuned in {
        ColourThresholdSegmenter(**dict(zip(THRESHOLD_GRID, v, strict=True)), kernel=k)
        for v in itertools.product(*THRESHOLD_GRID.values())
        for k in KERNELS
    }
    assert evaluate(tuned, images, masks) >= evaluate(ColourThresholdSegmenter(), images, masks)


def test_tiny_training_learns_and_round_trips_through_a_checkpoint(tmp_path: Path) -> None:
    images, masks = render_dataset(load_world("encinitas"), 48, seed=0)
    small_images = np.stack([image[::2, ::2][4:60] for image in images])
    small_masks = np.stack([mask[::2, ::2][4:60] for mask in masks])
    net = train_segmenter(
        small_images, small_masks, iterations=60, config=SMALL, batch_size=8, learning_rate=1e-2
    )
    assert evaluate(net, small_images, small_masks) > 0.6
    net.save(tmp_path / "seg.pt")
    loaded = load_segmenter(tmp_path / "seg.pt")
    np.testing.assert_array_equal(loaded.predict(small_images[:4]), net.predict(small_images[:4]))


def test_bad_checkpoints_name_the_file_and_the_mismatch(tmp_path: Path) -> None:
    path = tmp_path / "seg.pt"
    path.write_bytes(b"\x00" * 64)
    with pytest.raises(ConfigError, match=r"seg\.pt.*not a readable"):
        load_segmenter(path)
    RoadSegmenter(SMALL).save(path)
    payload = torch.load(path, weights_only=True)
    payload["config"]["channels"] = [8, 16, 32]
    torch.save(payload, path)
    with pytest.raises(ConfigError, match=r"seg\.pt.*do not match"):
        load_segmenter(path)


@pytest.mark.skipif(not shipped_model("segmenter.pt").exists(), reason="no shipped segmenter")
def test_shipped_segmenter_beats_the_baseline_on_the_held_out_park(
    held_out: tuple[np.ndarray, np.ndarray],
) -> None:
    network = evaluate(load_segmenter(shipped_model("segmenter.pt")), *held_out)
    assert network > 0.9
    assert network > evaluate(ColourThresholdSegmenter(), *held_out) + 0.2
