"""The robot's data file (``bt_nav/worlds/robot.yaml``): the calibrated robot parameters, read and written.

The file holds the `RobotConfig` fields that `bt-nav experiment calibrate` fits (the paved speed scale and
the surfaces' loss scale) with a comment that says how they were fitted, and ``calibrated_on``, the route
set whose course times they were fitted on (a report calls those course times calibrated, not
predicted, only for a robot calibrated on the routes it drives); every other field keeps its
documented default. The simulator uses `default_robot` whenever no robot is given, so the shipped file is
what every trial drives with; ``robot_paper_spacing.yaml`` beside it would hold the calibration on the
paper-spacing routes, which `bt-nav experiment paper --routes paper` uses (not shipped: on those routes
the fit has no solution, docs/calibration.md).
"""

from __future__ import annotations

from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Literal

from pydantic import Field, ValidationError

from bt_nav.errors import ConfigError, LocatedProblem, WorldLoadError
from bt_nav.missions.located_validation import validate_located
from bt_nav.missions.yaml_source import read_source
from bt_nav.sim.robot import RobotConfig

DEFAULT_ROBOT_FILE = "robot.yaml"

RouteSet = Literal["lab", "paper"]
"""The route sets a robot can be calibrated on (`--routes`): the lab's recorded routes, or routes drawn
along the same sidewalks with the paper's waypoint spacing."""
ROBOT_FILES: dict[RouteSet, str] = {"lab": DEFAULT_ROBOT_FILE, "paper": "robot_paper_spacing.yaml"}
"""Each route set's robot data file: the course times it is calibrated on are driven on those routes."""


def robot_file(name: str = DEFAULT_ROBOT_FILE) -> Path:
    """A shipped robot data file (by default the one every trial drives with)."""
    return Path(str(resources.files("bt_nav") / "worlds" / name))


class RobotFile(RobotConfig):
    """A robot data file: robot parameters, and the route set they were calibrated on."""

    calibrated_on: RouteSet | None = Field(
        None,
        description="Route set (`--routes`) on whose course times `bt-nav experiment calibrate` fitted "
        "these values; None (remove it) for values set by hand.",
    )


def load_robot_config(path: Path) -> RobotConfig:
    """The robot parameters of a data file: its fields over `RobotConfig`'s defaults.

    Raises: as `load_robot_file`.
    """
    return RobotConfig.model_validate(load_robot_file(path).model_dump(exclude={"calibrated_on"}))


def load_robot_option(path: Path) -> RobotFile:
    """The robot data file a `--robot` option names, refused with the option's name when it is missing.

    Raises:
        ConfigError: No such file.
        WorldLoadError: As `load_robot_file` (located).
    """
    if not path.is_file():
        raise ConfigError(f"Expected `--robot` to be a robot data file, actually: no file '{path}'")
    return load_robot_file(path)


def load_robot_file(path: Path) -> RobotFile:
    """A robot data file: its parameters and the route set they were calibrated on.

    Raises:
        ConfigError: The file is missing.
        WorldLoadError: Malformed YAML, not a mapping, or a field unknown or out of range, located
            (``path:line:col: message``) by the reader mission and world files use.
    """
    if not path.is_file():
        raise ConfigError(f"Expected a robot data file, actually: '{path}' does not exist")
    doc = read_source(path, str(path), WorldLoadError)
    if not isinstance(doc.data, dict):
        raise WorldLoadError([LocatedProblem(doc.location(()), "expected a mapping of robot parameters")])
    problems: list[LocatedProblem] = []
    robot = validate_located(RobotFile, doc, problems)
    if robot is None:
        raise WorldLoadError(problems)
    return robot


@lru_cache(maxsize=1)
def default_robot() -> RobotConfig:
    """The shipped robot: `RobotConfig` with the calibrated values of ``bt_nav/worlds/robot.yaml``."""
    return load_robot_config(robot_file())


def write_robot_file(
    path: Path, values: dict[str, float], provenance: str, calibrated_on: RouteSet | None = None
) -> Path:
    """Write `values` (fitted on the `calibrated_on` routes, if given) after a comment block.

    `provenance` is the comment, one line per line. The values are checked against `RobotConfig`
    first, so a file this writes always loads.
    """
    try:
        RobotConfig(**values)
    except ValidationError as error:
        fields = ", ".join(f"`{item['loc'][0]}`: {item['msg']}" for item in error.errors() if item["loc"])
        raise ConfigError(f"{path}: not a valid robot: {fields}") from None
    header = "".join(f"# {line}\n" if line else "#\n" for line in provenance.splitlines())
    body = "".join(f"{name}: {value!r}\n" for name, value in values.items())
    if calibrated_on is not None:
        body += f"calibrated_on: {calibrated_on}\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(header + body, encoding="utf-8")
    return path
