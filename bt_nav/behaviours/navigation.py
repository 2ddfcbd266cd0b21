"""Shared navigation sums for behaviours that drive to the current target: distance and heading error."""

from __future__ import annotations

from dataclasses import dataclass

from bt_nav import geo
from bt_nav.blackboard.mission import Waypoint
from bt_nav.blackboard.sensors import GpsFix


@dataclass(frozen=True, slots=True)
class TargetFix:
    """Where the target is as seen from one GPS fix.

    Args:
        distance_m: Geodesic distance from the fix to the target.
        bearing_deg: Forward azimuth from the fix to the target, from true north.
    """

    distance_m: float
    bearing_deg: float


class TargetTracker:
    """Distance and bearing to the target, recomputed only when the fix or the target changes.

    The geodesic solve costs tens of microseconds; fixes come at about 1 Hz while the tree ticks at
    10 Hz or more, so the result is cached per (fix, target).
    """

    def __init__(self) -> None:
        self._key: tuple[GpsFix, Waypoint] | None = None
        self._value = TargetFix(float("inf"), 0.0)

    def locate(self, fix: GpsFix, target: Waypoint) -> TargetFix:
        """Distance and bearing from `fix` to `target`."""
        key = (fix, target)
        if key != self._key:
            distance, bearing = geo.distance_and_bearing(
                fix.lat_deg, fix.lon_deg, target.lat_deg, target.lon_deg
            )
            self._key, self._value = key, TargetFix(distance, bearing)
        return self._value
