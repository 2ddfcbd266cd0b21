"""N robots stepped at once in one world: true state, physics at a fixed step, sensors at their rates.

Description:
    `BatchSimulation` holds N robots in numpy arrays (one entry per robot) and steps them together:
    the kinematics of `bt_nav.sim.robot`, then the compass, sonars and GPS at whole multiples of the
    physics step (`SensorsConfig.physics_dt_s`). Every operation is elementwise over robots, and each
    robot draws from its own seed's streams (`bt_nav.sim.noise`), so robot i of a batch is the same
    trial, bit for bit, as a batch of one with its seed. One robot (`bt_nav.sim.simulation.Simulation`)
    is a batch of one, and the experiment runner steps many trials in one batch (lockstep).

    Each robot holds a command (`hold`) until it is given another; `advance_to` steps every robot
    under its held command up to a clock time.

Arguments:
    world: Any `WorldModel`; route_name picks the start pose (the world's default if None).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import TypeVar

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field, model_validator

from bt_nav.blackboard.command import PULSE_NEUTRAL_US
from bt_nav.errors import ConfigError
from bt_nav.geo import declination_deg
from bt_nav.sim import compass, gps, sonar
from bt_nav.sim import robot as kinematics
from bt_nav.sim.compass import CompassConfig
from bt_nav.sim.gps import GpsConfig
from bt_nav.sim.noise import Streams
from bt_nav.sim.obstacles import REACH_SLACK_M, NearObstacles, world_obstacles
from bt_nav.sim.robot import RobotConfig
from bt_nav.sim.robot_file import default_robot
from bt_nav.sim.sonar import SonarConfig
from bt_nav.sim.world_model import FloatArray, PoseModel, WorldModel

TIME_EPS = 1e-9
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
        "app answered about every 400 ms, docs/design.md#the-robot), s.",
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


class BatchSimulation:
    """N robots driven in one world at once, each with its own seed's random streams.

    Args:
        world: The world to drive in.
        route_name: Route whose start pose all robots take (the world's default if None).
        robot: Robot parameters.
        sensors: Physics step and sensor settings.
        seeds: One seed per robot (N = len(seeds)).
        start: A start pose instead of the route's (a mission's `start:`).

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
        start: PoseModel | None = None,
    ) -> None:
        if not seeds:
            raise ConfigError("Expected at least one seed, actually: none")
        self.world = world
        self.route_name, self.start = _route_and_start(world, route_name, start)
        self.robot = robot if robot is not None else default_robot()
        self.sensors = sensors if sensors is not None else SensorsConfig()
        self.seeds = tuple(int(s) for s in seeds)
        self._table = _terrain_table(world, self.robot)
        circles, segments = world_obstacles(world)
        sonar_reach_m = sonar.reach_m(self.sensors.sonar) + REACH_SLACK_M
        self._near = NearObstacles(circles, segments, max(sonar_reach_m, self.robot.body_radius_m))
        self._declination_deg = declination_deg(world.frame.lat0_deg, world.frame.lon0_deg, world.date)
        self._streams = Streams.from_seeds(self.seeds)
        self._periods = (
            self.sensors.steps(self.sensors.compass.period_s),
            self.sensors.steps(self.sensors.sonar.period_s),
            self.sensors.steps(self.sensors.gps.period_s),
        )
        self._gps_first = self.sensors.steps(self.sensors.gps.first_fix_s)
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
        self.throttle_us: FloatArray = np.full(n, float(PULSE_NEUTRAL_US))
        self.steering_us: FloatArray = np.full(n, float(PULSE_NEUTRAL_US))
        self._commanded: tuple[FloatArray, FloatArray] | None = None
        """Speed and yaw rate of the held commands (`kinematics.commanded_motion`), None once changed."""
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
        start = self.start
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
        """Hold one command (one for all robots or one per robot) for `n_steps` physics steps."""
        self.hold(throttle_us, steering_us)
        self._run_held(n_steps)

    def hold(self, throttle_us: npt.ArrayLike, steering_us: npt.ArrayLike, robot: int | None = None) -> None:
        """Give every robot (or only `robot`) a command to hold from the next step on, µs."""
        if robot is None:
            self.throttle_us = np.full(self.n_robots, throttle_us, dtype=float)
            self.steering_us = np.full(self.n_robots, steering_us, dtype=float)
            self._commanded = None
        elif self.throttle_us[robot] != throttle_us or self.steering_us[robot] != steering_us:
            self.throttle_us[robot] = throttle_us
            self.steering_us[robot] = steering_us
            self._commanded = None

    def advance_to(self, t_s: float) -> int:
        """Step every robot under its held command to the last physics step at or before `t_s`.

        Returns the steps taken (0 when the batch is there already).
        """
        n_steps = max(0, math.floor((t_s - self.time_s) / self.sensors.physics_dt_s + TIME_EPS))
        self._run_held(n_steps)
        return n_steps

    def keep(self, robots: Sequence[int]) -> None:
        """Drop every robot but these, which become robots 0, 1, ... in this order.

        Each kept robot keeps its state and its place in its own random streams, so its trial goes on
        exactly as before (the lockstep runner drops the robots of ended trials this way).
        """
        index = np.asarray(robots, dtype=np.intp)
        self.seeds = tuple(self.seeds[i] for i in robots)
        self.state = _rows(self.state, index)
        self.gps = _rows(self.gps, index)
        self._streams.keep(robots)
        self._compass_bias_deg = self._compass_bias_deg[index]
        self.compass_deg, self.sonar_in, self.sonar_m = (
            self.compass_deg[index],
            self.sonar_in[index],
            self.sonar_m[index],
        )
        self.throttle_us, self.steering_us = self.throttle_us[index], self.steering_us[index]
        self._commanded = None

    def _run_held(self, n_steps: int) -> None:
        for _ in range(n_steps):
            self._move(self.throttle_us, self.steering_us)
            self.step_count += 1
            self._sample_sensors()

    def _move(self, throttle: FloatArray, steering: FloatArray) -> None:
        state, cfg, dt_s = self.state, self.robot, self.sensors.physics_dt_s
        terrain = self.world.terrain_at(state.east_m, state.north_m)
        if self._commanded is None:
            self._commanded = kinematics.commanded_motion(throttle, steering, cfg)
        speed_t, yaw_t = kinematics.ground_target(*self._commanded, terrain, state.grade, self._table, cfg)
        kinematics.respond(state, speed_t, yaw_t, dt_s, cfg)
        motion = kinematics.ground_motion(
            state, self._table.slip[terrain], self._streams.slip.draw(), dt_s, cfg
        )
        east, north = kinematics.proposed_position(state, motion)
        circles, segments = self._near.around(east, north)
        ds = motion.ds_m
        hit = kinematics.collides(east, north, cfg.body_radius_m, circles, segments)
        if hit.any():  # slide along what the step would hit; stay put where that hits something too
            from_e, from_n, step_ds = state.east_m[hit], state.north_m[hit], ds[hit]
            slid_e, slid_n = kinematics.slide(from_e, from_n, east[hit], north[hit], circles, segments)
            free = ~kinematics.collides(slid_e, slid_n, cfg.body_radius_m, circles, segments)
            kept = np.where(free, np.hypot(slid_e - from_e, slid_n - from_n), 0.0)
            share = kept / np.maximum(np.abs(step_ds), 1e-12)
            east[hit] = np.where(free, slid_e, from_e)  # this step's own arrays: edit in place
            north[hit] = np.where(free, slid_n, from_n)
            ds[hit] = np.sign(step_ds) * kept
            state.speed_mps[hit] *= np.minimum(share, 1.0)  # the contact takes the rest
        state.east_m, state.north_m = east, north
        state.heading_rad = state.heading_rad + motion.dtheta_rad
        elevation = self.world.elevation_at(state.east_m, state.north_m)
        dh = elevation - state.elevation_m
        moved = np.abs(ds) > 1e-9
        state.grade = np.where(moved, dh / np.where(moved, np.abs(ds), 1.0), state.grade)
        state.elevation_m = elevation
        rolling = self._table.rolling_resistance[terrain]
        state.energy_j = state.energy_j + kinematics.step_energy_j(ds, dh, motion.dtheta_rad, rolling, cfg)
        state.distance_m = state.distance_m + np.abs(ds)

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
        circles, segments = self._near.around(state.east_m, state.north_m)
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


