"""Routes with the paper's waypoint spacing, drawn along a park's sidewalks through the lab's route.

The paper says its waypoints were about 50-60 m apart; the lab's recorded routes have legs of 22-47 m.
`draw_route` follows the sidewalk that carries a lab route (the closed path through all its waypoints)
from its first waypoint, past each of the others in order, to its last, and places waypoints at equal
distances along that path, as close to `PAPER_SPACING_M` apart as a whole number of legs allows. The
first and last waypoints are the lab's, so start pose and goal are shared; every waypoint lies on the
sidewalk's centre line, as the paper's were placed on sidewalks.

`python -m bt_nav.sim.route_geometry` adds (or redraws) the ``<route>_paper_spacing`` route of each
shipped world's default route, and its start pose (the lab route's).
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import numpy as np
import numpy.typing as npt

from bt_nav.errors import ConfigError
from bt_nav.sim.gps_geometry import write_features
from bt_nav.sim.world import World, load_world
from bt_nav.sim.world_files import read_world_yaml

PAPER_SPACING_M = 55.0
"""The middle of the paper's "approximately 50-60 meters apart"."""
SUFFIX = "_paper_spacing"
_ON_PATH_M = 1.0

FloatArray = npt.NDArray[np.float64]


def _arclength(line: FloatArray) -> FloatArray:
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(line, axis=0).T))])


def _carrier(world: World, points: FloatArray) -> FloatArray:
    """The sidewalk centre line that passes within `_ON_PATH_M` of every point."""
    for line in world.sidewalk_polylines:
        gaps = [np.min(np.hypot(line[:, 0] - e, line[:, 1] - n)) for e, n in points]
        if max(gaps) <= _ON_PATH_M:
            return line
    raise ConfigError(f"world {world.name!r}: no single sidewalk carries every waypoint of the route")


def draw_route(world: World, route: str, spacing_m: float = PAPER_SPACING_M) -> FloatArray:
    """East/north of waypoints `spacing_m` (about) apart along the sidewalk through `route`, (N, 2)."""
    waypoints = world.routes[route]
    east, north = world.frame.to_enu([w.lat_deg for w in waypoints], [w.lon_deg for w in waypoints])
    points = np.stack([east, north], axis=1)
    carrier = _carrier(world, points)
    for line in (carrier, carrier[::-1]):  # walk the closed path the way the route goes round it
        along = _arclength(line)
        total = float(along[-1])
        stations = np.array([along[np.argmin(np.hypot(*(line - p).T))] for p in points])
        ends = np.concatenate([[0.0], np.cumsum(np.mod(np.diff(stations), total))])
        if ends[-1] < total:
            break
    legs = max(1, round(float(ends[-1]) / spacing_m))
    targets = stations[0] + np.linspace(0.0, float(ends[-1]), legs + 1)
    wrapped = np.mod(targets, total)
    drawn = np.stack([np.interp(wrapped, along, line[:, 0]), np.interp(wrapped, along, line[:, 1])], axis=1)
    drawn[0], drawn[-1] = points[0], points[-1]
    return drawn


def write_route(folder: Path, route: str, spacing_m: float = PAPER_SPACING_M) -> int:
    """Add or redraw ``<route>_paper_spacing`` in `folder`'s world files; the number of waypoints."""
    name = route + SUFFIX
    path = folder / "world.geojson"
    document = json.loads(path.read_text(encoding="utf-8"))
    kept = [f for f in document["features"] if f["properties"].get("route") != name]
    write_features(path, kept)
    _drop_start(folder / "world.yaml", name)
    world = load_world(folder)
    drawn = draw_route(world, route, spacing_m)
    lat, lon = world.frame.to_geodetic(drawn[:, 0], drawn[:, 1])
    points = [
        {
            "type": "Feature",
            "properties": {
                "kind": "waypoint",
                "route": name,
                "index": i,
                "source": "bt_nav.sim.route_geometry",
            },
            "geometry": {"type": "Point", "coordinates": [round(float(x), 7), round(float(y), 7)]},
        }
        for i, (x, y) in enumerate(zip(lon, lat, strict=True))
    ]
    write_features(path, kept + points)
    _add_start(folder / "world.yaml", route, name)
    return len(points)


def _drop_start(path: Path, name: str) -> None:
    """Remove the start pose of route `name` (its key line and indented lines) from world.yaml."""
    lines = path.read_text(encoding="utf-8").splitlines()
    out, skipping = [], False
    for line in lines:
        if line.startswith(f"  {name}:"):
            skipping = True
            continue
        if skipping and line.startswith("    "):
            continue
        skipping = False
        out.append(line)
    path.write_text("\n".join(out) + "\n", encoding="utf-8")


def _add_start(path: Path, route: str, name: str) -> None:
    """Give the new route the lab route's start pose (same first waypoint)."""
    text = path.read_text(encoding="utf-8")
    _, marker, rest = text.partition(f"\n  {route}:\n")
    if not marker:
        raise ConfigError(f"{path}: no start pose for route {route!r} to copy")
    body = []
    for line in rest.splitlines():
        if not line.startswith("    "):
            break
        body.append(line)
    start = f"\n  {name}:   # the lab route's start: the same first waypoint\n" + "\n".join(body) + "\n"
    path.write_text(text.rstrip("\n") + start, encoding="utf-8")


def main() -> None:
    """Draw the paper-spacing version of each shipped world's default route."""
    package = Path(str(resources.files("bt_nav") / "worlds"))
    for folder in sorted(p for p in package.iterdir() if (p / "world.yaml").is_file()):
        route = read_world_yaml(folder / "world.yaml")[0].default_route
        if route is not None:
            print(f"{folder.name}: {route}{SUFFIX}, {write_route(folder, route)} waypoints")


if __name__ == "__main__":
    main()
