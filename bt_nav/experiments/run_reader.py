"""What a run folder holds that a real robot's run holds too, read back to fit the simulator to it.

Opens four files and copies named fields only: ``track.gpx``'s GPS track (each fix's time, position and
accuracy), ``events.jsonl``'s motor commands, ``summary.json``'s end (reason, length) and ``run.json``'s
world, mission and driver. What only the simulator writes is never read, so a fit cannot lean on it: the
GPX's true track (a second track, named apart), trial.geojson and run.mcap (not opened), the view
records of events.jsonl (their positions are true ones in the simulator), and the summary's distance and
energy (the simulator's odometry).
"""

from __future__ import annotations

import datetime as dt
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gpxpy
import gpxpy.gpx
import numpy as np

from bt_nav.blackboard.command import PULSE_NEUTRAL_US
from bt_nav.errors import ConfigError
from bt_nav.logs import EVENTS_FILE, RUN_JSON, SUMMARY_JSON, TRACK_GPX
from bt_nav.logs.jsonl import read_events
from bt_nav.logs.track import GPS_FIX_UERE_M, GPS_TRACK
from bt_nav.sim.world_model import FloatArray


@dataclass(frozen=True, slots=True)
class Command:
    """A motor command, held from `t_s` until the next one.

    Args:
        t_s: Clock second it was sent.
        throttle_us: Throttle pulse, µs.
        steering_us: Steering pulse, µs.
    """

    t_s: float
    throttle_us: int
    steering_us: int


@dataclass(frozen=True, slots=True)
class RecordedRun:
    """One run as a robot records it: its fixes, its commands, where and how it ran.

    Args:
        folder: The run folder.
        mission: The mission's name.
        world: The world the run names (None: a robot run with no world).
        driver: ``sim`` or ``robot``.
        reason: How the run ended (summary.json's ``reason``).
        elapsed_s: Its length, clock seconds.
        fix_t_s: Clock second of each fix (the commands' clock).
        lat_deg: Latitude of each fix.
        lon_deg: Longitude of each fix.
        accuracy_m: Each fix's reported accuracy (68 % radius), m.
        commands: The commands in order, the first from clock zero (neutral until one is sent).
    """

    folder: Path
    mission: str
    world: str | None
    driver: str
    reason: str
    elapsed_s: float
    fix_t_s: FloatArray
    lat_deg: FloatArray
    lon_deg: FloatArray
    accuracy_m: FloatArray
    commands: tuple[Command, ...]


def read_run(folder: Path) -> RecordedRun:
    """Read a run folder's fixes, commands, world and end (see the module docstring for what is read).

    Raises:
        ConfigError: Not a folder, a file missing or malformed (one line naming the file).
    """
    if not folder.is_dir():
        raise ConfigError(f"Expected a run folder, actually: '{folder}' is not a folder")
    plan = _json_object(folder / RUN_JSON).get("plan")
    summary = _json_object(folder / SUMMARY_JSON)
    if not isinstance(plan, dict) or not isinstance(plan.get("mission"), str):
        raise ConfigError(f"{folder / RUN_JSON}: no `plan` with the mission's name")
    elapsed = summary.get("elapsed_s")
    if not isinstance(summary.get("reason"), str) or not isinstance(elapsed, int | float):
        raise ConfigError(f"{folder / SUMMARY_JSON}: no `reason` and `elapsed_s`")
    world = plan.get("world")
    t_s, lat, lon, accuracy = _fixes(folder / TRACK_GPX)
    return RecordedRun(
        folder=folder,
        mission=plan["mission"],
        world=world if isinstance(world, str) else None,
        driver=str(plan.get("driver", "sim")),
        reason=summary["reason"],
        elapsed_s=float(elapsed),
        fix_t_s=t_s,
        lat_deg=lat,
        lon_deg=lon,
        accuracy_m=accuracy,
        commands=_commands(folder / EVENTS_FILE),
    )


def _json_object(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{path}: missing (a run folder written by `bt-nav run` has it)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ConfigError(f"{path}: not readable JSON ({error})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: not a JSON object")
    return data


def _fixes(path: Path) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The GPS track's fixes: clock seconds (time minus the file's clock zero), position, accuracy."""
    try:
        gpx = gpxpy.parse(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{path}: missing (a run folder written by `bt-nav run` has it)") from None
    except (OSError, UnicodeDecodeError, gpxpy.gpx.GPXException) as error:
        raise ConfigError(f"{path}: not a GPX file ({error})") from None
    zero = gpx.time
    if not isinstance(zero, dt.datetime):
        raise ConfigError(f"{path}: no <metadata><time> (the run's clock zero, which bt-nav run writes)")
    tracks = [track for track in gpx.tracks if track.name == GPS_TRACK]
    if len(tracks) != 1:
        raise ConfigError(f"{path}: expected one track named {GPS_TRACK!r}, actually: {len(tracks)}")
    rows = []
    points = [point for segment in tracks[0].segments for point in segment.points]
    for number, point in enumerate(points, start=1):
        if point.time is None or point.horizontal_dilution is None:
            raise ConfigError(f"{path}: fix {number} of the GPS track has no <time> or no <hdop>")
        t_s = (point.time - zero).total_seconds()
        row = (t_s, point.latitude, point.longitude, point.horizontal_dilution * GPS_FIX_UERE_M)
        if not all(math.isfinite(value) for value in row):
            raise ConfigError(f"{path}: fix {number} of the GPS track is not a finite time and position")
        rows.append(row)
    if len(rows) < 2:
        raise ConfigError(f"{path}: the GPS track has {len(rows)} fix(es); a fit needs a track")
    table = np.array(rows, dtype=float)
    if np.any(np.diff(table[:, 0]) <= 0.0):
        raise ConfigError(f"{path}: the GPS track's times do not increase")
    return table[:, 0], table[:, 1], table[:, 2], table[:, 3]


def _commands(path: Path) -> tuple[Command, ...]:
    """The command events, from a neutral command at clock zero (the control loop's first)."""
    if not path.is_file():
        raise ConfigError(f"{path}: missing (a run folder written by `bt-nav run` has it)")
    commands = [Command(0.0, PULSE_NEUTRAL_US, PULSE_NEUTRAL_US)]
    for number, record in read_events(path):
        if not isinstance(record, dict) or record.get("event") != "command":
            continue
        t_s, throttle, steering = record.get("t_s"), record.get("throttle_us"), record.get("steering_us")
        if not (isinstance(t_s, int | float) and isinstance(throttle, int) and isinstance(steering, int)):
            raise ConfigError(f"{path}:{number}: a command without numeric t_s, throttle_us, steering_us")
        commands.append(Command(float(t_s), throttle, steering))
    return tuple(commands)
