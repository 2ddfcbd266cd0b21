"""Shares get intervals inside [0, 1]; each report row carries the paper's range, its basis and a verdict."""

from __future__ import annotations

from pathlib import Path

import pytest

from bt_nav.experiments.findings import range_finding
from bt_nav.experiments.protocol import ALDRICH_HIGH, ENCINITAS_LOW, TrialSpec, expand
from bt_nav.experiments.report import CALIBRATED_SHORTCUT, PREDICTED, markdown_table, report_rows
from bt_nav.experiments.results import TrialOutcome, WaypointRow
from bt_nav.experiments.stats import paper_proportion_range, proportion_ci
from bt_nav.experiments.summary import summarise

TREES = Path(__file__).resolve().parents[1] / "trees"


def test_proportion_intervals_stay_inside_0_and_1() -> None:
    for successes, trials in ((0, 10), (9, 10), (10, 10), (1, 1)):
        estimate = proportion_ci(successes, trials)
        assert 0.0 <= estimate.low <= estimate.mean <= estimate.high <= 1.0
    assert proportion_ci(9, 10).low == pytest.approx(0.596, abs=1e-3)  # Wilson, not 0.90 [0.76, 1.04]
    low, high = paper_proportion_range(4, 4)
    assert low == pytest.approx(0.398, abs=1e-3) and high == 1.0
    with pytest.raises(ValueError, match="successes"):
        proportion_ci(5, 4)


def _outcome(spec: TrialSpec, skips: int, elapsed_s: float) -> TrialOutcome:
    def row(i: int) -> WaypointRow:
        skipped, wait = 1 < i <= 1 + skips, 70.0 + i + spec.seed % 7
        return WaypointRow(i, "skipped" if skipped else "reached", wait, wait if skipped else None,
                           10.0, 5.0, False)  # fmt: skip

    return TrialOutcome(spec, True, "complete", elapsed_s + spec.trial, tuple(row(i) for i in range(1, 9)))


def test_rows_say_what_was_calibrated_and_which_predictions_miss_the_paper() -> None:
    encinitas = [_outcome(s, 0, 300.0) for s in expand([ENCINITAS_LOW], 3, TREES)]
    aldrich = [_outcome(s, 1, 361.0) for s in expand([ALDRICH_HIGH], 3, TREES)]
    summaries = {
        ENCINITAS_LOW.key: summarise(ENCINITAS_LOW.key, encinitas),
        ALDRICH_HIGH.key: summarise(ALDRICH_HIGH.key, aldrich),
    }
    rows = {(r.condition, r.metric): r for r in report_rows(summaries)}
    skips = rows[(ENCINITAS_LOW.title, "skips per 6 trials")]
    assert (
        skips.paper_range == "4.1-17.1 (Poisson 95%)" and skips.inside is False and skips.basis == PREDICTED
    )
    course = rows[(ALDRICH_HIGH.title, "course time (s)")]
    assert course.basis == CALIBRATED_SHORTCUT and course.inside is True
    shortcut = rows[(ALDRICH_HIGH.title, "share of trials with a shortcut")]
    assert shortcut.value.startswith("1.00 [") and shortcut.inside is True
    outside, fitted = range_finding(list(rows.values())).splitlines()
    assert "Encinitas, low 5-HT, skips per 6 trials" in outside and "course time" not in outside
    assert fitted.startswith("- Not checks") and "Aldrich, high 5-HT, course time (s)" in fitted
    assert "| predicted | **no** |" in markdown_table(list(rows.values()))


def test_a_single_skip_is_counted_in_the_singular() -> None:
    specs = expand([ALDRICH_HIGH], 1, TREES)
    outcomes = [_outcome(spec, 1 if spec.trial == 1 else 0, 361.0) for spec in specs]
    rows = {
        (r.condition, r.metric): r
        for r in report_rows({ALDRICH_HIGH.key: summarise(ALDRICH_HIGH.key, outcomes)})
    }
    assert rows[(ALDRICH_HIGH.title, "mean time before a skip (s)")].n == "1 skip"
