"""Skid-steer robot: RC pulses to wheel speeds, terrain-limited motion, slip and energy.

The model is the lab's robot (docs/design.md#the-robot): a Dagu Wild Thumper 6WD chassis whose motor
controller receives a throttle and a steering pulse and mixes them into left and right wheel speeds. Every
function works on arrays over robots, so one robot and a batch of thousands share the same maths.

Description:
    Each side's pulse is ``throttle ± steering_mix × steering`` offset from 1500 µs; a side's wheel
    speed follows the controller's piecewise-linear curve, with a dead-band around neutral, times
    `RobotConfig.speed_scale` (calibrated on the simulated road-following course time,
    `bt-nav experiment calibrate`). Forward speed is the mean of the sides, yaw rate their difference
    over the track width. The ground then keeps only a fraction of that speed
    (`TerrainClassModel.speed_factor`: turf and mulch drag on small wheels; every surface's loss times
    `RobotConfig.surface_loss_scale`, calibrated on the simulated shortcut course time), caps it
    (`max_speed_mps`), realises only part of the yaw rate (`turn_efficiency`: a skid-steer scrubs its
    wheels sideways to turn, which grass resists), and slows the robot on an up-slope. So speed and
    turn rate depend on both the pulse and the surface (docs/calibration.md tabulates them).
    Speed and yaw rate approach their targets with first-order lags;
    longitudinal slip and yaw noise perturb the motion over ground.

    Pivoting: with the throttle at stop, a mild steering pulse (1425/1575) puts each side inside the
    controller's dead-band, so the robot does not turn; a sharp one (1400/1600) pivots it slowly.

Action Space:
    ====================  ===========  ==================================================
    input                 unit         bounds
    ====================  ===========  ==================================================
    throttle pulse        µs           [1000, 2000]; 1500 stop, 1600 slow, 1700 fast
    steering pulse        µs           [1000, 2000]; < 1500 left, > 1500 right
    ====================  ===========  ==================================================

Energy:
    Mechanical work in joules, accumulated per step: rolling resistance ``Crr m g |ds|``, climbing
    ``m g max(dh, 0)`` (nothing is recovered downhill) and skid-steer scrubbing
    ``mu_lat m g |yaw rate| (track / 2) dt`` (the wheels slide sideways at about half the track
    times the yaw rate).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from bt_nav.blackboard.command import PULSE_NEUTRAL_US
from bt_nav.errors import ConfigError
from bt_nav.sim.robot_config import RobotConfig as RobotConfig  # the parameters of this model
from bt_nav.sim.world_model import FloatArray, IntArray, TerrainClassModel

GRAVITY_MPS2 = 9.80665


@dataclass(frozen=True, slots=True)
class TerrainTable:
    """Terrain-class parameters as arrays indexed by terrain id, for vectorised look-up.

    Args:
        rolling_resistance: Rolling-resistance coefficient per class.
        max_speed_mps: Top speed per class, m/s.
        turn_efficiency: Realised fraction of the commanded yaw rate per class.
        slip: Mean longitudinal slip fraction per class.
        speed_factor: Fraction of the commanded (paved) speed kept per class.
    """

    rolling_resistance: FloatArray
    max_speed_mps: FloatArray
    turn_efficiency: FloatArray
    slip: FloatArray
    speed_factor: FloatArray

    @classmethod
    def from_classes(cls, classes: tuple[TerrainClassModel, ...], loss_scale: float = 1.0) -> TerrainTable:
        """Tabulate a world's terrain classes (index = terrain id), each speed loss times `loss_scale`.

        `loss_scale` is `RobotConfig.surface_loss_scale`: a kept speed ``f`` becomes
        ``1 - loss_scale (1 - f)``.
        """
        if not classes:
            raise ConfigError("Expected at least one terrain class, actually: none")
        kept = 1.0 - loss_scale * (1.0 - np.array([c.speed_factor for c in classes], dtype=float))
        if np.any(kept <= 0.0):
            stopped = ", ".join(c.name for c, k in zip(classes, kept, strict=True) if k <= 0.0)
            raise ConfigError(
                "Expected `surface_loss_scale` to leave every surface some speed, actually: "
                f"{loss_scale} stops the robot on {stopped}"
            )
        return cls(
            rolling_resistance=np.array([c.rolling_resistance for c in classes], dtype=float),
            max_speed_mps=np.array([c.max_speed_mps for c in classes], dtype=float),
            turn_efficiency=np.array([c.turn_efficiency for c in classes], dtype=float),
            slip=np.array([c.slip for c in classes], dtype=float),
            speed_factor=kept,
        )


@dataclass(slots=True)
class RobotState:
    """The true state of N robots (one entry per robot).

    Args:
        east_m: East position, m.
        north_m: North position, m.
        heading_rad: Heading clockwise from true north, radians (unwrapped).
        speed_mps: Forward speed of the wheels (before slip), m/s.
        yaw_rate_rps: Yaw rate, clockwise positive, rad/s.
        elevation_m: Ground elevation at the position, m.
        grade: Up-grade along the last step (rise over run).
        distance_m: Cumulative distance over ground, m.
        energy_j: Cumulative mechanical energy, J.
    """

    east_m: FloatArray
    north_m: FloatArray
    heading_rad: FloatArray
    speed_mps: FloatArray
    yaw_rate_rps: FloatArray
    elevation_m: FloatArray
    grade: FloatArray
    distance_m: FloatArray
    energy_j: FloatArray

    @classmethod
    def at_rest(
        cls, east_m: FloatArray, north_m: FloatArray, heading_deg: FloatArray, elevation_m: FloatArray
    ) -> RobotState:
        """Robots standing still at the given poses."""
        zeros = np.zeros_like(east_m, dtype=float)
        return cls(
            east_m=np.array(east_m, dtype=float),
            north_m=np.array(north_m, dtype=float),
            heading_rad=np.radians(np.asarray(heading_deg, dtype=float)),
            speed_mps=zeros.copy(),
            yaw_rate_rps=zeros.copy(),
            elevation_m=np.array(elevation_m, dtype=float),
            grade=zeros.copy(),
            distance_m=zeros.copy(),
            energy_j=zeros.copy(),
        )

    @property
    def heading_deg(self) -> FloatArray:
        """Heading clockwise from true north, in [0, 360) degrees."""
        wrapped: FloatArray = np.mod(np.degrees(self.heading_rad), 360.0)
        return np.where(wrapped >= 360.0, 0.0, wrapped)


def side_speeds_mps(
    throttle_us: FloatArray, steering_us: FloatArray, config: RobotConfig
) -> tuple[FloatArray, FloatArray]:
    """Left and right wheel speeds that the motor controller's mix produces, m/s.

    Args:
        throttle_us: Throttle pulse per robot, µs.
        steering_us: Steering pulse per robot, µs (above 1500 turns right).
        config: Robot parameters.

    Returns:
        Left and right wheel ground speeds (before terrain limits), m/s.
    """
    throttle = np.asarray(throttle_us, dtype=float) - PULSE_NEUTRAL_US
    steer = config.steering_mix * (np.asarray(steering_us, dtype=float) - PULSE_NEUTRAL_US)
    return _pulse_curve(throttle + steer, config), _pulse_curve(throttle - steer, config)


def _pulse_curve(offset_us: FloatArray, config: RobotConfig) -> FloatArray:
    """Odd, piecewise-linear map from a side's pulse offset (µs) to its wheel speed (m/s)."""
    speed = (
        np.interp(np.abs(offset_us), config.pulse_offsets_us, config.pulse_speeds_mps) * config.speed_scale
    )
    signed: FloatArray = np.sign(offset_us) * speed
    return signed


