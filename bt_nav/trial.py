"""One trial: a mission resolved against run settings, run on a driver, logged to a run folder.

`plan_trial` resolves the configuration once (mission file < environment < command line);
`run_trial` builds clock, driver, tree and loop and runs it, with any observers (views, logs).
The CLI and the experiment runner both go through here.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import os
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import py_trees

from bt_nav.blackboard import keys
from bt_nav.blackboard.mission import Waypoint
from bt_nav.clock import Clock, PacedClock, SimClock, WallClock
from bt_nav.drivers.base import Driver
from bt_nav.errors import ConfigError
from bt_nav.logs import EVENTS_FILE, RUN_MCAP
from bt_nav.logs.jsonl import EventsWriter
from bt_nav.logs.mcap import McapSink
from bt_nav.logs.messages import MessageSink, RunMessages
from bt_nav.logs.records import TimeBase
from bt_nav.logs.run_info import write_run_info
from bt_nav.logs.summary import write_summary
from bt_nav.logs.track import TrackWriter
from bt_nav.missions.loader import Mission
from bt_nav.patience import PatienceModel
from bt_nav.runner import ControlLoop, LoopObserver, MissionResult
from bt_nav.settings import RunSettings, parse_serotonin, parse_speed
from bt_nav.view.live import ViewRecorder

if TYPE_CHECKING:
    from bt_nav.drivers.hardware_file import HardwareFile
    from bt_nav.sim.robot import RobotConfig


@dataclass(frozen=True)
class TrialPlan:
    """Everything a trial needs, resolved.

    Args:
        mission: The mission as loaded (its patience replaced by any override).
        world: World name or folder (the simulator's, or the one whose route the mission names).
        route_name: The world route, when the mission names one.
        waypoints: The route's waypoints.
        seed: The trial seed.
        speedup: Simulated seconds per wall second (None: as fast as possible).
        rate_hz: Control rate.
        time_limit_s: Clock seconds before the mission is ended.
        settings: The run settings it came from.
        hardware: The robot it runs on (None: the simulator).
        robot: The simulated robot's parameters (None: the shipped robot, `default_robot`).
    """

    mission: Mission
    world: str | None
    route_name: str | None
    waypoints: tuple[Waypoint, ...]
    seed: int
    speedup: float | None
    rate_hz: float
    time_limit_s: float
    settings: RunSettings
    hardware: HardwareFile | None = None
    robot: RobotConfig | None = None

    def describe(self) -> dict[str, Any]:
        """The plan as JSON-ready settings for the summary."""
        return {
            "mission": self.mission.name,
            "source": str(self.mission.source),
            "world": self.world,
            "route": self.route_name,
            "seed": self.seed,
            "serotonin": self.mission.patience.serotonin,
            "reward_prior": self.mission.patience.reward_prior,
            "patience_mode": self.mission.patience.mode,
            "rate_hz": self.rate_hz,
            "time_limit_s": self.time_limit_s,
            "driver": "sim" if self.hardware is None else "robot",
            "hardware": None if self.settings.hardware is None else str(self.settings.hardware),
        }


def plan_trial(mission: Mission, settings: RunSettings) -> TrialPlan:
    """Resolve a mission against the run settings (settings override the file)."""
    from bt_nav.sim.world import load_world

    hardware = robot_hardware(settings)  # bad device settings are refused before a run folder is made
    robot = simulated_robot(settings, hardware)
    world = settings.world or mission.world
    if world is None and (hardware is None or mission.waypoints is None):
        raise ConfigError(f"{mission.source}: no world given; set `world:` in the mission or pass --world")
    if world is not None:
        load_world(world)  # a bad world is refused here, before a run folder is written (loads are cached)
    if settings.serotonin is not None:
        params = mission.patience.model_dump(exclude={"serotonin", "reward_prior"})
        patience = PatienceModel.for_serotonin(parse_serotonin(settings.serotonin), **params)
        mission = dataclasses.replace(mission, patience=patience)
    if mission.waypoints is not None:
        waypoints = mission.waypoints
        if settings.world is not None and settings.world != mission.world:  # the loader checked its own
            command_line_world = load_world(settings.world)
            for waypoint in waypoints:
                problem = command_line_world.extent_problem(waypoint.lat_deg, waypoint.lon_deg)
                if problem is not None:
                    raise ConfigError(
                        f"{mission.source}: waypoint {waypoint.name!r} with --world {world}: {problem}"
                    )
    else:
        assert world is not None, "checked above: a world route needs a world"
        routes = load_world(world).routes
        if mission.route_name not in routes:
            raise ConfigError(
                f"world {world!r} has no route {mission.route_name!r}; it has: {', '.join(routes)}"
            )
        waypoints = routes[mission.route_name]
    return TrialPlan(
        mission=mission,
        world=world,
        route_name=mission.route_name,
        waypoints=waypoints,
        seed=settings.seed,
        speedup=parse_speed(settings.speed),
        rate_hz=settings.rate_hz or mission.rate_hz,
        time_limit_s=settings.time_limit_s or mission.time_limit_s,
        settings=settings,
        hardware=hardware,
        robot=robot,
    )


def simulated_robot(settings: RunSettings, hardware: HardwareFile | None) -> RobotConfig | None:
    """The robot file's parameters when `--robot` names one (None: the shipped robot).

    Raises:
        ConfigError: `--robot` on a robot run (it sets the simulator's robot), or no such file.
        WorldLoadError: The robot file has problems (located).
    """
    if settings.robot is None:
        return None
    if hardware is not None:
        raise ConfigError("--robot sets the simulated robot; a robot run drives the real one: drop --robot")
    from bt_nav.sim.robot_file import load_robot_option

    return load_robot_option(settings.robot)  # a RobotFile: the parameters and where they were fitted


def make_clock(speedup: float | None) -> Clock:
    """A simulated clock: free-running at 'max', paced against wall time otherwise."""
    return SimClock() if speedup is None else PacedClock(speedup)


def reads_key(root: py_trees.behaviour.Behaviour, key: str) -> bool:
    """True when some behaviour of the tree declares read access to a blackboard key."""
    return any(key in client.read for node in root.iterate() for client in node.blackboards)


def make_sim_driver(plan: TrialPlan, clock: Clock, root: py_trees.behaviour.Behaviour) -> Driver:
    """The simulator driver for the plan's world, robot and seed, at the mission's start (else the route's).

    The camera (the costliest sensor to simulate) renders only when a behaviour of the tree reads it.
    """
    from bt_nav.drivers.sim import SimDriver
    from bt_nav.sim.camera import Camera
    from bt_nav.sim.simulation import Simulation
    from bt_nav.sim.world import load_world

    if plan.world is None:
        raise ConfigError("the simulator needs a world: set `world:` in the mission or pass --world")
    world = load_world(plan.world)
    start = plan.mission.start_pose(plan.waypoints)
    problem = None if start is None else world.extent_problem(start.lat_deg, start.lon_deg)
    if problem is not None:  # the loader checked the start against the mission's world, not --world's
        raise ConfigError(f"{plan.mission.source}: `start` with --world {plan.world}: {problem}")
    pose = None if start is None else world.pose_at(start.lat_deg, start.lon_deg, start.heading_deg)
    simulation = Simulation(world, plan.route_name, plan.robot, seed=plan.seed, start=pose)
    if reads_key(root, keys.CAMERA):
        simulation.camera = Camera(world, seed=simulation.camera_seed)
    return SimDriver(simulation, clock)


def robot_hardware(settings: RunSettings) -> HardwareFile | None:
    """The robot the settings name: a hardware file, the `--driver ioio` shorthand flags, or None (sim).

    Raises:
        ConfigError: Both a hardware file and the shorthand flags, or a shorthand flag missing.
        HardwareLoadError: The hardware file has problems (located).
    """
    from bt_nav.drivers.hardware_file import load_hardware, shorthand_hardware

    shorthands = {"--port": settings.port, "--phone": settings.phone, "--gps": settings.gps}
    if settings.hardware is not None:
        given = [flag for flag, value in shorthands.items() if value is not None]
        if given:
            raise ConfigError(f"--hardware names the robot's devices; drop {', '.join(given)} (or the file)")
        return load_hardware(settings.hardware)
    if settings.driver == "sim":
        return None
    if settings.port is None:
        needs = (
            "the autopilot's connection: --port tcp:127.0.0.1:5760"
            if settings.driver == "mavlink"
            else "the board's serial URL: --port /dev/rfcomm0"
        )
        raise ConfigError(f"driver {settings.driver!r} needs {needs} (or BT_NAV_PORT)")
    return shorthand_hardware(
        settings.port, settings.phone, settings.phone_token, settings.gps, settings.driver
    )


def run_trial(
    plan: TrialPlan,
    observers: Sequence[LoopObserver] = (),
    driver: Driver | None = None,
    clock: Clock | None = None,
    on_end: Callable[[MissionResult], object] | None = None,
) -> MissionResult:
    """Run the planned trial and return how it ended.

    The simulator by default; on the plan's hardware the real robot on the wall clock (never paced).
    `on_end` receives the result on every way out once the mission has started: complete, time limit,
    link lost, and before a fault or an interrupt propagates (to write the summary).
    """
    if plan.hardware is not None:
        from bt_nav.drivers.hardware import robot_driver

        clock = clock or WallClock()
        driver = driver or robot_driver(plan.hardware, clock)
    clock = clock or make_clock(plan.speedup)
    root = plan.mission.build_tree()
    loop = build_loop(plan, driver or make_sim_driver(plan, clock, root), clock, root, observers)
    try:
        return loop.run()
    finally:
        if on_end is not None and loop.result is not None:
            on_end(loop.result)


def build_loop(
    plan: TrialPlan,
    driver: Driver,
    clock: Clock,
    root: py_trees.behaviour.Behaviour,
    observers: Sequence[LoopObserver] = (),
) -> ControlLoop:
    """The control loop of a planned trial over a driver and a built tree (`run()` it, or step it)."""
    return ControlLoop(
        driver,
        root,
        clock,
        plan.waypoints,
        rate_hz=plan.rate_hz,
        seed=plan.seed,
        observers=observers,
        time_limit_s=plan.time_limit_s,
        link_grace_s=plan.settings.link_grace_s,
    )


class TrialLog:
    """The run folder's writers as one observer set; `close()` always leaves valid files.

    Writes `run.json`/`tree.yaml` at once, then events.jsonl, track.gpx, trial.geojson and run.mcap as the
    run goes, and summary.json/.csv at the end. Absolute times are simulated (from a fixed epoch) in the
    simulator and the wall clock's on the robot.

    Args:
        run_dir: The run folder (created).
        plan: The trial plan (its route goes into the track files).
        live: More message sinks fed what run.mcap gets (e.g. a Foxglove websocket).
    """

    def __init__(self, run_dir: Path, plan: TrialPlan, live: Sequence[MessageSink] = ()) -> None:
        prepare_run_dir(run_dir)
        self.run_dir = run_dir
        self.plan = plan
        write_run_info(run_dir, plan.mission, plan.settings, plan.describe())
        times = TimeBase(wall_clock=plan.hardware is not None)
        self.events = EventsWriter(run_dir / EVENTS_FILE, plan.waypoints)
        self.track = TrackWriter(run_dir, plan.waypoints, times)
        metadata = {"mission": plan.mission.name, "seed": str(plan.seed), "world": str(plan.world)}
        self.messages = RunMessages((McapSink(run_dir / RUN_MCAP, metadata), *live), plan.waypoints, times)
        self.views = ViewRecorder(
            lambda t_s, state: self.events.write({"t_s": t_s, "event": "view", "state": state})
        )
        self.events.write({"t_s": 0.0, "event": "trial", **plan.describe()})

    @property
    def observers(self) -> tuple[LoopObserver, ...]:
        """The observers to hand to the control loop (views first: the end state precedes mission_end)."""
        return (self.views, self.events, self.track, self.messages)

    def finish(self, result: MissionResult) -> dict[str, Any]:
        """Write the summary for a mission however it ended (its reason says how)."""
        return write_summary(self.run_dir, result, self.plan.describe(), self.plan.waypoints)

    def close(self) -> None:
        """Flush the track files, finish run.mcap and close the event log (call in a `finally`)."""
        try:
            self.track.close()
            self.messages.close()
        finally:
            self.events.close()


def prepare_run_dir(run_dir: Path) -> None:
    """Create the run folder (and its parents) and check that logs can be written into it.

    Raises:
        ConfigError: The path is a file, or the folder cannot be created or written.
    """
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise ConfigError(f"run folder '{run_dir}': a file is in the way (--out names a folder)") from None
    except OSError as error:
        raise ConfigError(f"run folder '{run_dir}': cannot create it: {error.strerror or error}") from None
    if not os.access(run_dir, os.W_OK | os.X_OK):
        raise ConfigError(f"run folder '{run_dir}': not writable")


RUN_NAME_CHARS = 48
"""Longest mission-name part of a default run folder's name (file systems allow 255 bytes)."""


def run_folder_name(mission_name: str) -> str:
    """A mission name made safe as part of a folder name: one component, printable, bounded.

    Runs of characters other than letters, digits, '.', '-' and '_' become '_' (so '/', '..' and NUL
    cannot leave `runs/`); leading and trailing dots and underscores go.
    """
    safe = re.sub(r"[^\w.-]+", "_", mission_name, flags=re.ASCII)[:RUN_NAME_CHARS].strip("._")
    return safe or "mission"


def default_run_dir(plan: TrialPlan, root: Path = Path("runs")) -> Path:
    """A fresh folder `runs/<date-time>-<mission>-seed<N>`, the mission name made safe for it."""
    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    base = root / f"{stamp}-{run_folder_name(plan.mission.name)}-seed{plan.seed}"
    candidate, suffix = base, 1
    while candidate.exists():
        suffix += 1
        candidate = base.with_name(f"{base.name}-{suffix}")
    return candidate
