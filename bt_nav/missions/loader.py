"""Load a mission file into a validated `Mission`, reporting every problem of every file at once.

```
trees/x.yaml:12:7: unknown node type 'go_to_wayponit' (did you mean 'go_to_waypoint'?)
```
The steps: read each file safely (`yaml_source`), validate its sections (`schema`), walk the tree node
by node against the registry (shape, parameters, blackboard references, includes), then check that
node names are unique. Problems are collected, not raised one by one; `TreeLoadError` carries them all.
"""

from __future__ import annotations

import dataclasses
import importlib
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import py_trees
import yaml
from pydantic import BaseModel, ValidationError

from bt_nav.blackboard.command import PulseMap
from bt_nav.blackboard.mission import Waypoint
from bt_nav.errors import (
    ConfigError,
    LocatedProblem,
    SourceLocation,
    TreeLoadError,
    WorldLoadError,
    did_you_mean,
)
from bt_nav.missions.located_validation import (
    DataPath,
    Subject,
    doc_path,
    dotted,
    item_problem,
    short,
    value_at,
)
from bt_nav.missions.registry import (
    SUBTREE,
    BlackboardRef,
    BuildContext,
    NodeKind,
    NodeType,
    Registry,
    default_registry,
)
from bt_nav.missions.schema import MissionHeader, NodeSpec, SubtreeHeader, WaypointSpec
from bt_nav.missions.yaml_source import SourceDocument, plain_value, read_source, yaml11_trap
from bt_nav.patience import PatienceModel

Behaviour = py_trees.behaviour.Behaviour
M = TypeVar("M", bound=BaseModel)
_BLACKBOARD_KEY = re.compile(r"(/[A-Za-z_][A-Za-z0-9_]*)+")
_STRUCTURE_KEYS = frozenset({"type", "name", "children", "child"})
_SUBTREE_KEYS = ("file", "name", "type")
_TOP_LEVEL = "a mapping: a mission (`mission`, `route`, `tree`, ...) or a subtree (`tree`)"
_TOO_LONG_OR_SHORT = frozenset({"too_short", "too_long"})


@dataclass(frozen=True)
class Mission:
    """A validated mission: what to visit, how patient to be, how to run, and the tree.

    Args:
        name: The mission's name.
        description: What it does.
        source: The file it was loaded from.
        world: The world it is meant for (``encinitas``, ``aldrich``), if any.
        route_name: The world route it follows, when the route comes from the world.
        waypoints: The inline route (None when `route_name` is used).
        patience: The patience model of its `patience_timeout` nodes.
        rate_hz: Control steps per clock second.
        time_limit_s: Clock seconds after which the mission ends.
        pulses: The robot's RC pulse map.
        tree_spec: The validated tree, with source locations.
    """

    name: str
    description: str
    source: Path
    world: str | None
    route_name: str | None
    waypoints: tuple[Waypoint, ...] | None
    patience: PatienceModel
    rate_hz: float
    time_limit_s: float
    pulses: PulseMap
    tree_spec: NodeSpec

    def build_tree(self) -> Behaviour:
        """Fresh behaviours for the mission's tree (each call builds a new tree)."""
        return self.tree_spec.build(BuildContext(self.patience, self.pulses))


def load_mission(path: str | Path, root: Path | None = None, registry: Registry | None = None) -> Mission:
    """Load and validate a mission file and the subtree files it includes.

    Args:
        path: The mission file.
        root: The trees' root folder, which includes may not leave (default: the file's folder).
        registry: The node types allowed (default: bt_nav's and installed plugins').

    Returns:
        The mission.

    Raises:
        TreeLoadError: One located problem per fault, over all files.
    """
    session = _Session(Path(path), root, registry or default_registry())
    header, spec = session.load_top(MissionHeader)
    if header is None or spec is None:
        raise TreeLoadError(session.problems)
    return _mission(Path(path), header, spec)


