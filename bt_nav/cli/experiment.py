"""`bt-nav experiment paper|calibrate|sweep|sensitivity`: the paper's protocol, its calibration, sweeps."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import typer
from rich.console import Console

from bt_nav.errors import ConfigError

BackendOption = Annotated[
    str, typer.Option(help="local (worker processes) or ray (a Ray cluster; pip install 'bt_nav\\[ray]').")
]
WorkersOption = Annotated[int | None, typer.Option(help="Worker processes (default: one per CPU core).")]
TreesOption = Annotated[Path, typer.Option(help="Folder holding the mission files.")]
FormatOption = Annotated[str, typer.Option("--format", help="Figure format: png, pdf or svg.")]
DpiOption = Annotated[int, typer.Option(help="Figure resolution, dots per inch.")]
RoutesOption = Annotated[
    str,
    typer.Option(
        help="lab: the waypoints the lab's app drove (22-47 m apart, the default); paper: the paper's "
        "50-60 m spacing drawn along the same sidewalks (with the robot calibrated on them)."
    ),
]
ResumeOption = Annotated[
    bool, typer.Option(help="Keep the trials already stored in the output folder; run only the rest.")
]

experiment_app = typer.Typer(
    name="experiment", help="Reproduce the paper's experiments and sweep beyond them.", no_args_is_help=True
)


def _backend(text: str) -> Literal["local", "ray"]:
    if text == "local":
        return "local"
    if text == "ray":
        return "ray"
    raise ConfigError(f"Expected `--backend` to be 'local' or 'ray', actually: {text!r}")


@experiment_app.command("paper")
def paper(
    seeds: Annotated[int, typer.Option(min=1, help="Repetitions of each condition's set of trials.")] = 100,
    workers: WorkersOption = None,
    backend: BackendOption = "local",
    out: Annotated[Path, typer.Option(help="Output folder for report.md, trials.csv and figures.")] = Path(
        "experiments/paper"
    ),
    trees: TreesOption = Path("trees"),
    time_limit_s: Annotated[float | None, typer.Option(help="Mission time limit in clock seconds.")] = None,
    figure_format: FormatOption = "png",
    dpi: DpiOption = 150,
    resume: ResumeOption = False,
    routes: RoutesOption = "lab",
    robot: Annotated[
        Path | None,
        typer.Option(
            help="Robot data file to drive with (default: the one calibrated on --routes); a robot fitted "
            "on other routes makes its course times predictions."
        ),
    ] = None,
) -> None:
    """Run the paper's protocol (Encinitas 6+6 trials, Aldrich 4, road following if present) over N seeds."""
    from bt_nav.experiments.paper import run_paper
    from bt_nav.experiments.protocol import Overrides, calibrated_on, on_routes
    from bt_nav.figure_style import FigureOutput

    figures = FigureOutput(figure_format, dpi)
    changes = on_routes(routes, Overrides(time_limit_s=time_limit_s), robot)
    result = run_paper(
        seeds, out, workers, _backend(backend), trees, changes, figure_output=figures, resume=resume,
        calibrated=calibrated_on(routes, robot),
    )  # fmt: skip
    Console().print(
        f"{len(result.outcomes)} trials in {result.wall_s:.1f} s; report in {out / 'report.md'}",
        markup=False,
        highlight=False,
    )


FITS_COURSES = ("seeds", "workers", "backend", "trees", "tolerance", "routes")
"""`calibrate`'s options of the fit to the paper's course times, which `--from-runs` does not run."""


