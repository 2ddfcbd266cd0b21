"""`bt-nav replay` and `bt-nav plot wait|trial`: thin commands over bt_nav.view.replay and bt_nav.plots.

Both load inside the commands, so matplotlib is imported only by a command that draws.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console

from bt_nav.logs import EVENTS_FILE

if TYPE_CHECKING:
    from bt_nav.figure_style import FigureOutput


def _events_path(log: Path) -> Path:
    return log / EVENTS_FILE if log.is_dir() else log


def replay_command(
    log: Annotated[Path, typer.Argument(help="A run folder or its events.jsonl.")],
    speed: Annotated[str, typer.Option(help="Replay speed: 1x, 10x, ... or max (no waiting).")] = "1x",
    from_s: Annotated[float | None, typer.Option("--from", help="Start at this log time, seconds.")] = None,
) -> None:
    """Re-play a run's live view from its event log: space pauses, left/right arrows step, q quits."""
    from bt_nav.errors import ConfigError
    from bt_nav.settings import parse_speed
    from bt_nav.view.replay import replay

    if from_s is not None and not from_s >= 0.0:  # NaN too
        raise ConfigError(f"Expected `--from` to be a log time >= 0 s, actually: {from_s:g}")
    speedup = parse_speed(speed)
    replay(_events_path(log), math.inf if speedup is None else speedup, Console(), from_s)


plot_app = typer.Typer(help="Draw figures (PNG, PDF or SVG).", no_args_is_help=True)
FormatOption = Annotated[
    str | None, typer.Option("--format", help="png, pdf or svg (default: the --out suffix, else png).")
]
DpiOption = Annotated[int, typer.Option(help="Resolution in dots per inch.")]


def _output(out: Path, figure_format: str | None, dpi: int) -> FigureOutput:
    """The figure output for `--out`/`--format`/`--dpi`: an explicit format wins over the suffix."""
    from bt_nav.figure_style import FigureOutput

    return FigureOutput(figure_format or out.suffix.lstrip(".") or "png", dpi)


@plot_app.command("wait")
def plot_wait_command(
    out: Annotated[Path, typer.Option(help="Output file.")] = Path("p_wait.png"),
    figure_format: FormatOption = None,
    dpi: DpiOption = 150,
) -> None:
    """p(wait|t) for low and high serotonin, with the quit-time densities (the paper's Figure 3)."""
    from bt_nav import plots  # matplotlib loads only for the commands that draw

    typer.echo(str(plots.plot_wait(out, output=_output(out, figure_format, dpi))))


@plot_app.command("trial")
def plot_trial_command(
    run_dir: Annotated[Path, typer.Argument(help="A run folder written by `bt-nav run`.")],
    out: Annotated[Path | None, typer.Option(help="Output file (default: RUN_DIR/trial.<format>).")] = None,
    figure_format: FormatOption = None,
    dpi: DpiOption = 150,
) -> None:
    """The trial over its world map: waypoints, GPS track, arrivals and skips, park features in a legend."""
    from bt_nav import plots

    path = out or run_dir / "trial.png"
    typer.echo(str(plots.plot_trial(run_dir, path, _output(path, figure_format, dpi))))


def register(app: typer.Typer) -> None:
    """Add `replay` and the `plot` group to the bt-nav app."""
    app.command("replay")(replay_command)
    app.add_typer(plot_app, name="plot")
