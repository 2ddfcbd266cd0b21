"""Run many trials in worker processes (or on a Ray cluster), each from its own seed, with a progress bar.

Every trial is a pure function of its `TrialSpec` (`run_one`): the mission file, the overrides and the
seed fix every random stream, so results do not depend on which worker ran a trial or on how many
workers there were, and `run_trials` returns them in the order of the specs. Given a store
(`bt_nav.experiments.store`), each outcome is on disk as soon as its trial finishes, and a resumed run
runs only the trials the store does not hold yet.

Local workers are started with the ``spawn`` context: the parent holds threads (rich's progress
refresh thread, and any BLAS/torch pools that imports start), and forking a threaded process can
deadlock a child on a lock another thread held; ``spawn`` is also what macOS and Windows use, so the
runner behaves the same everywhere. Its cost, a fresh interpreter importing bt_nav (about a second per
worker), is paid once per worker, not per trial.
"""

from __future__ import annotations

import dataclasses
import importlib
import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from bt_nav.blackboard import keys
from bt_nav.blackboard.events import Event
from bt_nav.blackboard.mission import WaypointOutcome
from bt_nav.clock import SimClock
from bt_nav.errors import BtNavError, ConfigError
from bt_nav.experiments.protocol import TrialSpec
from bt_nav.experiments.results import MapMark, TrialOutcome, WaypointRow
from bt_nav.experiments.store import OutcomeStore, read_outcomes
from bt_nav.experiments.variants import (
    resample_route,
    robot_for,
    with_arrival_radius,
    with_route,
    world_for,
)
from bt_nav.missions.loader import Mission, load_mission
from bt_nav.runner import MissionResult, StepRecord
from bt_nav.settings import RunSettings
from bt_nav.trial import TrialPlan, plan_trial, reads_key, run_trial

Backend = Literal["local", "ray"]
Done = Callable[[TrialOutcome], None]
"""Called with each trial's outcome as it finishes (stores it, advances the progress bar)."""
_TRACK_PERIOD_S = 1.0


@lru_cache(maxsize=32)
def _mission(path: Path) -> Mission:
    """Missions are loaded once per process."""
    return load_mission(path)


def plan_for(spec: TrialSpec) -> TrialPlan:
    """The trial plan of a spec: its mission with the overrides applied, at its seed."""
    changes = spec.overrides
    mission = _mission(spec.mission_path)
    if changes.arrival_radius_m is not None:
        mission = with_arrival_radius(mission, changes.arrival_radius_m)
    settings = RunSettings(
        seed=spec.seed,
        serotonin=changes.serotonin,
        time_limit_s=changes.time_limit_s,
        rate_hz=changes.rate_hz,
        live=False,
    )
    plan = plan_trial(mission, settings)
    if changes.route_variant is not None:
        plan = with_route(plan, f"{plan.route_name}_{changes.route_variant}")
    if changes.spacing_m is not None:
        plan = dataclasses.replace(plan, waypoints=resample_route(plan.waypoints, changes.spacing_m))
    return plan


class _TrackRecorder:
    """Keeps the true position about once a second and where each arrival and skip happened."""

    def __init__(self) -> None:
        self.east_m: list[float] = []
        self.north_m: list[float] = []
        self.marks: list[MapMark] = []
        self._next_s = 0.0
        self._target = 0

    def on_event(self, event: Event) -> None:
        """Events are read from the mission state instead."""

    def on_step(self, step: StepRecord) -> None:
        """Record the position when due, and a mark when the target changed."""
        truth = step.snapshot.truth
        if "east_m" not in truth:
            return
        east, north = truth["east_m"], truth["north_m"]
        if step.t_s >= self._next_s:
            self.east_m.append(east)
            self.north_m.append(north)
            self._next_s = step.t_s + _TRACK_PERIOD_S
        mission = step.mission
        if mission.target_index != self._target:
            record = mission.records[self._target]
            kind = "skip" if record.outcome is WaypointOutcome.SKIPPED else "arrival"
            self.marks.append(MapMark(kind, east, north, self._target + 1))
            self._target = mission.target_index


