"""Three forward ultrasonic sonars, ray-cast against the world's obstacles, read as the robot reads them.

Description:
    The robot carries three MaxBotix LV-MaxSonar-EZ analog sonars (left, centre, right;
    docs/design.md#the-robot).
    Each cone is sampled by a fan of rays; a cone's range is the nearest hit of its rays against the
    obstacle circles and thick segments (capsules). The LV-EZ outputs Vcc/512 volts per inch, from
    6 in (anything nearer reads 6 in) to 254 in (6.45 m); the IOIO samples it with a 10-bit ADC
    referenced to 3.3 V and the app converts with ``inches = volts / (3.3 / 512)``, so readings come
    in steps of 512/1023 ≈ 0.5 in. The work is vectorised over robots and rays, with a broad phase
    that keeps only obstacles within reach of each robot.

Observation Space:
    ==================  ======  =============================================================
    output              unit    bounds
    ==================  ======  =============================================================
    inches (N, 3)       in      [6, 254] quantised; left, centre, right
    metres (N, 3)       m       [0.15, 6.45], or inf where nothing is in range (no echo)
    ==================  ======  =============================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from bt_nav.sim.world_model import FloatArray, IntArray

METRES_PER_INCH = 0.0254


class SonarMount(BaseModel):
    """Where a sonar sits on the chassis and where it points.

    Args:
        forward_m: Offset ahead of the robot's centre, m.
        left_m: Offset to the left of the centre line, m.
        yaw_deg: Pointing direction relative to the robot's heading, clockwise positive, degrees.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    forward_m: float
    left_m: float
    yaw_deg: float


def _default_mounts() -> tuple[SonarMount, SonarMount, SonarMount]:
    """Left, centre, right mounts (assumed): on the front bumper, the side ones splayed 30 degrees."""
    return (
        SonarMount(forward_m=0.20, left_m=0.10, yaw_deg=-30.0),
        SonarMount(forward_m=0.22, left_m=0.0, yaw_deg=0.0),
        SonarMount(forward_m=0.20, left_m=-0.10, yaw_deg=30.0),
    )


class SonarConfig(BaseModel):
    """The sonar ring: rate, geometry and the analog chain."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    period_s: float = Field(
        0.1, gt=0.0, description="Interval between readings (the LV-EZ free-runs at 20 Hz), s."
    )
    mounts: tuple[SonarMount, SonarMount, SonarMount] = Field(
        default_factory=_default_mounts, description="Left, centre and right sonar mounts."
    )
    cone_half_angle_deg: float = Field(
        15.0,
        gt=0.0,
        lt=90.0,
        description="Half-width of each detection cone for a person-sized target (assumed "
        "between the LV-EZ1's wide and the EZ4's narrow beam), degrees.",
    )
    rays_per_cone: int = Field(5, ge=1, description="Rays that sample each cone.")
    min_range_in: float = Field(6.0, ge=0.0, description="Nearest reading of the LV-EZ, in.")
    max_range_in: float = Field(254.0, gt=0.0, description="Farthest reading of the LV-EZ, in.")
    noise_sigma_in: float = Field(
        0.5, ge=0.0, description="Range noise per reading (assumed, about one ADC step), in."
    )
    vref_v: float = Field(3.3, gt=0.0, description="Sonar supply and ADC reference voltage, V.")
    adc_bits: int = Field(10, ge=1, description="Resolution of the IOIO's ADC, bits.")


@dataclass(frozen=True, slots=True)
class Rays:
    """A fan of rays per robot, shape (N, R): origins and unit directions (east, north).

    Args:
        east_m: Ray origin east, m.
        north_m: Ray origin north, m.
        dir_east: Direction east component.
        dir_north: Direction north component.
    """

    east_m: FloatArray
    north_m: FloatArray
    dir_east: FloatArray
    dir_north: FloatArray


@lru_cache(maxsize=16)
def _fan(config: SonarConfig) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per-ray mount offsets (forward, left; m) and yaw relative to the heading (rad), cached."""
    mounts, rays = config.mounts, config.rays_per_cone
    spread = np.linspace(-1.0, 1.0, rays) if rays > 1 else np.zeros(1)
    fwd = np.repeat([m.forward_m for m in mounts], rays)
    left = np.repeat([m.left_m for m in mounts], rays)
    yaw = np.repeat([m.yaw_deg for m in mounts], rays)
    yaw = yaw + np.tile(spread * config.cone_half_angle_deg, len(mounts))
    return fwd, left, np.radians(yaw)


