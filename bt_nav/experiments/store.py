"""The outcome store: every finished trial, one JSON line each, appended as it completes (`outcomes.jsonl`).

An experiment cut off after hours (a crash, SIGKILL, a lost machine) keeps every trial that finished:
each line is written whole, flushed and fsynced before the next trial is counted done. A resumed run
reads the store, skips the trials already in it, and the report is built from what the store holds.
Only the last line can be torn (the write that was under way when the process died); it is dropped
and the file cut back to the last whole line before anything is appended.

Floats go through JSON as `repr` text, which reads back to the same double, so an outcome read from the
store is equal to the one that was written, and so is every file made from it.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict
from pathlib import Path
from typing import Any

from bt_nav.blackboard.mission import WaypointOutcome
from bt_nav.errors import ConfigError
from bt_nav.experiments.protocol import Overrides, TrialSpec
from bt_nav.experiments.results import MapMark, TrialOutcome, WaypointRow

OUTCOMES_FILE = "outcomes.jsonl"
"""The store's name inside an experiment's output folder."""


def outcome_to_json(outcome: TrialOutcome) -> str:
    """One trial as one line of JSON (no newline)."""
    record = asdict(outcome)
    record["spec"]["mission_path"] = str(outcome.spec.mission_path)
    return json.dumps(record, separators=(",", ":"))


def outcome_from_json(line: str) -> TrialOutcome:
    """The trial a line of `outcome_to_json` describes."""
    record: dict[str, Any] = json.loads(line)
    spec: dict[str, Any] = record.pop("spec")
    spec["mission_path"] = Path(spec["mission_path"])
    spec["overrides"] = Overrides(**spec["overrides"])
    return TrialOutcome(
        spec=TrialSpec(**spec),
        complete=record["complete"],
        reason=record["reason"],
        elapsed_s=record["elapsed_s"],
        rows=tuple(_row(row) for row in record["rows"]),
        track_east_m=tuple(record["track_east_m"]),
        track_north_m=tuple(record["track_north_m"]),
        marks=tuple(MapMark(**mark) for mark in record["marks"]),
    )


def _row(record: dict[str, Any]) -> WaypointRow:
    """A stored waypoint row; an outcome under its old name (`not_targeted`) reads as its current one."""
    return WaypointRow(**{**record, "outcome": WaypointOutcome(record["outcome"]).value})


def read_outcomes(path: Path) -> dict[TrialSpec, TrialOutcome]:
    """Every whole line of a store, by trial (a torn last line is left out; a missing file is empty).

    Raises:
        ConfigError: A line before the last does not describe a trial (the file is not a store).
    """
    return _read(path)[0]


def _read(path: Path) -> tuple[dict[TrialSpec, TrialOutcome], int]:
    """The outcomes and the byte length of the whole lines that hold them."""
    if not path.is_file():
        return {}, 0
    data = path.read_bytes()
    outcomes: dict[TrialSpec, TrialOutcome] = {}
    good = 0
    for number, line in enumerate(data.splitlines(keepends=True), start=1):
        whole = line.endswith(b"\n")
        try:
            outcome = outcome_from_json(line.decode("utf-8"))
        except (ValueError, KeyError, TypeError) as error:
            if not whole:
                break  # the write the process died in
            raise ConfigError(f"{path}:{number}: not a trial outcome ({error}); move the file away") from None
        if not whole:
            break  # a whole record without its newline is torn too: the newline is written with it
        outcomes.setdefault(outcome.spec, outcome)
        good += len(line)
    return outcomes, good


class OutcomeStore:
    """Appends finished trials to `path`, durably; starts empty unless resuming.

    Args:
        path: The store file (its folder is created).
        resume: Keep the trials already stored (a torn last line is cut off); else start empty.

    Attributes:
        outcomes: The trials stored so far, by spec.
    """

    def __init__(self, path: Path, resume: bool) -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        if resume:
            self.outcomes, good = _read(path)
        else:
            self.outcomes, good = {}, 0
        with path.open("ab") as handle:
            handle.truncate(good)

    def append(self, outcome: TrialOutcome) -> None:
        """Store one finished trial; it is on disk when this returns."""
        with self.path.open("a", encoding="utf-8") as handle:
            handle.write(outcome_to_json(outcome) + "\n")
            handle.flush()
            os.fsync(handle.fileno())
        self.outcomes.setdefault(outcome.spec, outcome)
