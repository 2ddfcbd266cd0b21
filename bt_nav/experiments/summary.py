"""Per-condition statistics of trial outcomes: skip times, skips per set, course time, energy, leg times."""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bt_nav.experiments.results import TrialOutcome
from bt_nav.experiments.runner import plan_for
from bt_nav.experiments.stats import CountSummary, Estimate, count_ci, mean_ci, proportion_ci, ratio_ci
from bt_nav.geo import distance_m
from bt_nav.patience import PatienceModel

EARLIEST_QUIT_SHARE = 0.05
"""The "earliest quit" is the time by which this share of never-reached waypoints have been given up."""
_QUIT_HORIZON_S = 600


def quit_time_quantile_s(model: PatienceModel, share: float) -> float:
    """The first whole second by which `share` of the model's quit times (never-reached waypoint) fall."""
    k, p = model.quit_time_pmf(_QUIT_HORIZON_S)
    return float(k[np.searchsorted(np.cumsum(p) / np.sum(p), share)])


@dataclass(frozen=True, slots=True)
class LegSummary:
    """How long the legs patience governs took, against the earliest quit times, and how long they are.

    A skip needs a leg that outlasts the robot's patience, so few legs longer than the earliest quit
    mean few skips. A leg ends at a waypoint after the start that was reached or that patience gave up on
    and is neither the final waypoint nor a shortcut target (patience does not apply to those).

    Args:
        times_s: Time on target of every such leg of every trial (for a skipped waypoint, its skip time).
        lengths_m: Geodesic length of each route leg ending at WP2 ... the last-but-one waypoint.
        earliest_quit_s: The `EARLIEST_QUIT_SHARE` quantile of the patience model's quit time.
        arrival_radius_m: The largest arrival radius of the mission's nodes (NaN when none has one).
    """

    times_s: tuple[float, ...]
    lengths_m: tuple[float, ...]
    earliest_quit_s: float
    arrival_radius_m: float

    @property
    def median_s(self) -> float:
        """Median leg time."""
        return _quantile(self.times_s, 0.5)

    @property
    def p90_s(self) -> float:
        """90th percentile of the leg times."""
        return _quantile(self.times_s, 0.9)

    @property
    def length_range_m(self) -> tuple[float, float, float]:
        """Shortest, median and longest route leg (NaN without legs)."""
        return _quantile(self.lengths_m, 0.0), _quantile(self.lengths_m, 0.5), _quantile(self.lengths_m, 1.0)

    @property
    def share_outlasting_earliest_quit(self) -> float:
        """Share of legs that lasted longer than the earliest quit."""
        if not self.times_s:
            return math.nan
        return sum(t > self.earliest_quit_s for t in self.times_s) / len(self.times_s)


def _quantile(values: Sequence[float], q: float) -> float:
    return float(np.quantile(values, q)) if values else math.nan


@dataclass(frozen=True, slots=True)
class ConditionSummary:
    """What the trials of one condition (or one swept value) show.

    Args:
        key: The condition's key (or the swept value's label).
        trials: Trials behind it.
        skip_time_s: Mean time on target before a skip, pooled over skip events.
        skips_per_set: Skips per set of trials (one count per repetition).
        shortcut_share: Share of trials with at least one skip (Wilson interval).
        course_time_s: Clock seconds of the complete trials.
        completion_rate: Share of trials that reached the final waypoint (Wilson interval).
        reached: Waypoints reached per trial.
        skips: Skips per trial (exact Poisson interval).
        energy_j: Energy per trial.
        skip_rate_by_waypoint: Share of trials that skipped each waypoint (index 0 = WP1).
        skip_times_s: Every skip time, for histograms.
        legs: Leg times and lengths against the patience model's earliest quit.
    """

    key: str
    trials: int
    skip_time_s: Estimate
    skips_per_set: CountSummary
    shortcut_share: Estimate
    course_time_s: Estimate
    completion_rate: Estimate
    reached: Estimate
    skips: Estimate
    energy_j: Estimate
    skip_rate_by_waypoint: tuple[float, ...]
    skip_times_s: tuple[float, ...]
    legs: LegSummary

    def skip_share(self, waypoints: Sequence[int]) -> float:
        """Share of all skips that happened at the given 1-based waypoints."""
        total = sum(self.skip_rate_by_waypoint)
        return sum(self.skip_rate_by_waypoint[w - 1] for w in waypoints) / total if total else float("nan")


