"""Figures: p(wait|t) and quit-time densities (the paper's Figure 3), and a trial over its world map.

Drawn with matplotlib's Agg canvas on a private `Figure` (no pyplot state, no display needed), in the
paper's style, to PNG, PDF or SVG (`bt_nav.figure_style`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gpxpy
import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from bt_nav.errors import BtNavError
from bt_nav.figure_style import FigureOutput, paper_style, styled_figure
from bt_nav.geo import LocalFrame
from bt_nav.logs import EVENTS_FILE, RUN_JSON, SUMMARY_JSON, TRACK_GPX, TRIAL_GEOJSON
from bt_nav.patience import PatienceModel
from bt_nav.sim.render import MapEvent, RouteMark, draw_events, world_figure
from bt_nav.sim.world import load_world
from bt_nav.view.replay import LogEntry, read_log

LatLon = tuple[float, float]
_SEROTONIN_LEVELS = (("low", "#d73027"), ("high", "#4575b4"))
_MARK_KINDS = ("arrival", "skip")


def plot_wait(path: Path, t_max_s: int = 150, output: FigureOutput | None = None) -> Path:
    """Draw p(wait|t) for low and high serotonin above their quit-time densities.

    Args:
        path: Output file (its suffix is set to the output's format).
        t_max_s: Right end of the time axis, seconds.
        output: Format and dpi (default PNG at 150 dpi).

    Returns:
        The path written.
    """
    with paper_style():
        figure = styled_figure(5.0, 4.6)
        _draw_wait(figure.subplots(2, 1, sharex=True), t_max_s)
        return (output or FigureOutput()).save(figure, path)


def _draw_wait(panels: Any, t_max_s: int) -> None:
    top, bottom = panels
    t = np.linspace(0.0, t_max_s, 10 * t_max_s + 1)
    for level, colour in _SEROTONIN_LEVELS:
        model = PatienceModel.for_serotonin(level)
        label = f"{level} 5-HT (p = {model.reward_prior:.2f})"
        top.plot(t, model.survival(t), color=colour, label=label)
        k, pmf = model.quit_time_pmf(t_max_s)
        mean = float((k * pmf).sum())
        bottom.plot(k, pmf, color=colour, label=f"{level} 5-HT, mean {mean:.1f} s")
        bottom.axvline(mean, color=colour, linestyle=":", linewidth=1.0)
    top.set_ylabel("p(wait | t)")
    top.set_title("Patience: chance of still waiting for a waypoint")
    top.legend(loc="lower left")
    bottom.set_xlabel("time on target t (s)")
    bottom.set_ylabel("P(quit at t)")
    bottom.legend(loc="upper left")
    top.set_ylim(0.0, 1.02)
    bottom.set_ylim(bottom=0.0)
    for axes in (top, bottom):
        axes.set_xlim(0.0, t_max_s)


@dataclass
class TrialData:
    """What a run folder says about its trial: condition, the route it drove and what became of it.

    Args:
        world: The world name from summary.json or run.json (None if unknown).
        route: The world route name (None: the mission's own waypoints, or the world's default).
        waypoints: Waypoint (lat, lon, name) of the route the run drove, in route order.
        track: GPS fixes as (lat, lon), in time order.
        marks: Arrival and skip markers as (kind, lat, lon, label), where the robot was.
        outcomes: Each waypoint's outcome (``reached``, ``skipped``, ...), in route order; empty if unknown.
        mission: The mission's name.
        seed: The trial's seed.
        serotonin: The serotonin level in [0, 1].
        reward_prior: The patience model's reward prior p.
        ending: How the run ended, as the figure's second title line (None before summary.json).
        start: Where the simulated robot started, (lat, lon) (None: not logged, as on the robot).
    """

    world: str | None = None
    route: str | None = None
    waypoints: list[tuple[float, float, str]] = field(default_factory=list)
    track: list[LatLon] = field(default_factory=list)
    marks: list[tuple[str, float, float, str]] = field(default_factory=list)
    outcomes: list[str] = field(default_factory=list)
    mission: str | None = None
    seed: int | None = None
    serotonin: float | None = None
    reward_prior: float | None = None
    ending: str | None = None
    start: LatLon | None = None


def load_trial(run_dir: Path) -> TrialData:
    """Read a run folder: summary.json (or run.json), trial.geojson or track.gpx, and events.jsonl.

    Raises:
        BtNavError: The folder has no events.jsonl, or a file in it is malformed.
    """
    events_path = run_dir / EVENTS_FILE
    if not events_path.is_file():
        raise BtNavError(f"Expected a run folder with '{EVENTS_FILE}', actually: '{run_dir}'")
    trial = TrialData()
    _read_summary(run_dir / SUMMARY_JSON, run_dir / RUN_JSON, trial)
    _read_geojson(run_dir / TRIAL_GEOJSON, trial)
    if not trial.track:
        _read_gpx(run_dir / TRACK_GPX, trial)
    _read_events(read_log(events_path), trial)
    return trial


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise BtNavError(f"{path}: cannot read: {error}") from error


def _read_summary(path: Path, run_info: Path, trial: TrialData) -> None:
    """The condition from summary.json (or, for a run cut off before it, run.json), and the outcomes."""
    summary = _read_json(path) if path.is_file() else {}
    settings = summary.get("settings") or (_read_json(run_info).get("plan", {}) if run_info.is_file() else {})
    trial.world, trial.route = settings.get("world"), settings.get("route")
    trial.mission, trial.seed = settings.get("mission"), settings.get("seed")
    trial.serotonin, trial.reward_prior = settings.get("serotonin"), settings.get("reward_prior")
    rows = sorted(summary.get("waypoints", []), key=lambda row: row.get("waypoint", 0))
    trial.outcomes = [str(row.get("outcome")) for row in rows]
    if "reason" in summary:
        trial.ending = (
            f"{summary['reason']} after {summary.get('elapsed_s', 0.0):.0f} s: {summary.get('reached', 0)} "
            f"of {len(rows)} reached, {summary.get('skipped', 0)} skipped"
        )


def _read_geojson(path: Path, trial: TrialData) -> None:
    if not path.is_file():
        return
    for feature in _read_json(path).get("features", []):
        kind, coordinates = feature["properties"].get("kind"), feature["geometry"]["coordinates"]
        if kind == "track":
            trial.track = [(lat, lon) for lon, lat in coordinates]
        elif kind == "true_track" and coordinates:
            trial.start = (coordinates[0][1], coordinates[0][0])
        elif kind == "waypoint":
            name = feature["properties"].get("name", "")
            trial.waypoints.append((coordinates[1], coordinates[0], name))
        elif kind in _MARK_KINDS:
            label = _mark_label(kind, feature["properties"])
            trial.marks.append((kind, coordinates[1], coordinates[0], label))


def _read_gpx(path: Path, trial: TrialData) -> None:
    if not path.is_file():
        return
    try:
        gpx = gpxpy.parse(path.read_text(encoding="utf-8"))
    except (OSError, gpxpy.gpx.GPXException) as error:
        raise BtNavError(f"{path}: cannot read: {error}") from error
    trial.track = [(p.latitude, p.longitude) for t in gpx.tracks for s in t.segments for p in s.points]


def _read_events(entries: list[LogEntry], trial: TrialData) -> None:
    """Fill what the other files lacked from the event log's view states and arrival/skip events."""
    views = [(entry.t_s, entry.state) for entry in entries if entry.state is not None]
    if views and not trial.waypoints:
        trial.waypoints = [(w.lat_deg, w.lon_deg, w.name) for w in views[-1][1].waypoints]
    if views and not trial.outcomes:
        trial.outcomes = [w.outcome for w in views[-1][1].waypoints]
    located = [
        (t_s, state.telemetry.lat_deg, state.telemetry.lon_deg)
        for t_s, state in views
        if state.telemetry.lat_deg is not None and state.telemetry.lon_deg is not None
    ]
    if located and not trial.track:
        trial.track = [(lat, lon) for _, lat, lon in located]
    if located and not trial.marks:
        times = np.array([t_s for t_s, _, _ in located])
        for event in (entry.event for entry in entries if entry.event.name in _MARK_KINDS):
            _, lat, lon = located[int(np.abs(times - event.t_s).argmin())]
            trial.marks.append((event.name, lat, lon, _mark_label(event.name, event.fields)))


def _mark_label(kind: str, fields: dict[str, Any]) -> str:
    waypoint = fields.get("waypoint")  # run files number waypoints from 1 and name them
    name = fields.get("waypoint_name") or ("" if waypoint is None else f"WP{waypoint}")
    elapsed = fields.get("elapsed_s", fields.get("time_on_target_s"))
    return f"{kind} {name}" if elapsed is None else f"{kind} {name} ({float(elapsed):.0f} s)"


def plot_trial(run_dir: Path, path: Path, output: FigureOutput | None = None) -> Path:
    """Draw a trial over its world map: the route it drove, what became of each waypoint, track, marks.

    The route is the run folder's (a mission's own waypoints, too); the title names the mission, the
    serotonin condition, the seed and how the run ended. Without a known world (no summary.json or
    run.json), the same marks are drawn on plain metre axes.

    Args:
        run_dir: The run folder (events.jsonl, and summary.json, trial.geojson or track.gpx if present).
        path: Output file (its suffix is set to the output's format).
        output: Format and dpi (default PNG at 150 dpi).

    Returns:
        The path written.

    Raises:
        BtNavError: The run folder or one of its files cannot be read.
    """
    with paper_style():
        return (output or FigureOutput()).save(trial_figure(run_dir), path)


def trial_figure(run_dir: Path) -> Figure:
    """The figure `plot_trial` writes, for a run folder.

    Raises:
        BtNavError: The run folder or one of its files cannot be read, or it has no waypoints.
    """
    trial = load_trial(run_dir)
    if trial.world is None:
        return _plain_figure(trial)
    world = load_world(trial.world)
    east, north = _enu(world.frame, trial.track)
    marks = [
        MapEvent(kind, *_point_enu(world.frame, lat, lon), label) for kind, lat, lon, label in trial.marks
    ]
    start = None if trial.start is None else _point_enu(world.frame, *trial.start)
    return world_figure(
        world, trial.route, (east, north), marks, waypoints=_route_marks(world.frame, trial) or None,
        title=_title(world.title, trial), start_enu=start,
    )  # fmt: skip


def _route_marks(frame: LocalFrame, trial: TrialData) -> list[RouteMark]:
    """The run's waypoints in the world's frame, with their outcomes where the folder has them."""
    outcomes: list[str | None] = list(trial.outcomes)
    if len(outcomes) != len(trial.waypoints):
        outcomes = [None] * len(trial.waypoints)
    return [RouteMark(name, *_point_enu(frame, lat, lon), outcome)
            for (lat, lon, name), outcome in zip(trial.waypoints, outcomes, strict=True)]  # fmt: skip


def _title(place: str | None, trial: TrialData) -> str:
    """`encinitas_low at Encinitas Community Park, low serotonin (p = 0.50), seed 25`, then the ending."""
    mission = trial.mission or "trial"
    parts = [mission if place is None else f"{mission} at {place}"]
    if trial.serotonin is not None:
        level = {0.0: "low", 1.0: "high"}.get(float(trial.serotonin), f"{trial.serotonin:g}")
        prior = "" if trial.reward_prior is None else f" (p = {trial.reward_prior:.2f})"
        parts.append(f"{level} serotonin{prior}")
    if trial.seed is not None:
        parts.append(f"seed {trial.seed}")
    head = ", ".join(parts)
    return head if trial.ending is None else f"{head}\n{trial.ending}"


def _enu(frame: LocalFrame, points: list[LatLon]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    lat = np.array([p[0] for p in points], dtype=float)
    lon = np.array([p[1] for p in points], dtype=float)
    return frame.to_enu(lat, lon)


def _point_enu(frame: LocalFrame, lat: float, lon: float) -> tuple[float, float]:
    east, north = frame.to_enu(lat, lon)
    return float(east), float(north)


def _plain_figure(trial: TrialData) -> Figure:
    if not trial.waypoints:
        raise BtNavError(
            "Expected waypoints in the run folder (trial.geojson or view events), actually: none"
        )
    frame = LocalFrame(trial.waypoints[0][0], trial.waypoints[0][1])
    with paper_style():
        figure = styled_figure(5.0, 5.0)
        axes = figure.add_subplot()
        _draw_plain(axes, frame, trial)
        axes.set_title(_title(None, trial))
    return figure


def _draw_plain(axes: Axes, frame: LocalFrame, trial: TrialData) -> None:
    east, north = _enu(frame, [(lat, lon) for lat, lon, _ in trial.waypoints])
    axes.plot(east, north, "o--", color="black", markersize=4, linewidth=0.8, label="waypoints")
    if trial.track:
        axes.plot(*_enu(frame, trial.track), color="#2c7bb6", linewidth=1.2, label="GPS track")
    axes.set_aspect("equal")
    axes.set_xlabel("east (m)")
    axes.set_ylabel("north (m)")
    axes.figure.canvas.draw()  # the size settles before labels are placed
    events = [MapEvent(kind, *_point_enu(frame, lat, lon), label) for kind, lat, lon, label in trial.marks]
    names = [
        (float(e), float(n), name) for e, n, (_, _, name) in zip(east, north, trial.waypoints, strict=True)
    ]
    draw_events(axes, events, names)
    axes.legend(loc="best")
