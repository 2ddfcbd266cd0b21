"""Camera renders of a simulated park for training and scoring road segmenters.

Road following is docs/design.md#road-following.

No pretrained weights can be downloaded, so segmenters learn from these frames: poses near the
sidewalks, the renderer's ground-truth masks, and augmentation that varies lighting and the lens.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from bt_nav.policies.segmentation import Image, Mask
from bt_nav.sim.camera import Camera
from bt_nav.sim.world import Pose, World


def random_pose(world: World, rng: np.random.Generator, off_path_m: float = 3.0) -> Pose:
    """A camera pose near a sidewalk: a point along one (in proportion to length), offset across it.

    Half the poses look along the sidewalk (±45°), half in any direction.
    """
    lengths = np.array([np.sum(np.hypot(*np.diff(p, axis=0).T)) for p in world.sidewalk_polylines])
    index = int(rng.choice(len(lengths), p=lengths / lengths.sum()))
    line, width = world.sidewalk_polylines[index], world.sidewalk_widths_m[index]
    segment = int(rng.integers(len(line) - 1))
    a, b = line[segment], line[segment + 1]
    along = math.degrees(math.atan2(b[0] - a[0], b[1] - a[1]))
    centre = a + rng.random() * (b - a)
    normal = np.array([math.cos(math.radians(along)), -math.sin(math.radians(along))])
    point = centre + normal * rng.uniform(-(width / 2 + off_path_m), width / 2 + off_path_m)
    if rng.random() < 0.5:
        heading = along + 180.0 * int(rng.integers(2)) + rng.uniform(-45.0, 45.0)
    else:
        heading = rng.uniform(0.0, 360.0)
    return Pose(float(point[0]), float(point[1]), heading % 360.0)


def render_dataset(world: World, frames: int, seed: int) -> tuple[Image, Mask]:
    """Render frames from random poses near the world's sidewalks.

    Args:
        world: The park.
        frames: Number of frames.
        seed: Seed of the poses and of the camera's lighting and noise.

    Returns:
        Images (N, 120, 160, 3) uint8 and ground-truth road masks (N, 120, 160) bool.
    """
    rng = np.random.default_rng(seed)
    camera = Camera(world, seed=seed)
    pairs = [camera.render(random_pose(world, rng)) for _ in range(frames)]
    return np.stack([p[0] for p in pairs]), np.stack([p[1] for p in pairs])


def augment(image: Image, mask: Mask, rng: np.random.Generator) -> tuple[Image, Mask]:
    """Random lighting, colour cast, blur, sensor noise and a left-right flip of one frame."""
    frame = image.astype(np.float32)
    frame = (frame - 128.0) * rng.uniform(0.7, 1.3) + 128.0 + rng.uniform(-30.0, 30.0)
    frame *= rng.normal(1.0, 0.08, size=3).astype(np.float32)
    sigma = rng.uniform(0.0, 1.2)
    if sigma > 0.3:
        frame = np.asarray(cv2.GaussianBlur(frame, (0, 0), sigma), dtype=np.float32)
    frame += rng.normal(0.0, rng.uniform(0.0, 8.0), size=frame.shape).astype(np.float32)
    out = np.asarray(np.clip(frame, 0.0, 255.0), dtype=np.uint8)
    if rng.random() < 0.5:
        return np.ascontiguousarray(out[:, ::-1]), np.ascontiguousarray(mask[:, ::-1])
    return out, mask