def load_tree(
    path: str | Path,
    root: Path | None = None,
    registry: Registry | None = None,
    document: SourceDocument | None = None,
) -> NodeSpec:
    """Load the tree of a subtree file, or of a mission file (then validating the whole mission).

    Args:
        path: A subtree file (`tree:`, optional `description:`) or a mission file (has `mission:`).
        root: The trees' root folder (default: the file's folder).
        registry: The node types allowed (default: bt_nav's and installed plugins').
        document: The file already read into plain data (another format, such as Groot2 XML); None: read
            `path` as YAML.

    Returns:
        The validated tree.

    Raises:
        TreeLoadError: One located problem per fault, over all files.
    """
    session = _Session(Path(path), root, registry or default_registry(), document)
    header_model: type[BaseModel] = MissionHeader if session.top_is_mission() else SubtreeHeader
    header, spec = session.load_top(header_model)
    if header is None or spec is None:
        raise TreeLoadError(session.problems)
    return spec


def dump_tree(spec: NodeSpec) -> str:
    """A subtree file (`tree:` ...) holding `spec`, which loads back to the same structure."""
    return yaml.dump({"tree": spec.to_data()}, Dumper=_Dumper, sort_keys=False, allow_unicode=True)


def tree_signature(root: Behaviour) -> list[tuple[int, str, str]]:
    """(depth, class name, node name) of every node, parents first: a tree's structure for comparisons."""
    signature: list[tuple[int, str, str]] = []
    pending: list[tuple[int, Behaviour]] = [(0, root)]
    while pending:
        depth, node = pending.pop()
        signature.append((depth, type(node).__name__, node.name))
        pending.extend((depth + 1, child) for child in reversed(node.children))
    return signature


class _Dumper(yaml.SafeDumper):
    """Quotes every string that a plain scalar would misread (as a number, boolean, or YAML 1.1 trap)."""

    def represent_str(self, data: str) -> yaml.ScalarNode:
        """Write `data` plain when it reads back as itself, else double-quoted."""
        if yaml11_trap(data) is None and plain_value(data) == data:
            return super().represent_str(data)
        return self.represent_scalar("tag:yaml.org,2002:str", data, style='"')


_Dumper.add_representer(str, _Dumper.represent_str)


def _mission(source: Path, header: MissionHeader, spec: NodeSpec) -> Mission:
    route = header.route
    waypoints = None
    if route.waypoints is not None:
        names = _waypoint_names(route.waypoints)
        waypoints = tuple(
            Waypoint(w.lat_deg, w.lon_deg, n) for w, n in zip(route.waypoints, names, strict=True)
        )
    return Mission(
        name=header.mission.name,
        description=header.mission.description,
        source=source,
        world=header.world,
        route_name=route.world_route,
        waypoints=waypoints,
        patience=header.patience.model(),
        rate_hz=header.control.rate_hz,
        time_limit_s=header.control.time_limit_s,
        pulses=header.robot.pulses,
        tree_spec=spec,
    )


# --------------------------------------------------------------------------------------------------
# one load: the files read so far and the problems found in them


class _Session:
    """The state of one load: the root, the files being read (for cycles), and the problems."""

    def __init__(
        self, top: Path, root: Path | None, registry: Registry, top_doc: SourceDocument | None = None
    ) -> None:
        self.top = top
        self.root = _resolve(root or top.parent) or (root or top.parent).absolute()
        self.registry = registry
        self.problems: list[LocatedProblem] = []
        self.open_files: list[Path] = []
        self._top_doc = top_doc
        self._top_read = top_doc is not None

    def add(self, location: SourceLocation, message: str) -> None:
        self.problems.append(LocatedProblem(location, message))

    def read(self, path: Path, display_path: str) -> SourceDocument | None:
        try:
            return read_source(path, display_path)
        except TreeLoadError as error:
            self.problems.extend(error.problems)
            return None

    def top_document(self) -> SourceDocument | None:
        if not self._top_read:
            self._top_doc, self._top_read = self.read(self.top, str(self.top)), True
        return self._top_doc

    def top_is_mission(self) -> bool:
        doc = self.top_document()
        return doc is not None and isinstance(doc.data, dict) and "mission" in doc.data

    def load_top(self, header_model: type[M]) -> tuple[M | None, NodeSpec | None]:
        doc = self.top_document()
        if doc is None:
            return None, None
        header, spec = self.load_file(doc, _resolve(self.top) or self.top.absolute(), header_model)
        if isinstance(header, MissionHeader):
            _check_waypoint_names(self, doc, header)
            _check_world(self, doc, header)
        if spec is not None:
            _check_unique_names(self, spec)
        if self.problems:
            return None, None
        return header, spec

    def load_file(
        self, doc: SourceDocument, resolved: Path, header_model: type[M]
    ) -> tuple[M | None, NodeSpec | None]:
        """Validate a document's sections and its tree."""
        if doc.data is None:
            self.add(doc.location(()), f"the file is empty: expected {_TOP_LEVEL}")
            return None, None
        if not isinstance(doc.data, dict):
            self.add(doc.location(()), f"Expected {_TOP_LEVEL}, actually: {_kind(doc.data)}")
            return None, None
        sections = {key: value for key, value in doc.data.items() if key != "tree"}
        header = _validate(self, doc, header_model, sections, (), Subject("key"))
        if "tree" not in doc.data:
            self.add(doc.location(()), "missing required key 'tree'")
            return header, None
        self.open_files.append(resolved)
        try:
            spec = _TreeWalker(self, doc, resolved).node(("tree",))
        finally:
            self.open_files.pop()
        return header, spec

    def include(self, display_path: str, resolved: Path) -> NodeSpec | None:
        doc = self.read(resolved, display_path)
        if doc is None:
            return None
        return self.load_file(doc, resolved, SubtreeHeader)[1]


