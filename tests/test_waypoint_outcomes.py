"""A waypoint passed over by a shortcut has one name, `passed`, in the code, the logs and the live view.

Logs, experiment stores and replayed view states written under its old name, `not_targeted`, still read.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from bt_nav.blackboard.mission import MissionState, WaypointOutcome
from bt_nav.experiments.store import outcome_from_json
from bt_nav.logs.summary import summarise
from bt_nav.runner import MissionResult
from bt_nav.view.map import OUTCOME_STYLES
from bt_nav.view.state import Telemetry, ViewState
from tests.geometry import line_route


def test_a_skip_leaves_the_waypoints_it_jumps_over_passed_and_the_summary_counts_them() -> None:
    mission = MissionState.start(line_route(5), 0.0)
    mission.mark_skipped(10.0, 3)
    assert [record.outcome.value for record in mission.records] == [
        "skipped",
        "passed",
        "passed",
        "pending",
        "pending",
    ]
    result = MissionResult(False, "time_limit", 10.0, 10.0, tuple(mission.records), ())
    summary = summarise(result, {})
    assert summary["passed"] == 2 and "not_targeted" not in summary
    assert [row["outcome"] for row in summary["waypoints"]][:3] == ["skipped", "passed", "passed"]


def test_the_live_view_styles_every_outcome_by_its_name() -> None:
    assert set(OUTCOME_STYLES) == {outcome.value for outcome in WaypointOutcome}


def test_the_old_name_reads_as_passed_in_logs_stores_and_replays(tmp_path: Path) -> None:
    assert WaypointOutcome("not_targeted") is WaypointOutcome.PASSED
    row = {"waypoint": 2, "outcome": "not_targeted", "time_on_target_s": 0.0, "skip_time_s": None,
           "distance_m": 0.0, "energy_j": 0.0, "shortcut_target": False}  # fmt: skip
    spec = {"condition": "c", "label": "l", "repetition": 0, "trial": 0, "seed": 1, "mission_path": "m.yaml",
            "world": "w", "serotonin": "low", "overrides": {}}  # fmt: skip
    line = json.dumps({"spec": spec, "complete": False, "reason": "time_limit", "elapsed_s": 1.0,
                       "rows": [row], "track_east_m": [], "track_north_m": [], "marks": []})  # fmt: skip
    assert outcome_from_json(line).rows[0].outcome == "passed"
    state = ViewState.from_dict(_view_state({"name": "WP2", "lat_deg": 33.0, "lon_deg": -117.0,
                                             "outcome": "not_targeted"}))  # fmt: skip
    assert state.waypoints[0].outcome == "passed"


def _view_state(waypoint: dict[str, object]) -> dict[str, object]:
    """A minimal logged view state holding one waypoint."""
    telemetry = {field.name: None for field in dataclasses.fields(Telemetry)}
    return {
        "t_s": 0.0,
        "speedup": None,
        "tree": [],
        "telemetry": telemetry,
        "waypoints": [waypoint],
        "track": [],
    }
