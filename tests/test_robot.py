"""Skid-steer kinematics and energy: speed and turning per terrain, pivoting, slopes, collisions."""

from __future__ import annotations

import numpy as np
import pytest
from sim_world import GRASS, SIDEWALK, SLOPE, SLOPE_GRADE, FlatWorld, Pose

from bt_nav.errors import ConfigError
from bt_nav.sim import robot
from bt_nav.sim.robot import GRAVITY_MPS2, RobotConfig
from bt_nav.sim.simulation import BatchSimulation

QUIET = RobotConfig(slip_noise=0.0, yaw_noise_rad_per_sqrt_m=0.0, yaw_slip_noise=0.0)
FAST, SLOW, STOP = 1700, 1600, 1500
RIGHT, SHARP_RIGHT, NONE = 1575, 1600, 1500

# Start poses on each terrain, with open ground ahead (heading east keeps the terrain).
ON_SIDEWALK = Pose(-50.0, 50.0, 0.0)
ON_GRASS = Pose(150.0, 50.0, 0.0)


def _batch(start: Pose, config: RobotConfig = QUIET) -> BatchSimulation:
    return BatchSimulation(FlatWorld(start=start), robot=config, seeds=(0,))


def _drive(sim: BatchSimulation, seconds: float, throttle: int, steering: int) -> None:
    sim.run(round(seconds / sim.sensors.physics_dt_s), throttle, steering)


@pytest.mark.parametrize(
    ("start", "terrain", "throttle", "pulse_speed"),
    [
        (ON_SIDEWALK, SIDEWALK, FAST, 0.85),
        (ON_SIDEWALK, SIDEWALK, SLOW, 0.45),
        (ON_GRASS, GRASS, FAST, 0.85),
        (ON_GRASS, GRASS, SLOW, 0.45),
    ],
)
def test_straight_line_speed_is_the_pulse_speed_capped_by_terrain_less_slip(
    start: Pose, terrain: object, throttle: int, pulse_speed: float
) -> None:
    sim = _batch(start)
    _drive(sim, 5.0, throttle, NONE)
    before = sim.state.distance_m[0]
    _drive(sim, 10.0, throttle, NONE)
    measured = (sim.state.distance_m[0] - before) / 10.0
    expected = min(pulse_speed, terrain.max_speed_mps) * (1.0 - terrain.slip)  # type: ignore[attr-defined]
    assert measured == pytest.approx(expected, rel=1e-3)
    assert sim.state.heading_deg[0] == pytest.approx(0.0, abs=1e-9)


def _fitted_radius(east: np.ndarray, north: np.ndarray) -> float:
    """Least-squares (Kasa) circle fit: radius through the points, m."""
    design = np.column_stack([2 * east, 2 * north, np.ones_like(east)])
    (a, b, c), *_ = np.linalg.lstsq(design, east**2 + north**2, rcond=None)
    return float(np.sqrt(c + a * a + b * b))


def _circle(start: Pose, steering: int) -> float:
    sim = _batch(start)
    _drive(sim, 5.0, FAST, steering)
    east, north = [], []
    for _ in range(400):
        sim.step(FAST, steering)
        east.append(sim.state.east_m[0])
        north.append(sim.state.north_m[0])
    return _fitted_radius(np.array(east), np.array(north))


@pytest.mark.parametrize(
    ("start", "terrain", "steering"),
    [
        (ON_SIDEWALK, SIDEWALK, RIGHT),
        (ON_SIDEWALK, SIDEWALK, SHARP_RIGHT),
        (ON_GRASS, GRASS, RIGHT),
        (ON_GRASS, GRASS, SHARP_RIGHT),
    ],
)
def test_turning_radius_follows_mixing_terrain_cap_and_turn_efficiency(
    start: Pose, terrain: object, steering: int
) -> None:
    speed, yaw = robot.commanded_motion(np.array([FAST]), np.array([steering]), QUIET)
    ground = min(speed[0], terrain.max_speed_mps) * (1.0 - terrain.slip)  # type: ignore[attr-defined]
    expected = ground / (yaw[0] * terrain.turn_efficiency)  # type: ignore[attr-defined]
    assert _circle(start, steering) == pytest.approx(expected, rel=0.01)


