"""The simulation: true robot state, physics at a fixed step, sensors at their own rates, seeded noise.

Description:
    `BatchSimulation` steps N robots at once in one world (numpy arrays over robots) and is what Monte
    Carlo and RL use; `Simulation` is one robot, a batch with N = 1, whose physics takes a Python-float
    path (`_OneRobot`) that repeats the batch arithmetic operation for operation, so a batch with
    seeds s_i reproduces N single runs with seeds s_i bit for bit. Physics runs at a fixed step
    (`SensorsConfig.physics_dt_s`); the compass, sonars and GPS sample at whole multiples of it.

    Every random number comes from one seed per robot: `numpy.random.SeedSequence(seed)` is spawned
    into named child streams (`STREAM_NAMES`: gps, compass, slip, sonar, camera), and each stream is
    drawn in fixed-size blocks, a fixed number of values per event, so one stream's use never shifts
    another's and the same seed gives the same trial.

Observation Space:
    =====================  ======  ===================================================
    quantity               unit    notes
    =====================  ======  ===================================================
    east_m, north_m        m       true position in the world frame
    heading_deg            deg     true heading, clockwise from true north, [0, 360)
    compass_deg            deg     magnetic heading as the phone reports it
    sonar_in, sonar_m      in, m   left/centre/right (m: inf for no echo)
    GPS fix                m       `gps` state: last fix east/north, accuracy, count
    distance_m, energy_j   m, J    cumulative odometry
    =====================  ======  ===================================================

Episode End:
    None: the caller decides (a mission runner stops at mission end).

Arguments:
    world: Any `WorldModel`; route_name picks the start pose (the world's default if None).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal, Protocol

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field, model_validator

from bt_nav.blackboard.command import MotorCommand
from bt_nav.errors import ConfigError
from bt_nav.geo import declination_deg
from bt_nav.sim import compass, gps, sonar
from bt_nav.sim import robot as kinematics
from bt_nav.sim.compass import CompassConfig
from bt_nav.sim.gps import GpsConfig
from bt_nav.sim.robot import RobotConfig
from bt_nav.sim.robot_file import default_robot
from bt_nav.sim.sonar import SonarConfig
from bt_nav.sim.world_model import BoolArray, FloatArray, WorldModel

STREAM_NAMES = ("gps", "compass", "slip", "sonar", "camera")
"""Named random streams spawned from each robot's seed, in spawn order (never reorder)."""
_BLOCK_STEPS = 256
"""Events drawn per refill of a noise block."""
_TIME_EPS = 1e-9
"""Tolerance when converting clock seconds to whole physics steps."""


class SensorsConfig(BaseModel):
    """Physics step and the sensor models' settings."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    physics_dt_s: float = Field(0.05, gt=0.0, description="Fixed physics step, s.")
    gps: GpsConfig = Field(default_factory=GpsConfig)
    compass: CompassConfig = Field(default_factory=CompassConfig)
    sonar: SonarConfig = Field(default_factory=SonarConfig)
    camera_period_s: float = Field(
        0.4,
        gt=0.0,
        description="Interval between camera frames when a camera is attached (the road-following "
        "app answered about every 400 ms, DESIGN.md §5), s.",
    )

    @model_validator(mode="after")
    def _check_periods(self) -> SensorsConfig:
        for name, period in (
            ("gps.period_s", self.gps.period_s),
            ("gps.first_fix_s", self.gps.first_fix_s),
            ("compass.period_s", self.compass.period_s),
            ("sonar.period_s", self.sonar.period_s),
        ):
            steps = period / self.physics_dt_s
            if abs(steps - round(steps)) > 1e-6 or (period > 0 and round(steps) < 1):
                raise ConfigError(
                    f"Expected `{name}` to be a whole multiple of `physics_dt_s` "
                    f"({self.physics_dt_s} s), actually: {period} s"
                )
        return self

    def steps(self, period_s: float) -> int:
        """A period in whole physics steps."""
        return round(period_s / self.physics_dt_s)


class _NoiseBlocks:
    """Per-robot random draws served one event at a time, refilled in blocks.

    Each robot has its own generator; a refill draws `_BLOCK_STEPS` events of `width` values from
    every robot's generator, so what robot i sees never depends on the other robots.

    Args:
        generators: One generator per robot.
        width: Values per robot per event.
        kind: ``normal`` (standard normal) or ``uniform`` ([0, 1)).
    """

    def __init__(
        self, generators: Sequence[np.random.Generator], width: int, kind: Literal["normal", "uniform"]
    ) -> None:
        self._generators = generators
        self._width = width
        self._kind = kind
        self._block: FloatArray = np.empty((0, len(generators), width))
        self._first_rows: list[list[float]] = []
        self._next = 0

    def draw(self) -> FloatArray:
        """The next event's values, shape (N, width)."""
        if self._next >= self._block.shape[0]:
            self._fill()
        values: FloatArray = self._block[self._next]
        self._next += 1
        return values

    def draw_one(self) -> list[float]:
        """The next event's values of the first robot, as Python floats (the same numbers as `draw`)."""
        if self._next >= self._block.shape[0]:
            self._fill()
        values = self._first_rows[self._next]
        self._next += 1
        return values

    def _fill(self) -> None:
        self._block = np.stack([self._refill(g) for g in self._generators], axis=1)
        self._first_rows = self._block[:, 0, :].tolist()
        self._next = 0

    def _refill(self, generator: np.random.Generator) -> FloatArray:
        shape = (_BLOCK_STEPS, self._width)
        if self._kind == "normal":
            return generator.standard_normal(shape)
        return generator.random(shape)


