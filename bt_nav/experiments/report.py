"""The paper-versus-simulation report: a rich table on the terminal and `report.md` with the same table.

Each row is one figure of the paper's results (docs/design.md#results-of-the-paper) beside the simulated
mean with its 95 % interval, the range the paper's few events support, whether the row was calibrated or
predicted, and whether the simulated mean falls in that range. A condition whose mission file is missing
gets rows that say "not available", never a number. `bt_nav.experiments.findings` writes the discussion.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from rich.console import Console
from rich.table import Table

from bt_nav.experiments.protocol import ALDRICH_HIGH, ALDRICH_ROAD, ENCINITAS_HIGH, ENCINITAS_LOW, Condition
from bt_nav.experiments.stats import Estimate, paper_proportion_range, poisson_exact_ci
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
COURSE_TOLERANCE = 0.10
"""The issue's bar for course times: within ±10 % of the paper's."""
ROAD_TIME_RATIO_BAR = (1.0, 1.2)
"""The issue's bar for road following's course time over the shortcut runs' (paper 6:40 / 6:01 = 1.108)."""
PREDICTED = "predicted"
CALIBRATED_SHORTCUT = "calibrated (surface loss scale)"
CALIBRATED_ROAD = "calibrated (speed scale)"
CALIBRATED_RATIO = "calibrated (follows from the two course times)"
"""The bases of the figures parameters were fitted to (`bt-nav experiment calibrate`): the two Aldrich
course times, and so their ratio."""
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
        paper_range: The range the paper's figure supports (a Poisson or exact binomial 95 % interval
            on its few events) or the bar the issue sets, as text.
        value: The simulated mean with its interval, or "not available".
        n: The observations behind `value` (empty when not available).
        basis: ``calibrated on ...`` when a parameter was fitted to this figure, else ``predicted``.
        inside: Whether the simulated mean lies in `paper_range` (None: not judged).
    """

    condition: str
    metric: str
    paper: str
    paper_range: str
    value: str
    n: str
    basis: str = PREDICTED
    inside: bool | None = None


def counted(n: int, noun: str) -> str:
    """`n` and the noun, plural unless n is 1 ("1 skip", "3 skips")."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _within(estimate: Estimate, low: float, high: float) -> bool | None:
    return None if math.isnan(estimate.mean) else bool(low <= estimate.mean <= high)


def _exact_range(successes: int, trials: int) -> tuple[float, float, str]:
    low, high = paper_proportion_range(successes, trials)
    return low, high, f"{low:.2f}-{high:.2f} (exact 95%, {successes} of {trials})"


def _skip_rows(condition: Condition, summary: ConditionSummary) -> list[ReportRow]:
    paper_time = PAPER_SKIP_TIME_S[condition.key]
    approx = "about " if condition.key == ALDRICH_HIGH.key else ""
    tolerance = SKIP_TIME_TOLERANCE_S
    rows = [
        ReportRow(
            condition.title,
            "mean time before a skip (s)",
            f"{approx}{paper_time:.0f}",
            f"{paper_time - tolerance:.0f}-{paper_time + tolerance:.0f} (±{tolerance:.0f} s)",
            summary.skip_time_s.text(),
            counted(summary.skip_time_s.n, "skip"),
            inside=_within(summary.skip_time_s, paper_time - tolerance, paper_time + tolerance),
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
                str(paper_count),
                f"{low:.1f}-{high:.1f} (Poisson 95%)",
                f"{per_set.mean.text(2)}; one set: {per_set.range_low:.0f}-{per_set.range_high:.0f}",
                f"{per_set.mean.n} sets",
                inside=_within(per_set.mean, low, high),
            )
        )
    else:
        share = summary.shortcut_share
        trials = condition.trials_per_set
        low, high, text = _exact_range(trials, trials)
        rows.append(
            ReportRow(
                condition.title,
                "share of trials with a shortcut",
                f"{trials} of {trials}",
                text,
                f"{share.text(2)} ({share.mean * trials:.1f} of {trials})",
                f"{share.n} trials",
                inside=_within(share, low, high),
            )
        )
    return rows