def _kind(value: object) -> str:
    names = {dict: "a mapping", list: "a list", str: "text", bool: "a boolean", type(None): "nothing"}
    return names.get(type(value), f"a number ({value!r})")


# --------------------------------------------------------------------------------------------------
# pydantic errors -> located problems


def _validate(
    session: _Session, doc: SourceDocument, model: type[M], data: object, base: DataPath, subject: Subject
) -> M | None:
    """Validate `data` (found at `base`) with `model`; add one located problem per error."""
    try:
        return model.model_validate(data)
    except ValidationError as error:
        for item in error.errors(include_url=False):
            if isinstance(item.get("input"), BlackboardRef) and item["type"] != "extra_forbidden":
                path = doc_path(doc.data, base, item["loc"], model)
                name = dotted(path[len(base) :])
                message = f"{subject.noun} '{name}'{subject.owner} does not take a blackboard reference"
                session.add(doc.location(path), message)
                continue
            problem = item_problem(doc, model, base, item, subject)
            if problem is not None:
                session.problems.append(problem)
        return None


# --------------------------------------------------------------------------------------------------
# the tree, node by node


class _TreeWalker:
    """Check and build the `NodeSpec`s of one file's tree."""

    def __init__(self, session: _Session, doc: SourceDocument, resolved: Path) -> None:
        self.session = session
        self.doc = doc
        self.resolved = resolved

    def problem(self, path: DataPath, message: str, *, key: bool = False) -> None:
        if not self.doc.is_flagged(path):
            self.session.add(self.doc.location(path, key=key), message)

    def node(self, path: DataPath) -> NodeSpec | None:
        raw = value_at(self.doc.data, path)
        if not isinstance(raw, dict):
            self.problem(path, f"Expected a node (a mapping with `type`), actually: {_kind(raw)}")
            return None
        type_name = raw.get("type")
        if not isinstance(type_name, str):
            known = ", ".join(self.session.registry.names())
            self.problem(
                path if type_name is None else (*path, "type"), f"node needs a `type`; known: {known}"
            )
            return None
        if type_name == SUBTREE:
            return self.subtree(path, raw)
        node_type = self.session.registry.get(type_name)
        if node_type is None:
            hint = self.session.registry.suggest(type_name)
            self.problem((*path, "type"), f"unknown node type '{type_name}'{hint}")
            self.children(path, raw, None)
            return None
        name = self.name(path, raw, node_type.default_name)
        children = self.children(path, raw, node_type)
        params = self.params(path, raw, node_type)
        if name is None or children is None or params is None:
            return None
        if node_type.check_children is not None:
            problem = node_type.check_children(params, [child.name for child in children])
            if problem is not None:
                self.problem(path, problem)
                return None
        return NodeSpec(node_type, name, params, tuple(children), self.doc.location(path))

    def name(self, path: DataPath, raw: dict[str, object], default: str) -> str | None:
        name = raw.get("name", default)
        if not isinstance(name, str) or not name.strip():
            self.problem((*path, "name"), f"Expected `name` to be non-empty text, actually: {short(name)}")
            return None
        return name

    def children(
        self, path: DataPath, raw: dict[str, object], node_type: NodeType[Any] | None
    ) -> list[NodeSpec] | None:
        """The built children, after checking that their number fits the node's kind."""
        shape_ok = node_type is None or self.shape(path, raw, node_type)
        child_paths: list[DataPath] = []
        if isinstance(raw.get("children"), list):
            child_paths = [(*path, "children", i) for i in range(len(raw["children"]))]  # type: ignore[arg-type]
        elif "child" in raw:
            child_paths = [(*path, "child")]
        built = [self.node(child_path) for child_path in child_paths]
        if not shape_ok or any(child is None for child in built):
            return None
        return [child for child in built if child is not None]

    def shape(self, path: DataPath, raw: dict[str, object], node_type: NodeType[Any]) -> bool:
        """Check `child` / `children` against the node's kind; True when they fit."""
        what, kind = f"'{node_type.name}'", node_type.kind
        children = raw.get("children")
        if kind is NodeKind.LEAF:
            for key in ("children", "child"):
                if key in raw:
                    self.problem((*path, key), f"leaf {what} takes no `{key}`", key=True)
            return not ({"children", "child"} & raw.keys())
        if kind is NodeKind.DECORATOR:
            if "children" in raw:
                count = len(children) if isinstance(children, list) else "not a list"
                self.problem(
                    (*path, "children"),
                    f"decorator {what} takes exactly one `child`, not `children` ({count})",
                    key=True,
                )
                return False
            if "child" not in raw:
                self.problem(path, f"decorator {what} needs exactly one `child`, got none")
                return False
            return True
        if "child" in raw:
            self.problem(
                (*path, "child"), f"composite {what} takes `children` (a list), not `child`", key=True
            )
            return False
        if not isinstance(children, list) or not children:
            where = (*path, "children") if "children" in raw else path
            self.problem(where, f"composite {what} needs `children`: a list of at least one node")
            return False
        return True

    def params(self, path: DataPath, raw: dict[str, object], node_type: NodeType[Any]) -> BaseModel | None:
        values = {key: value for key, value in raw.items() if key not in _STRUCTURE_KEYS}
        resolved = {key: self.references(value, (*path, key)) for key, value in values.items()}
        if any(value is _BAD_REFERENCE for value in resolved.values()):
            return None
        subject = Subject("parameter", f" for '{node_type.name}'")
        return _validate(self.session, self.doc, node_type.params, resolved, path, subject)

    def references(self, value: object, path: DataPath) -> object:
        """`value` with every `{bb: /key}` mapping replaced by a `BlackboardRef`."""
        if isinstance(value, list):
            items = [self.references(item, (*path, i)) for i, item in enumerate(value)]
            return _BAD_REFERENCE if _BAD_REFERENCE in items else items
        if not isinstance(value, dict):
            return value
        if "bb" not in value:
            entries = {key: self.references(item, (*path, key)) for key, item in value.items()}
            return _BAD_REFERENCE if _BAD_REFERENCE in entries.values() else entries
        key = value["bb"]
        if set(value) != {"bb"} or not isinstance(key, str) or not _BLACKBOARD_KEY.fullmatch(key):
            shown = short(key) if set(value) == {"bb"} else "extra keys beside `bb`"
            self.problem(path, f"malformed blackboard reference ({shown}): write {{bb: /namespace/key}}")
            return _BAD_REFERENCE
        return BlackboardRef(bb=key)

    def subtree(self, path: DataPath, raw: dict[str, object]) -> NodeSpec | None:
        """Inline the tree of the file a `subtree` node names, renamed by its `name` if given."""
        for key in raw:
            if key not in _SUBTREE_KEYS:
                hint = did_you_mean(key, _SUBTREE_KEYS)
                self.problem(
                    (*path, key), f"unknown key '{key}' for 'subtree'{hint}; known: 'file', 'name'", key=True
                )
        file_value = raw.get("file")
        if not isinstance(file_value, str) or not file_value:
            self.problem(
                path if "file" not in raw else (*path, "file"),
                "'subtree' needs `file`: a path relative to this file",
            )
            return None
        name = self.name(path, raw, "subtree") if "name" in raw else None
        spec = self.included(path, file_value)
        if spec is None or ("name" in raw and name is None):
            return None
        return dataclasses.replace(spec, name=name) if name is not None else spec

    def included(self, path: DataPath, file_value: str) -> NodeSpec | None:
        relative = Path(file_value)
        target = _resolve(self.resolved.parent / relative)
        root, where = self.session.root, (*path, "file")
        if target is None:
            self.problem(where, f"include '{file_value}' is a symbolic link loop or not a valid path")
        elif relative.is_absolute() or not target.is_relative_to(root):
            self.problem(where, f"include '{file_value}' is outside the trees' root folder")
        elif target in self.session.open_files:
            cycle = [*self.session.open_files[self.session.open_files.index(target) :], target]
            chain = " -> ".join(str(p.relative_to(root)) for p in cycle)
            self.problem(where, f"include cycle: {chain}")
        elif not target.is_file():
            self.problem(where, f"include '{file_value}' not found")
        else:
            display = os.path.normpath(Path(self.doc.display_path).parent / relative)
            return self.session.include(display, target)
        return None


