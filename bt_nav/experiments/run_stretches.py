"""A recorded run cut into what identifies the robot: straight stretches on one surface, the turns between.

A **window** is the time under one straight, moving command (steering neutral), less its first
`SETTLE_S` and its last `END_MARGIN_S`. A **stretch** is a part of a window whose fixes all lie
confidently on one surface: the disc of each fix's reported accuracy (its 68 % radius) holds that surface
only, so a fix near a path's edge, where the GPS error could put the robot on either side, marks nothing.
Its speed is the slope of its fixes projected on the window's course. A **turn** is the change of course
from one window to the next with the commands sent between them, when the fixes from the one to the
other all lie on one surface (whose turn efficiency the turn met).

The GPS error wanders slowly (a Gauss-Markov bias with a correlation time tau of 30-120 s), so pieces
close in time share it: a robot driving a leg north and the next one south reads both fast, or both
slow. Each piece is therefore put in a **block** of `BLOCK_TAUS` correlation times, the unit the fit's
bootstrap resamples, so that its intervals carry that shared error.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass

import numpy as np

from bt_nav.blackboard.command import PULSE_NEUTRAL_US
from bt_nav.experiments.gps_scatter import Scatter, gps_expectations, line_fit, scatter_chunks
from bt_nav.experiments.run_reader import RecordedRun
from bt_nav.sim.robot import RobotConfig, commanded_motion
from bt_nav.sim.world_model import FloatArray, IntArray, TerrainClassModel, WorldModel

SETTLE_S = 1.5
"""Fixes this soon after a command are left out: the speed settles with a 0.3 s time constant, the yaw
rate with 0.2 s, and a robot's fix can lag its position by up to a second."""
END_MARGIN_S = 0.5
"""Fixes this close before a command's end are left out: a fix that ends a command (its arrival at a
waypoint, the new bearing it gives) was picked by where it lies, so its error is not a fair draw."""
MIN_FIXES = 5
"""Fewest fixes of a window."""
MIN_STRETCH_FIXES = 10
"""Fewest fixes of a stretch. Its speed is the length of a fitted velocity, which noise across the track
only lengthens: over 9 s of phone fixes by about 1 %, over 4 s by some 20 %."""
CUT_FIXES = 4
"""Fixes left out at a stretch's end where the surface marks change. The fixes marked just before the
change are those whose error did not carry them across, so they lag the robot (and those just after it
lead it): kept, they shorten the stretch's distance."""
MIN_MOVE_M = 1.0
"""Least displacement over a window for its course to mean anything (less: a stalled robot)."""
MIN_COURSE_M = 4.0
"""Least displacement over a window for its course to bound a turn (the course's error ~ GPS / this)."""
MIN_TURN_RAD = math.radians(30.0)
"""Least turn (as the current robot would make it) that counts. A small turn is mostly a correction the
GPS error set off (a fix that jumped aside moved the bearing), and that same jump skews the course
measured before it, in the turn's direction: over all small turns, they read larger than they were."""
MAX_TURN_GAP_S = 30.0
"""Longest time between two windows for the turn between them to count (the heading's drift grows)."""
BLOCK_TAUS = 4.0
"""A block's length in correlation times of the world's GPS error (the median at the run's fixes): after
four, the bias keeps 2 % of its correlation."""
UNMARKED = -1
"""The surface of a fix that lies within its accuracy of two surfaces."""
_DISC_STEPS = 20
_grid = np.arange(-_DISC_STEPS, _DISC_STEPS + 1) / _DISC_STEPS
_UNIT_DISC = np.array([(x, y) for x in _grid for y in _grid if x * x + y * y <= 1.0])
"""Points filling the unit disc 1/20 apart: scaled by an accuracy of up to 10 m, 0.5 m apart."""


@dataclass(frozen=True, slots=True)
class Stretch:
    """Straight driving on one surface.

    Args:
        block: Its block of time, numbered across the runs (the bootstrap's unit).
        surface: The terrain class under it.
        unit_speed_mps: Its command's speed on the pulse curve at speed scale 1 (forward or back), m/s.
        duration_s: From its first fix to its last, s.
        speed_mps: Speed along the track: the slope of its fixes projected on the window's course, m/s.
        speed_variance: The variance of `speed_mps` that the world's GPS model (at scale 1) gives, m²/s².
        grade: Up-grade along it from the world's elevation (rise over run).
    """

    block: int
    surface: TerrainClassModel
    unit_speed_mps: float
    duration_s: float
    speed_mps: float
    speed_variance: float
    grade: float


