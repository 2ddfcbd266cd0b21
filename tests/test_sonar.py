"""Sonar ray-casting against known obstacles, the analog read-out chain, and vectorisation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_world import TREE, WALL, FlatWorld

from bt_nav.sim import sonar
from bt_nav.sim.sonar import METRES_PER_INCH, SonarConfig

CONFIG = SonarConfig(noise_sigma_in=0.0)
CIRCLES, SEGMENTS = np.array([TREE]), np.array([WALL])
CENTRE_MOUNT = CONFIG.mounts[1].forward_m
SIDE_MOUNT = CONFIG.mounts[0]
ADC_STEP_IN = 512.0 / 1023.0


def _true_ranges(east: float, north: float, heading: float) -> np.ndarray:
    rays = sonar.sonar_rays(np.array([east]), np.array([north]), np.array([heading]), CONFIG)
    cast = sonar.cast_rays(rays, CIRCLES, SEGMENTS, CONFIG.max_range_in * METRES_PER_INCH)
    return sonar.cone_ranges_m(cast, CONFIG)[0]


def _read(east: float, north: float, heading: float) -> tuple[np.ndarray, np.ndarray]:
    inches, metres = sonar.read_sonars(
        np.array([east]), np.array([north]), np.array([heading]), CIRCLES, SEGMENTS, np.zeros((1, 3)), CONFIG
    )
    return inches[0], metres[0]


def test_centre_sonar_ranges_a_tree_dead_ahead_exactly() -> None:
    east, north, radius = TREE
    ranges = _true_ranges(east, north - 4.0, 0.0)
    assert ranges[1] == pytest.approx(4.0 - radius - CENTRE_MOUNT, abs=1e-12)
    assert np.isinf(ranges[0]) and np.isinf(ranges[2])


def test_a_cone_ranges_an_off_axis_tree_along_its_nearest_ray() -> None:
    east, north, radius = TREE
    ray_deg = CONFIG.cone_half_angle_deg / 2  # the centre cone's rays: 0, ±7.5, ±15 degrees
    distance = 3.0  # from the centre mount to the tree centre, along the 7.5-degree ray
    mount_east = east - distance * math.sin(math.radians(ray_deg))
    mount_north = north - distance * math.cos(math.radians(ray_deg))
    ranges = _true_ranges(mount_east, mount_north - CENTRE_MOUNT, 0.0)
    assert ranges[1] == pytest.approx(distance - radius, abs=1e-12)


def test_all_three_sonars_range_a_wall_behind_at_the_analytic_distances() -> None:
    _, wall_north, _, _, half = WALL
    robot_north = wall_north + 5.0  # 5 m north of the wall, facing south at it
    ranges = _true_ranges(0.0, robot_north, 180.0)
    assert ranges[1] == pytest.approx(5.0 - half - CENTRE_MOUNT, abs=1e-12)
    nearest_ray_deg = abs(SIDE_MOUNT.yaw_deg) - CONFIG.cone_half_angle_deg
    mount_north = robot_north - SIDE_MOUNT.forward_m
    side = (mount_north - (wall_north + half)) / math.cos(math.radians(nearest_ray_deg))
    assert ranges[0] == pytest.approx(side, abs=1e-12)
    assert ranges[2] == pytest.approx(side, abs=1e-12)


def test_wall_end_caps_are_round() -> None:
    e1, n1, _, _, half = WALL
    ranges = _true_ranges(e1 - 3.0, n1, 90.0)  # facing east at the wall's west end
    assert ranges[1] == pytest.approx(3.0 - half - CENTRE_MOUNT, abs=1e-12)


def test_readings_are_adc_quantised_inches_within_half_a_step() -> None:
    east, north, radius = TREE
    inches, metres = _read(east, north - 3.0, 0.0)
    true_in = (3.0 - radius - CENTRE_MOUNT) / METRES_PER_INCH
    assert abs(inches[1] - true_in) <= ADC_STEP_IN / 2 + 1e-9
    counts = inches[1] / ADC_STEP_IN
    assert counts == pytest.approx(round(counts), abs=1e-9)
    assert metres[1] == pytest.approx(inches[1] * METRES_PER_INCH)


def test_no_echo_reads_maximum_inches_and_infinite_metres() -> None:
    inches, metres = _read(50.0, 50.0, 0.0)
    assert inches == pytest.approx([254.0] * 3, abs=ADC_STEP_IN)
    assert np.isinf(metres).all()


def test_an_obstacle_inside_the_minimum_range_reads_six_inches() -> None:
    east, north, radius = TREE
    inches, _ = _read(east, north - radius - CENTRE_MOUNT - 0.05, 0.0)
    assert inches[1] == pytest.approx(6.0, abs=ADC_STEP_IN)
    assert inches[1] < 10.0  # the robot's stop rule fires


def test_vectorised_cast_equals_one_pose_at_a_time() -> None:
    rng = np.random.default_rng(0)
    east, north = rng.uniform(-25, 25, 200), rng.uniform(-15, 35, 200)
    heading = rng.uniform(0, 360, 200)
    rays = sonar.sonar_rays(east, north, heading, CONFIG)
    batch = sonar.cone_ranges_m(sonar.cast_rays(rays, CIRCLES, SEGMENTS, 6.45), CONFIG)
    single = np.array([_true_ranges(e, n, h) for e, n, h in zip(east, north, heading, strict=True)])
    np.testing.assert_array_equal(batch, single)
    assert np.isfinite(batch).any()


def test_simulation_samples_sonar_at_its_rate() -> None:
    from bt_nav.sim.simulation import BatchSimulation

    sim = BatchSimulation(FlatWorld(), seeds=(0,))
    assert sim.sonar_time_s == 0.0
    sim.run(3, 1500, 1500)
    assert sim.sonar_time_s == pytest.approx(0.1)