def _resolve(path: Path) -> Path | None:
    """The absolute path with every symbolic link followed; None when the links loop or it holds NUL."""
    try:
        return path.resolve()
    except (OSError, RuntimeError, ValueError):  # a symlink loop (RuntimeError before 3.13), a NUL byte
        return None


class _BadReference:
    """Marks a malformed blackboard reference, already reported."""


_BAD_REFERENCE = _BadReference()


# --------------------------------------------------------------------------------------------------
# whole-mission checks


def _check_unique_names(session: _Session, spec: NodeSpec) -> None:
    first: dict[str, SourceLocation] = {}
    for _, node in spec.walk():
        if node.name in first:
            earlier = first[node.name]
            where = f"line {earlier.line}, column {earlier.column}"
            where = where if earlier.path == node.location.path else str(earlier)
            message = f"duplicate node name '{node.name}' (first at {where}): give one another `name`"
            session.add(node.location, message)
        else:
            first[node.name] = node.location


def _waypoint_names(waypoints: list[WaypointSpec]) -> list[str]:
    """Each inline waypoint's name: its `name`, else WP1, WP2, ... by position."""
    return [w.name or f"WP{i}" for i, w in enumerate(waypoints, start=1)]


def _check_waypoint_names(session: _Session, doc: SourceDocument, header: MissionHeader) -> None:
    """Inline waypoints' names (given or by position) must differ: logs and the live view go by name."""
    first: dict[str, SourceLocation] = {}
    for i, name in enumerate(_waypoint_names(header.route.waypoints or [])):
        location = doc.location(("route", "waypoints", i, "name"))  # the waypoint's, when unnamed
        if name in first:
            earlier = first[name]
            message = (
                f"duplicate waypoint name '{name}' (first at line {earlier.line}, column {earlier.column}):"
                " give each waypoint its own `name`"
            )
            session.add(location, message)
        else:
            first[name] = location


