"""How a trial's `Overrides` change the mission, world and robot: arrival radius, route, GPS, speed.

The simulator reads its world through the `WorldModel` protocol, so a GPS-quality change is a world
wrapper (`ScaledGpsWorld`) rather than an edit of the world files or the simulator.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import itertools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from pydantic import ValidationError

from bt_nav.blackboard.mission import Waypoint
from bt_nav.errors import ConfigError
from bt_nav.geo import LocalFrame, destination, distance_and_bearing
from bt_nav.missions.loader import Mission
from bt_nav.missions.schema import NodeSpec
from bt_nav.sim.robot import RobotConfig
from bt_nav.sim.robot_file import default_robot
from bt_nav.sim.world import GpsQuality, World, load_world
from bt_nav.sim.world_model import BoolArray, FloatArray, IntArray, PoseModel, TerrainClassModel
from bt_nav.trial import TrialPlan


class ScaledGpsWorld:
    """A world whose GPS error (bias sigma and white noise) is `scale` times the original's, everywhere.

    Correlation times, dropouts and held fixes are unchanged. Every other member is the wrapped world's,
    including those the simulator reads for its fast paths.

    Args:
        world: The world to wrap.
        scale: Factor on the GPS error standard deviations (>= 0).
    """

    def __init__(self, world: World, scale: float) -> None:
        if not scale >= 0.0:
            raise ConfigError(f"Expected `gps_scale` >= 0, actually: {scale}")
        self._world = world
        self.scale = scale

    def __getattr__(self, name: str) -> Any:
        """Anything not overridden comes from the wrapped world."""
        return getattr(self._world, name)

    @property
    def name(self) -> str:
        """The world's name."""
        return self._world.name

    @property
    def frame(self) -> LocalFrame:
        """The local east-north frame."""
        return self._world.frame

    @property
    def date(self) -> dt.date:
        """The date of the trials."""
        return self._world.date

    @property
    def routes(self) -> Mapping[str, tuple[Waypoint, ...]]:
        """Named waypoint routes."""
        return self._world.routes

    @property
    def starts(self) -> Mapping[str, PoseModel]:
        """Start pose per route name."""
        return self._world.starts

    @property
    def default_route(self) -> str | None:
        """The route used when none is named (None: the world has no routes)."""
        return self._world.default_route

    @property
    def terrain_classes(self) -> Sequence[TerrainClassModel]:
        """Terrain classes."""
        return self._world.terrain_classes

    @property
    def obstacle_circles(self) -> FloatArray:
        """Round obstacles."""
        return self._world.obstacle_circles

    @property
    def obstacle_segments(self) -> FloatArray:
        """Straight obstacles."""
        return self._world.obstacle_segments

    def terrain_at(self, east_m: FloatArray, north_m: FloatArray) -> IntArray:
        """Terrain id at each point."""
        return self._world.terrain_at(east_m, north_m)

    def elevation_at(self, east_m: FloatArray, north_m: FloatArray) -> FloatArray:
        """Ground elevation at each point, m."""
        return self._world.elevation_at(east_m, north_m)

    def magnetic_interference_deg_at(self, east_m: FloatArray, north_m: FloatArray) -> FloatArray:
        """Local compass deflection at each point, degrees."""
        return self._world.magnetic_interference_deg_at(east_m, north_m)

    def on_sidewalk(self, east_m: FloatArray, north_m: FloatArray) -> BoolArray:
        """True where a point lies on a sidewalk."""
        return self._world.on_sidewalk(east_m, north_m)

    def gps_quality_at(self, east_m: FloatArray, north_m: FloatArray) -> GpsQuality:
        """The wrapped world's GPS quality with both error sigmas multiplied by `scale`."""
        quality = self._world.gps_quality_at(east_m, north_m)
        return dataclasses.replace(
            quality, sigma_m=quality.sigma_m * self.scale, white_sigma_m=quality.white_sigma_m * self.scale
        )


