"""Checks of a whole mission once every file is read: unique node and waypoint names, and the world.

Each adds located problems to the load's list rather than raising.
"""

from __future__ import annotations

import importlib
import os
from pathlib import Path
from typing import Any

from bt_nav.errors import ConfigError, LocatedProblem, SourceLocation, WorldLoadError, did_you_mean
from bt_nav.missions.schema import MissionHeader, NodeSpec, StartPose, WaypointSpec
from bt_nav.missions.yaml_source import SourceDocument


def check_unique_names(problems: list[LocatedProblem], spec: NodeSpec) -> None:
    """Every node name of the tree, includes inlined, must differ: logs and the live view go by name."""
    first: dict[str, SourceLocation] = {}
    for _, node in spec.walk():
        if node.name in first:
            earlier = first[node.name]
            where = f"line {earlier.line}, column {earlier.column}"
            where = where if earlier.path == node.location.path else str(earlier)
            message = f"duplicate node name '{node.name}' (first at {where}): give one another `name`"
            problems.append(LocatedProblem(node.location, message))
        else:
            first[node.name] = node.location


def waypoint_names(waypoints: list[WaypointSpec]) -> list[str]:
    """Each inline waypoint's name: its `name`, else WP1, WP2, ... by position."""
    return [w.name or f"WP{i}" for i, w in enumerate(waypoints, start=1)]


def check_waypoint_names(problems: list[LocatedProblem], doc: SourceDocument, header: MissionHeader) -> None:
    """Inline waypoints' names (given or by position) must differ: logs and the live view go by name."""
    first: dict[str, SourceLocation] = {}
    for i, name in enumerate(waypoint_names(header.route.waypoints or [])):
        location = doc.location(("route", "waypoints", i, "name"))  # the waypoint's, when unnamed
        if name in first:
            earlier = first[name]
            message = (
                f"duplicate waypoint name '{name}' (first at line {earlier.line}, column {earlier.column}):"
                " give each waypoint its own `name`"
            )
            problems.append(LocatedProblem(location, message))
        else:
            first[name] = location


def mission_world(world: str, folder: Path) -> str:
    """The `world` of a mission in `folder` as `bt_nav.sim.world.load_world` takes it, from any folder.

    A path (a value with a folder separator, or ``.``/``..``) is relative to the mission's folder and is
    made absolute; a name is kept, to be found on the world search path (`BT_NAV_WORLDS`, the shipped).
    """
    separators = {"/", os.sep} | ({os.altsep} if os.altsep else set())
    if world not in (".", "..") and not separators & set(world):
        return world
    path = Path(world).expanduser()
    return os.path.normpath(path if path.is_absolute() else folder.absolute() / path)


def check_world(
    problems: list[LocatedProblem], doc: SourceDocument, header: MissionHeader, folder: Path
) -> None:
    """Check the route and the start against `world` (resolved from the mission's `folder`).

    A `world_route` must be a route of the world; inline waypoints and a start pose must lie in its mapped
    area (`bt_nav.sim.world.World.extent_problem`); a world without routes has no route start pose.
    """
    route_name = header.route.world_route
    if header.world is None:
        if route_name is not None:
            message = "`world_route` needs the mission's `world`"
            problems.append(LocatedProblem(doc.location(("route", "world_route")), message))
        return
    try:
        world = _load_world(mission_world(header.world, folder))
    except ConfigError as error:
        problems.append(LocatedProblem(doc.location(("world",)), str(error)))
        return
    except WorldLoadError as error:
        problems.extend(error.problems)
        return
    if world is None:
        return
    if route_name is not None and route_name not in world.routes:
        known = ", ".join(f"'{name}'" for name in world.routes)
        hint = did_you_mean(route_name, list(world.routes))
        message = f"world '{header.world}' has no route '{route_name}'{hint}; known: {known}"
        problems.append(LocatedProblem(doc.location(("route", "world_route")), message))
    waypoints = header.route.waypoints or []
    for i, (waypoint, name) in enumerate(zip(waypoints, waypoint_names(waypoints), strict=True)):
        problem = world.extent_problem(waypoint.lat_deg, waypoint.lon_deg)
        if problem:
            where = f"'route.waypoints[{i}]' ({name}) is outside world '{header.world}'"
            problems.append(LocatedProblem(doc.location(("route", "waypoints", i)), f"{where}: {problem}"))
    start = header.start
    if start == "route_start" and route_name is None and world.default_route is None:
        written = isinstance(doc.data, dict) and "start" in doc.data
        message = (
            f"world '{header.world}' has no routes, so no route start pose (`start: route_start`, the"
            " default): set `start: first_waypoint` or a pose {lat_deg, lon_deg, heading_deg}"
        )
        problems.append(LocatedProblem(doc.location(("start",) if written else ("world",)), message))
    if isinstance(start, StartPose):
        problem = world.extent_problem(start.lat_deg, start.lon_deg)
        if problem:
            message = f"'start' is outside world '{header.world}': {problem}"
            problems.append(LocatedProblem(doc.location(("start",)), message))


def _load_world(world: str) -> Any:
    """The world (`bt_nav.sim.world.World`), or None where the simulator is not installed."""
    try:
        world_module = importlib.import_module("bt_nav.sim.world")
    except ImportError:
        return None
    return world_module.load_world(world)