def summarise(key: str, outcomes: Sequence[TrialOutcome]) -> ConditionSummary:
    """Statistics of one condition's trials (any order; repetitions are read from the specs)."""
    per_set_skips: dict[int, int] = defaultdict(int)
    for outcome in outcomes:
        per_set_skips[outcome.spec.repetition] += outcome.skips
    repetitions = sorted(per_set_skips)
    waypoints = max((len(o.rows) for o in outcomes), default=0)
    skipped = np.zeros(waypoints)
    for outcome in outcomes:
        for row in outcome.rows:
            skipped[row.waypoint - 1] += row.gave_up
    return ConditionSummary(
        key=key,
        trials=len(outcomes),
        skip_time_s=ratio_ci([sum(o.skip_times_s) for o in outcomes], [o.skips for o in outcomes]),
        skips_per_set=count_ci([per_set_skips[r] for r in repetitions]),
        shortcut_share=proportion_ci(sum(o.skips > 0 for o in outcomes), len(outcomes)),
        course_time_s=mean_ci([o.elapsed_s for o in outcomes if o.complete]),
        completion_rate=proportion_ci(sum(o.complete for o in outcomes), len(outcomes)),
        reached=mean_ci([o.reached for o in outcomes]),
        skips=count_ci([o.skips for o in outcomes]).mean,
        energy_j=mean_ci([o.energy_j for o in outcomes]),
        skip_rate_by_waypoint=tuple(float(x) for x in skipped / max(len(outcomes), 1)),
        skip_times_s=tuple(t for o in outcomes for t in o.skip_times_s),
        legs=summarise_legs(outcomes),
    )


def summarise_legs(outcomes: Sequence[TrialOutcome]) -> LegSummary:
    """Leg statistics of one condition's trials, with the route, patience and radius of the first one's plan.

    The trials of one condition (or one swept value) share their mission and overrides, so one plan
    describes them all.
    """
    if not outcomes:
        return LegSummary((), (), math.nan, math.nan)
    times = tuple(
        row.time_on_target_s
        for outcome in outcomes
        for row in outcome.rows
        if 1 < row.waypoint < len(outcome.rows)
        and (row.outcome == "reached" or row.gave_up)
        and not row.shortcut_target
    )
    plan = plan_for(outcomes[0].spec)
    governed = plan.waypoints[:-1]
    lengths = tuple(
        distance_m(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg) for a, b in itertools.pairwise(governed)
    )
    radii = [
        float(radius)
        for _, node in plan.mission.tree_spec.walk()
        if (radius := getattr(node.params, "arrival_radius_m", None)) is not None
    ]
    earliest = quit_time_quantile_s(plan.mission.patience, EARLIEST_QUIT_SHARE)
    return LegSummary(times, lengths, earliest, max(radii, default=math.nan))


@dataclass(frozen=True, slots=True)
class RoadComparison:
    """Road following against the shortcut runs on the same seeds (the paper's trade-off).

    Args:
        time_ratio: Course time, road / shortcut (ratio of means over pairs where both completed).
        energy_ratio: Energy, road / shortcut (ratio of means over all pairs).
        every_waypoint: Share of road-following trials that reached every waypoint (no skip), Wilson.
        shortcut_every_waypoint: The same share for the paired shortcut trials.
        extra_waypoints: Waypoints reached per trial, road minus shortcut, mean over pairs (the
            paper: road following "reached more waypoints").
    """

    time_ratio: Estimate
    energy_ratio: Estimate
    every_waypoint: Estimate
    shortcut_every_waypoint: Estimate
    extra_waypoints: Estimate


def compare_road(road: Sequence[TrialOutcome], shortcut: Sequence[TrialOutcome]) -> RoadComparison:
    """Pair each road-following trial with the shortcut trial of the same seed; paired-bootstrap ratios."""
    by_seed = {o.spec.seed: o for o in shortcut}
    pairs = [(r, by_seed[r.spec.seed]) for r in road if r.spec.seed in by_seed]
    timed = [(r, s) for r, s in pairs if r.complete and s.complete]
    return RoadComparison(
        time_ratio=_paired_ratio([r.elapsed_s for r, _ in timed], [s.elapsed_s for _, s in timed]),
        energy_ratio=_paired_ratio([r.energy_j for r, _ in pairs], [s.energy_j for _, s in pairs]),
        every_waypoint=proportion_ci(sum(_every_waypoint(r) for r, _ in pairs), len(pairs)),
        shortcut_every_waypoint=proportion_ci(sum(_every_waypoint(s) for _, s in pairs), len(pairs)),
        extra_waypoints=mean_ci([float(r.reached - s.reached) for r, s in pairs]),
    )


def _every_waypoint(outcome: TrialOutcome) -> bool:
    """True for a trial that completed without skipping any waypoint."""
    return outcome.complete and outcome.skips == 0


def _paired_ratio(numerator: Sequence[float], denominator: Sequence[float]) -> Estimate:
    """sum(numerator) / sum(denominator) over pairs, the bootstrap resampling pairs; n counts the pairs."""
    estimate = ratio_ci(numerator, denominator)
    return dataclasses.replace(estimate, n=len(numerator), method="paired bootstrap (BCa)")


def by_key(outcomes: Sequence[TrialOutcome], key: str = "condition") -> dict[str, list[TrialOutcome]]:
    """Outcomes grouped by the spec's `condition` or `label`, in first-seen order."""
    groups: dict[str, list[TrialOutcome]] = {}
    for outcome in outcomes:
        groups.setdefault(getattr(outcome.spec, key), []).append(outcome)
    return groups
