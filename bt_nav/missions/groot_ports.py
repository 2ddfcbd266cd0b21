"""BehaviorTree.CPP v4's port conventions for the Groot2 exchange: value text and blackboard ports.

BehaviorTree.CPP reads a port's text by its type (`convertFromString`), except that any text that is
`{...}` once spaces are stripped names a blackboard entry (`TreeNode::isBlackboardPointer`) and text
that starts with `json:` is JSON (`convertFromJSON`). So parameters go out as `20.0`, `true`, `fast`;
a `{bb: /mission/state}` reference as `{/mission/state}`; lists, mappings, null (where it is not the
default) and text that would read as something else as `json:...`. A port with no value takes its
default, so a null that is the default is not written at all.

A node type's blackboard data flow (what its behaviours declare with `reads` / `writes`) becomes ports
of its model whose default is the key, `{/sensors/gps}`: input ports for keys read, output ports for
keys written, inout ports for both. BehaviorTree.CPP gives a port absent from a node its default, so
instances leave them out; bt_nav cannot remap them, so an import accepts them only at their key.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from functools import cache
from typing import Any, Literal

import py_trees
from pydantic import ValidationError

from bt_nav.errors import ConfigError
from bt_nav.missions.node_type import BlackboardRef, BuildContext, NodeKind, NodeType

JSON_PREFIX = "json:"
"""BehaviorTree.CPP's prefix of a JSON port value."""
_NOT_IN_PORT_NAMES = re.compile(r"[^A-Za-z0-9_]")

Direction = Literal["input_port", "output_port", "inout_port"]


class PortTextError(ValueError):
    """A port's text that is no bt_nav value (bad JSON after `json:`, `{...}` that is no blackboard key)."""


def port_text(value: object) -> str:
    """A parameter value as a port's text, in BehaviorTree.CPP's conventions (see the module)."""
    if isinstance(value, dict) and set(value) == {"bb"} and _is_key(value["bb"]):
        return "{" + str(value["bb"]) + "}"
    if isinstance(value, bool | int | float):
        return json.dumps(value)
    plain = isinstance(value, str) and not value.startswith(JSON_PREFIX) and _pointer(value) is None
    if plain and _plain(str(value)) == value:
        return str(value)
    return JSON_PREFIX + json.dumps(value, ensure_ascii=False)


def port_value(text: str) -> object:
    """A port's text back to a parameter value (the inverse of `port_text`).

    Raises:
        PortTextError: Bad JSON after `json:`, or `{...}` holding no blackboard key (JSON written the
            way bt_nav exported it before it followed BehaviorTree.CPP, for one).
    """
    if text.startswith(JSON_PREFIX):
        try:
            value: object = json.loads(text.removeprefix(JSON_PREFIX))
        except ValueError as error:
            raise PortTextError(f"invalid JSON after `{JSON_PREFIX}`: {error}") from None
        return value
    key = _pointer(text)
    if key is not None:
        if not _is_key(key):
            raise PortTextError(
                f"{text!r} names a blackboard entry in BehaviorTree.CPP, and {key!r} is no blackboard key"
                f" (/namespace/name); write JSON as {JSON_PREFIX}{{...}}"
            )
        return {"bb": key}
    return _plain(text)


def _is_key(text: object) -> bool:
    """True for an absolute blackboard key as a `BlackboardRef` takes it (/namespace/name)."""
    try:
        BlackboardRef(bb=text)  # type: ignore[arg-type]  # checked here
    except ValidationError:
        return False
    return True


def _pointer(text: str) -> str | None:
    """What `{...}` text names as BehaviorTree.CPP reads it (outer spaces stripped); None for other text."""
    stripped = text.strip(" ")
    return stripped[1:-1] if len(stripped) >= 3 and stripped[0] == "{" and stripped[-1] == "}" else None


def _plain(text: str) -> object:
    """Text as BehaviorTree.CPP's typed ports read it: a number or boolean where it is one, else the text."""
    try:
        value = json.loads(text)
    except ValueError:
        return text
    return value if isinstance(value, bool | int | float) else text


@dataclass(frozen=True)
class BlackboardPort:
    """A blackboard key a node type's behaviours declare, as a port of its TreeNodesModel entry.

    Args:
        name: The port's name (the key without its slashes, which port names may not hold).
        key: The absolute blackboard key.
        direction: `input_port` (read), `output_port` (written) or `inout_port` (both).
    """

    name: str
    key: str
    direction: Direction

    @property
    def text(self) -> str:
        """The port's default and only accepted value: the key as a blackboard entry, `{/sensors/gps}`."""
        return "{" + self.key + "}"


@cache
def blackboard_ports(node_type: NodeType[Any]) -> tuple[BlackboardPort, ...]:
    """The keys a node type's behaviours declare, from one built with the default parameters.

    A type whose parameters have no defaults (py_trees' composites, `timeout`) cannot be built so, and
    declares none; bt_nav's own such types use no blackboard keys.

    Raises:
        ConfigError: A key's port name is one of the type's parameters.
    """
    try:
        params = node_type.params()
    except ValidationError:
        return ()
    children = [] if node_type.kind is NodeKind.LEAF else [py_trees.behaviours.Dummy(name="probe child")]
    root = node_type.build(params, node_type.default_name, children, BuildContext())
    read: set[str] = set()
    written: set[str] = set()
    for node in root.iterate():
        for client in node.blackboards if node not in children else ():
            read |= client.read
            written |= client.write | client.exclusive
            client.unregister(clear=False)  # a probe: leave no client behind on the blackboard
    ports = tuple(_port(key, key in read, key in written) for key in sorted(read | written))
    clash = [port.name for port in ports if port.name in node_type.params.model_fields]
    if clash:
        raise ConfigError(f"node type '{node_type.name}': blackboard port '{clash[0]}' is also a parameter")
    return ports


def _port(key: str, read: bool, written: bool) -> BlackboardPort:
    name = _NOT_IN_PORT_NAMES.sub("_", key.strip("/"))
    name = name if name[:1].isalpha() else f"bb_{name}"
    direction: Direction = "inout_port" if read and written else "output_port" if written else "input_port"
    return BlackboardPort(name, key, direction)