def sonar_rays(east_m: FloatArray, north_m: FloatArray, heading_deg: FloatArray, config: SonarConfig) -> Rays:
    """The rays of all three cones for each robot pose, shape (N, 3 * rays_per_cone)."""
    fwd, left, yaw = _fan(config)
    heading = np.radians(heading_deg)[:, None]
    sin_h, cos_h = np.sin(heading), np.cos(heading)
    origin_e = east_m[:, None] + fwd * sin_h - left * cos_h
    origin_n = north_m[:, None] + fwd * cos_h + left * sin_h
    ray_heading = heading + yaw
    return Rays(origin_e, origin_n, np.sin(ray_heading), np.cos(ray_heading))


def _ray_circle(
    oe: FloatArray,
    on: FloatArray,
    de: FloatArray,
    dn: FloatArray,
    ce: FloatArray,
    cn: FloatArray,
    r: FloatArray,
) -> FloatArray:
    """Distance along each ray to a circle (0 inside it, inf on a miss); arrays broadcast."""
    fe, fn = oe - ce, on - cn
    b = fe * de + fn * dn
    c = fe * fe + fn * fn - r * r
    disc = b * b - c
    with np.errstate(invalid="ignore"):
        t = -b - np.sqrt(disc)
    t = np.where((disc >= 0.0) & (t >= 0.0), t, np.inf)
    hit: FloatArray = np.where(c <= 0.0, 0.0, t)
    return hit


def _ray_segment(
    oe: FloatArray,
    on: FloatArray,
    de: FloatArray,
    dn: FloatArray,
    ae: FloatArray,
    an: FloatArray,
    se: FloatArray,
    sn: FloatArray,
) -> FloatArray:
    """Distance along each ray to a line segment a -> a + s (inf on a miss); arrays broadcast."""
    denom = de * sn - dn * se
    qe, qn = ae - oe, an - on
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (qe * sn - qn * se) / denom
        u = (qe * dn - qn * de) / denom
    ok = (np.abs(denom) > 1e-12) & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
    hit: FloatArray = np.where(ok, t, np.inf)
    return hit


def _near_pairs(
    east_m: FloatArray, north_m: FloatArray, centres: FloatArray, reach_m: FloatArray
) -> tuple[IntArray, IntArray]:
    """Robot and obstacle indices of every obstacle whose bounding circle lies within reach."""
    de = east_m[:, None] - centres[None, :, 0]
    dn = north_m[:, None] - centres[None, :, 1]
    robots, obstacles = np.nonzero(de * de + dn * dn < (reach_m * reach_m)[None, :])
    return robots, obstacles


def _circle_ranges(rays: Rays, robots: IntArray, circles: FloatArray) -> FloatArray:
    """Per (pair, ray) distance to the pair's circle."""
    ce, cn, r = (circles[:, j][:, None] for j in range(3))
    return _ray_circle(
        rays.east_m[robots], rays.north_m[robots], rays.dir_east[robots], rays.dir_north[robots], ce, cn, r
    )


def _capsule_ranges(rays: Rays, robots: IntArray, segments: FloatArray) -> FloatArray:
    """Per (pair, ray) distance to the pair's capsule (segment thickened by its half-thickness)."""
    oe, on = rays.east_m[robots], rays.north_m[robots]
    de, dn = rays.dir_east[robots], rays.dir_north[robots]
    e1, n1, e2, n2, h = (segments[:, j][:, None] for j in range(5))
    se, sn = e2 - e1, n2 - n1
    length = np.maximum(np.hypot(se, sn), 1e-12)
    ne, nn = -sn / length * h, se / length * h
    best = np.minimum(_ray_circle(oe, on, de, dn, e1, n1, h), _ray_circle(oe, on, de, dn, e2, n2, h))
    for sign in (1.0, -1.0):
        side = _ray_segment(oe, on, de, dn, e1 + sign * ne, n1 + sign * nn, se, sn)
        best = np.minimum(best, side)
    return best


