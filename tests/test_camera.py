"""The forward camera: its road mask matches the world's raster geometry (speed: benchmarks/camera.py)."""

from pathlib import Path

import numpy as np
import pytest

from bt_nav.sim.camera import Camera
from bt_nav.sim.world import Pose, World, load_world

STRAIGHT = Path(__file__).parent / "data" / "worlds" / "straight"


@pytest.fixture(scope="module")
def straight() -> World:
    return load_world(STRAIGHT)


def test_looking_along_the_sidewalk_puts_the_road_centred_at_the_bottom(straight: World) -> None:
    camera = Camera(straight, seed=0)
    image, mask = camera.render(Pose(0.0, 0.0, 90.0))
    assert image.shape == (120, 160, 3) and image.dtype == np.uint8
    assert mask.shape == (120, 160) and mask.dtype == np.bool_
    assert mask[-1].all()  # the 2 m sidewalk fills the view just in front of the camera
    row = mask[30]  # about 6 m ahead: a band narrower than the image, centred
    columns = np.flatnonzero(row)
    assert 0 < len(columns) < 60
    assert abs(columns.mean() - 79.5) < 2.0
    assert len(columns) == columns[-1] - columns[0] + 1
    assert not mask[:20].any()  # sky


def test_looking_across_the_sidewalk_gives_a_horizontal_band(straight: World) -> None:
    camera = Camera(straight, seed=0)
    _, mask = camera.render(Pose(0.0, -2.0, 0.0))  # 1 m to 3 m ahead lies paving
    rows = np.flatnonzero(mask.any(axis=1))
    assert mask[rows].all()  # full-width rows
    assert 30 < rows.min() < rows.max() < 70
    assert not mask[-1].any()


@pytest.mark.parametrize(
    "pose",
    [Pose(-9.2, -38.9, 147.0), Pose(-12.0, -33.0, 200.0), Pose(-44.3, -124.8, 280.0)],
)
def test_mask_matches_ray_cast_raster_lookups(pose: Pose) -> None:
    world = load_world("aldrich")
    camera = Camera(world, seed=1)
    _, mask = camera.render(pose)
    east, north, ground = camera.ground_points(pose)
    truth = world.on_sidewalk(east, north) & ground
    assert (mask == truth).mean() > 0.995
    assert truth.any()


def test_frames_vary_but_repeat_per_seed(straight: World) -> None:
    pose = Pose(0.0, 0.0, 90.0)
    first = [Camera(straight, seed=3).render(pose)[0] for _ in range(2)]
    assert np.array_equal(first[0], first[1])
    camera = Camera(straight, seed=3)
    a, b = camera.render(pose)[0], camera.render(pose)[0]
    assert not np.array_equal(a, b)
    road, grass = a[100][70:90].mean(), a[30][:10].mean()
    assert road != grass