def _run_plan(plan: TrialPlan, spec: TrialSpec, recorder: _TrackRecorder | None) -> MissionResult:
    observers = () if recorder is None else (recorder,)
    changes = spec.overrides
    if changes.gps_scale is None and not changes.robot_changes:
        return run_trial(plan, observers)
    from bt_nav.drivers.sim import SimDriver
    from bt_nav.sim.camera import Camera
    from bt_nav.sim.simulation import Simulation
    from bt_nav.sim.world import load_world

    if plan.world is None:
        raise ConfigError(f"{spec.mission_path}: the simulator needs a world")
    clock = SimClock()
    world = load_world(plan.world)
    simulation = Simulation(
        world_for(world, changes.gps_scale), plan.route_name, robot_for(changes.robot_changes), seed=plan.seed
    )
    if reads_key(plan.mission.build_tree(), keys.CAMERA):
        simulation.camera = Camera(world, seed=simulation.camera_seed)
    return run_trial(plan, observers, driver=SimDriver(simulation, clock), clock=clock)


def run_one(spec: TrialSpec) -> TrialOutcome:
    """Run one trial on the simulator and return its per-waypoint outcome (a pure function of `spec`)."""
    plan = plan_for(spec)
    recorder = _TrackRecorder() if spec.record_track else None
    result = _run_plan(plan, spec, recorder)
    rows = tuple(
        WaypointRow(
            waypoint=r.index + 1,
            outcome=r.outcome.value,
            time_on_target_s=r.time_on_target_s,
            skip_time_s=r.skip_time_s,
            distance_m=r.distance_m,
            energy_j=r.energy_j,
            shortcut_target=r.shortcut_target,
        )
        for r in result.records
    )
    if recorder is None:
        return TrialOutcome(spec, result.complete, result.reason, result.elapsed_s, rows)
    return TrialOutcome(
        spec,
        result.complete,
        result.reason,
        result.elapsed_s,
        rows,
        tuple(recorder.east_m),
        tuple(recorder.north_m),
        tuple(recorder.marks),
    )


def default_workers() -> int:
    """One worker per CPU core."""
    return os.cpu_count() or 1


def run_trials(
    specs: Sequence[TrialSpec],
    workers: int | None = None,
    backend: Backend = "local",
    progress: bool = True,
    console: Console | None = None,
    ray_address: str | None = None,
    store: Path | None = None,
    resume: bool = False,
) -> list[TrialOutcome]:
    """Run every trial and return the outcomes in the order of `specs`.

    Args:
        specs: The trials.
        workers: Worker processes for the local backend (default: one per core; 1 runs in this process);
            on Ray, the most trials in flight at once (default: as many as the cluster schedules).
        backend: ``local`` (worker processes on this machine) or ``ray`` (tasks on a Ray cluster).
        progress: Show a progress bar with the time remaining.
        console: Where the progress bar goes (stderr by default).
        ray_address: The Ray cluster to join (None: Ray's default, ``RAY_ADDRESS`` or a local cluster).
        store: Append each finished trial to this file as it completes (`bt_nav.experiments.store`);
            the outcomes returned are then the ones read back from it.
        resume: Keep the trials already in `store` and run only the others (else the store starts empty).

    Raises:
        ConfigError: `workers` < 1, an unknown backend, or Ray asked for but not installed.
    """
    count = default_workers() if workers is None else workers
    if count < 1:
        raise ConfigError(f"Expected `workers` >= 1, actually: {workers}")
    if backend not in ("local", "ray"):
        raise ConfigError(f"Expected `backend` to be 'local' or 'ray', actually: {backend!r}")
    kept = OutcomeStore(store, resume) if store is not None else None
    finished: dict[TrialSpec, TrialOutcome] = dict(kept.outcomes) if kept is not None else {}
    todo = [spec for spec in dict.fromkeys(specs) if spec not in finished]
    bar = Progress(
        TextColumn("[progress.description]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("eta"),
        TimeRemainingColumn(),
        console=console or Console(stderr=True),
        disable=not progress,
        transient=False,
    )
    with bar:
        task = bar.add_task("trials", total=len(specs), completed=len(specs) - len(todo))

        def done(outcome: TrialOutcome) -> None:
            if kept is not None:
                kept.append(outcome)
            finished[outcome.spec] = outcome
            bar.update(task, advance=1)

        if backend == "ray":
            _run_ray(todo, done, ray_address, workers)
        elif count == 1 or len(todo) <= 1:
            _run_here(todo, done)
        else:
            _run_pool(todo, min(count, len(todo)), done)
    if store is not None:
        finished = read_outcomes(store)
    return [finished[spec] for spec in specs]


def _run_here(specs: Sequence[TrialSpec], done: Done) -> None:
    for spec in specs:
        done(run_one(spec))


def _run_pool(specs: Sequence[TrialSpec], workers: int, done: Done) -> None:
    context = multiprocessing.get_context("spawn")
    with one_thread_per_worker():
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=context)
        try:
            futures = {pool.submit(run_one, s): s for s in specs}
            for future in as_completed(futures):
                done(_outcome(future, futures[future]))
        finally:  # on Ctrl-C, SIGTERM or a failed trial, drop the queued trials instead of running them all
            pool.shutdown(wait=True, cancel_futures=True)


