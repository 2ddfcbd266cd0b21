"""What the robot, sensor and simulation models need from a world, as structural types.

`bt_nav.sim.world.World` (loaded from a world's data files) satisfies `WorldModel`, and so does any
small synthetic world a test builds: the models depend on these members only. Every query takes
arrays of east/north metres in the world's local frame and answers one value per point.
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Mapping, Sequence
from typing import Protocol

import numpy as np
import numpy.typing as npt

from bt_nav.blackboard.mission import Waypoint
from bt_nav.geo import LocalFrame

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int_]
BoolArray = npt.NDArray[np.bool_]


class TerrainClassModel(Protocol):
    """One terrain class: how the ground under the wheels limits and costs motion.

    Attributes:
        name: Label (``sidewalk``, ``grass``, ...).
        rolling_resistance: Rolling-resistance coefficient (dimensionless, force / weight).
        max_speed_mps: Top ground speed the chassis reaches on this ground, in m/s.
        turn_efficiency: Fraction of the commanded skid-steer yaw rate realised (0-1].
        slip: Mean longitudinal wheel slip (fraction of wheel speed lost, 0-1).
        speed_factor: Fraction (0-1] of the commanded (paved) speed kept on this ground.
    """

    @property
    def name(self) -> str:
        """Label of the class."""
        ...

    @property
    def rolling_resistance(self) -> float:
        """Rolling-resistance coefficient."""
        ...

    @property
    def max_speed_mps(self) -> float:
        """Top speed on this ground, m/s."""
        ...

    @property
    def turn_efficiency(self) -> float:
        """Fraction of the commanded yaw rate realised."""
        ...

    @property
    def slip(self) -> float:
        """Mean longitudinal slip fraction."""
        ...

    @property
    def speed_factor(self) -> float:
        """Fraction of the commanded (paved) speed kept."""
        ...


class GpsQualityModel(Protocol):
    """GPS error parameters at a set of points (one entry per point).

    Attributes:
        sigma_m: Standard deviation of the slowly varying bias per axis, in metres.
        tau_s: Correlation time of the bias, in seconds.
        white_sigma_m: Standard deviation of the per-fix white noise per axis, in metres.
        dropout_rate_hz: Rate of missed fixes, per second.
        hold_prob: Probability that a fix repeats the previous one.
    """

    @property
    def sigma_m(self) -> FloatArray:
        """Bias standard deviation per axis, m."""
        ...

    @property
    def tau_s(self) -> FloatArray:
        """Bias correlation time, s."""
        ...

    @property
    def white_sigma_m(self) -> FloatArray:
        """White-noise standard deviation per axis, m."""
        ...

    @property
    def dropout_rate_hz(self) -> FloatArray:
        """Missed-fix rate, 1/s."""
        ...

    @property
    def hold_prob(self) -> FloatArray:
        """Probability of a repeated fix."""
        ...


class PoseModel(Protocol):
    """A planar pose in the world frame (heading clockwise from true north, degrees)."""

    @property
    def east_m(self) -> float:
        """East coordinate, m."""
        ...

    @property
    def north_m(self) -> float:
        """North coordinate, m."""
        ...

    @property
    def heading_deg(self) -> float:
        """Heading clockwise from true north, degrees."""
        ...


class WorldModel(Protocol):
    """The members of a simulator world that the robot and sensor models read."""

    @property
    def name(self) -> str:
        """The world's name."""
        ...

    @property
    def frame(self) -> LocalFrame:
        """The local east-north frame tied to WGS84."""
        ...

    @property
    def date(self) -> dt.date:
        """The date of the trials (for magnetic declination)."""
        ...

    @property
    def routes(self) -> Mapping[str, tuple[Waypoint, ...]]:
        """Named waypoint routes."""
        ...

    @property
    def starts(self) -> Mapping[str, PoseModel]:
        """Start pose per route name."""
        ...

    @property
    def default_route(self) -> str | None:
        """The route used when none is named (None: the world has no routes)."""
        ...

    @property
    def terrain_classes(self) -> Sequence[TerrainClassModel]:
        """Terrain classes; the index is the terrain id that `terrain_at` returns."""
        ...

    @property
    def obstacle_circles(self) -> FloatArray:
        """Round obstacles, shape (K, 3): east_m, north_m, radius_m."""
        ...

    @property
    def obstacle_segments(self) -> FloatArray:
        """Straight obstacles, shape (L, 5): e1_m, n1_m, e2_m, n2_m, half_thickness_m."""
        ...

    def terrain_at(self, east_m: FloatArray, north_m: FloatArray) -> IntArray:
        """Terrain id at each point."""
        ...

    def elevation_at(self, east_m: FloatArray, north_m: FloatArray) -> FloatArray:
        """Ground elevation at each point, m."""
        ...

    def gps_quality_at(self, east_m: FloatArray, north_m: FloatArray) -> GpsQualityModel:
        """GPS error parameters at each point."""
        ...

    def magnetic_interference_deg_at(self, east_m: FloatArray, north_m: FloatArray) -> FloatArray:
        """Local compass deflection at each point, degrees (clockwise positive)."""
        ...

    def on_sidewalk(self, east_m: FloatArray, north_m: FloatArray) -> BoolArray:
        """True where a point lies on a sidewalk."""
        ...
