"""The robot's data file (``bt_nav/worlds/robot.yaml``): the calibrated robot parameters, read and written.

The file holds the `RobotConfig` fields that `bt-nav experiment calibrate` fits (the paved speed scale and
the surfaces' loss scale) with a comment that says how they were fitted; every other field keeps its
documented default. The simulator uses `default_robot` whenever no robot is given, so the shipped file is
what every trial drives with; ``robot_paper_spacing.yaml`` beside it holds the calibration on the
paper-spacing routes, which `bt-nav experiment paper --routes paper` uses.
"""

from __future__ import annotations

from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from bt_nav.errors import ConfigError, LocatedProblem, SourceLocation, WorldLoadError
from bt_nav.sim.robot import RobotConfig

DEFAULT_ROBOT_FILE = "robot.yaml"


def robot_file(name: str = DEFAULT_ROBOT_FILE) -> Path:
    """A shipped robot data file (by default the one every trial drives with)."""
    return Path(str(resources.files("bt_nav") / "worlds" / name))


def load_robot_config(path: Path) -> RobotConfig:
    """The robot parameters of a data file: its fields over `RobotConfig`'s defaults.

    Raises:
        ConfigError: The file is missing or is not a YAML mapping.
        WorldLoadError: A field is unknown or out of range (``path:line:col: message``).
    """
    if not path.is_file():
        raise ConfigError(f"Expected a robot data file, actually: '{path}' does not exist")
    text = path.read_text(encoding="utf-8")
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        data: Any = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ConfigError(f"{path}: not valid YAML: {error}") from None
    if not isinstance(data, dict) or not isinstance(node, yaml.MappingNode):
        raise ConfigError(f"{path}: Expected a mapping of robot parameters, actually: {type(data).__name__}")
    marks = {key.value: key.start_mark for key, _ in node.value if isinstance(key, yaml.ScalarNode)}
    try:
        return RobotConfig(**data)
    except ValidationError as error:
        problems = []
        for item in error.errors():
            field = str(item["loc"][0]) if item["loc"] else ""
            mark = marks.get(field)
            line, column = (mark.line + 1, mark.column + 1) if mark else (1, 1)
            problems.append(
                LocatedProblem(SourceLocation(str(path), line, column), f"`{field}`: {item['msg']}")
            )
        raise WorldLoadError(problems) from None


@lru_cache(maxsize=1)
def default_robot() -> RobotConfig:
    """The shipped robot: `RobotConfig` with the calibrated values of ``bt_nav/worlds/robot.yaml``."""
    return load_robot_config(robot_file())


def write_robot_file(path: Path, values: dict[str, float], provenance: str) -> Path:
    """Write the calibrated `values` to `path` after a comment block (`provenance`, one line per line).

    The values are checked against `RobotConfig` first, so a file this writes always loads.
    """
    try:
        RobotConfig(**values)
    except ValidationError as error:
        fields = ", ".join(f"`{item['loc'][0]}`: {item['msg']}" for item in error.errors() if item["loc"])
        raise ConfigError(f"{path}: not a valid robot: {fields}") from None
    header = "".join(f"# {line}\n" if line else "#\n" for line in provenance.splitlines())
    body = "".join(f"{name}: {value!r}\n" for name, value in values.items())
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(header + body, encoding="utf-8")
    return path
