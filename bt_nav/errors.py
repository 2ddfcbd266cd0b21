"""The bt_nav error hierarchy: every fault a user can cause or meet is one of these.

The CLI translates them once, at its boundary, into one plain line per problem and a non-zero exit.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pydantic import ValidationError


def did_you_mean(name: str, known: Sequence[str]) -> str:
    """A ` (did you mean 'x'?)` hint from difflib, or an empty string when nothing is close."""
    close = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


class BtNavError(Exception):
    """Base of every error bt_nav raises on purpose."""


class ConfigError(BtNavError):
    """A parameter or configuration value is invalid; the message names the field and the value."""

    @classmethod
    def from_validation(cls, error: ValidationError, section: str) -> ConfigError:
        """One ``section.field: message (got value)`` per problem of a pydantic error, joined by ``; ``."""
        problems = []
        for item in error.errors():
            field = ".".join(str(part) for part in item["loc"])
            message = str(item["msg"]).removeprefix("Value error, ")
            problems.append(f"{section}.{field}: {message} (got {item.get('input')!r})")
        return cls("; ".join(problems))


@dataclass(frozen=True, slots=True)
class SourceLocation:
    """A place in a source file, 1-based, as editors and compilers print it."""

    path: str
    line: int
    column: int

    def __str__(self) -> str:
        return f"{self.path}:{self.line}:{self.column}"


@dataclass(frozen=True, slots=True)
class LocatedProblem:
    """One problem found in a file, with where it is."""

    location: SourceLocation
    message: str

    def __str__(self) -> str:
        return f"{self.location}: {self.message}"


class FileLoadError(BtNavError):
    """A user file (mission, world) has one or more problems; all of them are carried at once."""

    def __init__(self, problems: Sequence[LocatedProblem]) -> None:
        self.problems = tuple(problems)
        super().__init__("\n".join(str(p) for p in self.problems))

    def __reduce__(self) -> tuple[type[FileLoadError], tuple[tuple[LocatedProblem, ...]]]:
        """Pickle by problems, so the error crosses process boundaries (experiment workers) intact."""
        return type(self), (self.problems,)


class TreeLoadError(FileLoadError):
    """A mission/tree file is malformed or invalid."""


class WorldLoadError(FileLoadError):
    """A simulator world file is malformed or invalid."""


class HardwareLoadError(FileLoadError):
    """A hardware file (a robot's motors and sensor sources) is malformed or invalid."""


class MapLoadError(FileLoadError):
    """A map file that `bt-nav world` reads (OpenStreetMap XML or PBF, GPX) is malformed or unreadable."""


class DriverError(BtNavError):
    """A driver (serial link, sensor bridge, simulator) failed; the message names the port or device."""


class DriverTimeout(DriverError):
    """A request to a device got no answer in time; the message names the command."""


class ArmingRefused(DriverError):
    """An autopilot refused to arm at mission start; the message gives its reason. No command was sent."""


class LinkDown(DriverError):
    """A device's link is down and being re-established; the control loop pauses rather than ends."""


class MissionFault(BtNavError):
    """A mission that had started ended on a fault (a behaviour or a driver raised); the CLI exits 4."""


class BehaviourError(BtNavError):
    """A behaviour raised while the tree was ticking; the message names the behaviour."""

    def __init__(self, behaviour_name: str, cause: BaseException) -> None:
        self.behaviour_name = behaviour_name
        self.cause = cause
        super().__init__(f"behaviour '{behaviour_name}' raised {type(cause).__name__}: {cause}")

    def __reduce__(self) -> tuple[type[BehaviourError], tuple[str, BaseException]]:
        """Pickle by name and cause, so the error crosses process boundaries intact."""
        return type(self), (self.behaviour_name, self.cause)
