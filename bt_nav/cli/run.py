"""`bt-nav run MISSION.yaml`: a mission on the simulator (or the robot) with the live tree view and logs."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console

if TYPE_CHECKING:
    from bt_nav.runner import MissionResult


def run(
    mission_file: Annotated[Path, typer.Argument(help="Mission YAML file.", show_default=False)],
    world: Annotated[str | None, typer.Option(help="World name or folder (overrides the mission).")] = None,
    serotonin: Annotated[str | None, typer.Option(help="low, high or a level in [0, 1].")] = None,
    seed: Annotated[int | None, typer.Option(help="Trial seed (default 0).")] = None,
    speed: Annotated[
        str | None,
        typer.Option(help="Simulated speed: 1x, 10x, any Nx, or max (as fast as it goes; default)."),
    ] = None,
    driver: Annotated[
        str | None,
        typer.Option(help="sim (default), ioio (with --port and --phone/--gps) or mavlink (with --port)."),
    ] = None,
    hardware: Annotated[
        Path | None,
        typer.Option(help="Hardware file: the robot's motors and sensor sources (docs/hardware.md)."),
    ] = None,
    robot: Annotated[
        Path | None,
        typer.Option(
            help="The simulated robot's data file, as `experiment paper --robot` takes it (e.g. one "
            "`experiment calibrate --from-runs` fitted); the simulator only."
        ),
    ] = None,
    live: Annotated[
        bool | None, typer.Option("--live/--no-live", help="Live tree view on a terminal.")
    ] = None,
    out: Annotated[Path | None, typer.Option(help="Run folder (default: a new one under runs/).")] = None,
    rate_hz: Annotated[float | None, typer.Option(help="Control rate in Hz.")] = None,
    time_limit_s: Annotated[float | None, typer.Option(help="Mission time limit in clock seconds.")] = None,
    port: Annotated[
        str | None,
        typer.Option(help="IOIO serial URL (driver ioio) or autopilot connection (driver mavlink)."),
    ] = None,
    phone: Annotated[
        str | None, typer.Option(help="Phone bridge HOST:PORT to listen on (driver ioio).")
    ] = None,
    phone_token: Annotated[str | None, typer.Option(help="Phone bridge shared secret (driver ioio).")] = None,
    gps: Annotated[str | None, typer.Option(help="NMEA GPS URL (driver ioio).")] = None,
    link_grace_s: Annotated[
        float | None, typer.Option(help="Longest board link drop that pauses the mission (default 2 s).")
    ] = None,
    foxglove: Annotated[
        bool, typer.Option(help="Serve the live run on a Foxglove websocket (see docs/foxglove.md).")
    ] = False,
    foxglove_port: Annotated[int, typer.Option(help="Port of the Foxglove websocket (on 127.0.0.1).")] = 8765,
) -> None:
    """Run a mission; logs go to the run folder. Settings: mission file < BT_NAV_* environment < options.

    Exits 0 complete, 1 incomplete, 2 bad input, 3 link lost, 4 fault, 130/143 interrupted; the
    summary is written on every way out once the mission has started.
    """
    from bt_nav.cli.driver_log import driver_log_lines
    from bt_nav.cli.errors import exit_code_for
    from bt_nav.errors import BtNavError, MissionFault
    from bt_nav.missions.loader import load_mission
    from bt_nav.settings import resolve_settings
    from bt_nav.trial import TrialLog, default_run_dir, plan_trial, run_trial
    from bt_nav.view.live import LiveView
    from bt_nav.view.progress import MissionProgress

    settings = resolve_settings(
        world=world, serotonin=serotonin, seed=seed, speed=speed, driver=driver, hardware=hardware,
        robot=robot, live=live, out=out, rate_hz=rate_hz, time_limit_s=time_limit_s, port=port, phone=phone,
        phone_token=phone_token, gps=gps, link_grace_s=link_grace_s,
    )  # fmt: skip
    plan = plan_trial(load_mission(mission_file), settings)
    run_dir = settings.out or default_run_dir(plan)
    console = Console()
    live_sinks = []
    if foxglove:
        from bt_nav.logs.foxglove_live import FoxgloveSink

        live_sinks.append(FoxgloveSink(foxglove_port))
        console.print(f"Foxglove: open ws://127.0.0.1:{live_sinks[0].port}", markup=False, highlight=False)
    log = TrialLog(run_dir, plan, live_sinks)
    view: LiveView | MissionProgress
    if settings.live or not console.is_terminal:
        view = LiveView(console, plan.speedup)  # off a terminal: one plain line per event
    else:
        view = MissionProgress(console, len(plan.waypoints))
    summaries: list[dict[str, Any]] = []
    closing = [f"{plan.mission.name}: interrupted before the mission started; logs in {run_dir}"]

    def ended(result: MissionResult) -> None:
        """Write the summary and word the closing line, so the live view's last frame leaves room for it."""
        summaries.append(log.finish(result))
        closing[0] = closing_line(plan.mission.name, summaries[0], len(plan.waypoints), run_dir)
        if isinstance(view, LiveView):
            view.leave_room_for(closing[0])

    try:
        with view, driver_log_lines(console):
            result = run_trial(plan, (*log.observers, view), on_end=ended)
    except BtNavError as error:
        if not summaries:
            raise  # the mission never started: bad input
        raise MissionFault(f"{error} (summary in {run_dir})") from error
    except (KeyboardInterrupt, SystemExit):  # Ctrl-C, or SIGTERM unwinding as SystemExit(143)
        console.print(closing[0], markup=False, highlight=False, soft_wrap=True)
        raise  # the CLI exits 130 / 143
    finally:
        log.close()
    console.print(closing[0], markup=False, highlight=False, soft_wrap=True)
    if not result.complete:
        raise typer.Exit(code=exit_code_for(result.reason))


def closing_line(mission: str, summary: Mapping[str, Any], waypoints: int, run_dir: Path) -> str:
    """The run's one closing line: how it ended, after how long, the counts, distance, energy, the run folder.

    Args:
        mission: The mission's name.
        summary: The run's summary (`summary.json`'s fields).
        waypoints: Waypoints of the route.
        run_dir: The run folder.
    """
    return (
        f"{mission}: {summary['reason']} after {summary['elapsed_s']:.0f} s; reached {summary['reached']} "
        f"of {waypoints}, skipped {summary['skipped']}; driven {summary['distance_m']:.0f} m, "
        f"{summary['energy_j']:.0f} J; logs in {run_dir}"
    )


def register(app: typer.Typer) -> None:
    """Add `run` to the app."""
    app.command()(run)