def stream_seeds(seed: int) -> dict[str, np.random.SeedSequence]:
    """The named child seed sequences of one robot's seed (`STREAM_NAMES`)."""
    children = np.random.SeedSequence(seed).spawn(len(STREAM_NAMES))
    return dict(zip(STREAM_NAMES, children, strict=True))


@dataclass(slots=True)
class _Streams:
    """The noise sources of a batch, one generator per robot per stream."""

    slip: _NoiseBlocks
    gps_normal: _NoiseBlocks
    gps_uniform: _NoiseBlocks
    compass: _NoiseBlocks
    sonar: _NoiseBlocks
    camera_seeds: tuple[int, ...]

    @classmethod
    def from_seeds(cls, seeds: Sequence[int]) -> _Streams:
        children = [stream_seeds(s) for s in seeds]

        def generators(name: str) -> list[np.random.Generator]:
            return [np.random.default_rng(c[name]) for c in children]

        gps_gens = generators("gps")
        return cls(
            slip=_NoiseBlocks(generators("slip"), 3, "normal"),
            gps_normal=_NoiseBlocks(gps_gens, gps.NORMALS_PER_FIX, "normal"),
            gps_uniform=_NoiseBlocks(gps_gens, gps.UNIFORMS_PER_FIX, "uniform"),
            compass=_NoiseBlocks(generators("compass"), 1, "normal"),
            sonar=_NoiseBlocks(generators("sonar"), 3, "normal"),
            camera_seeds=tuple(int(c["camera"].generate_state(1)[0]) for c in children),
        )


def _obstacles(world: WorldModel) -> tuple[FloatArray, FloatArray]:
    circles = np.asarray(world.obstacle_circles, dtype=float).reshape(-1, 3)
    segments = np.asarray(world.obstacle_segments, dtype=float).reshape(-1, 5)
    return circles, segments


_NEAR_MARGIN_M = 2.0
"""How far a robot may move before the obstacles near it are gathered again, m."""
_REACH_SLACK_M = 0.5
"""Added to a sonar's reach when leaving obstacles out, far above any rounding in the ray origins, m."""