@experiment_app.command("calibrate")
def calibrate(
    ctx: typer.Context,
    run_dirs: Annotated[
        list[Path] | None, typer.Argument(help="Run folders to fit (with --from-runs).", show_default=False)
    ] = None,
    from_runs: Annotated[
        bool,
        typer.Option(
            "--from-runs",
            help="Fit the robot on the run folders given (your own robot's runs) instead of the paper's "
            "course times: its paved speed, surface loss and turn rate where they identify them.",
        ),
    ] = False,
    world: Annotated[
        str | None, typer.Option(help="The world the runs were driven in (default: each run's own).")
    ] = None,
    seeds: Annotated[
        int,
        typer.Option(
            min=2, help="Road-following trials, and sets of the 4 Aldrich high-5-HT trials, per evaluation."
        ),
    ] = 10,
    workers: WorkersOption = None,
    backend: BackendOption = "local",
    out: Annotated[
        Path | None,
        typer.Option(
            help="Robot data file to write (default: the route set's shipped file in bt_nav/worlds; with "
            "--from-runs, robot_from_runs.yaml)."
        ),
    ] = None,
    trees: TreesOption = Path("trees"),
    tolerance: Annotated[
        float, typer.Option(min=1e-6, help="Stop when each fitted parameter is known to within this.")
    ] = 1e-2,
    routes: RoutesOption = "lab",
) -> None:
    """Fit the paved speed (road following's 6:40) and the surfaces' speed loss (the shortcut runs' 6:01).

    With --from-runs RUN_DIR...: fit the robot on recorded runs instead (docs/calibration.md).
    """
    if from_runs:
        sources = {f"--{name}": ctx.get_parameter_source(name) for name in FITS_COURSES}
        given = [flag for flag, source in sources.items() if getattr(source, "name", "") == "COMMANDLINE"]
        if given:
            raise ConfigError(f"--from-runs fits recorded runs: {', '.join(given)} set the course-time fit")
        _calibrate_from_runs(run_dirs or [], world, out or Path("robot_from_runs.yaml"))
        return
    if run_dirs or world is not None:
        raise ConfigError("run folders and --world are for `calibrate --from-runs RUN_DIR...`")
    from bt_nav.experiments.calibrate import SCALE_TOLERANCE, write_calibration
    from bt_nav.experiments.calibrate import calibrate as run_calibration
    from bt_nav.experiments.protocol import route_set
    from bt_nav.sim.robot_file import ROBOT_FILES, robot_file

    chosen = route_set(routes)  # before the long fit, so a bad name stops at once
    console = Console()

    def show(values: dict[str, float], condition: str, course_s: float) -> None:
        shown = ", ".join(f"{name} {value:.4f}" for name, value in values.items())
        console.print(f"{shown}: {condition} mean course time {course_s:.1f} s", markup=False)

    result = run_calibration(
        seeds, workers, _backend(backend), trees, chosen, on_evaluation=show, tolerance=tolerance
    )
    command = f"bt-nav experiment calibrate --seeds {seeds} --routes {routes}"
    if tolerance != SCALE_TOLERANCE:
        command += f" --tolerance {tolerance:g}"
    path = write_calibration(out or robot_file(ROBOT_FILES[chosen]), result, command)
    fitted = ", ".join(
        f"{fit.course.parameter} {fit.value} ({fit.course.condition.key} {fit.time_s.mean:.1f} s over "
        f"{fit.time_s.n} trials)"
        for fit in result.fits
    )
    console.print(f"{fitted} written to {path}", markup=False, highlight=False)


def _calibrate_from_runs(run_dirs: list[Path], world: str | None, out: Path) -> None:
    """`calibrate --from-runs`: fit, print what was found, write the robot file and how to predict with it."""
    from bt_nav.experiments.calibrate_runs import (
        calibrate_from_runs,
        parameter_lines,
        predict_commands,
        run_lines,
        write_fitted_robot,
    )
    from bt_nav.sim.world import load_world

    fit, worlds = calibrate_from_runs(run_dirs, world)
    console = Console()
    lines = parameter_lines(fit, load_world(worlds[0]))
    for line in (*run_lines(fit, worlds), *lines):
        console.print(line, markup=False, highlight=False, soft_wrap=True)
    given_world = [] if world is None else ["--world", world]
    words = ["bt-nav experiment calibrate --from-runs", *map(str, run_dirs), *given_world, "--out", str(out)]
    path = write_fitted_robot(out, fit, lines, " ".join(words))
    console.print(f"robot written to {path}; predict patience with it:", markup=False, highlight=False)
    for predict in predict_commands(path, worlds):
        console.print(f"  {predict}", markup=False, highlight=False, soft_wrap=True)


