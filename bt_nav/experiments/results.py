"""What one trial produced, as plain picklable records, and the per-waypoint CSV (`trials.csv`).

Floats are written with `repr`, the shortest text that reads back to the same double, so two runs
that computed the same numbers write byte-identical files; `*_s` times are first rounded to ms, as in
every run file (`bt_nav.logs.records`).
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from bt_nav.experiments.protocol import TrialSpec
from bt_nav.logs.records import rounded_times

CSV_COLUMNS = (
    "condition",
    "world",
    "serotonin",
    "label",
    "seed",
    "repetition",
    "trial",
    "waypoint",
    "outcome",
    "time_on_target_s",
    "skip_time_s",
    "skip_reason",
    "distance_m",
    "energy_j",
    "shortcut_target",
    "complete",
    "elapsed_s",
    "reason",
)
"""Columns of `trials.csv`, one row per waypoint per trial (`waypoint` is 1-based, as in the paper)."""


@dataclass(frozen=True, slots=True)
class WaypointRow:
    """One waypoint of one trial.

    Args:
        waypoint: 1-based position in the route (the paper's WP number).
        outcome: ``reached``, ``skipped``, ``passed`` or ``pending`` (the target at a time limit).
        time_on_target_s: Clock seconds with this waypoint as the target.
        skip_time_s: Seconds on target when patience ran out (None unless patience gave up on it).
        distance_m: Distance driven while it was the target.
        energy_j: Energy spent while it was the target.
        shortcut_target: True when it became the target through a shortcut.
        skip_reason: ``patience`` or ``failure`` for a skipped waypoint, else None; None too for a skip
            read from a store written before reasons were recorded, which counts as patience's.
    """

    waypoint: int
    outcome: str
    time_on_target_s: float
    skip_time_s: float | None
    distance_m: float
    energy_j: float
    shortcut_target: bool
    skip_reason: str | None = None

    @property
    def gave_up(self) -> bool:
        """True when patience gave up on this waypoint (a skip the skip statistics count)."""
        return self.outcome == "skipped" and self.skip_reason != "failure"


@dataclass(frozen=True, slots=True)
class MapMark:
    """Where something happened on a recorded track.

    Args:
        kind: ``arrival`` or ``skip``.
        east_m: True east position, m.
        north_m: True north position, m.
        waypoint: 1-based waypoint it concerns.
    """

    kind: str
    east_m: float
    north_m: float
    waypoint: int


@dataclass(frozen=True, slots=True)
class TrialOutcome:
    """How one trial ended.

    Args:
        spec: The trial that was run.
        complete: True when the final waypoint was reached.
        reason: ``complete`` or ``time_limit``.
        elapsed_s: Clock seconds from start to end.
        rows: One row per waypoint.
        track_east_m: True east positions about once a second (empty unless the spec asked for them).
        track_north_m: True north positions, as `track_east_m`.
        marks: Arrivals and skips on the track (empty unless recorded).
    """

    spec: TrialSpec
    complete: bool
    reason: str
    elapsed_s: float
    rows: tuple[WaypointRow, ...]
    track_east_m: tuple[float, ...] = ()
    track_north_m: tuple[float, ...] = ()
    marks: tuple[MapMark, ...] = ()

    @property
    def skips(self) -> int:
        """Waypoints patience gave up on in this trial (skips after a failure are not counted)."""
        return sum(row.gave_up for row in self.rows)

    @property
    def reached(self) -> int:
        """Waypoints reached in this trial."""
        return sum(row.outcome == "reached" for row in self.rows)

    @property
    def energy_j(self) -> float:
        """Energy spent over the whole trial."""
        return sum(row.energy_j for row in self.rows)

    @property
    def skip_times_s(self) -> tuple[float, ...]:
        """Time on target at each skip, in route order."""
        return tuple(row.skip_time_s for row in self.rows if row.skip_time_s is not None)


def _text(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def csv_rows(outcomes: Iterable[TrialOutcome]) -> Iterable[list[str]]:
    """The CSV rows of the outcomes, in the order given."""
    for outcome in outcomes:
        spec = outcome.spec
        for row in outcome.rows:
            values = (
                spec.condition,
                spec.world,
                spec.serotonin,
                spec.label,
                spec.seed,
                spec.repetition,
                spec.trial,
                row.waypoint,
                row.outcome,
                row.time_on_target_s,
                row.skip_time_s,
                row.skip_reason,
                row.distance_m,
                row.energy_j,
                int(row.shortcut_target),
                int(outcome.complete),
                outcome.elapsed_s,
                outcome.reason,
            )
            yield [_text(v) for v in rounded_times(dict(zip(CSV_COLUMNS, values, strict=True))).values()]


def write_trials_csv(path: Path, outcomes: Sequence[TrialOutcome]) -> Path:
    """Write `trials.csv` (one row per waypoint per trial) and return its path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(CSV_COLUMNS)
        writer.writerows(csv_rows(outcomes))
    return path
