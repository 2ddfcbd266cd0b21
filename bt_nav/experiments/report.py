"""The paper-versus-simulation report: a rich table on the terminal and `report.md` with the same table.

Each row is one figure of the paper's results (DESIGN.md §7) beside the simulated mean with its 95 %
interval and the number of observations behind it. A condition whose mission file is missing (road
following, until it lands) gets rows that say "not available", never a number. The discussion
states, with the numbers, where the simulation agrees with the paper and where it does not.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from rich.console import Console
from rich.table import Table

from bt_nav.experiments.protocol import ALDRICH_HIGH, ALDRICH_ROAD, ENCINITAS_HIGH, ENCINITAS_LOW, Condition
from bt_nav.experiments.stats import poisson_exact_ci
from bt_nav.experiments.summary import EARLIEST_QUIT_SHARE, ConditionSummary, RoadComparison

NOT_AVAILABLE = "not available"
WAYPOINTS_ROAD_MINUS_SHORTCUT = "waypoints reached per trial, road - shortcut"
SKIP_TIME_TOLERANCE_S = 3.0
"""The issue's bar: the mean time before a skip within this many seconds of the paper's."""
PAPER_SKIP_TIME_S = {ENCINITAS_LOW.key: 68.0, ENCINITAS_HIGH.key: 97.0, ALDRICH_HIGH.key: 98.0}
PAPER_SKIPS_PER_SET = {ENCINITAS_LOW.key: 9, ENCINITAS_HIGH.key: 2}
PAPER_ALDRICH_COURSE_S = 6 * 60 + 1.0
PAPER_ROAD_COURSE_S = 6 * 60 + 40.0
ALDRICH_HARD_WAYPOINTS = (2, 3)
PAPER_WAYPOINT_SPACING_M = (50.0, 60.0)
"""The paper's waypoint spacing: "Waypoints were approximately 50-60 meters apart" (caption of its park
figure; its Encinitas results repeat "The waypoints were roughly 50-60 meters apart")."""


@dataclass(frozen=True, slots=True)
class ReportRow:
    """One line of the comparison.

    Args:
        condition: The condition's title.
        metric: What is compared.
        paper: The paper's figure, as text.
        value: The simulated mean with its interval, or "not available".
        n: The observations behind `value` (empty when not available).
    """

    condition: str
    metric: str
    paper: str
    value: str
    n: str


def _skip_rows(condition: Condition, summary: ConditionSummary) -> list[ReportRow]:
    paper_time = PAPER_SKIP_TIME_S[condition.key]
    approx = "about " if condition.key == ALDRICH_HIGH.key else ""
    rows = [
        ReportRow(
            condition.title,
            "mean time before a skip (s)",
            f"{approx}{paper_time:.0f}",
            summary.skip_time_s.text(),
            f"{summary.skip_time_s.n} skips",
        )
    ]
    per_set = summary.skips_per_set
    if condition.key in PAPER_SKIPS_PER_SET:
        paper_count = PAPER_SKIPS_PER_SET[condition.key]
        low, high = poisson_exact_ci(paper_count)
        rows.append(
            ReportRow(
                condition.title,
                f"skips per {condition.trials_per_set} trials",
                f"{paper_count} (Poisson 95%: {low:.1f}-{high:.1f})",
                f"{per_set.mean.text(2)}; one set: {per_set.range_low:.0f}-{per_set.range_high:.0f}",
                f"{per_set.mean.n} sets",
            )
        )
    else:
        shortcut = summary.sets_with_shortcut
        rows.append(
            ReportRow(
                condition.title,
                f"trials with a shortcut, of {condition.trials_per_set}",
                str(condition.trials_per_set),
                shortcut.mean.text(2),
                f"{shortcut.mean.n} sets",
            )
        )
    return rows


def _aldrich_rows(summary: ConditionSummary) -> list[ReportRow]:
    share = summary.skip_share(ALDRICH_HARD_WAYPOINTS)
    ranked = sorted(enumerate(summary.skip_rate_by_waypoint, start=1), key=lambda item: -item[1])
    top = ", ".join(f"WP{w} {rate:.2f}" for w, rate in ranked[:3] if rate > 0)
    return [
        ReportRow(
            ALDRICH_HIGH.title,
            "share of skips at WP2-WP3",
            "WP2 and WP3",
            f"{share:.2f} (skips per trial: {top})",
            f"{summary.skip_time_s.n} skips",
        ),
        ReportRow(
            ALDRICH_HIGH.title,
            "course time (s)",
            f"{PAPER_ALDRICH_COURSE_S:.0f} (6:01)",
            summary.course_time_s.text(0),
            f"{summary.course_time_s.n} trials",
        ),
    ]


def _road_rows(summary: ConditionSummary | None, versus: RoadComparison | None) -> list[ReportRow]:
    title = ALDRICH_ROAD.title
    paper_ratio = f"{PAPER_ROAD_COURSE_S / PAPER_ALDRICH_COURSE_S:.3f} (6:40 / 6:01)"
    if summary is None:
        return [
            ReportRow(title, "course time (s)", f"{PAPER_ROAD_COURSE_S:.0f} (6:40)", NOT_AVAILABLE, ""),
            ReportRow(title, "course time, road / shortcut", paper_ratio, NOT_AVAILABLE, ""),
            ReportRow(title, "trials reaching every waypoint", "all (1 of 1)", NOT_AVAILABLE, ""),
            ReportRow(title, WAYPOINTS_ROAD_MINUS_SHORTCUT, "above 0 (more waypoints)", NOT_AVAILABLE, ""),
            ReportRow(title, "energy, road / shortcut", "below 1 (less energy)", NOT_AVAILABLE, ""),
        ]
    n_trials = f"{summary.trials} trials"
    course = ReportRow(
        title, "course time (s)", f"{PAPER_ROAD_COURSE_S:.0f} (6:40)", summary.course_time_s.text(0), n_trials
    )
    reached = f"{summary.reached.text(2)} waypoints per trial"
    if versus is None:
        return [course, ReportRow(title, "waypoints reached per trial", "all", reached, n_trials)]
    return [
        course,
        ReportRow(
            title, "course time, road / shortcut", paper_ratio, versus.time_ratio.text(3),
            f"{versus.time_ratio.n} seed pairs",
        ),
        ReportRow(
            title, "trials reaching every waypoint", "all (1 of 1)",
            f"{versus.every_waypoint.text(2)} (shortcut runs, same seeds: "
            f"{versus.shortcut_every_waypoint.text(2)}); {reached}", f"{versus.every_waypoint.n} seed pairs",
        ),
        ReportRow(
            title, WAYPOINTS_ROAD_MINUS_SHORTCUT, "above 0 (more waypoints)", versus.extra_waypoints.text(2),
            f"{versus.extra_waypoints.n} seed pairs",
        ),
        ReportRow(
            title, "energy, road / shortcut", "below 1 (less energy)", versus.energy_ratio.text(3),
            f"{versus.energy_ratio.n} seed pairs",
        ),
    ]  # fmt: skip


def report_rows(
    summaries: Mapping[str, ConditionSummary], road: RoadComparison | None = None
) -> list[ReportRow]:
    """The comparison rows for whatever conditions were run; road following says "not available" if absent.

    Args:
        summaries: Statistics per condition key.
        road: Road following against the shortcut runs of the same seeds, when both ran.
    """
    rows: list[ReportRow] = []
    for condition in (ENCINITAS_LOW, ENCINITAS_HIGH, ALDRICH_HIGH):
        if condition.key in summaries:
            rows.extend(_skip_rows(condition, summaries[condition.key]))
    if ALDRICH_HIGH.key in summaries:
        rows.extend(_aldrich_rows(summaries[ALDRICH_HIGH.key]))
    rows.extend(_road_rows(summaries.get(ALDRICH_ROAD.key), road))
    return rows


def rich_table(rows: Sequence[ReportRow]) -> Table:
    """The rows as a rich table: condition | metric | paper | bt_nav mean [95% CI] | n."""
    table = Table(title="bt_nav vs the paper (95% confidence intervals)")
    for header in ("condition", "metric", "paper", "bt_nav mean [95% CI]", "n"):
        table.add_column(header)
    for row in rows:
        table.add_row(row.condition, row.metric, row.paper, row.value, row.n)
    return table


def print_table(rows: Sequence[ReportRow], console: Console | None = None) -> None:
    """Print the comparison table."""
    (console or Console()).print(rich_table(rows))


def markdown_table(rows: Sequence[ReportRow]) -> str:
    """The rows as a Markdown table."""
    lines = ["| condition | metric | paper | bt_nav mean [95% CI] | n |", "|---|---|---|---|---|"]
    lines += [f"| {r.condition} | {r.metric} | {r.paper} | {r.value} | {r.n} |" for r in rows]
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
        f"- {condition.title}: mean time before a skip {estimate.text()} s over {estimate.n} skips, "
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


def _aldrich_finding(summary: ConditionSummary) -> str:
    share = summary.skip_share(ALDRICH_HARD_WAYPOINTS)
    shortcut = summary.sets_with_shortcut
    return (
        f"- {ALDRICH_HIGH.title}: skips after {summary.skip_time_s.text()} s (paper: about 98 s); "
        f"{share:.0%} of the skips are at WP2-WP3, the waypoints inside the worst GPS zone; "
        f"{shortcut.mean.text(2)} of {ALDRICH_HIGH.trials_per_set} trials per set take a shortcut "
        f"(paper: all four). Course time {summary.course_time_s.text(0)} s vs the paper's 361 s (6:01)."
    )


def _road_finding(versus: RoadComparison) -> str:
    slower = "longer" if versus.time_ratio.mean > 1 else "shorter"
    energy = "less" if versus.energy_ratio.mean < 1 else "more"
    extra = "more" if versus.extra_waypoints.mean > 0 else "fewer"
    return (
        f"- {ALDRICH_ROAD.title}: on the same seeds as the shortcut runs it took {slower} "
        f"({versus.time_ratio.text(3)} times the course time; paper 1.108) and used {energy} energy "
        f"({versus.energy_ratio.text(3)} times; paper: less); {versus.every_waypoint.text(2)} of its trials "
        f"reached every waypoint against {versus.shortcut_every_waypoint.text(2)} of the shortcut runs: "
        f"it reached {extra} waypoints per trial (road - shortcut {versus.extra_waypoints.text(2)}; "
        "paper: its one trial reached every waypoint, more than the shortcut runs, which all skipped)."
    )


def discussion(
    summaries: Mapping[str, ConditionSummary],
    model_means_s: Mapping[str, float],
    road: RoadComparison | None = None,
) -> str:
    """The findings, condition by condition, with the numbers behind each statement."""
    lines = ["## Findings", ""]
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
        lines.append(_aldrich_finding(summaries[ALDRICH_HIGH.key]))
    if ALDRICH_ROAD.key not in summaries:
        lines.append(f"- {ALDRICH_ROAD.title}: {NOT_AVAILABLE}: its mission file is not in the trees folder.")
    elif road is not None:
        lines.append(_road_finding(road))
    lines += ["", "## Why the simulation may differ from the paper", "", *_CAVEATS]
    return "\n".join(lines)


_CAVEATS = (
    "- The paper's counts rest on 9 and 2 events and its mean skip times on those same 9 and 2 skips; "
    "a single field session cannot separate a rate of 6 from one of 12.",
    "- Which waypoints are hard to reach depends on the drawn sidewalk geometry, obstacles and GPS zones "
    "of the simulated parks (bt_nav/worlds/SOURCES.md): they are plausible, not surveyed, so per-waypoint "
    "skip rates reflect the simulated parks, and skip counts follow from how many legs take longer than "
    "the patience curve allows.",
    "- The robot's speed on each surface and the GPS error magnitudes and correlation times are "
    "published ranges or assumptions (docs/calibration.md), not fitted to these figures; two choices "
    "did use the paper: the cruise speed (from its Aldrich course times) and the place of the worst "
    "Aldrich GPS zone (by WP2-WP3), so those two comparisons are not independent checks.",
    "- On the robot the patience draw happened at each GPS fix (about 1 Hz, irregular); bt_nav draws at "
    "exact 1 s instants, which is what the paper's p(wait|t) describes.",
)


def write_markdown(
    path: Path,
    rows: Sequence[ReportRow],
    summaries: Mapping[str, ConditionSummary],
    model_means_s: Mapping[str, float],
    header: str,
    figures: Sequence[Path] = (),
    road: RoadComparison | None = None,
) -> Path:
    """Write `report.md`: header, table, skip rates per waypoint, leg durations, findings, figures."""
    parts = [
        "# bt_nav vs the paper",
        "",
        header,
        "",
        markdown_table(rows),
        "",
        _waypoint_table(summaries),
        "",
        leg_table(summaries),
        "",
    ]
    parts.append(discussion(summaries, model_means_s, road))
    if figures:
        parts += ["", "## Figures", ""]
        parts += [f"![{figure.stem}]({figure.name})" for figure in figures]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(parts) + "\n", encoding="utf-8")
    return path


def _waypoint_table(summaries: Mapping[str, ConditionSummary]) -> str:
    width = max((len(s.skip_rate_by_waypoint) for s in summaries.values()), default=0)
    lines = [
        "Skips per trial at each waypoint (WP1 is the start; the final waypoint is never skipped):",
        "",
        "| condition | " + " | ".join(f"WP{i}" for i in range(1, width + 1)) + " |",
        "|---|" + "---|" * width,
    ]
    for key, summary in summaries.items():
        cells = [f"{rate:.2f}" for rate in summary.skip_rate_by_waypoint]
        cells += [""] * (width - len(cells))
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def leg_table(summaries: Mapping[str, ConditionSummary]) -> str:
    """Leg times against the earliest quit, and the route's leg lengths, one row per condition."""
    spacing_low, spacing_high = PAPER_WAYPOINT_SPACING_M
    lines = [
        "Leg durations: time on each waypoint that patience governs (WP2 to the last-but-one, not a "
        f"shortcut target) over all trials, against the earliest quit (the model's {EARLIEST_QUIT_SHARE:.0%} "
        f"quantile of quit times); the paper's waypoints were {spacing_low:.0f}-{spacing_high:.0f} m apart:",
        "",
        "| condition | legs | median (s) | 90% (s) | earliest quit (s) | legs longer | route legs (m), "
        "min/median/max |",
        "|---|---|---|---|---|---|---|",
    ]
    for key, summary in summaries.items():
        legs = summary.legs
        lengths = "/".join(f"{m:.0f}" for m in legs.length_range_m)
        lines.append(
            f"| {key} | {len(legs.times_s)} | {legs.median_s:.0f} | {legs.p90_s:.0f} | "
            f"{legs.earliest_quit_s:.0f} | {legs.share_outlasting_earliest_quit:.1%} | {lengths} |"
        )
    return "\n".join(lines)