class _NearObstacles:
    """The obstacles within reach of one robot, gathered again whenever it leaves a box around it.

    An obstacle farther than `reach_m` from every point of the box cannot touch the robot's disc nor
    give a sonar echo within range, so collision tests and ray casts against only these give the
    same answers as against all of them.

    Args:
        circles: Round obstacles, shape (K, 3).
        segments: Straight obstacles, shape (L, 5).
        reach_m: Farthest distance from the robot's centre at which an obstacle can matter, m.
    """

    def __init__(self, circles: FloatArray, segments: FloatArray, reach_m: float) -> None:
        self._all_circles, self._all_segments = circles, segments
        self._circle_reach = circles[:, 2] + reach_m
        self._segment_centres = 0.5 * (segments[:, 0:2] + segments[:, 2:4])
        half = 0.5 * np.hypot(segments[:, 2] - segments[:, 0], segments[:, 3] - segments[:, 1])
        self._segment_reach = half + segments[:, 4] + reach_m
        self._box = (math.inf, math.inf, -math.inf, -math.inf)
        self.circles, self.segments = circles[:0], segments[:0]
        self.circle_rows: tuple[tuple[float, float, float], ...] = ()
        self.segment_rows: tuple[tuple[float, float, float, float, float], ...] = ()
        self._segment_bounds: tuple[tuple[float, float, float], ...] = ()

    def update(self, east_m: float, north_m: float) -> None:
        """Make the subsets cover a robot at this position."""
        e0, n0, e1, n1 = self._box
        if e0 <= east_m <= e1 and n0 <= north_m <= n1:
            return
        box = (
            east_m - _NEAR_MARGIN_M,
            north_m - _NEAR_MARGIN_M,
            east_m + _NEAR_MARGIN_M,
            north_m + _NEAR_MARGIN_M,
        )
        self._box = box
        self.circles = self._all_circles[_within(box, self._all_circles[:, :2], self._circle_reach)]
        self.segments = self._all_segments[_within(box, self._segment_centres, self._segment_reach)]
        self.circle_rows = tuple((c[0], c[1], c[2]) for c in self.circles.tolist())
        self.segment_rows = tuple((g[0], g[1], g[2], g[3], g[4]) for g in self.segments.tolist())
        self._segment_bounds = tuple(
            (0.5 * (e1 + e2), 0.5 * (n1 + n2), 0.5 * math.hypot(e2 - e1, n2 - n1) + h)
            for e1, n1, e2, n2, h in self.segment_rows
        )

    def around(self, east_m: float, north_m: float, reach_m: float) -> tuple[FloatArray, FloatArray]:
        """The gathered obstacles whose bounding circles come within `reach_m` of a point in the box."""
        self.update(east_m, north_m)
        circles = [
            i
            for i, (ce, cn, r) in enumerate(self.circle_rows)
            if math.hypot(east_m - ce, north_m - cn) < r + reach_m
        ]
        segments = [
            i
            for i, (me, mn, r) in enumerate(self._segment_bounds)
            if math.hypot(east_m - me, north_m - mn) < r + reach_m
        ]
        return self.circles[circles], self.segments[segments]


def _within(box: tuple[float, float, float, float], centres: FloatArray, reach_m: FloatArray) -> BoolArray:
    """True for the centres nearer than their reach to some point of the box (e0, n0, e1, n1)."""
    de = centres[:, 0] - np.clip(centres[:, 0], box[0], box[2])
    dn = centres[:, 1] - np.clip(centres[:, 1], box[1], box[3])
    near: BoolArray = de * de + dn * dn < reach_m * reach_m
    return near


@dataclass(frozen=True, slots=True)
class _TerrainLookup:
    """Terrain id and on-sidewalk at one point in Python floats, equal to the world's own queries.

    A world with a terrain raster (`bt_nav.sim.world.World`: ``raster``, ``default_terrain_id``,
    ``sidewalk_id``) is read with the same cell arithmetic as its `terrain_at`; any other world is
    asked through its `WorldModel` methods.
    """

    world: WorldModel
    ids: npt.NDArray[np.uint8] | None = None
    east_min_m: float = 0.0
    north_max_m: float = 0.0
    resolution_m: float = 1.0
    rows: int = 0
    cols: int = 0
    default_id: int = 0
    sidewalk_id: int = 0

    @classmethod
    def of(cls, world: WorldModel) -> _TerrainLookup:
        """The lookup for a world."""
        raster = getattr(world, "raster", None)
        default_id, sidewalk_id = (
            getattr(world, "default_terrain_id", None),
            getattr(world, "sidewalk_id", None),
        )
        if raster is None or not isinstance(default_id, int) or not isinstance(sidewalk_id, int):
            return cls(world)
        grid = raster.grid
        rows, cols = grid.shape
        return cls(
            world,
            raster.ids,
            grid.east_min_m,
            grid.north_max_m,
            grid.resolution_m,
            rows,
            cols,
            default_id,
            sidewalk_id,
        )

    def terrain(self, east_m: float, north_m: float) -> int:
        """Terrain id at a point (`WorldModel.terrain_at`)."""
        if self.ids is None:
            return int(self.world.terrain_at(np.array([east_m]), np.array([north_m]))[0])
        col = math.floor((east_m - self.east_min_m) / self.resolution_m)
        row = math.floor((self.north_max_m - north_m) / self.resolution_m)
        if 0 <= row < self.rows and 0 <= col < self.cols:
            return int(self.ids[row, col])
        return self.default_id

    def on_sidewalk(self, east_m: float, north_m: float) -> bool:
        """True where the ground is paved (`WorldModel.on_sidewalk`)."""
        if self.ids is None:
            return bool(self.world.on_sidewalk(np.array([east_m]), np.array([north_m]))[0])
        return self.terrain(east_m, north_m) == self.sidewalk_id