def _aldrich_rows(summary: ConditionSummary) -> list[ReportRow]:
    share = summary.skip_share(ALDRICH_HARD_WAYPOINTS)
    ranked = sorted(enumerate(summary.skip_rate_by_waypoint, start=1), key=lambda item: -item[1])
    top = ", ".join(f"WP{w} {rate:.2f}" for w, rate in ranked[:3] if rate > 0)
    trials = ALDRICH_HIGH.trials_per_set
    low, high, text = _exact_range(trials, trials)
    course = summary.course_time_s
    return [
        ReportRow(
            ALDRICH_HIGH.title,
            "share of skips at WP2-WP3",
            "all (WP2 and WP3)",
            text,
            f"{share:.2f} (skips per trial: {top})",
            counted(summary.skip_time_s.n, "skip"),
            inside=None if math.isnan(share) else bool(low <= share <= high),
        ),
        ReportRow(
            ALDRICH_HIGH.title,
            "course time (s)",
            f"{PAPER_ALDRICH_COURSE_S:.0f} (6:01)",
            _percent_range(PAPER_ALDRICH_COURSE_S),
            course.text(0),
            f"{course.n} trials",
            CALIBRATED_SHORTCUT,
            _within(course, *_bounds(PAPER_ALDRICH_COURSE_S)),
        ),
    ]


def _bounds(value: float) -> tuple[float, float]:
    return value * (1.0 - COURSE_TOLERANCE), value * (1.0 + COURSE_TOLERANCE)


def _percent_range(value: float) -> str:
    low, high = _bounds(value)
    return f"{low:.0f}-{high:.0f} (±{COURSE_TOLERANCE:.0%})"


def _road_rows(summary: ConditionSummary | None, versus: RoadComparison | None) -> list[ReportRow]:
    title = ALDRICH_ROAD.title
    paper_ratio = f"{PAPER_ROAD_COURSE_S / PAPER_ALDRICH_COURSE_S:.3f} (6:40 / 6:01)"
    ratio_low, ratio_high = ROAD_TIME_RATIO_BAR
    ratio_range = f"{ratio_low:.1f}-{ratio_high:.1f} (the issue's bar)"
    every_low, every_high, every_range = _exact_range(1, 1)
    if summary is None:
        return [
            ReportRow(
                title,
                "course time (s)",
                f"{PAPER_ROAD_COURSE_S:.0f} (6:40)",
                "",
                NOT_AVAILABLE,
                "",
                CALIBRATED_ROAD,
            ),
            ReportRow(
                title,
                "course time, road / shortcut",
                paper_ratio,
                ratio_range,
                NOT_AVAILABLE,
                "",
                CALIBRATED_RATIO,
            ),
            ReportRow(title, "trials reaching every waypoint", "1 of 1", every_range, NOT_AVAILABLE, ""),
            ReportRow(title, WAYPOINTS_ROAD_MINUS_SHORTCUT, "above 0", ">= 0", NOT_AVAILABLE, ""),
            ReportRow(title, "energy, road / shortcut", "below 1", "< 1", NOT_AVAILABLE, ""),
        ]
    n_trials = f"{summary.trials} trials"
    course = ReportRow(
        title,
        "course time (s)",
        f"{PAPER_ROAD_COURSE_S:.0f} (6:40)",
        _percent_range(PAPER_ROAD_COURSE_S),
        summary.course_time_s.text(0),
        n_trials,
        CALIBRATED_ROAD,
        _within(summary.course_time_s, *_bounds(PAPER_ROAD_COURSE_S)),
    )
    reached = f"{summary.reached.text(2)} waypoints per trial"
    if versus is None:
        return [course, ReportRow(title, "waypoints reached per trial", "all", "", reached, n_trials)]
    return [
        course,
        ReportRow(
            title, "course time, road / shortcut", paper_ratio, ratio_range, versus.time_ratio.text(3),
            f"{versus.time_ratio.n} seed pairs", CALIBRATED_RATIO,
            _within(versus.time_ratio, ratio_low, ratio_high),
        ),
        ReportRow(
            title, "trials reaching every waypoint", "1 of 1", every_range,
            f"{versus.every_waypoint.text(2)} (shortcut runs, same seeds: "
            f"{versus.shortcut_every_waypoint.text(2)}); {reached}", f"{versus.every_waypoint.n} seed pairs",
            inside=_within(versus.every_waypoint, every_low, every_high),
        ),
        ReportRow(
            title, WAYPOINTS_ROAD_MINUS_SHORTCUT, "above 0 (more waypoints)", ">= 0",
            versus.extra_waypoints.text(2), f"{versus.extra_waypoints.n} seed pairs",
            inside=_within(versus.extra_waypoints, 0.0, math.inf),
        ),
        ReportRow(
            title, "energy, road / shortcut", "below 1 (less energy)", "< 1", versus.energy_ratio.text(3),
            f"{versus.energy_ratio.n} seed pairs", inside=_within(versus.energy_ratio, 0.0, 1.0 - 1e-12),
        ),
    ]  # fmt: skip


