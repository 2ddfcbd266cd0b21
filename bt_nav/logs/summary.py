"""The per-trial summary: summary.json (the result and settings) and summary.csv (one row per waypoint)."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from bt_nav.blackboard.mission import SkipReason, Waypoint, WaypointOutcome, WaypointRecord
from bt_nav.logs import SUMMARY_CSV, SUMMARY_JSON
from bt_nav.logs.jsonl import json_safe
from bt_nav.logs.records import file_record, rounded_times
from bt_nav.runner import MissionResult

WAYPOINT_COLUMNS = ("waypoint", "waypoint_name", "outcome", "time_on_target_s", "skip_time_s", "skip_reason",
                    "distance_m", "energy_j", "shortcut_target")  # fmt: skip


def waypoint_row(record: WaypointRecord) -> dict[str, Any]:
    """One waypoint's record as a flat row (0-based `waypoint`, as in memory; files convert it)."""
    return {
        "waypoint": record.index,
        "outcome": record.outcome.value,
        "time_on_target_s": round(record.time_on_target_s, 3),
        "skip_time_s": None if record.skip_time_s is None else round(record.skip_time_s, 3),
        "skip_reason": None if record.skip_reason is None else record.skip_reason.value,
        "distance_m": round(record.distance_m, 3),
        "energy_j": round(record.energy_j, 3),
        "shortcut_target": record.shortcut_target,
    }


def summarise(
    result: MissionResult, settings: dict[str, Any], route: Sequence[Waypoint] = ()
) -> dict[str, Any]:
    """The trial's headline figures, its settings and every waypoint's record (1-based, named by `route`).

    `skipped` and `skip_times_s` count patience's give-ups only; `skipped_on_failure` counts the waypoints
    left for a shortcut because the behaviour driving to them failed.
    """
    records = result.records
    skipped = [r.skip_reason for r in records if r.outcome == WaypointOutcome.SKIPPED]
    summary: dict[str, Any] = rounded_times(json_safe({
        "complete": result.complete,
        "reason": result.reason,
        "elapsed_s": round(result.elapsed_s, 3),
        "paused_s": round(result.paused_s, 3),
        "error": result.error,
        "reached": sum(r.outcome == WaypointOutcome.REACHED for r in records),
        "skipped": skipped.count(SkipReason.PATIENCE),
        "skipped_on_failure": skipped.count(SkipReason.FAILURE),
        "passed": sum(r.outcome == WaypointOutcome.PASSED for r in records),
        "distance_m": round(sum(r.distance_m for r in records), 3),
        "energy_j": round(sum(r.energy_j for r in records), 3),
        "skip_times_s": [r.skip_time_s for r in records if r.skip_time_s is not None],
        "settings": settings,
        "waypoints": [file_record(waypoint_row(r), route) for r in records],
    }))  # fmt: skip
    return summary


def write_summary(
    run_dir: Path, result: MissionResult, settings: dict[str, Any], route: Sequence[Waypoint] = ()
) -> dict[str, Any]:
    """Write summary.json and summary.csv into the run folder; return the summary."""
    summary = summarise(result, settings, route)
    (run_dir / SUMMARY_JSON).write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    with (run_dir / SUMMARY_CSV).open("w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=WAYPOINT_COLUMNS)
        writer.writeheader()
        writer.writerows(summary["waypoints"])
    return summary