class BatchSimulation:
    """N robots driven in one world at once, each with its own seed's random streams.

    Args:
        world: The world to drive in.
        route_name: Route whose start pose all robots take (the world's default if None).
        robot: Robot parameters.
        sensors: Physics step and sensor settings.
        seeds: One seed per robot (N = len(seeds)).

    Raises:
        ConfigError: For an unknown route or no seeds.
    """

    def __init__(
        self,
        world: WorldModel,
        route_name: str | None = None,
        robot: RobotConfig | None = None,
        sensors: SensorsConfig | None = None,
        seeds: Sequence[int] = (0,),
    ) -> None:
        if not seeds:
            raise ConfigError("Expected at least one seed, actually: none")
        self.world = world
        self.route_name = _route_name(world, route_name)
        self.robot = robot if robot is not None else default_robot()
        self.sensors = sensors if sensors is not None else SensorsConfig()
        self.seeds = tuple(int(s) for s in seeds)
        self._table = _terrain_table(world, self.robot)
        self._circles, self._segments = _obstacles(world)
        self._declination_deg = declination_deg(world.frame.lat0_deg, world.frame.lon0_deg, world.date)
        self._streams = _Streams.from_seeds(self.seeds)
        self._periods = (
            self.sensors.steps(self.sensors.compass.period_s),
            self.sensors.steps(self.sensors.sonar.period_s),
            self.sensors.steps(self.sensors.gps.period_s),
        )
        self._gps_first = self.sensors.steps(self.sensors.gps.first_fix_s)
        self._one = _OneRobot(self) if len(self.seeds) == 1 else None
        self.state = self._start_state()
        self.gps = self._start_gps()
        self._compass_bias_deg = self.sensors.compass.bias_sigma_deg * self._streams.compass.draw()[:, 0]
        self.step_count = 0
        n = len(self.seeds)
        self.compass_deg: FloatArray = np.full(n, np.nan)
        self.compass_time_s = math.nan
        self.sonar_in: FloatArray = np.full((n, 3), np.nan)
        self.sonar_m: FloatArray = np.full((n, 3), np.inf)
        self.sonar_time_s = math.nan
        self._sample_sensors()

    @property
    def n_robots(self) -> int:
        """Number of robots."""
        return len(self.seeds)

    @property
    def time_s(self) -> float:
        """Simulated time since the start, s."""
        return self.step_count * self.sensors.physics_dt_s

    @property
    def declination_deg(self) -> float:
        """Magnetic declination the compass model applies, degrees (east positive)."""
        return self._declination_deg

    @property
    def camera_seeds(self) -> tuple[int, ...]:
        """Seed per robot for a camera model (from each robot's ``camera`` stream)."""
        return self._streams.camera_seeds

    def _start_state(self) -> kinematics.RobotState:
        start = self.world.starts[self.route_name]
        n = len(self.seeds)
        east = np.full(n, float(start.east_m))
        north = np.full(n, float(start.north_m))
        heading = np.full(n, float(start.heading_deg))
        return kinematics.RobotState.at_rest(east, north, heading, self.world.elevation_at(east, north))

    def _start_gps(self) -> gps.GpsState:
        quality = self.world.gps_quality_at(self.state.east_m, self.state.north_m)
        return gps.GpsState.stationary(quality, self._streams.gps_normal.draw())

    def step(self, throttle_us: npt.ArrayLike, steering_us: npt.ArrayLike) -> None:
        """Advance every robot by one physics step, then sample the sensors that are due.

        Args:
            throttle_us: Throttle pulse, one for all robots or one per robot, µs.
            steering_us: Steering pulse, one for all robots or one per robot, µs.
        """
        self.run(1, throttle_us, steering_us)

    def run(self, n_steps: int, throttle_us: npt.ArrayLike, steering_us: npt.ArrayLike) -> None:
        """Hold one command for `n_steps` physics steps, sampling the sensors that fall due.

        A batch of one takes `_OneRobot`'s Python-float path, which does the same arithmetic.
        """
        n = self.n_robots
        throttle = np.full(n, throttle_us, dtype=float)
        steering = np.full(n, steering_us, dtype=float)
        if self._one is not None:
            self._one.run(n_steps, float(throttle[0]), float(steering[0]))
            return
        for _ in range(n_steps):
            self._move(throttle, steering)
            self.step_count += 1
            self._sample_sensors()

    def _move(self, throttle: FloatArray, steering: FloatArray) -> None:
        state, cfg, dt_s = self.state, self.robot, self.sensors.physics_dt_s
        terrain = self.world.terrain_at(state.east_m, state.north_m)
        speed_t, yaw_t = kinematics.target_motion(throttle, steering, terrain, state.grade, self._table, cfg)
        kinematics.respond(state, speed_t, yaw_t, dt_s, cfg)
        motion = kinematics.ground_motion(
            state, self._table.slip[terrain], self._streams.slip.draw(), dt_s, cfg
        )
        east, north = kinematics.proposed_position(state, motion)
        blocked = kinematics.collides(east, north, cfg.body_radius_m, self._circles, self._segments)
        ds = np.where(blocked, 0.0, motion.ds_m)
        state.east_m = np.where(blocked, state.east_m, east)
        state.north_m = np.where(blocked, state.north_m, north)
        state.speed_mps = np.where(blocked, 0.0, state.speed_mps)
        state.heading_rad = state.heading_rad + motion.dtheta_rad
        elevation = self.world.elevation_at(state.east_m, state.north_m)
        dh = elevation - state.elevation_m
        moved = np.abs(ds) > 1e-9
        state.grade = np.where(moved, dh / np.where(moved, np.abs(ds), 1.0), state.grade)
        state.elevation_m = elevation
        rolling = self._table.rolling_resistance[terrain]
        state.energy_j = state.energy_j + kinematics.step_energy_j(ds, dh, motion.dtheta_rad, rolling, cfg)
        state.distance_m = state.distance_m + np.abs(ds)

    def _sensors_due(self) -> bool:
        """True when some sensor samples at the current step."""
        compass_steps, sonar_steps, gps_steps = self._periods
        k = self.step_count
        since_gps = k - self._gps_first
        return (
            k % compass_steps == 0 or k % sonar_steps == 0 or (since_gps >= 0 and since_gps % gps_steps == 0)
        )

    def _sample_sensors(self) -> None:
        compass_steps, sonar_steps, gps_steps = self._periods
        k = self.step_count
        if k % compass_steps == 0:
            self._sample_compass()
        if k % sonar_steps == 0:
            self._sample_sonar()
        since_gps = k - self._gps_first
        if since_gps >= 0 and since_gps % gps_steps == 0:
            self._sample_gps()

    def _sample_compass(self) -> None:
        state = self.state
        interference = self.world.magnetic_interference_deg_at(state.east_m, state.north_m)
        self.compass_deg = compass.magnetic_heading_deg(
            state.heading_deg,
            self._declination_deg,
            self._compass_bias_deg,
            interference,
            self._streams.compass.draw()[:, 0],
            self.sensors.compass,
        )
        self.compass_time_s = self.time_s

    def _sample_sonar(self) -> None:
        state = self.state
        circles, segments = self._circles, self._segments
        if self._one is not None:
            circles, segments = self._one.near.around(
                float(state.east_m[0]), float(state.north_m[0]), self._one.sonar_reach_m
            )
        self.sonar_in, self.sonar_m = sonar.read_sonars(
            state.east_m,
            state.north_m,
            state.heading_deg,
            circles,
            segments,
            self._streams.sonar.draw(),
            self.sensors.sonar,
        )
        self.sonar_time_s = self.time_s

    def _sample_gps(self) -> None:
        state = self.state
        quality = self.world.gps_quality_at(state.east_m, state.north_m)
        gps.sample_fix(
            self.gps,
            state.east_m,
            state.north_m,
            quality,
            self._streams.gps_normal.draw(),
            self._streams.gps_uniform.draw(),
            self.time_s,
            self.sensors.gps,
        )