def report_rows(
    summaries: Mapping[str, ConditionSummary], road: RoadComparison | None = None, calibrated: bool = True
) -> list[ReportRow]:
    """The comparison rows for whatever conditions were run; road following says "not available" if absent.

    Args:
        summaries: Statistics per condition key.
        road: Road following against the shortcut runs of the same seeds, when both ran.
        calibrated: Whether the robot was calibrated on the routes driven; if not (a robot fitted on
            other routes), the course times it was fitted on are predictions here.
    """
    rows: list[ReportRow] = []
    for condition in (ENCINITAS_LOW, ENCINITAS_HIGH, ALDRICH_HIGH):
        if condition.key in summaries:
            rows.extend(_skip_rows(condition, summaries[condition.key]))
    if ALDRICH_HIGH.key in summaries:
        rows.extend(_aldrich_rows(summaries[ALDRICH_HIGH.key]))
    rows.extend(_road_rows(summaries.get(ALDRICH_ROAD.key), road))
    if calibrated:
        return rows
    return [row if row.basis == PREDICTED else replace(row, basis=PREDICTED) for row in rows]


def _verdict(row: ReportRow) -> str:
    return "" if row.inside is None else ("yes" if row.inside else "**no**")


_HEADERS = ("condition", "metric", "paper", "paper's range", "bt_nav mean [95% CI]", "n", "basis", "in range")


def rich_table(rows: Sequence[ReportRow]) -> Table:
    """The rows as a rich table, with the paper's range, the basis and whether bt_nav falls in range."""
    table = Table(title="bt_nav vs the paper (95% confidence intervals)")
    for header in _HEADERS:
        table.add_column(header)
    for row in rows:
        cells = (row.condition, row.metric, row.paper, row.paper_range, row.value, row.n, row.basis)
        table.add_row(*cells, _verdict(row).replace("*", ""))
    return table


def print_table(rows: Sequence[ReportRow], console: Console | None = None) -> None:
    """Print the comparison table."""
    (console or Console()).print(rich_table(rows))


def markdown_table(rows: Sequence[ReportRow]) -> str:
    """The rows as a Markdown table."""
    lines = ["| " + " | ".join(_HEADERS) + " |", "|" + "---|" * len(_HEADERS)]
    lines += [
        f"| {r.condition} | {r.metric} | {r.paper} | {r.paper_range} | {r.value} | {r.n} | {r.basis} | "
        f"{_verdict(r)} |"
        for r in rows
    ]
    return "\n".join(lines)


def write_markdown(
    path: Path,
    rows: Sequence[ReportRow],
    summaries: Mapping[str, ConditionSummary],
    header: str,
    findings: str,
    figures: Sequence[Path] = (),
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
    parts.append(findings)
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
