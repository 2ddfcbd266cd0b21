"""Road following against the shortcut runs of the same seeds: the paper's time and energy trade-off."""

from __future__ import annotations

from pathlib import Path

import pytest

from bt_nav.experiments.findings import discussion
from bt_nav.experiments.protocol import ALDRICH_HIGH, ALDRICH_ROAD, TrialSpec, expand
from bt_nav.experiments.report import report_rows
from bt_nav.experiments.results import TrialOutcome, WaypointRow
from bt_nav.experiments.summary import compare_road, summarise

TREES = Path(__file__).resolve().parents[1] / "trees"


def _outcome(spec: TrialSpec, elapsed_s: float, energy_j: float, skipped: bool = False) -> TrialOutcome:
    outcomes = ["reached", "skipped" if skipped else "reached", "reached"]
    rows = tuple(
        WaypointRow(i, outcome, 10.0, 10.0 if outcome == "skipped" else None, 0.0, energy_j / 3, False)
        for i, outcome in enumerate(outcomes, start=1)
    )
    return TrialOutcome(spec, elapsed_s < 1800.0, "complete", elapsed_s, rows)


def _trials() -> tuple[list[TrialOutcome], list[TrialOutcome]]:
    specs = expand([ALDRICH_HIGH, ALDRICH_ROAD], 3, TREES)
    road_specs = [s for s in specs if s.condition == ALDRICH_ROAD.key]
    road = [
        _outcome(road_specs[0], 400.0, 600.0),
        _outcome(road_specs[1], 420.0, 650.0, skipped=True),
        _outcome(road_specs[2], 1800.0, 700.0),  # hit the time limit: no course time to compare
    ]
    by_seed = {s.seed: s for s in road_specs}
    shortcut = [  # trial 0 of each set shares its seed with the road trial; the other trials must not count
        _outcome(s, 360.0 + 10 * s.repetition, 700.0) if s.seed in by_seed else _outcome(s, 9999.0, 1e6)
        for s in specs
        if s.condition == ALDRICH_HIGH.key
    ]
    return road, shortcut


def test_each_road_trial_is_compared_with_the_shortcut_trial_of_its_seed() -> None:
    comparison = compare_road(*_trials())
    assert comparison.time_ratio.mean == pytest.approx((400 + 420) / (360 + 370))
    assert comparison.time_ratio.n == 2
    assert comparison.energy_ratio.mean == pytest.approx((600 + 650 + 700) / (3 * 700))
    assert comparison.energy_ratio.n == 3
    assert comparison.every_waypoint.mean == pytest.approx(1 / 3)
    assert comparison.shortcut_every_waypoint.mean == pytest.approx(1.0)
    assert comparison.extra_waypoints.mean == pytest.approx(-1 / 3)  # the road trial that skipped


def test_the_report_shows_the_ratios_and_says_which_way_the_trade_off_goes() -> None:
    road, shortcut = _trials()
    comparison = compare_road(road, shortcut)
    summaries = {ALDRICH_ROAD.key: summarise(ALDRICH_ROAD.key, road)}
    rows = {row.metric: row for row in report_rows(summaries, comparison)}
    assert rows["course time, road / shortcut"].value.startswith(f"{820 / 730:.3f}")
    assert rows["energy, road / shortcut"].value.startswith(f"{1950 / 2100:.3f}")
    assert rows["trials reaching every waypoint"].value.startswith("0.33")
    assert "shortcut runs, same seeds: 1.00" in rows["trials reaching every waypoint"].value
    assert rows["waypoints reached per trial, road - shortcut"].value.startswith("-0.33")
    finding = discussion(summaries, {}, comparison)
    assert "took longer" in finding and "used less energy" in finding
    assert "reached fewer waypoints per trial" in finding


def test_a_robot_calibrated_on_other_routes_makes_the_course_times_predictions() -> None:
    road, shortcut = _trials()
    comparison = compare_road(road, shortcut)
    summaries = {ALDRICH_ROAD.key: summarise(ALDRICH_ROAD.key, road)}
    fitted_here = {row.metric: row.basis for row in report_rows(summaries, comparison)}
    elsewhere = {row.metric: row.basis for row in report_rows(summaries, comparison, calibrated=False)}
    assert fitted_here["course time (s)"].startswith("calibrated")
    assert set(elsewhere.values()) == {"predicted"}
    finding = discussion(summaries, {}, comparison, calibrated=False)
    assert "not a check" not in finding and "paper 1.108, predicted" in finding