class _OneRobot:
    """`BatchSimulation._move` for a batch of one, in Python floats, operation for operation.

    The same sums and products in the same order give the same IEEE results; the transcendental
    functions (sin, cos) and the world's elevation go through numpy on one-element arrays, as in the
    batch path, and obstacles far from the robot (`_NearObstacles`) are skipped, which changes no
    answer. So a batch of one matches robot i of a batch bit for bit (tests/test_simulation.py).

    Args:
        sim: The batch of one this steps (its state is read at each `run` and written back).
    """

    def __init__(self, sim: BatchSimulation) -> None:
        self._sim = sim
        cfg = sim.robot
        self._dt_s = sim.sensors.physics_dt_s
        self._alpha_v, self._alpha_w = kinematics.response_gains(self._dt_s, cfg)
        self._rest_yaw = kinematics.rest_yaw_rps(cfg)
        weight = cfg.mass_kg * kinematics.GRAVITY_MPS2
        self._weight = weight
        self._scrub = cfg.lateral_friction * weight
        table = sim._table
        self._cap = table.max_speed_mps.tolist()
        self._kept = table.speed_factor.tolist()
        self._turn = table.turn_efficiency.tolist()
        self._slip = table.slip.tolist()
        self._rolling = (table.rolling_resistance * weight).tolist()
        self._lookup = _TerrainLookup.of(sim.world)
        self.sonar_reach_m = sonar.reach_m(sim.sensors.sonar) + _REACH_SLACK_M
        reach = max(self.sonar_reach_m, cfg.body_radius_m) + _NEAR_MARGIN_M
        self.near = _NearObstacles(sim._circles, sim._segments, reach)
        self._commands: dict[tuple[float, float], tuple[float, float]] = {}
        self._angle = np.zeros(1)
        self._east, self._north = np.zeros(1), np.zeros(1)
        self._ground_at = (math.nan, math.nan, 0, 0.0)

    def _commanded(self, throttle: float, steering: float) -> tuple[float, float]:
        key = (throttle, steering)
        motion = self._commands.get(key)
        if motion is None:
            speed, yaw = kinematics.commanded_motion(
                np.array([throttle]), np.array([steering]), self._sim.robot
            )
            motion = (float(speed[0]), float(yaw[0]))
            if len(self._commands) > 64:
                self._commands.clear()
            self._commands[key] = motion
        return motion

    def _ground(self, east_m: float, north_m: float) -> tuple[int, float]:
        """Terrain id and elevation at a point (the last point's answer is kept)."""
        last_e, last_n, terrain, elevation = self._ground_at
        if east_m == last_e and north_m == last_n:
            return terrain, elevation
        terrain = self._lookup.terrain(east_m, north_m)
        self._east[0], self._north[0] = east_m, north_m
        elevation = float(self._sim.world.elevation_at(self._east, self._north)[0])
        self._ground_at = (east_m, north_m, terrain, elevation)
        return terrain, elevation

    def run(self, n_steps: int, throttle: float, steering: float) -> None:
        """Hold a command for `n_steps` physics steps, sampling sensors as they fall due."""
        sim, cfg, dt_s = self._sim, self._sim.robot, self._dt_s
        alpha_v, alpha_w, rest_v, rest_w = self._alpha_v, self._alpha_w, cfg.rest_speed_mps, self._rest_yaw
        speed_c, yaw_c = self._commanded(throttle, steering)
        state, slip_noise, near, angle = sim.state, sim._streams.slip, self.near, self._angle
        east, north, heading = float(state.east_m[0]), float(state.north_m[0]), float(state.heading_rad[0])
        speed, yaw, grade = float(state.speed_mps[0]), float(state.yaw_rate_rps[0]), float(state.grade[0])
        elevation, distance, energy = (
            float(state.elevation_m[0]),
            float(state.distance_m[0]),
            float(state.energy_j[0]),
        )
        for _ in range(n_steps):
            terrain, _ = self._ground(east, north)
            # kinematics.target_motion
            cap = self._cap[terrain]
            factor = min(max(1.0 - cfg.slope_speed_gain * grade, cfg.min_slope_factor), cfg.max_slope_factor)
            speed_t = min(max(speed_c * self._kept[terrain], -cap), cap) * factor
            yaw_t = yaw_c * self._turn[terrain]
            # kinematics.respond
            v = speed + alpha_v * (speed_t - speed)
            w = yaw + alpha_w * (yaw_t - yaw)
            speed = 0.0 if speed_t == 0.0 and abs(v) < rest_v else v
            yaw = 0.0 if yaw_t == 0.0 and abs(w) < rest_w else w
            # kinematics.ground_motion
            n_slip, n_yaw, n_walk = slip_noise.draw_one()
            slip_now = min(max(self._slip[terrain] * (1.0 + cfg.slip_noise * n_slip), 0.0), 1.0)
            ds = speed * (1.0 - slip_now) * dt_s
            walk = cfg.yaw_noise_rad_per_sqrt_m * math.sqrt(abs(ds)) * n_walk
            dtheta = yaw * dt_s * (1.0 + cfg.yaw_slip_noise * n_yaw) + walk
            # kinematics.proposed_position and collides
            angle[0] = heading + 0.5 * dtheta
            east_p = east + ds * float(np.sin(angle)[0])
            north_p = north + ds * float(np.cos(angle)[0])
            near.update(east_p, north_p)
            if kinematics.collides_one(
                east_p, north_p, cfg.body_radius_m, near.circle_rows, near.segment_rows
            ):
                ds, speed = 0.0, 0.0
            else:
                east, north = east_p, north_p
            heading = heading + dtheta
            _, elevation_now = self._ground(east, north)
            dh = elevation_now - elevation
            if abs(ds) > 1e-9:
                grade = dh / abs(ds)
            elevation = elevation_now
            # kinematics.step_energy_j
            rolling = self._rolling[terrain] * abs(ds)
            climbing = self._weight * max(dh, 0.0)
            scrubbing = self._scrub * abs(dtheta) * 0.5 * cfg.track_m
            energy = energy + (rolling + climbing + scrubbing)
            distance = distance + abs(ds)
            sim.step_count += 1
            if sim._sensors_due():
                self._store(east, north, heading, speed, yaw, elevation, grade, distance, energy)
                sim._sample_sensors()
        self._store(east, north, heading, speed, yaw, elevation, grade, distance, energy)

    def _store(self, *values: float) -> None:
        """Write the robot's state back as fresh one-element arrays (the order of `RobotState`)."""
        state = self._sim.state
        (
            state.east_m,
            state.north_m,
            state.heading_rad,
            state.speed_mps,
            state.yaw_rate_rps,
            state.elevation_m,
            state.grade,
            state.distance_m,
            state.energy_j,
        ) = (np.array([v]) for v in values)