_Rows = TypeVar("_Rows", kinematics.RobotState, gps.GpsState)


def _rows(arrays: _Rows, index: npt.NDArray[np.intp]) -> _Rows:
    """A per-robot dataclass of arrays with only the robots at `index`."""
    return dataclasses.replace(
        arrays, **{f.name: getattr(arrays, f.name)[index] for f in dataclasses.fields(arrays)}
    )


def _route_and_start(
    world: WorldModel, route_name: str | None, start: PoseModel | None
) -> tuple[str | None, PoseModel]:
    """The route (None on a world without routes) and the start pose: `start`, else the route's."""
    name = world.default_route if route_name is None else route_name
    if name is None:
        if start is None:
            raise ConfigError(
                f"world '{world.name}' has no routes, so no route start pose: start the robot at"
                " `first_waypoint` or at a pose {lat_deg, lon_deg, heading_deg} (a mission's `start:`)"
            )
        return None, start
    if name not in world.starts:
        known = ", ".join(f"'{k}'" for k in sorted(world.starts))
        raise ConfigError(f"Expected a route of world '{world.name}', actually: '{name}'; known: {known}")
    return name, world.starts[name] if start is None else start


def _terrain_table(world: WorldModel, robot: RobotConfig) -> kinematics.TerrainTable:
    return kinematics.TerrainTable.from_classes(tuple(world.terrain_classes), robot.surface_loss_scale)
