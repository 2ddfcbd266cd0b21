"""The simulation: true robot state, physics at a fixed step, sensors at their own rates, seeded noise.

Description:
    `BatchSimulation` steps N robots at once in one world (numpy arrays over robots) and is what Monte
    Carlo and RL use; `Simulation` is one robot, and runs the same code with N = 1, so a batch with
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
from bt_nav.sim.sonar import SonarConfig
from bt_nav.sim.world_model import FloatArray, WorldModel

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
        self._next = 0

    def draw(self) -> FloatArray:
        """The next event's values, shape (N, width)."""
        if self._next >= self._block.shape[0]:
            self._block = np.stack([self._refill(g) for g in self._generators], axis=1)
            self._next = 0
        values: FloatArray = self._block[self._next]
        self._next += 1
        return values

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
        self.robot = robot if robot is not None else RobotConfig()
        self.sensors = sensors if sensors is not None else SensorsConfig()
        self.seeds = tuple(int(s) for s in seeds)
        self._table = _terrain_table(world)
        self._circles, self._segments = _obstacles(world)
        self._declination_deg = declination_deg(world.frame.lat0_deg, world.frame.lon0_deg, world.date)
        self._streams = _Streams.from_seeds(self.seeds)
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
        n = self.n_robots
        throttle = np.full(n, throttle_us, dtype=float)
        steering = np.full(n, steering_us, dtype=float)
        self._move(throttle, steering)
        self.step_count += 1
        self._sample_sensors()

    def run(self, n_steps: int, throttle_us: npt.ArrayLike, steering_us: npt.ArrayLike) -> None:
        """Hold one command for `n_steps` physics steps."""
        for _ in range(n_steps):
            self.step(throttle_us, steering_us)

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

    def _due(self, period_s: float, first_s: float = 0.0) -> bool:
        first = self.sensors.steps(first_s)
        since = self.step_count - first
        return since >= 0 and since % self.sensors.steps(period_s) == 0

    def _sample_sensors(self) -> None:
        if self._due(self.sensors.compass.period_s):
            self._sample_compass()
        if self._due(self.sensors.sonar.period_s):
            self._sample_sonar()
        if self._due(self.sensors.gps.period_s, self.sensors.gps.first_fix_s):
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
        self.sonar_in, self.sonar_m = sonar.read_sonars(
            state.east_m,
            state.north_m,
            state.heading_deg,
            self._circles,
            self._segments,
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


def _route_name(world: WorldModel, route_name: str | None) -> str:
    name = world.default_route if route_name is None else route_name
    if name not in world.starts:
        known = ", ".join(f"'{k}'" for k in sorted(world.starts))
        raise ConfigError(f"Expected a route of world '{world.name}', actually: '{name}'; known: {known}")
    return name


def _terrain_table(world: WorldModel) -> kinematics.TerrainTable:
    return kinematics.TerrainTable.from_classes(tuple(world.terrain_classes))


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
        if not fixes.has_fix[0]:
            return None
        lat, lon = self.world.frame.to_geodetic(fixes.east_m[0], fixes.north_m[0])
        return GpsReading(
            float(lat),
            float(lon),
            float(fixes.accuracy_m[0]),
            float(fixes.last_fix_s[0]),
            int(fixes.fix_count[0]),
        )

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
        east, north = np.array([pose.east_m]), np.array([pose.north_m])
        lat, lon = self.world.frame.to_geodetic(east, north)
        return {
            "east_m": pose.east_m,
            "north_m": pose.north_m,
            "heading_deg": pose.heading_deg,
            "lat_deg": float(lat[0]),
            "lon_deg": float(lon[0]),
            "terrain": float(self.world.terrain_at(east, north)[0]),
            "on_sidewalk": float(bool(self.world.on_sidewalk(east, north)[0])),
        }