def _route_name(world: WorldModel, route_name: str | None) -> str:
    name = world.default_route if route_name is None else route_name
    if name not in world.starts:
        known = ", ".join(f"'{k}'" for k in sorted(world.starts))
        raise ConfigError(f"Expected a route of world '{world.name}', actually: '{name}'; known: {known}")
    return name


def _terrain_table(world: WorldModel, robot: RobotConfig) -> kinematics.TerrainTable:
    return kinematics.TerrainTable.from_classes(tuple(world.terrain_classes), robot.surface_loss_scale)


class CameraModel(Protocol):
    """A forward camera that renders a frame at a pose (S1's `bt_nav.sim.camera.Camera`)."""

    def render(self, pose: Any) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.bool_]]:
        """RGB image (H x W x 3, uint8) and ground-truth road mask (H x W, bool) at a pose."""
        ...


@dataclass(frozen=True, slots=True)
class TruePose:
    """The robot's true planar pose.

    Args:
        east_m: East position, m.
        north_m: North position, m.
        heading_deg: Heading clockwise from true north, [0, 360), degrees.
    """

    east_m: float
    north_m: float
    heading_deg: float


@dataclass(frozen=True, slots=True)
class GpsReading:
    """The last delivered GPS fix.

    Args:
        lat_deg: Latitude, degrees.
        lon_deg: Longitude, degrees.
        accuracy_m: Reported 68 % accuracy, m.
        time_s: Simulated time of delivery, s.
        count: Fixes delivered so far (held ones included).
    """

    lat_deg: float
    lon_deg: float
    accuracy_m: float
    time_s: float
    count: int


