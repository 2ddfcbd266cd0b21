"""A drive that fails is not a skip of patience's: events, summary.json/.csv and trials.csv say which."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from bt_nav.blackboard.mission import MissionState, Tally, Waypoint
from bt_nav.experiments.protocol import TrialSpec
from bt_nav.experiments.results import CSV_COLUMNS, TrialOutcome, WaypointRow, csv_rows
from bt_nav.logs.jsonl import read_events
from bt_nav.missions.loader import load_mission
from bt_nav.settings import RunSettings
from bt_nav.trial import TrialLog, plan_trial, run_trial

FAILING_DRIVE = """\
mission: {name: failing_drive}
world: encinitas
route: {world_route: encinitas_community_park}
control: {time_limit_s: 2.0}
tree:
  type: selector
  name: Navigate
  memory: false
  children:
    - type: sequence
      name: ReachTarget
      memory: false
      children:
        - type: patience_timeout
          child:              # a user's drive that fails before the first fix
            type: success_is_failure
            child: {type: stop}
        - type: advance_waypoint
    - type: choose_shortcut
"""


def test_shortcuts_after_a_failing_drive_are_failures_not_skips(tmp_path: Path) -> None:
    mission_file = tmp_path / "failing.yaml"
    mission_file.write_text(FAILING_DRIVE)
    plan = plan_trial(load_mission(mission_file), RunSettings(seed=3))
    log = TrialLog(tmp_path / "run", plan)
    try:
        summary = log.finish(run_trial(plan, log.observers))
    finally:
        log.close()
    events = [record for _, record in read_events(tmp_path / "run" / "events.jsonl")]
    shortcuts = [e for e in events if e["event"] == "shortcut"]
    assert shortcuts and {e["reason"] for e in shortcuts} == {"failure"}
    assert [e for e in events if e["event"] == "skip"] == []  # patience never gave up
    assert (summary["skipped"], summary["skip_times_s"]) == (0, [])
    assert summary["skipped_on_failure"] == len(shortcuts)
    on_disk = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert [row["skip_reason"] for row in on_disk["waypoints"] if row["outcome"] == "skipped"] == [
        "failure"
    ] * len(shortcuts)
    with (tmp_path / "run" / "summary.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert [(r["skip_reason"], r["skip_time_s"]) for r in rows if r["outcome"] == "skipped"] == [
        ("failure", "")
    ] * len(shortcuts)


def test_trial_statistics_count_patience_give_ups_only() -> None:
    spec = TrialSpec("c", Path("m.yaml"), "encinitas", "low", 0, 0, 1)
    rows = (
        WaypointRow(1, "skipped", 0.0, None, 0.0, 0.0, False, "failure"),
        WaypointRow(2, "skipped", 70.0, 70.0, 9.0, 1.0, True, "patience"),
        WaypointRow(3, "reached", 5.0, None, 2.0, 1.0, True),
    )
    outcome = TrialOutcome(spec, True, "complete", 75.0, rows)
    assert (outcome.skips, outcome.skip_times_s) == (1, (70.0,))
    table = [dict(zip(CSV_COLUMNS, row, strict=True)) for row in csv_rows([outcome])]
    assert [(r["outcome"], r["skip_reason"]) for r in table] == [
        ("skipped", "failure"), ("skipped", "patience"), ("reached", "")
    ]  # fmt: skip


def test_every_view_counts_a_failed_drive_apart_from_patiences_skips() -> None:
    route = tuple(Waypoint(33.0 + i * 1e-3, -117.0, f"WP{i + 1}") for i in range(4))
    mission = MissionState.start(route, 0.0)
    mission.mark_skipped(1.0, 2)  # the drive to WP1 failed
    mission.give_up()
    mission.mark_skipped(80.0, 3)  # patience ran out on WP3
    assert mission.tally() == Tally(reached=0, skipped=1, failed=1)
    assert str(mission.tally()) == "0 reached, 1 skipped, 1 failed"
    assert str(Tally(4, 1, 0)) == "4 reached, 1 skipped"  # no failures: the count the paper's runs need