def commanded_motion(
    throttle_us: FloatArray, steering_us: FloatArray, config: RobotConfig
) -> tuple[FloatArray, FloatArray]:
    """Forward speed (m/s) and clockwise yaw rate (rad/s) of a perfect skid-steer for a command."""
    left, right = side_speeds_mps(throttle_us, steering_us, config)
    return 0.5 * (left + right), (left - right) / config.track_m


def slope_factor(grade: FloatArray, config: RobotConfig) -> FloatArray:
    """Speed multiplier on a slope: below 1 uphill, slightly above 1 downhill."""
    factor: FloatArray = np.minimum(
        np.maximum(1.0 - config.slope_speed_gain * grade, config.min_slope_factor),
        config.max_slope_factor,
    )
    return factor


def target_motion(
    throttle_us: FloatArray,
    steering_us: FloatArray,
    terrain_id: IntArray,
    grade: FloatArray,
    table: TerrainTable,
    config: RobotConfig,
) -> tuple[FloatArray, FloatArray]:
    """Speed (m/s) and yaw rate (rad/s) the robot settles to on its ground and slope."""
    speed, yaw = commanded_motion(throttle_us, steering_us, config)
    return ground_target(speed, yaw, terrain_id, grade, table, config)


def ground_target(
    speed_mps: FloatArray,
    yaw_rps: FloatArray,
    terrain_id: IntArray,
    grade: FloatArray,
    table: TerrainTable,
    config: RobotConfig,
) -> tuple[FloatArray, FloatArray]:
    """`target_motion` from the command's `commanded_motion` (which a held command computes once)."""
    cap = table.max_speed_mps[terrain_id]
    kept = speed_mps * table.speed_factor[terrain_id]
    speed = np.minimum(np.maximum(kept, -cap), cap) * slope_factor(grade, config)
    return speed, yaw_rps * table.turn_efficiency[terrain_id]


