"""The findings of the paper-versus-simulation report: what agrees with the paper, what does not, and why.

Each statement carries its numbers; predictions outside the paper's range are listed by name first,
so a reader does not have to scan the table for them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from bt_nav.experiments.protocol import ALDRICH_HIGH, ALDRICH_ROAD, ENCINITAS_HIGH, ENCINITAS_LOW, Condition
from bt_nav.experiments.report import (
    ALDRICH_HARD_WAYPOINTS,
    NOT_AVAILABLE,
    PAPER_SKIP_TIME_S,
    PAPER_SKIPS_PER_SET,
    PAPER_WAYPOINT_SPACING_M,
    PREDICTED,
    SKIP_TIME_TOLERANCE_S,
    ReportRow,
    counted,
)
from bt_nav.experiments.stats import poisson_exact_ci
from bt_nav.experiments.summary import EARLIEST_QUIT_SHARE, ConditionSummary, RoadComparison


def range_finding(rows: Sequence[ReportRow]) -> str:
    """Every prediction outside the paper's range (or that none is), then the calibrated rows (no checks)."""
    judged = [r for r in rows if r.inside is not None and r.basis == PREDICTED]
    outside = [r for r in judged if not r.inside]
    if not outside:
        lines = [f"- All {len(judged)} predictions that can be judged fall inside the paper's range."]
    else:
        names = "; ".join(f"{r.condition}, {r.metric}: {r.value} against {r.paper_range}" for r in outside)
        lines = [f"- {len(outside)} of {len(judged)} predictions fall outside the paper's range: {names}."]
    fitted = [r for r in rows if r.basis != PREDICTED and r.value != NOT_AVAILABLE]
    if fitted:
        names = "; ".join(f"{r.condition}, {r.metric}: {r.value} ({r.basis})" for r in fitted)
        lines.append(f"- Not checks, because parameters were fitted to them: {names}.")
    return "\n".join(lines)


def _skip_time_finding(condition: Condition, summary: ConditionSummary, model_mean_s: float) -> str:
    paper = PAPER_SKIP_TIME_S[condition.key]
    estimate = summary.skip_time_s
    if math.isnan(estimate.mean):
        return f"- {condition.title}: no skips were simulated, so there is no mean time before a skip."
    gap = estimate.mean - paper
    verdict = "within" if abs(gap) <= SKIP_TIME_TOLERANCE_S else "outside"
    if estimate.mean < model_mean_s:
        why = (
            "skips at waypoints the robot would soon have reached are cut short, "
            "which pulls the simulated mean below that"
        )
    else:
        why = "the simulated mean is not below it, as it would be if reachable waypoints cut skips short"
    return (
        f"- {condition.title}: mean time before a skip {estimate.text()} s "
        f"over {counted(estimate.n, 'skip')}, "
        f"{gap:+.1f} s from the paper's {paper:.0f} s ({verdict} ±{SKIP_TIME_TOLERANCE_S:.0f} s). "
        f"The patience model alone gives {model_mean_s:.1f} s for a waypoint that is never reached; {why}."
    )


def _count_finding(condition: Condition, summary: ConditionSummary) -> str:
    paper = PAPER_SKIPS_PER_SET[condition.key]
    per_set = summary.skips_per_set
    low, high = poisson_exact_ci(paper)
    covered = "covers" if per_set.mean.covers(paper) else "does not cover"
    trials = condition.trials_per_set
    return (
        f"- {condition.title}: {per_set.mean.text(2)} skips per {trials} trials; the interval {covered} "
        f"the paper's {paper}. One set of {trials} trials, like the paper's, shows "
        f"{per_set.range_low:.0f}-{per_set.range_high:.0f} skips 95% of the time; "
        f"{per_set.share_at_least(paper):.0%} of simulated sets show {paper} or more and "
        f"{per_set.share_at_most(paper):.0%} show {paper} or fewer. The paper's count is a single "
        f"Poisson-like observation: {paper} events are consistent with a true mean from {low:.1f} to "
        f"{high:.1f}, so the field data cannot pin the rate more tightly than that."
    )


def _leg_finding(condition: Condition, summary: ConditionSummary) -> str:
    legs = summary.legs
    paper = PAPER_SKIPS_PER_SET[condition.key]
    fewer = "fewer" if summary.skips_per_set.mean.mean < paper else "more"
    head = (
        f"- {condition.title}: {fewer} skips than the paper's {paper} per {condition.trials_per_set} trials"
    )
    if not legs.times_s:
        return f"{head}, and no trial finished a leg that patience governs, so leg times cannot say why."
    spacing_low, spacing_high = PAPER_WAYPOINT_SPACING_M
    shortest, median, longest = legs.length_range_m
    return (
        f"{head}. A skip needs a leg that outlasts the robot's patience: legs took a median "
        f"{legs.median_s:.0f} s (90%: {legs.p90_s:.0f} s), and {legs.share_outlasting_earliest_quit:.1%} "
        f"of the {len(legs.times_s)} legs outlasted the earliest {EARLIEST_QUIT_SHARE:.0%} of quit times "
        f"({legs.earliest_quit_s:.0f} s). The route's legs to WP2-WP{len(legs.lengths_m) + 1} are "
        f"{shortest:.0f}-{longest:.0f} m (median {median:.0f} m) against the paper's stated "
        f"{spacing_low:.0f}-{spacing_high:.0f} m, and a leg ends at the first fix within "
        f"{legs.arrival_radius_m:.0f} m of its waypoint (the arrival radius)."
    )


