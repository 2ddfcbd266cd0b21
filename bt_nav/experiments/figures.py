"""Figures of an experiment (PNG, matplotlib Agg): skip times against the model, skip rates, sample tracks."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from bt_nav.experiments.results import TrialOutcome
from bt_nav.experiments.summary import ConditionSummary
from bt_nav.patience import PatienceModel

_HORIZON_S = 240


def model_mean_quit_s(model: PatienceModel, horizon_s: int = 600) -> float:
    """Mean quit time of a never-reached waypoint under the model (paper mode)."""
    k, p = model.quit_time_pmf(horizon_s)
    return float(np.sum(k * p) / np.sum(p))


def _save(figure: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(figure)
    figure.savefig(path, dpi=110, bbox_inches="tight")
    return path


def skip_time_histograms(
    summaries: Mapping[str, ConditionSummary],
    models: Mapping[str, PatienceModel],
    paper_means_s: Mapping[str, float],
    path: Path,
) -> Path:
    """One panel per condition: simulated skip times (density) against the model's quit-time density."""
    keys = [key for key in summaries if key in models]
    figure = Figure(figsize=(4.2 * max(len(keys), 1), 3.4))
    for i, key in enumerate(keys):
        axes = figure.add_subplot(1, max(len(keys), 1), i + 1)
        times = np.asarray(summaries[key].skip_times_s)
        k, p = models[key].quit_time_pmf(_HORIZON_S)
        if times.size:
            axes.hist(
                times,
                bins=np.arange(0.5, _HORIZON_S + 1.5, 2.0).tolist(),
                density=True,
                color="#9ecae1",
                label=f"bt_nav skips (n={times.size})",
            )
            axes.axvline(
                float(times.mean()), color="#08519c", lw=1.2, label=f"bt_nav mean {times.mean():.1f} s"
            )
        axes.plot(k, p, color="#d95f02", lw=1.5, label="model p(quit at k)")
        if key in paper_means_s:
            axes.axvline(
                paper_means_s[key], color="black", ls="--", lw=1.0, label=f"paper {paper_means_s[key]:.0f} s"
            )
        axes.set_xlim(0, 160)
        axes.set_title(key)
        axes.set_xlabel("time on target at skip (s)")
        axes.set_ylabel("density")
        axes.legend(fontsize=7)
    return _save(figure, path)


def waypoint_skip_rates(summaries: Mapping[str, ConditionSummary], path: Path) -> Path:
    """Grouped bars: share of trials that skipped each waypoint, per condition."""
    figure = Figure(figsize=(7.5, 3.4))
    axes = figure.add_subplot(1, 1, 1)
    width = 0.8 / max(len(summaries), 1)
    for i, (key, summary) in enumerate(summaries.items()):
        rates = np.asarray(summary.skip_rate_by_waypoint)
        axes.bar(
            np.arange(1, rates.size + 1) + (i - (len(summaries) - 1) / 2) * width, rates, width, label=key
        )
    axes.set_xlabel("waypoint")
    axes.set_ylabel("skips per trial")
    axes.set_title("Where the robot gives up")
    axes.legend(fontsize=7)
    return _save(figure, path)


def sample_tracks(
    outcomes: Sequence[TrialOutcome], route_names: Mapping[str, str | None], folder: Path
) -> list[Path]:
    """The true track of each outcome that recorded one, on its world's map, with arrivals and skips."""
    from bt_nav.sim.render import MapEvent, render_world_png
    from bt_nav.sim.world import load_world

    paths = []
    for outcome in outcomes:
        if not outcome.track_east_m:
            continue
        spec = outcome.spec
        marks = [MapEvent(m.kind, m.east_m, m.north_m, f"WP{m.waypoint}") for m in outcome.marks]
        path = folder / f"track_{spec.condition}{spec.label}_rep{spec.repetition}_trial{spec.trial}.png"
        paths.append(
            render_world_png(
                load_world(spec.world),
                path,
                route_names.get(spec.condition),
                (outcome.track_east_m, outcome.track_north_m),
                marks,
                dpi=90,
            )
        )
    return paths
