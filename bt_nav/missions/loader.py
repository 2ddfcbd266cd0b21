"""Load a mission file into a validated `Mission`, reporting every problem of every file at once.

```
trees/x.yaml:12:7: unknown node type 'go_to_wayponit' (did you mean 'go_to_waypoint'?)
```
The steps: read each file safely (`yaml_source`), validate its sections (`schema`), walk the tree node
by node against the registry (`tree_walker`: shape, parameters, blackboard references, includes),
then check the whole mission (`mission_checks`: unique names, the world). Problems are collected, not
raised one by one; `TreeLoadError` carries them all.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import py_trees
import yaml
from pydantic import BaseModel

from bt_nav.blackboard.command import PulseMap
from bt_nav.blackboard.mission import Waypoint
from bt_nav.errors import LocatedProblem, SourceLocation, TreeLoadError
from bt_nav.geo import bearing_deg
from bt_nav.missions.located_validation import Subject
from bt_nav.missions.mission_checks import (
    check_unique_names,
    check_waypoint_names,
    check_world,
    mission_world,
    waypoint_names,
)
from bt_nav.missions.registry import BuildContext, Registry, default_registry
from bt_nav.missions.schema import MissionHeader, NodeSpec, StartPose, StartRule, SubtreeHeader
from bt_nav.missions.tree_walker import TreeWalker, kind_of, resolve_path, validate
from bt_nav.missions.yaml_source import SourceDocument, plain_value, read_source, yaml11_trap
from bt_nav.patience import PatienceModel

Behaviour = py_trees.behaviour.Behaviour
M = TypeVar("M", bound=BaseModel)
_TOP_LEVEL = "a mapping: a mission (`mission`, `route`, `tree`, ...) or a subtree (`tree`)"


@dataclass(frozen=True)
class Mission:
    """A validated mission: what to visit, how patient to be, how to run, and the tree.

    Args:
        name: The mission's name.
        description: What it does.
        source: The file it was loaded from.
        world: The world it is meant for, if any: a name (``encinitas``, ``aldrich``) or a folder's
            absolute path (the file's `world:` path, relative to the file's folder).
        route_name: The world route it follows, when the route comes from the world.
        waypoints: The inline route (None when `route_name` is used).
        patience: The patience model of its `patience_timeout` nodes.
        rate_hz: Control steps per clock second.
        time_limit_s: Clock seconds after which the mission ends.
        pulses: The robot's RC pulse map.
        tree_spec: The validated tree, with source locations.
        start: Where the simulated robot starts (`start_pose` resolves it on a route).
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
    start: StartRule | StartPose = "route_start"

    def start_pose(self, waypoints: Sequence[Waypoint]) -> StartPose | None:
        """The simulated robot's start on `waypoints` (the trial's route); None: the world route's start pose.

        `first_waypoint` stands on the first waypoint facing the second (north on a one-waypoint route).
        """
        if isinstance(self.start, StartPose):
            return self.start
        if self.start == "route_start":
            return None
        first = waypoints[0]
        heading = 0.0
        if len(waypoints) > 1:
            heading = bearing_deg(first.lat_deg, first.lon_deg, waypoints[1].lat_deg, waypoints[1].lon_deg)
        return StartPose(lat_deg=first.lat_deg, lon_deg=first.lon_deg, heading_deg=heading)

    def build_context(self) -> BuildContext:
        """The mission-wide values its tree is built with: the patience model and the pulse map."""
        return BuildContext(self.patience, self.pulses)

    def build_tree(self) -> Behaviour:
        """Fresh behaviours for the mission's tree (each call builds a new tree)."""
        return self.tree_spec.build(self.build_context())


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


def load_tree_and_context(
    path: str | Path, root: Path | None = None, registry: Registry | None = None
) -> tuple[NodeSpec, BuildContext]:
    """The tree of a subtree or mission file, with the mission-wide values it is built with.

    A mission file gives its own patience model and pulses (what `tree show --detail` prints for its
    `patience_timeout` nodes); a subtree file has neither and gets the defaults.

    Raises:
        TreeLoadError: One located problem per fault, over all files.
    """
    session = _Session(Path(path), root, registry or default_registry())
    if session.top_is_mission():
        header, spec = session.load_top(MissionHeader)
        if header is not None and spec is not None:
            mission = _mission(Path(path), header, spec)
            return mission.tree_spec, mission.build_context()
    else:
        subtree, spec = session.load_top(SubtreeHeader)
        if subtree is not None and spec is not None:
            return spec, BuildContext()
    raise TreeLoadError(session.problems)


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
        names = waypoint_names(route.waypoints)
        waypoints = tuple(
            Waypoint(w.lat_deg, w.lon_deg, n) for w, n in zip(route.waypoints, names, strict=True)
        )
    return Mission(
        name=header.mission.name,
        description=header.mission.description,
        source=source,
        world=None if header.world is None else mission_world(header.world, source.parent),
        route_name=route.world_route,
        waypoints=waypoints,
        patience=header.patience.model(),
        rate_hz=header.control.rate_hz,
        time_limit_s=header.control.time_limit_s,
        pulses=header.robot.pulses,
        tree_spec=spec,
        start=header.start,
    )


# --------------------------------------------------------------------------------------------------
# one load: the files read so far and the problems found in them


class _Session:
    """The state of one load: the root, the files being read (for cycles), and the problems."""

    def __init__(
        self, top: Path, root: Path | None, registry: Registry, top_doc: SourceDocument | None = None
    ) -> None:
        self.top = top
        self.root = resolve_path(root or top.parent) or (root or top.parent).absolute()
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
        header, spec = self.load_file(doc, resolve_path(self.top) or self.top.absolute(), header_model)
        if isinstance(header, MissionHeader):
            check_waypoint_names(self.problems, doc, header)
            check_world(self.problems, doc, header, self.top.parent)
        if spec is not None:
            check_unique_names(self.problems, spec)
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
            self.add(doc.location(()), f"Expected {_TOP_LEVEL}, actually: {kind_of(doc.data)}")
            return None, None
        sections = {key: value for key, value in doc.data.items() if key != "tree"}
        header = validate(self.problems, doc, header_model, sections, (), Subject("key"))
        if "tree" not in doc.data:
            self.add(doc.location(()), "missing required key 'tree'")
            return header, None
        self.open_files.append(resolved)
        try:
            spec = TreeWalker(self, doc, resolved).node(("tree",))
        finally:
            self.open_files.pop()
        return header, spec

    def include(self, display_path: str, resolved: Path) -> NodeSpec | None:
        doc = self.read(resolved, display_path)
        if doc is None:
            return None
        return self.load_file(doc, resolved, SubtreeHeader)[1]