def _aldrich_finding(summary: ConditionSummary, calibrated: bool) -> str:
    share = summary.skip_share(ALDRICH_HARD_WAYPOINTS)
    shortcut = summary.shortcut_share
    basis = (
        "on which the surfaces' speed loss was calibrated, so it is not a check"
        if calibrated
        else "a prediction here: the robot was calibrated on other routes"
    )
    return (
        f"- {ALDRICH_HIGH.title}: skips after {summary.skip_time_s.text()} s (paper: about 98 s); "
        f"{share:.0%} of the skips are at WP2-WP3 (predicted: the GPS zones follow the park's trees, "
        f"bowl and buildings, not the paper's skip places); {shortcut.text(2)} of the trials take a "
        f"shortcut (paper: all four). Course time {summary.course_time_s.text(0)} s vs the paper's 361 s "
        f"(6:01), {basis}."
    )


def _road_finding(versus: RoadComparison, calibrated: bool) -> str:
    slower = "longer" if versus.time_ratio.mean > 1 else "shorter"
    energy = "less" if versus.energy_ratio.mean < 1 else "more"
    gap = versus.extra_waypoints.mean
    extra = "more" if gap > 0 else ("fewer" if gap < 0 else "as many")
    basis = "a consequence of the two calibrated course times, not a check" if calibrated else "predicted"
    return (
        f"- {ALDRICH_ROAD.title}: on the same seeds as the shortcut runs it took {slower} "
        f"({versus.time_ratio.text(3)} times the course time; paper 1.108, {basis}) "
        f"and used {energy} energy "
        f"({versus.energy_ratio.text(3)} times; paper: less); {versus.every_waypoint.text(2)} of its trials "
        f"reached every waypoint against {versus.shortcut_every_waypoint.text(2)} of the shortcut runs: "
        f"it reached {extra} waypoints per trial (road - shortcut {versus.extra_waypoints.text(2)}; "
        "paper: its one trial reached every waypoint, more than the shortcut runs, which all skipped)."
    )


def discussion(
    summaries: Mapping[str, ConditionSummary],
    model_means_s: Mapping[str, float],
    road: RoadComparison | None = None,
    rows: Sequence[ReportRow] = (),
    calibrated: bool = True,
) -> str:
    """The findings: predictions outside the paper's range first, then condition by condition.

    `calibrated`: whether the robot was calibrated on the routes driven (see `report_rows`).
    """
    lines = ["## Findings", ""]
    if rows:
        lines.append(range_finding(rows))
    for condition in (ENCINITAS_LOW, ENCINITAS_HIGH, ALDRICH_HIGH):
        if condition.key in summaries:
            lines.append(
                _skip_time_finding(condition, summaries[condition.key], model_means_s[condition.key])
            )
    for condition in (ENCINITAS_LOW, ENCINITAS_HIGH):
        if condition.key in summaries:
            summary = summaries[condition.key]
            lines.append(_count_finding(condition, summary))
            if not summary.skips_per_set.mean.covers(PAPER_SKIPS_PER_SET[condition.key]):
                lines.append(_leg_finding(condition, summary))
    if ALDRICH_HIGH.key in summaries:
        lines.append(_aldrich_finding(summaries[ALDRICH_HIGH.key], calibrated))
    if ALDRICH_ROAD.key not in summaries:
        lines.append(f"- {ALDRICH_ROAD.title}: {NOT_AVAILABLE}: its mission file is not in the trees folder.")
    elif road is not None:
        lines.append(_road_finding(road, calibrated))
    lines += ["", "## Why the simulation may differ from the paper", "", *_CAVEATS]
    if not calibrated:
        lines.append("- This run drives a robot fitted on other routes: on these routes no row was fitted.")
    return "\n".join(lines)


_CAVEATS = (
    "- The paper's counts rest on 9 and 2 events and its mean skip times on those same 9 and 2 skips; "
    "a single field session cannot separate a rate of 6 from one of 12.",
    "- Which waypoints are hard to reach depends on the drawn sidewalk geometry, obstacles and GPS zones "
    "of the simulated parks (bt_nav/worlds/SOURCES.md): they are plausible, not surveyed, so per-waypoint "
    "skip rates reflect the simulated parks, and skip counts follow from how many legs take longer than "
    "the patience curve allows.",
    "- Two parameters are fitted to paper figures (`bt-nav experiment calibrate`): the robot's speed on "
    "paving, so that simulated road following takes the paper's 6:40, and a factor on every unpaved "
    "surface's speed loss, so that the shortcut runs take its 6:01; their ratio follows. The surfaces' "
    "relative speeds and the GPS error magnitudes and correlation times are published figures or "
    "assumptions (docs/calibration.md); the GPS zones follow the parks' trees, bowl and buildings. Every "
    "other row is a prediction.",
    "- On the robot the patience draw happened at each GPS fix (about 1 Hz, irregular); bt_nav draws at "
    "exact 1 s instants, which is what the paper's p(wait|t) describes.",
)