@dataclass(frozen=True, slots=True)
class Motion:
    """One step's motion over ground, per robot.

    Args:
        ds_m: Signed distance over ground, m.
        dtheta_rad: Heading change, clockwise positive, rad.
    """

    ds_m: FloatArray
    dtheta_rad: FloatArray


def ground_motion(
    state: RobotState,
    slip: FloatArray,
    noise: FloatArray,
    dt_s: float,
    config: RobotConfig,
) -> Motion:
    """Distance and heading change over one step, with slip and yaw noise.

    Args:
        state: Robot state after the speed response for this step.
        slip: Mean slip fraction of the ground under each robot.
        noise: Standard normal draws, shape (N, 3): slip, yaw-rate scale, heading walk.
        dt_s: Step length, s.
        config: Robot parameters.

    Returns:
        The step's motion.
    """
    slip_now = np.minimum(np.maximum(slip * (1.0 + config.slip_noise * noise[:, 0]), 0.0), 1.0)
    ds = state.speed_mps * (1.0 - slip_now) * dt_s
    walk = config.yaw_noise_rad_per_sqrt_m * np.sqrt(np.abs(ds)) * noise[:, 2]
    dtheta = state.yaw_rate_rps * dt_s * (1.0 + config.yaw_slip_noise * noise[:, 1]) + walk
    return Motion(ds_m=ds, dtheta_rad=dtheta)


def respond(
    state: RobotState,
    speed_target: FloatArray,
    yaw_target: FloatArray,
    dt_s: float,
    config: RobotConfig,
) -> None:
    """First-order approach of speed and yaw rate to their targets over one step (in place).

    Friction holds the robot once a zero target has brought it below `RobotConfig.rest_speed_mps`
    (or the matching yaw rate), so a neutral command stops it rather than letting it creep forever.
    """
    alpha_v, alpha_w = response_gains(dt_s, config)
    speed = state.speed_mps + alpha_v * (speed_target - state.speed_mps)
    yaw = state.yaw_rate_rps + alpha_w * (yaw_target - state.yaw_rate_rps)
    rest_yaw = rest_yaw_rps(config)
    state.speed_mps = np.where((speed_target == 0.0) & (np.abs(speed) < config.rest_speed_mps), 0.0, speed)
    state.yaw_rate_rps = np.where((yaw_target == 0.0) & (np.abs(yaw) < rest_yaw), 0.0, yaw)


def response_gains(dt_s: float, config: RobotConfig) -> tuple[float, float]:
    """Fractions of the gap to the speed and yaw-rate targets closed in one step of `dt_s`."""
    return float(-np.expm1(-dt_s / config.speed_tau_s)), float(-np.expm1(-dt_s / config.yaw_tau_s))


def rest_yaw_rps(config: RobotConfig) -> float:
    """Yaw rate below which friction holds a robot commanded not to turn (`rest_speed_mps` at a side)."""
    return config.rest_speed_mps / (0.5 * config.track_m)


def proposed_position(state: RobotState, motion: Motion) -> tuple[FloatArray, FloatArray]:
    """Position after the motion, integrated at the mid-step heading (east = sin, north = cos)."""
    mid = state.heading_rad + 0.5 * motion.dtheta_rad
    return state.east_m + motion.ds_m * np.sin(mid), state.north_m + motion.ds_m * np.cos(mid)


def step_energy_j(
    ds_m: FloatArray,
    dh_m: FloatArray,
    dtheta_rad: FloatArray,
    rolling_resistance: FloatArray,
    config: RobotConfig,
) -> FloatArray:
    """Mechanical energy of one step: rolling, climbing and skid-steer scrubbing, J.

    Args:
        ds_m: Distance over ground this step, m (sign ignored).
        dh_m: Elevation change this step, m (only climbing costs).
        dtheta_rad: Heading change this step, rad (sign ignored).
        rolling_resistance: Rolling-resistance coefficient of the ground under each robot.
        config: Robot parameters.

    Returns:
        Energy per robot, J.
    """
    weight = config.mass_kg * GRAVITY_MPS2
    rolling = rolling_resistance * weight * np.abs(ds_m)
    climbing = weight * np.maximum(dh_m, 0.0)
    scrubbing = config.lateral_friction * weight * np.abs(dtheta_rad) * 0.5 * config.track_m
    energy: FloatArray = rolling + climbing + scrubbing
    return energy


