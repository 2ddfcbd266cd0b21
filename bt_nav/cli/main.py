"""Entry point of `bt-nav`: builds the Typer app and turns bt_nav errors into plain lines and exit 2."""

from __future__ import annotations

import signal
import sys
import types
from typing import Annotated

import typer

from bt_nav import __version__
from bt_nav.cli import doctor, experiment, mavlink_sim, phone_sim, run, train, tree, view_commands, world
from bt_nav.cli.errors import ExitCode, report_error
from bt_nav.cli.help import use_help_classes
from bt_nav.errors import BtNavError, MissionFault

app = typer.Typer(
    name="bt-nav",
    help="Behaviour-tree GPS navigation with neuromodulated patience.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"bt-nav {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Print the version."),
    ] = False,
) -> None:
    """Behaviour-tree GPS navigation with neuromodulated patience."""


for command_group in (run, tree, view_commands, experiment, train, doctor, phone_sim, mavlink_sim, world):
    command_group.register(app)
use_help_classes(app)


def _exit_on_sigterm(signum: int, frame: types.FrameType | None) -> None:
    """SIGTERM unwinds like Ctrl-C, so every `finally` runs: the motors stop and the logs close."""
    raise SystemExit(128 + signum)


def main() -> None:
    """Run the CLI; a bt_nav error prints plainly and exits 2, never with a traceback."""
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    try:
        app()
    except MissionFault as error:
        report_error(error)
        sys.exit(ExitCode.FAULT)
    except BtNavError as error:
        report_error(error)
        sys.exit(ExitCode.BAD_INPUT)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        sys.exit(ExitCode.INTERRUPTED)
