"""`bt-nav world import` and `bt-nav world route`: your own park, from an OpenStreetMap map and a GPX track.

`import` writes a world folder (`bt_nav.sim.osm_import`, `bt_nav.sim.world_writer`); `route` writes a
mission whose waypoints lie on a world's sidewalks along a GPX track (`bt_nav.sim.gpx_route`,
`bt_nav.missions.mission_writer`). docs/your_park.md walks through both. Bad input is one line and
exit 2, as everywhere (the errors are bt_nav's; `bt_nav.cli.main` prints them).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from bt_nav.errors import ConfigError

world_app = typer.Typer(
    name="world",
    help="Make a simulator world from an OpenStreetMap map, and routes on it.",
    no_args_is_help=True,
)

ForceOption = Annotated[bool, typer.Option("--force", help="Replace what is already there.")]


def register(app: typer.Typer) -> None:
    """Add the `world` group to the `bt-nav` app."""
    app.add_typer(world_app)


@world_app.command("import")
def import_map(
    osm_file: Annotated[
        Path,
        typer.Argument(
            help="An OpenStreetMap extract: .osm XML (openstreetmap.org's Export, Overpass) or .osm.pbf.",
            show_default=False,
        ),
    ],
    out: Annotated[
        Path,
        typer.Option(
            "--out", help="The world folder to write (world.yaml, world.geojson).", show_default=False
        ),
    ],
    name: Annotated[str | None, typer.Option(help="The world's name (default: the folder's name).")] = None,
    bbox: Annotated[
        str | None, typer.Option(help="Keep only this box, S,W,N,E in degrees (default: the file's bounds).")
    ] = None,
    dem: Annotated[
        Path | None,
        typer.Option(
            "--dem",
            help="Ground heights: an ESRI ASCII grid (gdal_translate -of AAIGrid) in WGS84 lon/lat degrees"
            " covering the park, copied into the folder as elevation.asc (default: level ground).",
            show_default=False,
        ),
    ] = None,
    force: ForceOption = False,
) -> None:
    """Import an OpenStreetMap extract as a world folder for the simulator.

    Footways, paths, pedestrian ways and cycleways become sidewalks; landuse, leisure, natural and surface
    areas terrain; trees, buildings, walls, fences, benches, waste baskets and bollards obstacles; GPS
    zones are derived from the trees and buildings. The world has no routes: `bt-nav world route` draws
    one. A mission names the world by its folder (`world: worlds/mypark`, relative to the mission file) or
    by name when its parent folder is on BT_NAV_WORLDS. With `--dem` the ground has the grid's heights
    (grade slows the robot and costs energy); without it, the ground is level. The same files always give
    the same folder, byte for byte.
    """
    from bt_nav.sim.box_clip import Box
    from bt_nav.sim.osm_import import read_osm
    from bt_nav.sim.world_writer import WORLD_FILES, write_world

    box = None if bbox is None else Box.parse(bbox)
    taken = [file for file in WORLD_FILES if (out / file).exists()]
    if taken and not force:
        raise ConfigError(f"{out}: already holds a world ({', '.join(taken)}): pass --force to replace it")
    extract = read_osm(osm_file, box)
    try:
        summary = write_world(extract, out, name or out.resolve().name, osm_file, dem)
    except OSError as error:
        raise ConfigError(f"{out}: cannot write the world: {error.strerror or error}") from None
    width, height = summary.size_m
    typer.echo(
        f"wrote {out}: {summary.sidewalks} sidewalks ({summary.sidewalk_length_m:,.0f} m), {summary.terrain}"
        f" terrain areas, {summary.obstacles} obstacles, {summary.gps_zones} GPS zones over {width:,.0f} x"
        f" {height:,.0f} m"
    )


@world_app.command("route")
def route(
    from_gpx: Annotated[
        Path,
        typer.Option(
            "--from-gpx",
            help="A GPX track or route: drawn in a map tool, or a run's track.gpx (its GPS track).",
            show_default=False,
        ),
    ],
    world: Annotated[
        str,
        typer.Option(
            help="The world: a folder, or a name (shipped, or on BT_NAV_WORLDS).", show_default=False
        ),
    ],
    out: Annotated[Path, typer.Option("--out", help="The mission file to write.", show_default=False)],
    spacing: Annotated[
        float,
        typer.Option(
            help="Metres between waypoints along the track (55: the paper's 50-60 m).", min=1.0, max=1000.0
        ),
    ] = 55.0,
    name: Annotated[str | None, typer.Option(help="The mission's name (default: the file's name).")] = None,
    force: ForceOption = False,
) -> None:
    """Write a mission whose waypoints follow a GPX track along a world's sidewalks.

    Every track point is snapped to the nearest sidewalk; waypoints are placed at equal distances along
    the snapped track, as near `--spacing` apart as a whole number of legs allows, from its first point
    to its last. The mission has the default tree, low serotonin and starts on the first waypoint.
    """
    from bt_nav.missions.mission_writer import route_mission
    from bt_nav.sim.gpx_route import read_track, route_along
    from bt_nav.sim.world import load_world

    if out.exists() and not force:
        raise ConfigError(f"{out}: already exists: pass --force to replace it")
    loaded = load_world(world)
    waypoints = route_along(loaded, read_track(from_gpx), spacing, str(from_gpx))
    reference = _world_reference(world, out)
    legs = len(waypoints) - 1
    header = (
        f"Written by `bt-nav world route` from {from_gpx.name}, on the sidewalks of world {loaded.name!r}."
    )
    description = f"{len(waypoints)} waypoints about {spacing:g} m apart along {from_gpx.name}"
    text = route_mission(
        name or out.stem, reference, [(lat, lon) for lat, lon in waypoints], description, header
    )
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as error:
        raise ConfigError(f"{out}: cannot write the mission: {error.strerror or error}") from None
    typer.echo(f"wrote {out}: {len(waypoints)} waypoints, {legs} legs; run it with `bt-nav run {out}`")


def _world_reference(world: str, mission: Path) -> str:
    """`world` as the mission file names it: a folder by its path from the file's folder, a name as it is."""
    if not Path(world).is_dir():  # a name, found on the world search path
        return world
    relative = Path(os.path.relpath(Path(world).resolve(), mission.resolve().parent)).as_posix()
    return relative if relative == "." or "/" in relative else f"./{relative}"  # a bare word reads as a name
