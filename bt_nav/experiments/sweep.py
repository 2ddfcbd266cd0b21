"""`experiment sweep`: one parameter varied over a range, N seeded trials per value, curves with 95 % CIs.

The sweepable parameters are the serotonin level (0 = the paper's low, 1 = its high), the arrival
radius, a factor on the world's GPS error, the waypoint spacing (the route resampled) and the robot's
two calibrated speeds (`bt-nav experiment calibrate`): its speed scale on paving and the scale on the
surfaces' speed loss. The seed of
trial r is the same for every swept value (common random numbers), so the curves show the effect of
the parameter rather than seed-to-seed noise. Writes `sweep.csv`, `sweep.png` and `trials.csv`.
"""

from __future__ import annotations

import csv
import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import numpy.typing as npt

from bt_nav.errors import ConfigError
from bt_nav.experiments.protocol import DEFAULT_TREES, Overrides, TrialSpec, trial_seed
from bt_nav.experiments.results import TrialOutcome, write_trials_csv
from bt_nav.experiments.runner import Backend, run_trials
from bt_nav.experiments.stats import Estimate
from bt_nav.experiments.store import OUTCOMES_FILE
from bt_nav.experiments.summary import ConditionSummary, by_key, summarise
from bt_nav.figure_style import FigureOutput, paper_style, styled_figure

Parameter = Literal[
    "serotonin", "arrival_radius_m", "gps_scale", "spacing_m", "speed_scale", "surface_loss_scale"
]
PARAMETER_LABELS: dict[Parameter, str] = {
    "serotonin": "serotonin level (0 = low, 1 = high)",
    "speed_scale": "robot speed scale on paving (x pulse-speed curve)",
    "surface_loss_scale": "scale on the surfaces' speed loss",
    "arrival_radius_m": "arrival radius (m)",
    "gps_scale": "GPS error scale (x world sigma)",
    "spacing_m": "waypoint spacing (m)",
}
SWEEP_MISSIONS = {"aldrich": "aldrich_high.yaml", "encinitas": "encinitas_high.yaml"}
"""The mission each world's sweeps start from (its serotonin is the swept one for serotonin sweeps)."""
_METRICS = ("course_time_s", "reached", "skips", "energy_j")
_METRIC_LABELS = ("course time (s), complete trials", "waypoints reached", "skips", "energy (J)")


def parse_range(text: str) -> tuple[float, ...]:
    """``start:stop:count`` -> `count` evenly spaced values from start to stop inclusive (``0:1:11``).

    The steps are rounded to 12 decimals, so ``0:1:11`` runs and records 0.3, not linspace's
    0.30000000000000004. A plain number or a comma-separated list is taken as the values themselves.

    Raises:
        ConfigError: Malformed text, or a count below 1.
    """
    try:
        if ":" in text:
            start, stop, count = text.split(":")
            number = int(count)
            if number < 1:
                raise ValueError
            return tuple(round(float(v), 12) for v in np.linspace(float(start), float(stop), number))
        return tuple(float(part) for part in text.split(","))
    except ValueError:
        raise ConfigError(
            f"Expected a range `start:stop:count` (e.g. 0:1:11) or a list 1,2,3, actually: {text!r}"
        ) from None


def _overrides(parameter: Parameter, value: float, base: Overrides) -> Overrides:
    if parameter == "serotonin":
        if not 0.0 <= value <= 1.0:
            raise ConfigError(f"Expected serotonin levels in [0, 1], actually: {value}")
        return dataclasses.replace(base, serotonin=repr(round(value, 12)))
    if parameter == "arrival_radius_m":
        return dataclasses.replace(base, arrival_radius_m=value)
    if parameter == "gps_scale":
        return dataclasses.replace(base, gps_scale=value)
    if parameter == "speed_scale":
        return dataclasses.replace(base, speed_scale=value)
    if parameter == "surface_loss_scale":
        return dataclasses.replace(base, surface_loss_scale=value)
    return dataclasses.replace(base, spacing_m=value)


def sweep_specs(
    world: str,
    parameter: Parameter,
    values: Sequence[float],
    seeds: int,
    trees: Path = DEFAULT_TREES,
    base: Overrides | None = None,
) -> list[TrialSpec]:
    """One trial per seed per value, the seeds shared by every value."""
    if world not in SWEEP_MISSIONS:
        raise ConfigError(f"Expected a world among {', '.join(SWEEP_MISSIONS)}, actually: {world!r}")
    if seeds < 1:
        raise ConfigError(f"Expected `seeds` >= 1, actually: {seeds}")
    mission = trees / SWEEP_MISSIONS[world]
    specs = []
    for value in values:
        changes = _overrides(parameter, value, base or Overrides())
        serotonin = changes.serotonin or "high"
        for repetition in range(seeds):
            specs.append(
                TrialSpec(
                    condition=f"sweep_{world}",
                    mission_path=mission,
                    world=world,
                    serotonin=serotonin,
                    repetition=repetition,
                    trial=0,
                    seed=trial_seed(f"sweep_{world}", repetition, 0),
                    overrides=changes,
                    label=f"{parameter}={value:g}",
                )
            )
    return specs