def collides(
    east_m: FloatArray,
    north_m: FloatArray,
    radius_m: float,
    circles: FloatArray,
    segments: FloatArray,
) -> npt.NDArray[np.bool_]:
    """True where a disc of `radius_m` at each point overlaps an obstacle.

    Args:
        east_m: East position per robot, m.
        north_m: North position per robot, m.
        radius_m: Radius of the robot's bounding disc, m.
        circles: Round obstacles, shape (K, 3): east, north, radius (m).
        segments: Straight obstacles, shape (L, 5): e1, n1, e2, n2, half-thickness (m).

    Returns:
        One flag per robot.
    """
    hit = np.zeros(np.shape(east_m), dtype=bool)
    if len(circles):
        de, dn = _away_from_circles(east_m, north_m, circles)
        reach = circles[None, :, 2] + radius_m
        hit |= np.any(de * de + dn * dn < reach * reach, axis=1)
    if len(segments):
        gap = _distance_to_segments(east_m, north_m, segments) - segments[None, :, 4]
        hit |= np.any(gap < radius_m, axis=1)
    return hit


def _distance_to_segments(east_m: FloatArray, north_m: FloatArray, segments: FloatArray) -> FloatArray:
    """Distance from each point to each segment's centre line, shape (N, L), m."""
    away_e, away_n = _away_from_segments(east_m, north_m, segments)
    distance: FloatArray = np.sqrt(away_e * away_e + away_n * away_n)
    return distance


def _away_from_circles(
    east_m: FloatArray, north_m: FloatArray, circles: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """From each circle's centre to each point, east and north, shape (N, K), m."""
    return east_m[:, None] - circles[None, :, 0], north_m[:, None] - circles[None, :, 1]


def _away_from_segments(
    east_m: FloatArray, north_m: FloatArray, segments: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """From each segment's nearest centre-line point to each point, east and north, shape (N, L), m."""
    e1, n1 = segments[None, :, 0], segments[None, :, 1]
    de, dn = segments[None, :, 2] - e1, segments[None, :, 3] - n1
    length2 = np.maximum(de * de + dn * dn, 1e-12)
    pe, pn = east_m[:, None] - e1, north_m[:, None] - n1
    t = np.minimum(np.maximum((pe * de + pn * dn) / length2, 0.0), 1.0)
    return pe - t * de, pn - t * dn


def slide(
    east_m: FloatArray,
    north_m: FloatArray,
    to_east_m: FloatArray,
    to_north_m: FloatArray,
    circles: FloatArray,
    segments: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Where robots whose step would hit an obstacle end up: slid along the surface they touch.

    The step from (`east_m`, `north_m`) to (`to_east_m`, `to_north_m`) loses its part along the
    normal of the nearest obstacle surface, pointing into it; the part along the surface remains. So
    a glancing contact (a trunk brushed by the robot's flank, out of the sonars' cones) drags the
    robot past it, as a real bumper scrapes by, while a head-on one leaves almost no step at all: a
    robot stopped dead by a brushed trunk would press against it until patience ran out.

    Returns:
        The slid positions (the caller tests them for collisions again).
    """
    gaps, away_e, away_n = [], [], []
    if len(circles):
        ce, cn = _away_from_circles(east_m, north_m, circles)
        gaps.append(np.hypot(ce, cn) - circles[None, :, 2])
        away_e.append(ce)
        away_n.append(cn)
    if len(segments):
        se, sn = _away_from_segments(east_m, north_m, segments)
        gaps.append(np.hypot(se, sn) - segments[None, :, 4])
        away_e.append(se)
        away_n.append(sn)
    if not gaps:
        return to_east_m, to_north_m
    rows = np.arange(len(east_m))
    nearest = np.argmin(np.concatenate(gaps, axis=1), axis=1)
    normal_e = np.concatenate(away_e, axis=1)[rows, nearest]
    normal_n = np.concatenate(away_n, axis=1)[rows, nearest]
    length = np.maximum(np.hypot(normal_e, normal_n), 1e-12)
    normal_e, normal_n = normal_e / length, normal_n / length
    step_e, step_n = to_east_m - east_m, to_north_m - north_m
    into = np.minimum(step_e * normal_e + step_n * normal_n, 0.0)
    return east_m + step_e - into * normal_e, north_m + step_n - into * normal_n
