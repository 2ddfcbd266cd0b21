"""The node types a mission file may name: type name -> (parameter model, builder, kind).

Nothing outside the registry can be built from a file: there is no module path in the format. Other
packages add node types through the entry-point group `bt_nav.behaviours`; each entry point names a
function `register(registry: Registry) -> None`. Registering a name twice raises. What an entry is
lives in `bt_nav.missions.node_type` (re-exported here); bt_nav's own in `bt_nav.missions.builtin_types`.
"""

from __future__ import annotations

import importlib.metadata
import re
from collections.abc import Iterator
from functools import lru_cache
from typing import Any

from bt_nav.errors import ConfigError, did_you_mean
from bt_nav.missions.builtin_types import NoParams, builtin_types
from bt_nav.missions.node_type import BlackboardRef, BuildContext, NodeKind, NodeType, Params, leaf_type

__all__ = [
    "ENTRY_POINT_GROUP",
    "SUBTREE",
    "BlackboardRef",
    "BuildContext",
    "NoParams",
    "NodeKind",
    "NodeType",
    "Params",
    "Registry",
    "builtin_registry",
    "default_registry",
    "leaf_type",
    "register_entry_points",
]

ENTRY_POINT_GROUP = "bt_nav.behaviours"
"""Entry-point group through which other packages register node types."""
SUBTREE = "subtree"
"""The reserved type name of an include; the loader handles it, the registry refuses it."""

_TYPE_NAME = re.compile(r"[a-z][a-z0-9_]*")


class Registry:
    """Node types by name; registering a name twice raises `ConfigError`."""

    def __init__(self) -> None:
        self._types: dict[str, NodeType[Any]] = {}

    def register(self, node_type: NodeType[Any]) -> None:
        """Add a node type.

        Raises:
            ConfigError: The name is taken, reserved, or not lower snake case.
        """
        name = node_type.name
        if not _TYPE_NAME.fullmatch(name):
            raise ConfigError(f"Expected a lower_snake_case node type name, actually: '{name}'")
        if name == SUBTREE or name in self._types:
            raise ConfigError(f"node type '{name}' is already registered")
        self._types[name] = node_type

    def get(self, name: str) -> NodeType[Any] | None:
        """The node type called `name`, or None."""
        return self._types.get(name)

    def names(self) -> tuple[str, ...]:
        """All registered names and `subtree`, sorted."""
        return tuple(sorted([*self._types, SUBTREE]))

    def suggest(self, name: str) -> str:
        """A ` (did you mean 'x'?)` hint for a misspelt name, or an empty string."""
        return did_you_mean(name, self.names())

    def __iter__(self) -> Iterator[NodeType[Any]]:
        return iter(self._types[name] for name in sorted(self._types))

    def __len__(self) -> int:
        return len(self._types)


def builtin_registry() -> Registry:
    """A registry of bt_nav's own node types only."""
    registry = Registry()
    for node_type in builtin_types():
        registry.register(node_type)
    return registry


def register_entry_points(registry: Registry) -> None:
    """Let every installed package in the `bt_nav.behaviours` entry-point group add its node types.

    Raises:
        ConfigError: A plugin failed to load or to register (a duplicate name, for instance).
    """
    for entry_point in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        try:
            register = entry_point.load()
            register(registry)
        except ConfigError as error:
            raise ConfigError(
                f"behaviour plugin '{entry_point.name}' ({entry_point.value}): {error}"
            ) from error
        except Exception as error:
            message = f"behaviour plugin '{entry_point.name}' ({entry_point.value}) failed: {error!r}"
            raise ConfigError(message) from error


@lru_cache(maxsize=1)
def default_registry() -> Registry:
    """bt_nav's node types plus those of installed plugins (read once per process)."""
    registry = builtin_registry()
    register_entry_points(registry)
    return registry
