"""The online-learning curve: on-road share and route progress against trials (`bt-nav train online`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from bt_nav.figure_style import FigureOutput, paper_style, styled_figure
from bt_nav.training.online import OnlineTrial


def rolling_mean(values: Sequence[float], window: int) -> np.ndarray:
    """Mean of each value and the `window - 1` before it (fewer at the start)."""
    data = np.asarray(values, dtype=float)
    sums = np.cumsum(np.concatenate([[0.0], data]))
    counts = np.minimum(np.arange(1, data.size + 1), window)
    means: np.ndarray = (sums[1:] - sums[np.arange(1, data.size + 1) - counts]) / counts
    return means


def plot_learning_curve(
    history: Sequence[OnlineTrial], path: Path, window: int = 10, output: FigureOutput | None = None
) -> Path:
    """Draw each trial's on-road share and route progress, with their rolling means, against trials.

    Args:
        history: The trials, in order.
        path: Output file (its suffix is set to the output's format).
        window: Trials in the rolling mean.
        output: Format and dpi (default PNG at 150 dpi).

    Returns:
        The path written.
    """
    trials = [r.trial for r in history]
    panels = (
        ([100.0 * r.on_road_share for r in history], "on paving, % of distance"),
        ([r.route_progress_m for r in history], "route progress, m"),
    )
    with paper_style():
        figure = styled_figure(5.0, 4.0)
        axes = figure.subplots(2, 1, sharex=True)
        for ax, (values, label) in zip(axes, panels, strict=True):
            ax.plot(trials, values, ".", color="#9ecae1", markersize=3, label="trial")
            ax.plot(trials, rolling_mean(values, window), color="#08519c", label=f"mean of {window}")
            ax.set_ylabel(label)
        axes[0].legend(loc="lower right")
        axes[-1].set_xlabel("trial of online learning (from an untrained DQN)")
        return (output or FigureOutput()).save(figure, path)
