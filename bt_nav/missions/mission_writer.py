"""A mission file with inline waypoints and the default tree: what `bt-nav world route` writes.

The tree is `bt_nav.tree.create_mission_tree`'s, written out as `trees/encinitas_low.yaml` holds it
with its obstacle reflex inline (a file written anywhere cannot include `trees/subtrees/reflex.yaml`).
The robot starts on the first waypoint facing the second (`start: first_waypoint`), since a world
imported from a map has no route start pose; patience is low serotonin, as `make demo`'s mission.
"""

from __future__ import annotations

import json
from collections.abc import Sequence

DEFAULT_TREE = """\
tree:
  type: selector
  name: Mission
  memory: false
  children:
    - type: sequence             # the obstacle reflex: while a sonar reads under 10 inches, stop or swerve
      name: ObstacleReflex
      memory: false
      children:
        - type: obstacle_ahead
          threshold_m: 0.254     # 10 inches
          clear_hold_s: 2.0      # keep the reflex 2 s after the sonars clear, driving past the obstacle
        - type: avoid_obstacle
          threshold_m: 0.254
          clear_hold_s: 2.0
    - type: sequence
      name: Finish
      memory: false
      children:
        - type: mission_complete
        - type: stop
    - type: selector
      name: Navigate
      memory: false
      children:
        - type: sequence
          name: ReachTarget
          memory: false
          children:
            - type: patience_timeout
              child:
                type: go_to_waypoint
                arrival_radius_m: 20.0
                throttle: fast   # 1700 us, as the lab's app drove
            - type: advance_waypoint
        - type: choose_shortcut
"""
"""The default mission tree (docs/missions.md, "A full example"), reflex inline."""


def route_mission(
    name: str, world: str, waypoints: Sequence[tuple[float, float]], description: str, header: str
) -> str:
    """The text of a mission file driving `waypoints` (latitude, longitude) on `world`.

    Args:
        name: The mission's name.
        world: The mission's `world:` (a name, or a folder path relative to the mission file).
        waypoints: The route, degrees; named WP1, WP2, ... in order.
        description: The mission's description.
        header: A comment (one line, without ``#``) saying where the route came from.
    """
    lines = [
        f"# {header}",
        "mission:",
        f"  name: {json.dumps(name)}",
        f"  description: {json.dumps(description)}",
        f"world: {json.dumps(world)}",
        "route:",
        "  waypoints:",
        *(
            f"    - {{lat_deg: {lat:.7f}, lon_deg: {lon:.7f}, name: WP{number}}}"
            for number, (lat, lon) in enumerate(waypoints, start=1)
        ),
        "start: first_waypoint          # on WP1, facing WP2 (a world imported from a map has no route)",
        "patience:",
        "  serotonin: low",
        "control:",
        "  rate_hz: 10.0",
        "  time_limit_s: 3600.0",
    ]
    return "\n".join(lines) + "\n" + DEFAULT_TREE