@dataclass(frozen=True, slots=True)
class SweepResult:
    """What a sweep produced.

    Args:
        parameter: The swept parameter.
        values: The swept values, in order.
        summaries: Statistics per value, in the same order.
        outcomes: Every trial.
        files: Files written.
    """

    parameter: Parameter
    values: tuple[float, ...]
    summaries: tuple[ConditionSummary, ...]
    outcomes: tuple[TrialOutcome, ...]
    files: tuple[Path, ...]


def run_sweep(
    world: str,
    parameter: Parameter,
    values: Sequence[float],
    seeds: int,
    out: Path,
    workers: int | None = None,
    backend: Backend = "local",
    trees: Path = DEFAULT_TREES,
    base: Overrides | None = None,
    progress: bool = True,
    figure_output: FigureOutput | None = None,
    resume: bool = False,
) -> SweepResult:
    """Run the sweep and write `sweep.csv` (one row per value), `sweep.png` and `trials.csv` to `out`.

    Each trial is stored in `out` as it finishes; `resume` runs only the trials not stored yet.
    """
    specs = sweep_specs(world, parameter, values, seeds, trees, base)
    outcomes = run_trials(specs, workers, backend, progress, store=out / OUTCOMES_FILE, resume=resume)
    groups = by_key(outcomes, "label")
    summaries = tuple(summarise(label, group) for label, group in groups.items())
    files = (
        write_trials_csv(out / "trials.csv", outcomes),
        write_sweep_csv(out / "sweep.csv", parameter, values, summaries),
        plot_sweep(out / "sweep.png", parameter, values, summaries, world, figure_output),
    )
    return SweepResult(parameter, tuple(values), summaries, tuple(outcomes), files)


def write_sweep_csv(
    path: Path, parameter: Parameter, values: Sequence[float], summaries: Sequence[ConditionSummary]
) -> Path:
    """One row per value: trials, completion rate, and mean/low/high of each metric, unrounded.

    The interval ends are those the figure draws (`band`): never below 0, counts never above the
    route's waypoints.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    header = [parameter, "trials", "completion_rate"]
    header += [f"{metric}_{part}" for metric in _METRICS for part in ("mean", "low", "high")]
    waypoints = max((len(s.skip_rate_by_waypoint) for s in summaries), default=0)
    bands = {metric: band(metric, [getattr(s, metric) for s in summaries], waypoints) for metric in _METRICS}
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(header)
        for i, (value, summary) in enumerate(zip(values, summaries, strict=True)):
            cells = [repr(value), str(summary.trials), repr(summary.completion_rate.mean)]
            for metric in _METRICS:
                low, high = bands[metric]
                cells += [repr(getattr(summary, metric).mean), repr(float(low[i])), repr(float(high[i]))]
            writer.writerow(cells)
    return path


def band(
    metric: str, estimates: Sequence[Estimate], waypoints: int
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The interval ends of `metric`, clipped to what it can be: never below 0, counts at most `waypoints`."""
    upper = waypoints if metric in ("reached", "skips") else np.inf
    low, high = (np.clip(np.array([getattr(e, end) for e in estimates], dtype=float), 0.0, upper)
                 for end in ("low", "high"))  # fmt: skip
    return low, high


def plot_sweep(
    path: Path,
    parameter: Parameter,
    values: Sequence[float],
    summaries: Sequence[ConditionSummary],
    world: str,
    output: FigureOutput | None = None,
) -> Path:
    """Four panels (course time, waypoints reached, skips, energy) against the swept value, with CI bands.

    Bands are clipped to what the metric can be: never below 0, counts never above the route's waypoints.
    """
    waypoints = max((len(s.skip_rate_by_waypoint) for s in summaries), default=0)
    x = np.asarray(values, dtype=float)
    with paper_style():
        figure = styled_figure(7.0, 5.0)
        for i, (metric, label) in enumerate(zip(_METRICS, _METRIC_LABELS, strict=True)):
            axes = figure.add_subplot(2, 2, i + 1)
            estimates = [getattr(s, metric) for s in summaries]
            mean = np.array([e.mean for e in estimates])
            axes.fill_between(
                x, *band(metric, estimates, waypoints), color="#9ecae1", alpha=0.6, label="95% CI"
            )
            axes.plot(x, mean, "o-", color="#08519c", ms=3, label="mean")
            axes.set_xlabel(PARAMETER_LABELS[parameter])
            axes.set_ylabel(label)
        figure.suptitle(f"{world}: {summaries[0].trials if summaries else 0} trials per value")
        return (output or FigureOutput()).save(figure, path)
