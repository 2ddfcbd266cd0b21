"""The forward camera: geometry of the road mask, standing objects that hide it, fixed shadows, haze.

Speed: benchmarks/camera.py.
"""

from pathlib import Path

import numpy as np
import pytest

from bt_nav.sim.camera import Camera
from bt_nav.sim.ground_texture import world_ground
from bt_nav.sim.scene import world_objects, world_sun
from bt_nav.sim.world import Pose, World, load_world

STRAIGHT = Path(__file__).parent / "data" / "worlds" / "straight"


@pytest.fixture(scope="module")
def straight() -> World:
    return load_world(STRAIGHT)


def test_looking_along_the_sidewalk_puts_the_road_centred_at_the_bottom(straight: World) -> None:
    camera = Camera(straight, seed=0, people_per_km=0.0)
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
    camera = Camera(straight, seed=0, people_per_km=0.0)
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
    hidden = camera.occlusion(pose)
    _, mask = camera.render(pose)
    east, north, ground = camera.ground_points(pose)
    truth = world.on_sidewalk(east, north) & ground & ~hidden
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


def test_a_frame_is_the_same_whether_or_not_the_frames_before_it_were_rendered(straight: World) -> None:
    poses = [Pose(-30.0 + 2.0 * k, 0.0, 90.0 + 5.0 * k) for k in range(4)]
    camera, skipping = Camera(straight, seed=5), Camera(straight, seed=5)
    rendered = [camera.render(pose) for pose in poses]
    taken = [skipping.capture(pose) for pose in poses]
    last_image, last_mask = taken[-1]()  # only the last frame rendered
    assert np.array_equal(last_image, rendered[-1][0]) and np.array_equal(last_mask, rendered[-1][1])
    again_image, _ = taken[-1]()
    assert np.array_equal(again_image, last_image)  # rendering a taken frame again gives the same pixels
    first_image, _ = taken[0]()  # and an earlier one rendered late is the frame it was
    assert np.array_equal(first_image, rendered[0][0])
    assert not np.array_equal(rendered[-2][0], rendered[-1][0])


def test_people_on_the_path_hide_it_and_are_not_road(straight: World) -> None:
    pose = Pose(-30.0, 0.0, 90.0)
    crowd = Camera(straight, seed=4, people_per_km=300.0)
    _, mask = crowd.render(pose)
    hidden = crowd.occlusion(pose)
    east, north, ground = crowd.ground_points(pose)
    paving = straight.on_sidewalk(east, north) & ground
    assert (hidden & paving).sum() > 20  # people stand on the path in view ...
    assert not mask[hidden].any()  # ... and the road behind them is not road
    assert np.array_equal(mask, paving & ~hidden)
    assert hidden[: round(crowd.height * 0.15)].any()  # they stand taller than the camera, into the sky
    again = Camera(straight, seed=4, people_per_km=300.0)
    assert np.array_equal(again.occlusion(pose), hidden)  # placed by the seed


def test_trees_rise_above_the_horizon_in_perspective() -> None:
    world = load_world("aldrich")
    objects = world_objects(world)
    trunk = objects.columns[np.argmax(objects.columns[:, 2])]  # the thickest trunk
    camera = Camera(world, seed=0, people_per_km=0.0)
    near, far = (camera.occlusion(Pose(trunk[0], trunk[1] - d, 0.0)) for d in (4.0, 12.0))  # looking north
    base = 59.5 - camera.focal_px * np.tan(np.radians(15.0) - np.arctan(0.3 / (4.0 - trunk[2])))
    assert near[: round(base) - 1, 80].all() and not near[round(base) + 1 :, 80].any()  # foot to frame top
    assert near[0].sum() > far[0].sum() > 0  # nearer looks wider


def test_shadows_are_fixed_to_the_objects_by_one_sun() -> None:
    world = load_world("aldrich")
    light = world_ground(world)[:, :, 3]
    grid, offset = world.raster.grid, world_sun(world).shadow_per_metre
    columns = world_objects(world).columns
    trees = columns[(columns[:, 2] > 0.12) & (columns[:, 4] > 2.0)]  # trunks, not posts or bins
    for east, north in trees[:, :2] + offset * 1.5:  # where 1.5 m of each trunk casts its shadow
        rows, cols, inside = grid.cell(east, north)
        assert not inside or light[rows, cols] < 80
    rows, cols, _ = grid.cell(trees[:, 0] - offset[0] * 1.5, trees[:, 1] - offset[1] * 1.5)  # the sunny side
    assert np.median(light[rows, cols]) > 200


def test_ground_reaches_a_hazy_horizon_and_paving_varies_in_colour(straight: World) -> None:
    camera = Camera(straight, seed=0, people_per_km=0.0)
    image, _ = camera.render(Pose(0.0, 1.5, 0.0))  # looking north, across grass
    far_ground = np.flatnonzero(camera._below.all(axis=1) & ~camera._ground.any(axis=1))
    assert len(far_ground) >= 1  # rows beyond the mask's range still see ground ...
    grass = image[-10:].astype(float)
    hazy = image[far_ground].astype(float)
    assert (grass[:, :, 1] - grass[:, :, 2]).mean() > 1.3 * (
        hazy[:, :, 1] - hazy[:, :, 2]
    ).mean()  # ... hazed grey
    world = load_world("aldrich")
    texture, paved = world_ground(world), world.raster.ids == world.sidewalk_id
    rows, cols = np.nonzero(paved)
    medians = []
    for i in range(0, len(rows), len(rows) // 40):  # 40 places spread along the paths
        r, c = slice(rows[i] - 15, rows[i] + 15), slice(cols[i] - 15, cols[i] + 15)  # 3 m windows
        medians.append(np.median(texture[r, c, :3][paved[r, c]], axis=0))
    assert np.ptp(np.array(medians), axis=0).max() > 40  # paving is not one grey across the park
