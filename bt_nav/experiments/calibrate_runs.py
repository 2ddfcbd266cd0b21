"""`experiment calibrate --from-runs`: read the runs, fit them, write the robot file, and say what was found.

Every parameter the runs identify is reported as calibrated on them, with its interval; one they cannot
identify keeps its current value (the shipped robot's), and the report and the file's comment say why.
What the file then predicts (skips per trial against serotonin, course times) is a prediction.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from bt_nav.errors import ConfigError
from bt_nav.experiments.fit_runs import BOOTSTRAP_SEED, RESAMPLES, RunsFit, fit_runs
from bt_nav.experiments.run_reader import read_run
from bt_nav.sim.robot import RobotConfig, commanded_motion
from bt_nav.sim.robot_file import default_robot, write_robot_file
from bt_nav.sim.world import World, load_world

FAST_US = (1700, 1500)
"""The "fast" straight command, whose speed on paving the report gives."""
FAST_TURN_US = (1700, 1575)
"""The "fast" turn to the right, whose turn rate on paving the report gives."""
WRITTEN = ("speed_scale", "surface_loss_scale", "steering_mix")
"""The robot file's fields this fit sets (each fitted, or kept at the current value)."""
DIGITS = 4
"""Decimals written: far finer than any interval these fits give."""


def calibrate_from_runs(folders: Sequence[Path], world: str | None) -> tuple[RunsFit, tuple[str, ...]]:
    """Read and fit the runs in `folders`, each in `world` or else the world its run.json names.

    Returns:
        The fit, and the world of each run.

    Raises:
        ConfigError: No folders, a run folder missing a file or holding a malformed one, or a run with no
            world and none given.
    """
    if not folders:
        raise ConfigError("Expected at least one run folder after --from-runs, actually: none")
    runs = [read_run(folder) for folder in folders]
    names = []
    for run in runs:
        name = world or run.world
        if name is None:
            raise ConfigError(
                f"{run.folder}: its run.json names no world; pass the one it drove in: --world W"
            )
        names.append(name)
    worlds = [load_world(name) for name in names]
    return fit_runs(runs, worlds, default_robot()), tuple(names)


def _paved_class(world: World) -> int | None:
    return next((i for i, c in enumerate(world.terrain_classes) if c.speed_factor == 1.0), None)


def run_lines(fit: RunsFit, worlds: Sequence[str]) -> list[str]:
    """One line per run: how it ended, and what it gave the fit."""
    lines = []
    for run, pieces, world in zip(fit.runs, fit.pieces, worlds, strict=True):
        seconds: dict[str, float] = {}
        for stretch in pieces.stretches:
            seconds[stretch.surface.name] = seconds.get(stretch.surface.name, 0.0) + stretch.duration_s
        surfaces = ", ".join(f"{s:.0f} s on {name}" for name, s in seconds.items()) or "none on one surface"
        driver = "simulator" if run.driver == "sim" else "robot"
        pieces_text = f"{pieces.windows} straight commands ({surfaces}), {len(pieces.turns)} turns"
        lines.append(
            f"{run.folder}: {run.mission} on {world} ({driver}), {run.reason} after {run.elapsed_s:.0f} s; "
            f"{pieces.fixes} fixes, {pieces_text}"
        )
    return lines


def parameter_lines(fit: RunsFit, world: World) -> list[str]:
    """One line per parameter: calibrated with its interval and what identified it, or why not."""
    lines = []
    for fitted in fit.parameters:
        if fitted.estimate is None:
            kept = getattr(fit.robot, fitted.name, None)
            keeps = "" if kept is None else f"; keeps {kept:g}"
            lines.append(f"{fitted.name}: {fitted.basis}{keeps}")
            continue
        meaning = _meaning(fitted.name, fit.robot, world)
        lines.append(f"{fitted.name} {fitted.estimate.text(3)}: calibrated on {fitted.basis}{meaning}")
    return lines


def _meaning(name: str, robot: RobotConfig, world: World) -> str:
    """What a fitted value means on the ground."""
    paved = _paved_class(world)
    if name == "speed_scale":
        speed, _ = commanded_motion(np.array([FAST_US[0]]), np.array([FAST_US[1]]), robot)
        return f" (fast, {FAST_US[0]} µs, on paving: {float(speed[0]):.3f} m/s before slip)"
    if name == "steering_mix" and paved is not None:
        _, yaw = commanded_motion(np.array([FAST_TURN_US[0]]), np.array([FAST_TURN_US[1]]), robot)
        rate = math.degrees(float(yaw[0])) * world.terrain_classes[paved].turn_efficiency
        return f" (fast turn, {FAST_TURN_US[0]}/{FAST_TURN_US[1]} µs, on paving: {rate:.0f} °/s)"
    if name == "gps_scale":
        return " (the world's GPS error, not the robot's: not in the robot file; sweep --gps-scale takes it)"
    return ""


def write_fitted_robot(path: Path, fit: RunsFit, lines: Sequence[str], command: str) -> Path:
    """Write the fitted robot (`WRITTEN` fields) with a comment naming the runs, the method and the fit."""
    provenance = [
        "The simulated robot fitted on recorded runs (bt_nav.sim.robot_file; every other RobotConfig field",
        "keeps its documented default). Written by:",
        f"  {command}",
        f"from {len(fit.runs)} run(s): {', '.join(str(run.folder) for run in fit.runs)}.",
        "Method (docs/calibration.md#fitted-on-recorded-runs): the GPS track's straight stretches on one",
        "surface and its turns, against the simulator's speed and turn law; 95 % intervals from a block",
        f"bootstrap ({RESAMPLES} resamples, seed {BOOTSTRAP_SEED}). Calibrated on these runs, not predicted;",
        "a parameter they do not identify keeps the shipped robot's value:",
        *(f"  {line}" for line in lines),
        "Driven with this file, skips, course times and energy are predictions.",
    ]
    values = {name: round(float(getattr(fit.robot, name)), DIGITS) for name in WRITTEN}
    return write_robot_file(path, values, "\n".join(provenance))


def predict_commands(path: Path, worlds: Sequence[str]) -> list[str]:
    """The commands that predict patience with the fitted robot file."""
    sweeps = [
        f"bt-nav experiment sweep --serotonin 0:1:11 --world {w} --robot {path}"
        for w in dict.fromkeys(worlds)
    ]
    return [*sweeps, f"bt-nav experiment paper --robot {path}"]