@contextmanager
def one_thread_per_worker() -> Iterator[None]:
    """Start workers with OMP_NUM_THREADS=1, so W workers load W cores, not W x cores.

    It must be in a worker's environment when its interpreter starts: a spawned worker re-runs the
    parent's entry script (the `bt-nav` CLI), whose imports may load torch before any initializer runs,
    and torch reads OMP_NUM_THREADS once. The parent's own value is restored afterwards.
    """
    previous = os.environ.get("OMP_NUM_THREADS")
    os.environ["OMP_NUM_THREADS"] = "1"
    try:
        yield
    finally:
        if previous is None:
            del os.environ["OMP_NUM_THREADS"]
        else:
            os.environ["OMP_NUM_THREADS"] = previous


def _outcome(future: Future[TrialOutcome], spec: TrialSpec) -> TrialOutcome:
    """A worker's result; a failure in a trial becomes a `BtNavError` naming the trial.

    Ray wraps a task's exception in one that carries the original as `cause`; that is what is reported.
    """
    try:
        return future.result()
    except Exception as raised:
        cause = getattr(raised, "cause", None)
        error = cause if isinstance(cause, Exception) else raised
        if isinstance(error, BtNavError):
            raise error from None
        trial = f"{spec.condition} repetition {spec.repetition} trial {spec.trial}"
        raise BtNavError(f"{trial} failed: {type(error).__name__}: {error}") from error


def _import_ray() -> Any:
    try:
        return importlib.import_module("ray")
    except ImportError:
        raise ConfigError("backend 'ray' needs Ray: pip install 'bt_nav[ray]'") from None


def _run_ray(specs: Sequence[TrialSpec], done: Done, address: str | None, in_flight: int | None) -> None:
    """Each trial as a Ray task of one CPU, at most `in_flight` at once; each result as it arrives.

    The tasks run `run_one` on the cluster's workers, which import bt_nav and read the mission files
    at the specs' paths; only the outcomes travel back to this process. A local cluster this call
    started is shut down at the end.
    """
    ray = _import_ray()
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, log_to_driver=False, include_dashboard=False)
    try:
        remote_run = ray.remote(num_cpus=1)(run_one)
        queued = list(reversed(specs))
        pending: dict[Any, TrialSpec] = {}
        while queued or pending:
            while queued and (in_flight is None or len(pending) < in_flight):
                spec = queued.pop()
                pending[remote_run.remote(spec)] = spec
            finished, _ = ray.wait(list(pending), num_returns=1)
            for ref in finished:
                done(_outcome(ref.future(), pending.pop(ref)))
    finally:
        if started:
            ray.shutdown()