def robot_for(changes: Mapping[str, float]) -> RobotConfig:
    """The shipped (calibrated) robot with the given `RobotConfig` fields changed (checked)."""
    robot = default_robot()
    if not changes:
        return robot
    try:
        return RobotConfig(**{**robot.model_dump(), **changes})
    except ValidationError as error:
        fields = ", ".join(f"`{item['loc'][0]}`: {item['msg']}" for item in error.errors() if item["loc"])
        raise ConfigError(f"Expected a valid robot override, actually: {fields}") from None


def world_for(world: World, gps_scale: float | None) -> World | ScaledGpsWorld:
    """The world as loaded, or wrapped so that its GPS error is `gps_scale` times larger."""
    return world if gps_scale is None else ScaledGpsWorld(world, gps_scale)


def with_route(plan: TrialPlan, route: str) -> TrialPlan:
    """The plan driving another route of its world (its waypoints and its start pose)."""
    if plan.world is None:
        raise ConfigError(f"{plan.mission.source}: a route override needs a world")
    routes = load_world(plan.world).routes
    if route not in routes:
        raise ConfigError(f"world {plan.world!r} has no route {route!r}; it has: {', '.join(routes)}")
    return dataclasses.replace(plan, route_name=route, waypoints=routes[route])


def resample_route(route: Sequence[Waypoint], spacing_m: float) -> tuple[Waypoint, ...]:
    """Waypoints evenly spaced, about `spacing_m` apart, along the geodesic legs of `route`.

    The first and last waypoints are kept; the count is the route length over the spacing, rounded,
    and at least one leg. Interpolated points lie on the straight legs, so they may fall off a curved
    sidewalk between the original waypoints.
    """
    if not spacing_m > 0.0:
        raise ConfigError(f"Expected `spacing_m` > 0, actually: {spacing_m}")
    if len(route) < 2:
        return tuple(route)
    legs = [
        (a, *distance_and_bearing(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg))
        for a, b in itertools.pairwise(route)
    ]
    ends = np.cumsum([length_m for _, length_m, _ in legs])
    count = max(1, round(float(ends[-1]) / spacing_m))
    points = []
    for i, along in enumerate(np.linspace(0.0, float(ends[-1]), count + 1)):
        leg_index = min(int(np.searchsorted(ends, along, side="left")), len(legs) - 1)
        start = 0.0 if leg_index == 0 else float(ends[leg_index - 1])
        leg_start, length_m, azimuth_deg = legs[leg_index]
        lat_deg, lon_deg = destination(
            leg_start.lat_deg, leg_start.lon_deg, azimuth_deg, min(along - start, length_m)
        )
        points.append(Waypoint(lat_deg, lon_deg, f"WP{i + 1}"))
    first, last = route[0], route[-1]
    points[0] = Waypoint(first.lat_deg, first.lon_deg, "WP1")
    points[-1] = Waypoint(last.lat_deg, last.lon_deg, f"WP{len(points)}")
    return tuple(points)


def with_arrival_radius(mission: Mission, radius_m: float) -> Mission:
    """The mission with every node that has an `arrival_radius_m` parameter set to `radius_m`."""
    if not radius_m > 0.0 or math.isinf(radius_m):
        raise ConfigError(f"Expected `arrival_radius_m` > 0, actually: {radius_m}")
    tree, changed = _set_param(mission.tree_spec, "arrival_radius_m", radius_m)
    if not changed:
        raise ConfigError(f"{mission.source}: no node has an `arrival_radius_m` parameter to override")
    return dataclasses.replace(mission, tree_spec=tree)


def _set_param(spec: NodeSpec, name: str, value: float) -> tuple[NodeSpec, bool]:
    children = [_set_param(child, name, value) for child in spec.children]
    changed = any(flag for _, flag in children)
    params = spec.params
    if name in type(params).model_fields:
        params = params.model_copy(update={name: value})
        changed = True
    new = dataclasses.replace(spec, params=params, children=tuple(child for child, _ in children))
    return new, changed