def _check_world(session: _Session, doc: SourceDocument, header: MissionHeader) -> None:
    """Check the route against `world` where the simulator's worlds load.

    A `world_route` must be a route of the world, and inline waypoints must lie within its extent.
    """
    route_name = header.route.world_route
    if header.world is None:
        if route_name is not None:
            session.add(doc.location(("route", "world_route")), "`world_route` needs the mission's `world`")
        return
    try:
        world = _load_world(header.world)
    except ConfigError as error:
        session.add(doc.location(("world",)), str(error))
        return
    except WorldLoadError as error:
        session.problems.extend(error.problems)
        return
    if world is None:
        return
    if route_name is not None and route_name not in world.routes:
        known = ", ".join(f"'{name}'" for name in world.routes)
        hint = did_you_mean(route_name, list(world.routes))
        message = f"world '{header.world}' has no route '{route_name}'{hint}; known: {known}"
        session.add(doc.location(("route", "world_route")), message)
    for i, waypoint in enumerate(header.route.waypoints or []):
        problem = world.extent_problem(waypoint.lat_deg, waypoint.lon_deg)
        if problem:
            where = f"'route.waypoints[{i}]' is outside world '{header.world}'"
            session.add(doc.location(("route", "waypoints", i)), f"{where}: {problem}")


def _load_world(world: str) -> Any:
    """The world (`bt_nav.sim.world.World`), or None where the simulator is not installed."""
    try:
        world_module = importlib.import_module("bt_nav.sim.world")
    except ImportError:
        return None
    return world_module.load_world(world)