@dataclass(frozen=True, slots=True)
class Turn:
    """The course change from one window to the next, and the commands between them.

    Args:
        course_change_rad: Observed change of course over ground, clockwise, wrapped to (-pi, pi].
        course_variance: Its variance under the world's GPS model at scale 1 (both courses'), rad².
        throttle_us: Throttle of each command between the two straight ones, µs.
        steering_us: Steering of each, µs.
        duration_s: How long each was held, s.
        surface: The terrain class the turn was made on.
        block: The block of time of the window after it.
    """

    course_change_rad: float
    course_variance: float
    throttle_us: FloatArray
    steering_us: FloatArray
    duration_s: FloatArray
    surface: TerrainClassModel
    block: int


@dataclass(frozen=True, slots=True)
class RunPieces:
    """What one run gives the fit.

    Args:
        stretches: Its stretches.
        turns: Its turns.
        scatter: Its windows' fixes about their lines, in chunks.
        windows: Its windows.
        blocks: Its blocks of time (numbered on from the run before).
        fix_spacing_s: Median time between its fixes, s.
        turning_commands: Commands it sent with the steering off neutral.
        fixes: Its fixes, a repeat of the one before (a phone re-sending a cached fix) left out.
    """

    stretches: tuple[Stretch, ...]
    turns: tuple[Turn, ...]
    scatter: tuple[Scatter, ...]
    windows: int
    blocks: int
    fix_spacing_s: float
    turning_commands: int
    fixes: int


@dataclass(frozen=True, slots=True)
class _Window:
    """A window: its block, its command, the heading and that heading's variance, how far, which fixes."""

    block: int
    command: int
    heading_rad: float
    course_variance: float
    moved_m: float
    fixes: IntArray


def confident_surface(
    world: WorldModel, east_m: FloatArray, north_m: FloatArray, radius_m: FloatArray
) -> IntArray:
    """Each point's terrain id where the disc of its radius holds one surface only, else `UNMARKED`."""
    east = east_m[:, None] + radius_m[:, None] * _UNIT_DISC[None, :, 0]
    north = north_m[:, None] + radius_m[:, None] * _UNIT_DISC[None, :, 1]
    ids = np.asarray(world.terrain_at(east.ravel(), north.ravel())).reshape(east.shape)
    single = np.all(ids == ids[:, :1], axis=1)
    marked: IntArray = np.where(single, ids[:, 0], UNMARKED)
    return marked