@experiment_app.command("sweep")
def sweep(
    world: Annotated[str, typer.Option(help="aldrich or encinitas.")] = "aldrich",
    serotonin: Annotated[
        str | None, typer.Option(help="Sweep the serotonin level: start:stop:count.")
    ] = None,
    arrival_radius: Annotated[str | None, typer.Option(help="Sweep the arrival radius (m).")] = None,
    gps_scale: Annotated[str | None, typer.Option(help="Sweep a factor on the world's GPS error.")] = None,
    spacing: Annotated[str | None, typer.Option(help="Sweep the waypoint spacing (m).")] = None,
    speed_scale: Annotated[
        str | None, typer.Option(help="Sweep the robot's speed scale (the calibrated one is in robot.yaml).")
    ] = None,
    surface_loss_scale: Annotated[
        str | None, typer.Option(help="Sweep the scale on the surfaces' speed loss (calibrated: robot.yaml).")
    ] = None,
    seeds: Annotated[int, typer.Option(min=1, help="Trials per swept value.")] = 100,
    workers: WorkersOption = None,
    backend: BackendOption = "local",
    out: Annotated[
        Path | None, typer.Option(help="Output folder (default experiments/sweep-<param>).")
    ] = None,
    trees: TreesOption = Path("trees"),
    figure_format: FormatOption = "png",
    dpi: DpiOption = 150,
    resume: ResumeOption = False,
    robot: Annotated[
        Path | None,
        typer.Option(help="Robot data file to drive with (default: the shipped bt_nav/worlds/robot.yaml)."),
    ] = None,
) -> None:
    """Vary one parameter: --serotonin, --arrival-radius, --gps-scale, --spacing, --speed-scale, ..."""
    from bt_nav.experiments.protocol import on_routes
    from bt_nav.experiments.sweep import Parameter, parse_range, run_sweep
    from bt_nav.figure_style import FigureOutput

    options: tuple[tuple[Parameter, str | None], ...] = (
        ("serotonin", serotonin),
        ("arrival_radius_m", arrival_radius),
        ("gps_scale", gps_scale),
        ("spacing_m", spacing),
        ("speed_scale", speed_scale),
        ("surface_loss_scale", surface_loss_scale),
    )
    given = [(name, text) for name, text in options if text is not None]
    if len(given) != 1:
        raise ConfigError(
            "give exactly one of --serotonin, --arrival-radius, --gps-scale, --spacing, --speed-scale, "
            "--surface-loss-scale (start:stop:count)"
        )
    parameter, text = given[0]
    folder = out or Path(f"experiments/sweep-{parameter}")
    figures = FigureOutput(figure_format, dpi)
    base = on_routes("lab", robot=robot)
    result = run_sweep(world, parameter, parse_range(text), seeds, folder, workers, _backend(backend), trees,
                       base=base, figure_output=figures, resume=resume)  # fmt: skip
    Console().print(
        f"{len(result.outcomes)} trials; curves in {figures.path(folder / 'sweep')}, "
        f"table in {folder / 'sweep.csv'}",
        markup=False,
        highlight=False,
    )


@experiment_app.command("sensitivity")
def sensitivity(
    speed_scale: Annotated[str | None, typer.Option(help="Speed scales: start:stop:count or a list.")] = None,
    surface_loss_scale: Annotated[
        str | None, typer.Option(help="Scales on the surfaces' speed loss: start:stop:count or a list.")
    ] = None,
    gps_scale: Annotated[
        str | None, typer.Option(help="GPS error scales: start:stop:count or a list.")
    ] = None,
    seeds: Annotated[int, typer.Option(min=1, help="Sets of 6 Encinitas trials per value and level.")] = 10,
    workers: WorkersOption = None,
    backend: BackendOption = "local",
    out: Annotated[Path, typer.Option(help="Output folder.")] = Path("experiments/sensitivity"),
    trees: TreesOption = Path("trees"),
) -> None:
    """Encinitas skips per 6 trials against the speeds and/or the GPS error, with the paper's ranges."""
    from bt_nav.experiments.sensitivity import Knob, run_sensitivity
    from bt_nav.experiments.sweep import parse_range

    given: dict[Knob, str | None] = {
        "speed_scale": speed_scale, "surface_loss_scale": surface_loss_scale, "gps_scale": gps_scale
    }  # fmt: skip
    knobs = {knob: parse_range(text) for knob, text in given.items() if text is not None}
    if not knobs:
        raise ConfigError("give --speed-scale, --surface-loss-scale and/or --gps-scale (start:stop:count)")
    _, files = run_sensitivity(knobs, seeds, out, workers, _backend(backend), trees)
    Console().print(f"figure in {files[1]}, table in {files[0]}", markup=False, highlight=False)


def register(app: typer.Typer) -> None:
    """Add the `experiment` command group to the bt-nav app."""
    app.add_typer(experiment_app)
