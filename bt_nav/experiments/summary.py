"""Per-condition statistics of a set of trial outcomes: skip times, skips per set, course time, energy."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bt_nav.experiments.results import TrialOutcome
from bt_nav.experiments.stats import CountSummary, Estimate, count_ci, mean_ci, ratio_ci


@dataclass(frozen=True, slots=True)
class ConditionSummary:
    """What the trials of one condition (or one swept value) show.

    Args:
        key: The condition's key (or the swept value's label).
        trials: Trials behind it.
        skip_time_s: Mean time on target before a skip, pooled over skip events.
        skips_per_set: Skips per set of trials (one count per repetition).
        sets_with_shortcut: Trials with at least one skip, per set.
        course_time_s: Clock seconds of the complete trials.
        completion_rate: Share of trials that reached the final waypoint.
        reached: Waypoints reached per trial.
        skips: Skips per trial.
        energy_j: Energy per trial.
        skip_rate_by_waypoint: Share of trials that skipped each waypoint (index 0 = WP1).
        skip_times_s: Every skip time, for histograms.
    """

    key: str
    trials: int
    skip_time_s: Estimate
    skips_per_set: CountSummary
    sets_with_shortcut: CountSummary
    course_time_s: Estimate
    completion_rate: Estimate
    reached: Estimate
    skips: Estimate
    energy_j: Estimate
    skip_rate_by_waypoint: tuple[float, ...]
    skip_times_s: tuple[float, ...]

    def skip_share(self, waypoints: Sequence[int]) -> float:
        """Share of all skips that happened at the given 1-based waypoints."""
        total = sum(self.skip_rate_by_waypoint)
        return sum(self.skip_rate_by_waypoint[w - 1] for w in waypoints) / total if total else float("nan")


def summarise(key: str, outcomes: Sequence[TrialOutcome]) -> ConditionSummary:
    """Statistics of one condition's trials (any order; repetitions are read from the specs)."""
    per_set_skips: dict[int, int] = defaultdict(int)
    per_set_shortcut: dict[int, int] = defaultdict(int)
    for outcome in outcomes:
        per_set_skips[outcome.spec.repetition] += outcome.skips
        per_set_shortcut[outcome.spec.repetition] += int(outcome.skips > 0)
    repetitions = sorted(per_set_skips)
    waypoints = max((len(o.rows) for o in outcomes), default=0)
    skipped = np.zeros(waypoints)
    for outcome in outcomes:
        for row in outcome.rows:
            skipped[row.waypoint - 1] += row.outcome == "skipped"
    return ConditionSummary(
        key=key,
        trials=len(outcomes),
        skip_time_s=ratio_ci([sum(o.skip_times_s) for o in outcomes], [o.skips for o in outcomes]),
        skips_per_set=count_ci([per_set_skips[r] for r in repetitions]),
        sets_with_shortcut=count_ci([per_set_shortcut[r] for r in repetitions]),
        course_time_s=mean_ci([o.elapsed_s for o in outcomes if o.complete]),
        completion_rate=mean_ci([float(o.complete) for o in outcomes]),
        reached=mean_ci([o.reached for o in outcomes]),
        skips=mean_ci([o.skips for o in outcomes]),
        energy_j=mean_ci([o.energy_j for o in outcomes]),
        skip_rate_by_waypoint=tuple(float(x) for x in skipped / max(len(outcomes), 1)),
        skip_times_s=tuple(t for o in outcomes for t in o.skip_times_s),
    )


def by_key(outcomes: Sequence[TrialOutcome], key: str = "condition") -> dict[str, list[TrialOutcome]]:
    """Outcomes grouped by the spec's `condition` or `label`, in first-seen order."""
    groups: dict[str, list[TrialOutcome]] = {}
    for outcome in outcomes:
        groups.setdefault(getattr(outcome.spec, key), []).append(outcome)
    return groups