def test_grass_turns_wider_than_sidewalk_and_sharp_turns_tighter() -> None:
    sidewalk, grass = _circle(ON_SIDEWALK, RIGHT), _circle(ON_GRASS, RIGHT)
    assert grass > sidewalk
    assert _circle(ON_SIDEWALK, SHARP_RIGHT) < sidewalk
    assert 1.0 < sidewalk < 4.0


def test_at_stop_a_mild_turn_does_not_pivot_and_a_sharp_one_pivots_slowly() -> None:
    mild = _batch(ON_SIDEWALK)
    _drive(mild, 3.0, STOP, RIGHT)
    assert mild.state.heading_deg[0] == 0.0
    sharp = _batch(ON_SIDEWALK)
    _drive(sharp, 3.0, STOP, SHARP_RIGHT)
    assert 5.0 < sharp.state.heading_deg[0] < 90.0
    assert sharp.state.distance_m[0] == pytest.approx(0.0, abs=1e-12)


def test_left_pulse_turns_counter_clockwise() -> None:
    sim = _batch(ON_SIDEWALK)
    _drive(sim, 2.0, FAST, 1425)
    assert 180.0 < sim.state.heading_deg[0] < 360.0


def _energy_for_distance(start: Pose, distance_m: float) -> tuple[float, float]:
    sim = _batch(Pose(start.east_m, start.north_m, 90.0 if start.east_m < 200 else start.heading_deg))
    while sim.state.distance_m[0] < distance_m:
        sim.step(FAST, NONE)
    return float(sim.state.energy_j[0]), float(sim.state.distance_m[0])


def test_the_same_path_costs_more_on_grass_than_on_sidewalk() -> None:
    sidewalk_j, sidewalk_m = _energy_for_distance(Pose(0.0, 50.0, 90.0), 20.0)
    grass_j, grass_m = _energy_for_distance(Pose(120.0, 50.0, 90.0), 20.0)
    assert grass_j / grass_m > 2.0 * sidewalk_j / sidewalk_m
    weight = QUIET.mass_kg * GRAVITY_MPS2
    assert sidewalk_j == pytest.approx(SIDEWALK.rolling_resistance * weight * sidewalk_m, rel=1e-9)


def test_climbing_costs_m_g_dh_and_descending_recovers_nothing() -> None:
    weight = QUIET.mass_kg * GRAVITY_MPS2
    up = _batch(Pose(210.0, 0.0, 90.0))
    _drive(up, 20.0, FAST, NONE)
    rise = up.state.elevation_m[0] - SLOPE_GRADE * 10.0
    rolling = SLOPE.rolling_resistance * weight * up.state.distance_m[0]
    assert up.state.energy_j[0] == pytest.approx(rolling + weight * rise, rel=1e-9)
    down = _batch(Pose(260.0, 0.0, 270.0))
    _drive(down, 20.0, FAST, NONE)
    rolling = SLOPE.rolling_resistance * weight * down.state.distance_m[0]
    assert down.state.energy_j[0] == pytest.approx(rolling, rel=1e-9)


def test_up_slope_slows_the_robot() -> None:
    up, down = _batch(Pose(210.0, 0.0, 90.0)), _batch(Pose(260.0, 0.0, 270.0))
    _drive(up, 10.0, FAST, NONE)
    _drive(down, 10.0, FAST, NONE)
    flat_speed = 0.85 * (1.0 - SLOPE.slip)
    assert up.state.distance_m[0] / 10.0 < 0.8 * flat_speed
    assert down.state.distance_m[0] > up.state.distance_m[0]


