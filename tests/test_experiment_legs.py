"""Leg durations against the patience model's earliest quit, and the report text built from them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bt_nav.experiments.findings import discussion
from bt_nav.experiments.protocol import ENCINITAS_LOW, Overrides, TrialSpec, expand
from bt_nav.experiments.report import leg_table
from bt_nav.experiments.results import TrialOutcome, WaypointRow
from bt_nav.experiments.summary import ConditionSummary, summarise
from bt_nav.patience import PatienceModel

pytestmark = [  # identical skip times in every trial make the skip-time bootstrap degenerate; not tested here
    pytest.mark.filterwarnings("ignore:The BCa confidence interval cannot be calculated"),
    pytest.mark.filterwarnings("ignore:invalid value encountered in scalar divide:RuntimeWarning"),
]
TREES = Path(__file__).resolve().parents[1] / "trees"
ROUTE_WAYPOINTS = 10
LEGS = [
    # WP1 is the start, WP6 a shortcut target, WP10 the final waypoint: none of them is a leg.
    [
        ("reached", 1.0),
        ("reached", 30.0),
        ("reached", 50.0),
        ("skipped", 70.0),
        ("passed", 0.0),
        ("shortcut", 40.0),
        ("reached", 20.0),
        ("reached", 66.0),
        ("reached", 10.0),
        ("reached", 90.0),
    ],
    # Ended at the time limit: the pending waypoint is not a finished leg.
    [("reached", 1.0), ("reached", 40.0), ("pending", 80.0)] + [("pending", 0.0)] * 7,
]
"""Legs of the two trials: 30, 50, 70, 20, 66, 10 and 40 s."""


def _outcome(spec: TrialSpec, legs: list[tuple[str, float]]) -> TrialOutcome:
    rows = tuple(
        WaypointRow(
            waypoint=i,
            outcome="reached" if outcome == "shortcut" else outcome,
            time_on_target_s=time_s,
            skip_time_s=time_s if outcome == "skipped" else None,
            distance_m=0.0,
            energy_j=0.0,
            shortcut_target=outcome == "shortcut",
        )
        for i, (outcome, time_s) in enumerate(legs, start=1)
    )
    assert len(rows) == ROUTE_WAYPOINTS
    complete = rows[-1].outcome == "reached"
    return TrialOutcome(spec, complete, "complete" if complete else "time_limit", 300.0, rows)


def _summary(overrides: Overrides | None = None) -> ConditionSummary:
    """Two sets: LEGS as set 0 (one skip) and again as set 1 (one skip)."""
    specs = expand([ENCINITAS_LOW], 2, TREES, overrides)
    outcomes = [_outcome(spec, LEGS[spec.trial % 2]) for spec in specs if spec.trial < 2]
    return summarise(ENCINITAS_LOW.key, outcomes)


def _first_second_with_quit_share(model: PatienceModel, share: float) -> float:
    """Paper mode quits at draw k with chance 1 - S(k), so P(quit by k) = 1 - prod_{j<=k} S(j)."""
    k = np.arange(1, 601)
    quit_by = 1.0 - np.cumprod(model.survival(k))
    return float(k[np.argmax(quit_by >= share)])


def test_legs_are_the_patience_governed_waypoints_that_ended() -> None:
    assert sorted(_summary().legs.times_s) == sorted([30.0, 50.0, 70.0, 20.0, 66.0, 10.0, 40.0] * 2)


def test_leg_statistics_against_the_earliest_quit() -> None:
    legs = _summary().legs
    assert legs.earliest_quit_s == _first_second_with_quit_share(PatienceModel.for_serotonin("low"), 0.05)
    assert 60.0 < legs.earliest_quit_s < 70.0
    assert legs.median_s == pytest.approx(40.0)
    assert legs.p90_s == pytest.approx(66.0 + 0.7 * (70.0 - 66.0))  # 14 legs: 0.9 * 13 = 11.7 in sorted order
    assert legs.share_outlasting_earliest_quit == pytest.approx(4 / 14)  # 66, 66, 70, 70 > 65
    assert legs.arrival_radius_m == 20.0
    assert len(legs.lengths_m) == ROUTE_WAYPOINTS - 2
    assert legs.length_range_m == pytest.approx((21.9, 33.0, 44.9), abs=0.05)


def test_patience_and_radius_come_from_the_plan_with_its_overrides() -> None:
    legs = _summary(Overrides(serotonin="high", arrival_radius_m=7.5)).legs
    assert legs.earliest_quit_s == _first_second_with_quit_share(PatienceModel.for_serotonin("high"), 0.05)
    assert 85.0 < legs.earliest_quit_s < 100.0
    assert legs.share_outlasting_earliest_quit == 0.0
    assert legs.arrival_radius_m == 7.5


def test_no_legs_give_no_numbers() -> None:
    legs = summarise(ENCINITAS_LOW.key, []).legs
    assert legs.times_s == () and np.isnan(legs.median_s) and np.isnan(legs.share_outlasting_earliest_quit)


def test_a_count_the_interval_misses_is_explained_with_the_leg_numbers() -> None:
    summary = _summary()
    assert summary.skips_per_set.mean.mean == 1.0 and not summary.skips_per_set.mean.covers(9)
    text = discussion({ENCINITAS_LOW.key: summary}, {ENCINITAS_LOW.key: 71.0})
    (finding,) = [line for line in text.splitlines() if "A skip needs a leg" in line]
    assert finding.startswith("- Encinitas, low 5-HT: fewer skips than the paper's 9 per 6 trials.")
    for number in (
        "a median 40 s (90%: 69 s)",
        "28.6% of the 14 legs outlasted the earliest 5% of quit times (65 s)",
        "legs to WP2-WP9 are 22-45 m (median 33 m)",
        "the paper's stated 50-60 m",
        "within 20 m of its waypoint",
    ):
        assert number in finding
    assert "| encinitas_low | 14 | 40 | 69 | 65 | 28.6% | 22/33/45 |" in leg_table(
        {ENCINITAS_LOW.key: summary}
    )


def test_a_covered_count_needs_no_leg_finding() -> None:
    specs = expand([ENCINITAS_LOW], 2, TREES)
    skips_per_set = {0: 5, 1: 13}
    outcomes = []
    for spec in specs:
        skips = min(max(skips_per_set[spec.repetition] - spec.trial * 8, 0), 8)
        legs = [("reached", 1.0)] + [("skipped", 70.0)] * skips + [("reached", 30.0)] * (8 - skips)
        outcomes.append(_outcome(spec, [*legs, ("reached", 30.0)]))
    summary = summarise(ENCINITAS_LOW.key, outcomes)
    assert summary.skips_per_set.mean.mean == 9.0 and summary.skips_per_set.mean.covers(9)
    assert "A skip needs a leg" not in discussion({ENCINITAS_LOW.key: summary}, {ENCINITAS_LOW.key: 71.0})