def run_pieces(run: RecordedRun, world: WorldModel, robot: RobotConfig, first_block: int = 0) -> RunPieces:
    """Cut a run into stretches, turns and scatter on `world`'s surface map and GPS model.

    Args:
        run: The recorded run.
        world: The world it was driven in.
        robot: The current robot: its pulse curve turns commands into speeds, and its turn rate decides
            which turns are large enough to count.
        first_block: The number of this run's first block (runs are numbered on).
    """
    east, north = world.frame.to_enu(run.lat_deg, run.lon_deg)
    new = np.ones(len(east), dtype=bool)
    new[1:] = (np.diff(run.lat_deg) != 0.0) | (np.diff(run.lon_deg) != 0.0)
    t_s, east, north, accuracy = run.fix_t_s[new], east[new], north[new], run.accuracy_m[new]
    surfaces = confident_surface(world, east, north, accuracy)
    block_s = BLOCK_TAUS * float(np.median(np.asarray(world.gps_quality_at(east, north).tau_s, dtype=float)))
    classes = tuple(world.terrain_classes)
    starts = np.array([c.t_s for c in run.commands])
    ends = np.append(starts[1:], math.inf)
    throttle = np.array([c.throttle_us for c in run.commands], dtype=float)
    steering = np.array([c.steering_us for c in run.commands], dtype=float)
    unit_speed, _ = commanded_motion(throttle, steering, robot.model_copy(update={"speed_scale": 1.0}))
    windows: list[_Window] = []
    for k in np.flatnonzero((steering == PULSE_NEUTRAL_US) & (unit_speed != 0.0)):
        fixes = np.flatnonzero((t_s >= starts[k] + SETTLE_S) & (t_s < ends[k] - END_MARGIN_S))
        if len(fixes) < MIN_FIXES:
            continue
        v_east, v_north = line_fit(t_s[fixes], east[fixes])[0], line_fit(t_s[fixes], north[fixes])[0]
        moved = math.hypot(v_east, v_north) * float(t_s[fixes[-1]] - t_s[fixes[0]])
        if moved >= MIN_MOVE_M:  # the heading: the course, or its reverse when backing up
            heading = math.atan2(v_east, v_north) + (0.0 if unit_speed[k] > 0.0 else math.pi)
            across = gps_expectations(world, t_s[fixes], east[fixes], north[fixes])[0]  # velocity, per axis
            variance = across / (v_east * v_east + v_north * v_north)
            block = int((t_s[fixes[0]] - t_s[0]) // block_s)
            windows.append(_Window(block, int(k), heading, variance, moved, fixes))
    numbers = {block: first_block + i for i, block in enumerate(sorted({w.block for w in windows}))}
    windows = [dataclasses.replace(w, block=numbers[w.block]) for w in windows]
    stretches, scatter = [], []
    for window in windows:
        fixes = window.fixes
        scatter += scatter_chunks(world, window.block, t_s[fixes], east[fixes], north[fixes])
        course = np.array([math.sin(window.heading_rad), math.cos(window.heading_rad)])
        along = (east * course[0] + north * course[1]) * math.copysign(1.0, unit_speed[window.command])
        for part in _same_surface_runs(fixes, surfaces):
            surface = classes[int(surfaces[part[0]])]
            speed = abs(float(unit_speed[window.command]))
            pick = (t_s[part], east[part], north[part], along[part])
            stretches.append(_stretch(world, window.block, surface, speed, *pick))
    turns = _turns(windows, surfaces, classes, starts, ends, throttle, steering, robot)
    return RunPieces(
        stretches=tuple(stretches),
        turns=tuple(turns),
        scatter=tuple(scatter),
        windows=len(windows),
        blocks=len(numbers),
        fix_spacing_s=float(np.median(np.diff(t_s))) if len(t_s) > 1 else math.inf,
        turning_commands=int(np.count_nonzero(steering != PULSE_NEUTRAL_US)),
        fixes=len(t_s),
    )


def _same_surface_runs(fixes: IntArray, surfaces: IntArray) -> list[IntArray]:
    """The runs of consecutive `fixes` on one marked surface, less `CUT_FIXES` at an end cut by another.

    Each kept run has at least `MIN_STRETCH_FIXES`.
    """
    cuts = np.flatnonzero(np.diff(surfaces[fixes]) != 0) + 1
    parts = np.split(fixes, cuts)
    last = len(parts) - 1
    trimmed = [
        part[(CUT_FIXES if i > 0 else 0) : len(part) - (CUT_FIXES if i < last else 0)]
        for i, part in enumerate(parts)
    ]
    return [part for part in trimmed if len(part) >= MIN_STRETCH_FIXES and surfaces[part[0]] != UNMARKED]


def _stretch(
    world: WorldModel,
    block: int,
    surface: TerrainClassModel,
    unit_speed_mps: float,
    t_s: FloatArray,
    east: FloatArray,
    north: FloatArray,
    along: FloatArray,
) -> Stretch:
    speed, _ = line_fit(t_s, along)
    duration = float(t_s[-1] - t_s[0])
    rise = np.diff(np.asarray(world.elevation_at(east[[0, -1]], north[[0, -1]]), dtype=float))[0]
    run_m = abs(speed) * duration
    return Stretch(
        block=block,
        surface=surface,
        unit_speed_mps=unit_speed_mps,
        duration_s=duration,
        speed_mps=speed,
        speed_variance=gps_expectations(world, t_s, east, north)[0],
        grade=float(rise / run_m) if run_m > MIN_MOVE_M else 0.0,
    )


def _turns(
    windows: list[_Window],
    surfaces: IntArray,
    classes: tuple[TerrainClassModel, ...],
    starts: FloatArray,
    ends: FloatArray,
    throttle: FloatArray,
    steering: FloatArray,
    robot: RobotConfig,
) -> list[Turn]:
    """The turns between consecutive windows that bound them well, on one surface, large enough."""
    _, yaw = commanded_motion(throttle, steering, robot)
    turns = []
    for before, after in itertools.pairwise(windows):
        between = np.arange(before.command + 1, after.command)
        span = surfaces[before.fixes[-1] : after.fixes[0] + 1]
        durations = ends[between] - starts[between]
        if (
            min(before.moved_m, after.moved_m) < MIN_COURSE_M
            or starts[after.command] - ends[before.command] > MAX_TURN_GAP_S
            or np.any(span != span[0])
            or span[0] == UNMARKED
        ):
            continue
        surface = classes[int(span[0])]
        if abs(float(np.sum(yaw[between] * durations))) * surface.turn_efficiency < MIN_TURN_RAD:
            continue
        change = math.remainder(after.heading_rad - before.heading_rad, math.tau)
        variance = before.course_variance + after.course_variance
        commands = (throttle[between], steering[between], durations)
        turns.append(Turn(change, variance, *commands, surface, after.block))
    return turns