def test_turning_costs_scrubbing_energy() -> None:
    weight = QUIET.mass_kg * GRAVITY_MPS2
    sim = _batch(ON_SIDEWALK)
    _drive(sim, 3.0, STOP, SHARP_RIGHT)
    turned = np.radians(sim.state.heading_deg[0])
    expected = QUIET.lateral_friction * weight * turned * 0.5 * QUIET.track_m
    assert sim.state.energy_j[0] == pytest.approx(expected, rel=1e-9)


def test_robot_stops_at_an_obstacle_instead_of_passing_through() -> None:
    sim = _batch(Pose(0.0, 20.0, 0.0))  # the tree at (0, 30), radius 0.5, dead ahead
    _drive(sim, 30.0, FAST, NONE)
    gap = 30.0 - sim.state.north_m[0] - 0.5
    assert 0.0 < gap - QUIET.body_radius_m < 0.1


def test_a_glancing_contact_slides_the_robot_past_the_obstacle() -> None:
    """A trunk brushed by the flank (0.6 m off the path, under the 0.75 m of radii) drags it aside."""
    sim = _batch(Pose(0.6, 20.0, 0.0))  # the tree at (0, 30), radius 0.5, just left of the path
    _drive(sim, 30.0, FAST, NONE)
    assert sim.state.north_m[0] > 35.0  # past the tree, not pressed against it
    assert sim.state.east_m[0] >= 0.75 - 1e-9  # never through it
    assert sim.state.distance_m[0] == pytest.approx(sim.state.north_m[0] - 20.0, abs=0.2)


def test_slip_noise_makes_runs_differ_by_seed() -> None:
    world = FlatWorld(start=ON_SIDEWALK)
    sim = BatchSimulation(world, seeds=(1, 2))
    sim.run(100, FAST, NONE)
    assert sim.state.east_m[0] != sim.state.east_m[1]


def test_config_rejects_a_malformed_pulse_curve() -> None:
    with pytest.raises(ConfigError, match="pulse_offsets_us"):
        RobotConfig(pulse_offsets_us=(0.0, 50.0, 40.0), pulse_speeds_mps=(0.0, 0.1, 0.2))


@pytest.mark.parametrize("throttle", [SLOW, FAST])
def test_speed_depends_on_pulse_scale_and_surface(throttle: int) -> None:
    lawn = GRASS.__class__(GRASS.name, GRASS.rolling_resistance, 5.0, GRASS.turn_efficiency, GRASS.slip, 0.6)
    table = robot.TerrainTable.from_classes((SIDEWALK, lawn))
    scaled = QUIET.model_copy(update={"speed_scale": 0.7})
    ids, none, flat = np.array([0, 1]), np.full(2, float(NONE)), np.zeros(2)
    base, _ = robot.target_motion(np.full(2, float(throttle)), none, ids, flat, table, QUIET)
    slower, _ = robot.target_motion(np.full(2, float(throttle)), none, ids, flat, table, scaled)
    assert slower == pytest.approx(0.7 * base)
    assert base[1] == pytest.approx(0.6 * base[0])  # the lawn keeps 60 % of the paved speed at any pulse


def test_a_batch_of_one_keeps_the_surface_speed_factor_like_the_batch() -> None:
    world = FlatWorld(start=ON_GRASS)
    slow_lawn = GRASS.__class__(GRASS.name, GRASS.rolling_resistance, 5.0, 0.5, 0.0, 0.5)
    world.terrain_classes = (SIDEWALK, slow_lawn, SLOPE)
    one = BatchSimulation(world, robot=QUIET, seeds=(0,))
    two = BatchSimulation(world, robot=QUIET, seeds=(0, 1))
    for sim in (one, two):
        _drive(sim, 10.0, FAST, NONE)
    assert one.state.distance_m[0] == pytest.approx(two.state.distance_m[0])
    assert one.state.distance_m[0] == pytest.approx(0.5 * 0.85 * 10.0, rel=0.05)
