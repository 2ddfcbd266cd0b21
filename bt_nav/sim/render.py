"""Pictures of a world: terrain, sidewalks, obstacles, GPS quality, a route and a trajectory (PNG/PDF/SVG).

Drawn with matplotlib's Agg backend (no display needed), in the world's local frame (metres east and
north of its reference point), like the paper's park figures, with a legend beside the map for every park
feature and mark, and the GPS colour bar as tall as the map. Waypoints show what became of them; their
names and the marks' labels are placed clear of each other and of the markers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backend_bases import RendererBase
from matplotlib.collections import LineCollection
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch
from matplotlib.text import Annotation, Text
from matplotlib.transforms import Bbox

from bt_nav.figure_style import FigureOutput, paper_style, styled_figure
from bt_nav.sim.world import World

_TERRAIN_COLOURS = {
    "sidewalk": "#b9b7b0",
    "grass": "#a9d18e",
    "rough": "#c8a97e",
    "slope": "#8fbf6a",
}
_EVENT_STYLE = {"arrival": ("o", "#1a9850"), "skip": ("X", "#d73027")}
_OUTCOME_STYLE = {
    "reached": ("#1a9850", "black", "waypoint reached"),
    "skipped": ("#d73027", "black", "waypoint skipped"),
    "pending": ("#bdbdbd", "black", "waypoint not reached"),
    None: ("black", "black", "waypoints"),
}
"""Marker face, edge and legend entry of a waypoint by its outcome (None: unknown)."""
_PASSED_STYLE = ("white", "#555555", "waypoint passed over (shortcut)")
"""Any other outcome: passed over by a shortcut (`passed`, `not_targeted` in older logs)."""
_MAX_IMAGE_CELLS = 1200  # longest side of the terrain image drawn, cells
_LABEL_OFFSETS_PT = tuple(
    (round(r * np.cos(a)), round(r * np.sin(a)))
    for r in (14, 28, 42, 56)
    for a in np.radians(range(45, 405, 45))
)
"""Where an event label may go, in points from its mark, nearest first (each on a leader line)."""
_NAME_OFFSETS_PT = tuple(
    (round(r * np.cos(a)), round(r * np.sin(a))) for r in (6, 12) for a in np.radians(range(45, 405, 45))
)
"""Where a waypoint's name may go, in points from its marker, nearest first (no leader line)."""
_MARKER_HALF_PT = 4.0  # half the side of the box a marker keeps clear of labels, points
_LABEL_BOX = {"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.8}
_LEADER_LINE = {"arrowstyle": "-", "lw": 0.5, "color": "#333333"}


@dataclass(frozen=True, slots=True)
class MapEvent:
    """A marker on the map.

    Args:
        kind: ``arrival`` (green circle), ``skip`` (red cross) or any other label (black dot).
        east_m: East of the frame's reference point, metres.
        north_m: North of the frame's reference point, metres.
        label: Text drawn beside the marker.
    """

    kind: str
    east_m: float
    north_m: float
    label: str = ""


@dataclass(frozen=True, slots=True)
class RouteMark:
    """A waypoint of the route a trial drove, and what became of it.

    Args:
        name: Waypoint label (``WP1``, ...).
        east_m: East of the frame's reference point, metres.
        north_m: North of the frame's reference point, metres.
        outcome: ``reached``, ``skipped``, ``pending`` or passed over (``passed``); None when unknown.
    """

    name: str
    east_m: float
    north_m: float
    outcome: str | None = None


def render_world_figure(
    world: World,
    path: str | Path,
    route: str | None = None,
    track_enu: tuple[npt.ArrayLike, npt.ArrayLike] | None = None,
    events: Sequence[MapEvent] = (),
    output: FigureOutput | None = None,
    *,
    waypoints: Sequence[RouteMark] | None = None,
    title: str | None = None,
    start_enu: tuple[float, float] | None = None,
) -> Path:
    """Draw a world to a figure file (see `world_figure` for what is drawn).

    Args:
        world: The world.
        path: Output file (its suffix is set to the output's format).
        route: The world route whose waypoints are drawn unless `waypoints` are given, and whose start
            is marked unless `start_enu` is (the world's default if None).
        track_enu: A trajectory as (east metres, north metres) arrays, drawn as a line.
        events: Markers for arrivals, skips and the like.
        output: Format and dpi (default PNG at 150 dpi).
        waypoints: The route the trial drove, with outcomes (a mission's own waypoints, say).
        title: The figure's title (default: the world and the route's name).
        start_enu: Where the robot started, (east, north) metres.

    Returns:
        The path written.
    """
    with paper_style():
        figure = world_figure(world, route, track_enu, events, waypoints=waypoints, title=title,
                              start_enu=start_enu)  # fmt: skip
        return (output or FigureOutput()).save(figure, Path(path))


def world_figure(
    world: World,
    route: str | None = None,
    track_enu: tuple[npt.ArrayLike, npt.ArrayLike] | None = None,
    events: Sequence[MapEvent] = (),
    *,
    waypoints: Sequence[RouteMark] | None = None,
    title: str | None = None,
    start_enu: tuple[float, float] | None = None,
) -> Figure:
    """The world's map with the route, the start, a trajectory and marks; arguments as `render_world_figure`.

    The legend stands beside the map, right of the GPS colour bar, which is as tall as the map.
    """
    route_name = route or world.default_route
    marks = list(waypoints) if waypoints is not None else _world_route(world, route_name)
    route_start = None if route_name is None else world.starts[route_name]
    with paper_style():
        figure = styled_figure(8.0, 4.8)
        axes = figure.add_subplot()
        axes.grid(False)
        e0, n0, e1, n1 = world.bounds_m
        axes.set_xlim(e0, e1)
        axes.set_ylim(n0, n1)
        axes.set_aspect("equal")
        _draw_terrain(axes, world)
        _draw_gps(axes, world)
        _draw_sidewalks(axes, world)
        _draw_obstacles(axes, world)
        _draw_waypoints(axes, marks)
        start = start_enu or (None if route_start is None else (route_start.east_m, route_start.north_m))
        if start is not None:  # a world without routes, and no trial's start
            axes.plot(*start, "^", color="#2c7bb6", markersize=6, label="start")
        if track_enu is not None:
            east, north = (np.asarray(v, dtype=float) for v in track_enu)
            axes.plot(east, north, color="#2c7bb6", linewidth=1.2, label="trajectory")
        _mark_events(axes, events)
        axes.set_xlabel("east (m)")
        axes.set_ylabel("north (m)")
        axes.set_title(title or (world.title if route_name is None else f"{world.title}: {route_name}"))
        handles = [*_feature_handles(world), *axes.get_legend_handles_labels()[0]]
        figure.legend(handles=handles, loc="outside right upper")
        figure.canvas.draw()  # the layout settles the map's size before labels are placed in points
        label_marks(axes, events, [(m.east_m, m.north_m, m.name) for m in marks])
    return figure


def _world_route(world: World, route: str | None) -> list[RouteMark]:
    waypoints = () if route is None else world.routes[route]
    east, north = world.frame.to_enu([w.lat_deg for w in waypoints], [w.lon_deg for w in waypoints])
    return [RouteMark(w.name, float(e), float(n)) for e, n, w in zip(east, north, waypoints, strict=True)]


def _feature_handles(world: World) -> list[Artist]:
    """Legend entries for the park: terrain classes present, sidewalks, trees/posts and walls."""
    present = set(np.unique(world.raster.ids).tolist())
    handles: list[Artist] = [
        Patch(color=_TERRAIN_COLOURS.get(c.name, "#cccccc"), label=c.name.replace("_", " "))
        for i, c in enumerate(world.terrain_classes)
        if i in present
    ]
    handles.append(Line2D([], [], color="#555555", linewidth=0.9, label="sidewalk centre line"))
    if len(world.obstacle_circles):
        handles.append(Patch(color="#1b5e20", alpha=0.8, label="tree / post"))
    if len(world.obstacle_segments):
        handles.append(Line2D([], [], color="#4e342e", linewidth=1.5, label="wall / fence"))
    return handles


def _draw_terrain(axes: Axes, world: World) -> None:
    ids = world.raster.ids
    step = max(1, max(ids.shape) // _MAX_IMAGE_CELLS)
    colours = [_TERRAIN_COLOURS.get(c.name, "#cccccc") for c in world.terrain_classes]
    cmap = ListedColormap(colours)
    e0, n0, e1, n1 = world.bounds_m
    axes.imshow(
        ids[::step, ::step],
        cmap=cmap,
        vmin=-0.5,
        vmax=len(colours) - 0.5,
        extent=(e0, e1, n0, n1),
        interpolation="nearest",
        origin="upper",
    )


def _draw_gps(axes: Axes, world: World) -> None:
    e0, n0, e1, n1 = world.bounds_m
    east, north = np.meshgrid(np.linspace(e0, e1, 200), np.linspace(n0, n1, 200))
    sigma = world.gps_quality_at(east, north).sigma_m
    if np.ptp(sigma) == 0.0:
        return
    sigma = np.where(sigma > sigma.min(), sigma, np.nan)  # leave open sky unshaded
    contours = axes.contourf(east, north, sigma, levels=8, cmap="Purples", alpha=0.35, antialiased=True)
    bar = axes.inset_axes((1.02, 0.0, 0.03, 1.0))  # in axes units: exactly as tall as the map
    colourbar = axes.figure.colorbar(contours, cax=bar)
    colourbar.set_label("GPS error sigma per axis (m)")


def _draw_sidewalks(axes: Axes, world: World) -> None:
    for line in world.sidewalk_polylines:
        axes.plot(line[:, 0], line[:, 1], color="#555555", linewidth=0.9)


def _draw_obstacles(axes: Axes, world: World) -> None:
    for east, north, radius in world.obstacle_circles:
        axes.add_patch(Circle((east, north), radius, color="#1b5e20", alpha=0.8))
    segments = world.obstacle_segments[:, :4].reshape(-1, 2, 2)
    axes.add_collection(LineCollection(list(segments), colors="#4e342e", linewidths=1.5))


def _draw_waypoints(axes: Axes, marks: Sequence[RouteMark]) -> None:
    """The route in order (dotted) and each waypoint's marker styled by its outcome (names: `draw_events`)."""
    if not marks:
        return
    axes.plot([m.east_m for m in marks], [m.north_m for m in marks], ":", color="#333333", linewidth=0.8,
              label="route, in order")  # fmt: skip
    for outcome in dict.fromkeys(m.outcome for m in marks):
        face, edge, label = _OUTCOME_STYLE.get(outcome, _PASSED_STYLE)
        chosen = [m for m in marks if m.outcome == outcome]
        axes.plot([m.east_m for m in chosen], [m.north_m for m in chosen], "s", markerfacecolor=face,
                  markeredgecolor=edge, markersize=5, linestyle="none", label=label, zorder=4)  # fmt: skip


def draw_events(
    axes: Axes, events: Sequence[MapEvent], names: Sequence[tuple[float, float, str]] = ()
) -> None:
    """Mark arrivals, skips and other events, and label them and the named points (see `label_marks`)."""
    _mark_events(axes, events)
    label_marks(axes, events, names)


def _mark_events(axes: Axes, events: Sequence[MapEvent]) -> None:
    for kind in dict.fromkeys(event.kind for event in events):
        marker, colour = _EVENT_STYLE.get(kind, (".", "black"))
        chosen = [e for e in events if e.kind == kind]
        axes.plot(
            [e.east_m for e in chosen],
            [e.north_m for e in chosen],
            marker,
            color=colour,
            markersize=7,
            linestyle="none",
            label=kind,
        )


def label_marks(
    axes: Axes, events: Sequence[MapEvent], names: Sequence[tuple[float, float, str]] = ()
) -> None:
    """Label the events' marks and the named points (waypoints), none on another.

    A name goes right beside its point; an event's label fans out around its mark on a leader line.
    Neither covers a marker or another label, nor leaves the axes.

    Args:
        axes: The axes, with their limits and size settled (labels are placed in points).
        events: The marks drawn (an empty label: none).
        names: (east, north, text) of points already drawn, to label.
    """
    renderer = axes.figure.canvas.get_renderer()  # type: ignore[attr-defined]  # Agg canvas
    half = _MARKER_HALF_PT * axes.figure.dpi / 72.0
    points = [(e.east_m, e.north_m) for e in events] + [(east, north) for east, north, _ in names]
    placed = [Bbox.from_extents(x - half, y - half, x + half, y + half)
              for x, y in axes.transData.transform(points)] if points else []  # fmt: skip
    inside = axes.get_window_extent(renderer)
    for east, north, name in names:
        text = axes.annotate(name, (east, north), _NAME_OFFSETS_PT[0], textcoords="offset points",
                             fontsize=6.5, va="center", bbox=_LABEL_BOX)  # fmt: skip
        placed.append(_place(text, _NAME_OFFSETS_PT, placed, inside, renderer))
    for event in (e for e in events if e.label):
        anchor = (event.east_m, event.north_m)
        text = axes.annotate(event.label, anchor, _LABEL_OFFSETS_PT[0], textcoords="offset points",
                             fontsize=6, va="center", bbox=_LABEL_BOX, arrowprops=_LEADER_LINE)  # fmt: skip
        placed.append(_place(text, _LABEL_OFFSETS_PT, placed, inside, renderer))


def _place(
    text: Annotation,
    offsets: Sequence[tuple[int, int]],
    placed: list[Bbox],
    inside: Bbox,
    renderer: RendererBase,
) -> Bbox:
    """Move `text` to the first of `offsets` (points) where it is clear of `placed` and inside; its box."""
    for offset in offsets:
        text.set_position(offset)
        text.set_horizontalalignment("left" if offset[0] >= 0 else "right")
        text.update_positions(renderer)
        box = Text.get_window_extent(text, renderer)  # the text alone, not its leader line
        if (
            inside.contains(box.x0, box.y0)
            and inside.contains(box.x1, box.y1)
            and not any(box.overlaps(other) for other in placed)
        ):
            return box
    text.set_position(offsets[0])  # nowhere clear: the nearest place
    text.set_horizontalalignment("left")
    text.update_positions(renderer)
    return Text.get_window_extent(text, renderer)
