"""`experiment sensitivity`: Encinitas skips per 6 trials against the speeds and the GPS error.

The skip counts are predictions, never fitted; this shows how robust they are to the knobs that move
leg durations most: the two calibrated speeds (on paving, and the surfaces' loss) and the GPS error.
Each value runs the paper's Encinitas protocol (6 trials per set at low and at high serotonin, the same
seeds at every value) and the figure marks the paper's 9 and 2 with the Poisson 95 % ranges those single
counts support, and the calibrated value of each knob.
"""

from __future__ import annotations

import csv
import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from bt_nav.experiments.protocol import DEFAULT_TREES, ENCINITAS_HIGH, ENCINITAS_LOW, Overrides, expand
from bt_nav.experiments.report import PAPER_SKIPS_PER_SET
from bt_nav.experiments.runner import Backend, run_trials
from bt_nav.experiments.stats import Estimate, count_ci, poisson_exact_ci
from bt_nav.figure_style import FigureOutput, styled_figure
from bt_nav.sim.robot_file import default_robot

Knob = Literal["speed_scale", "surface_loss_scale", "gps_scale"]
KNOB_LABELS: dict[Knob, str] = {
    "speed_scale": "robot speed scale on paving (calibrated value marked)",
    "surface_loss_scale": "scale on the surfaces' speed loss (calibrated value marked)",
    "gps_scale": "GPS error scale (x the derived zones' sigma)",
}
CONDITIONS = (ENCINITAS_LOW, ENCINITAS_HIGH)
_COLOURS = {ENCINITAS_LOW.key: "#d95f02", ENCINITAS_HIGH.key: "#1b9e77"}


@dataclass(frozen=True, slots=True)
class Point:
    """Skips per 6 trials of one condition at one value of one knob."""

    knob: Knob
    value: float
    condition: str
    skips_per_set: Estimate


def _knob_overrides(knob: Knob, value: float) -> Overrides:
    if knob == "gps_scale":
        return Overrides(gps_scale=value)
    if knob == "surface_loss_scale":
        return Overrides(surface_loss_scale=value)
    return Overrides(speed_scale=value)


def run_knob(
    knob: Knob, values: Sequence[float], seeds: int, workers: int | None, backend: Backend, trees: Path
) -> list[Point]:
    """Skips per set at each value (the paper's Encinitas sets, `seeds` of them per value), in one run."""
    specs = [
        dataclasses.replace(spec, label=repr(value))
        for value in values
        for spec in expand(CONDITIONS, seeds, trees, _knob_overrides(knob, value), tracks_per_condition=0)
    ]
    per_set: dict[tuple[str, str], dict[int, int]] = {}
    for outcome in run_trials(specs, workers, backend, progress=False):
        counts = per_set.setdefault((outcome.spec.label, outcome.spec.condition), {})
        counts[outcome.spec.repetition] = counts.get(outcome.spec.repetition, 0) + outcome.skips
    return [
        Point(knob, value, condition.key, count_ci(list(per_set[(repr(value), condition.key)].values())).mean)
        for value in values
        for condition in CONDITIONS
    ]


def write_csv(path: Path, points: Sequence[Point]) -> Path:
    """One row per knob, value and condition: mean skips per set and its exact Poisson interval."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(["knob", "value", "condition", "sets", "skips_per_set", "low", "high"])
        for p in points:
            e = p.skips_per_set
            writer.writerow(
                [p.knob, repr(p.value), p.condition, e.n, repr(e.mean), repr(e.low), repr(e.high)]
            )
    return path


def plot(path: Path, points: Sequence[Point], seeds: int) -> Path:
    """One panel per knob: simulated skips per 6 trials with 95 % intervals, the paper's counts and bands."""
    knobs = list(dict.fromkeys(p.knob for p in points))
    figure = styled_figure(5.2 * len(knobs), 4.2)
    robot = default_robot()
    calibrated = {
        "speed_scale": robot.speed_scale,
        "surface_loss_scale": robot.surface_loss_scale,
        "gps_scale": 1.0,
    }
    for i, knob in enumerate(knobs):
        axes = figure.add_subplot(1, len(knobs), i + 1)
        for condition in CONDITIONS:
            paper = PAPER_SKIPS_PER_SET[condition.key]
            low, high = poisson_exact_ci(paper)
            colour = _COLOURS[condition.key]
            axes.axhspan(low, high, color=colour, alpha=0.12)
            axes.axhline(paper, color=colour, ls="--", lw=1.0, label=f"paper {paper} ({low:.1f}-{high:.1f})")
            mine = [p for p in points if p.knob == knob and p.condition == condition.key]
            x = np.array([p.value for p in mine])
            mean = np.array([p.skips_per_set.mean for p in mine])
            err = np.array(
                [[m - p.skips_per_set.low, p.skips_per_set.high - m] for p, m in zip(mine, mean, strict=True)]
            ).T
            axes.errorbar(x, mean, yerr=err, fmt="o-", color=colour, ms=4, capsize=3, label=condition.title)
        axes.axvline(calibrated[knob], color="grey", lw=0.8, ls=":")
        axes.set_xlabel(KNOB_LABELS[knob])
        axes.set_ylabel("skips per 6 trials")
        axes.grid(alpha=0.3)
        axes.legend(fontsize=7)
    figure.suptitle(f"Encinitas: skips per 6 trials, {seeds} sets per value (shaded: paper's Poisson 95%)")
    return FigureOutput().save(figure, path)


def run_sensitivity(
    knobs: Mapping[Knob, Sequence[float]],
    seeds: int,
    out: Path,
    workers: int | None = None,
    backend: Backend = "local",
    trees: Path = DEFAULT_TREES,
) -> tuple[list[Point], tuple[Path, Path]]:
    """Run every knob's values and write `sensitivity.csv` and `sensitivity.png` to `out`."""
    points = [
        p for knob, values in knobs.items() for p in run_knob(knob, values, seeds, workers, backend, trees)
    ]
    return points, (write_csv(out / "sensitivity.csv", points), plot(out / "sensitivity.png", points, seeds))