def cast_rays(rays: Rays, circles: FloatArray, segments: FloatArray, max_range_m: float) -> FloatArray:
    """Nearest obstacle along each ray, shape (N, R), m (inf beyond `max_range_m`).

    Args:
        rays: Ray fans per robot.
        circles: Round obstacles, shape (K, 3): east, north, radius (m).
        segments: Straight obstacles, shape (L, 5): e1, n1, e2, n2, half-thickness (m).
        max_range_m: Farthest range of interest, m.

    Returns:
        Distance along each ray to the first obstacle, m.
    """
    ranges = np.full(rays.east_m.shape, np.inf)
    east, north = rays.east_m[:, 0], rays.north_m[:, 0]
    slack = max_range_m + float(
        np.max(np.hypot(rays.east_m - east[:, None], rays.north_m - north[:, None]), initial=0.0)
    )
    if len(circles):
        robots, index = _near_pairs(east, north, circles[:, :2], circles[:, 2] + slack)
        if robots.size:
            np.minimum.at(ranges, robots, _circle_ranges(rays, robots, circles[index]))
    if len(segments):
        mid = 0.5 * (segments[:, 0:2] + segments[:, 2:4])
        half = 0.5 * np.hypot(segments[:, 2] - segments[:, 0], segments[:, 3] - segments[:, 1])
        robots, index = _near_pairs(east, north, mid, half + segments[:, 4] + slack)
        if robots.size:
            np.minimum.at(ranges, robots, _capsule_ranges(rays, robots, segments[index]))
    capped: FloatArray = np.where(ranges <= max_range_m, ranges, np.inf)
    return capped


def cone_ranges_m(ray_ranges_m: FloatArray, config: SonarConfig) -> FloatArray:
    """Nearest hit per cone, shape (N, 3): left, centre, right, m."""
    per_cone = ray_ranges_m.reshape(ray_ranges_m.shape[0], 3, config.rays_per_cone)
    nearest: FloatArray = per_cone.min(axis=2)
    return nearest


def analog_inches(range_m: FloatArray, normals: FloatArray, config: SonarConfig) -> FloatArray:
    """What the app reads, in inches: noisy, clipped to the sonar's span, through the ADC.

    Args:
        range_m: True range per cone, m (inf for no echo).
        normals: Standard normal draws, same shape.
        config: Sonar parameters.

    Returns:
        Quantised readings in inches (the maximum reading where nothing echoes).
    """
    inches = np.minimum(range_m / METRES_PER_INCH, config.max_range_in)
    inches = np.clip(inches + config.noise_sigma_in * normals, config.min_range_in, config.max_range_in)
    volts_per_inch = config.vref_v / 512.0
    full_scale = float(2**config.adc_bits - 1)
    counts = np.clip(np.round(inches * volts_per_inch / config.vref_v * full_scale), 0.0, full_scale)
    quantised: FloatArray = counts * (config.vref_v / full_scale) / volts_per_inch
    return quantised


def inches_to_metres(inches: FloatArray, range_m: FloatArray) -> FloatArray:
    """Readings in metres for the blackboard: inf where the true range has no echo."""
    metres: FloatArray = np.where(np.isfinite(range_m), inches * METRES_PER_INCH, np.inf)
    return metres


def reach_m(config: SonarConfig) -> float:
    """Farthest a sonar can see from the robot's centre: the mounts' offset plus the maximum range, m."""
    offset = max(math.hypot(m.forward_m, m.left_m) for m in config.mounts)
    return offset + config.max_range_in * METRES_PER_INCH


def read_sonars(
    east_m: FloatArray,
    north_m: FloatArray,
    heading_deg: FloatArray,
    circles: FloatArray,
    segments: FloatArray,
    normals: FloatArray,
    config: SonarConfig,
) -> tuple[FloatArray, FloatArray]:
    """Sonar readings of every robot, shape (N, 3) each: inches as read, and metres.

    Args:
        east_m: East position per robot, m.
        north_m: North position per robot, m.
        heading_deg: Heading per robot, clockwise from true north, degrees.
        circles: Round obstacles, shape (K, 3); those farther than `reach_m` from every robot may be
            left out, which changes no reading.
        segments: Straight obstacles, shape (L, 5), likewise.
        normals: Standard normal draws, shape (N, 3).
        config: Sonar parameters.

    Returns:
        Inches (quantised) and metres (inf for no echo), left/centre/right.
    """
    max_range_m = config.max_range_in * METRES_PER_INCH
    if len(circles) or len(segments):
        rays = sonar_rays(east_m, north_m, heading_deg, config)
        true_m = cone_ranges_m(cast_rays(rays, circles, segments, max_range_m), config)
    else:
        true_m = np.full((len(east_m), 3), np.inf)
    inches = analog_inches(true_m, normals, config)
    return inches, inches_to_metres(inches, true_m)