@dataclass(frozen=True, slots=True)
class CameraImage:
    """A rendered camera frame.

    Args:
        image_rgb: H x W x 3 uint8 image.
        road_mask: H x W ground-truth road mask.
        time_s: Simulated time of capture, s.
    """

    image_rgb: npt.NDArray[np.uint8]
    road_mask: npt.NDArray[np.bool_]
    time_s: float


class Simulation:
    """One robot in a world: a `BatchSimulation` of one, with scalar read-outs and an optional camera.

    Args:
        world: The world to drive in.
        route_name: Route whose start pose the robot takes (the world's default if None).
        robot: Robot parameters.
        sensors: Physics step and sensor settings.
        seed: The one seed of every random stream of this trial.
        camera: A camera to render frames with (off when None).
    """

    def __init__(
        self,
        world: WorldModel,
        route_name: str | None = None,
        robot: RobotConfig | None = None,
        sensors: SensorsConfig | None = None,
        seed: int = 0,
        camera: CameraModel | None = None,
    ) -> None:
        self.batch = BatchSimulation(world, route_name, robot, sensors, seeds=(seed,))
        self.camera = camera
        self.camera_image: CameraImage | None = None
        self._lookup = _TerrainLookup.of(world)
        self._gps_reading: GpsReading | None = None
        self._render_camera()

    @property
    def world(self) -> WorldModel:
        """The world."""
        return self.batch.world

    @property
    def route_name(self) -> str:
        """The route whose start pose was taken."""
        return self.batch.route_name

    @property
    def time_s(self) -> float:
        """Simulated time since the start, s."""
        return self.batch.time_s

    @property
    def physics_dt_s(self) -> float:
        """The fixed physics step, s."""
        return self.batch.sensors.physics_dt_s

    @property
    def camera_seed(self) -> int:
        """Seed for a camera model, from this trial's ``camera`` stream."""
        return self.batch.camera_seeds[0]

    def step(self, dt_s: float, command: MotorCommand) -> None:
        """Hold `command` for `dt_s` seconds, in whole physics steps (the remainder is dropped)."""
        self.advance_to(self.time_s + dt_s, command)

    def advance_to(self, t_s: float, command: MotorCommand) -> int:
        """Hold `command` until the last physics step at or before `t_s`; returns the steps taken."""
        n_steps = max(0, math.floor((t_s - self.time_s) / self.physics_dt_s + _TIME_EPS))
        self.batch.run(n_steps, command.throttle_us, command.steering_us)
        if n_steps:
            self._render_camera()
        return n_steps

    def _render_camera(self) -> None:
        if self.camera is None:
            return
        last = self.camera_image
        if last is None or self.time_s >= last.time_s + self.batch.sensors.camera_period_s - _TIME_EPS:
            rgb, mask = self.camera.render(self.pose)
            self.camera_image = CameraImage(rgb, mask, self.time_s)

    @property
    def pose(self) -> TruePose:
        """The true pose now."""
        state = self.batch.state
        return TruePose(float(state.east_m[0]), float(state.north_m[0]), float(state.heading_deg[0]))

    @property
    def gps_fix(self) -> GpsReading | None:
        """The last delivered GPS fix (None before the first)."""
        fixes = self.batch.gps
        count = int(fixes.fix_count[0])
        if count == 0:
            return None
        if self._gps_reading is None or self._gps_reading.count != count:
            lat, lon = self.world.frame.to_geodetic(fixes.east_m[0], fixes.north_m[0])
            self._gps_reading = GpsReading(
                float(lat), float(lon), float(fixes.accuracy_m[0]), float(fixes.last_fix_s[0]), count
            )
        return self._gps_reading

    @property
    def compass(self) -> tuple[float, float]:
        """Last compass reading: magnetic heading (degrees) and its time (s)."""
        return float(self.batch.compass_deg[0]), self.batch.compass_time_s

    @property
    def sonar(self) -> tuple[tuple[float, float, float], tuple[float, float, float], float]:
        """Last sonar reading: inches, metres (inf for no echo) as left/centre/right, and its time (s)."""
        inches, metres = self.batch.sonar_in[0], self.batch.sonar_m[0]
        return (
            (float(inches[0]), float(inches[1]), float(inches[2])),
            (float(metres[0]), float(metres[1]), float(metres[2])),
            self.batch.sonar_time_s,
        )

    @property
    def odometry(self) -> tuple[float, float]:
        """Cumulative distance over ground (m) and mechanical energy (J)."""
        state = self.batch.state
        return float(state.distance_m[0]), float(state.energy_j[0])

    def truth(self) -> dict[str, float]:
        """Ground truth for logs: pose, latitude/longitude, terrain id and on-sidewalk (1.0/0.0)."""
        pose = self.pose
        lat, lon = self.world.frame.to_geodetic(pose.east_m, pose.north_m)
        return {
            "east_m": pose.east_m,
            "north_m": pose.north_m,
            "heading_deg": pose.heading_deg,
            "lat_deg": float(lat),
            "lon_deg": float(lon),
            "terrain": float(self._lookup.terrain(pose.east_m, pose.north_m)),
            "on_sidewalk": float(self._lookup.on_sidewalk(pose.east_m, pose.north_m)),
        }
