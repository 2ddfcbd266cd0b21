"""Pure render functions: a `ViewState` (or an event) in, a rich renderable (or a line) out.

Nothing here reads the clock, the tree or the blackboard, so the live view and replay draw the same
picture from the same state, and tests check it on a fixed-width recording console.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
from rich.console import Group, RenderableType
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from bt_nav.blackboard.events import Event
from bt_nav.geo import LocalFrame
from bt_nav.view.state import LatLon, Telemetry, TreeRow, ViewState, WaypointView

STATUS_STYLES = {"SUCCESS": "green", "FAILURE": "red", "RUNNING": "yellow", "INVALID": "dim"}
_STATUS_GLYPHS = {"SUCCESS": "✔", "FAILURE": "✘", "RUNNING": "●", "INVALID": "·"}
_OUTCOME_STYLES = {"reached": "bold green", "skipped": "bold red", "not_targeted": "dim", "pending": "bold"}
_WAYPOINT_LABELS = "123456789ABCDEFGHIJKLMNOPQRSTUVWXYZ"
_CHAR_ASPECT = 2.0  # a terminal cell is about twice as tall as it is wide


def render_tree(state: ViewState) -> RenderableType:
    """The tree, one node a line: status glyph and colour, running branch in bold, feedback dimmed."""
    text = Text(no_wrap=True, overflow="ellipsis")
    for index, row in enumerate(state.tree):
        if index:
            text.append("\n")
        text.append_text(_tree_line(row))
    return Panel(text, title="tree", border_style="blue")


def _tree_line(row: TreeRow) -> Text:
    style = STATUS_STYLES.get(row.status, "")
    line = Text("  " * row.depth)
    line.append(f"{_STATUS_GLYPHS.get(row.status, '?')} ", style=style)
    line.append(row.name, style=f"bold {style} on grey15" if row.on_running_branch else style)
    line.append(f" {row.status}", style=style)
    if row.feedback:
        line.append(f"  {row.feedback}", style="dim")
    return line


def render_telemetry(state: ViewState) -> RenderableType:
    """Position, target, patience and counters as a two-column table."""
    table = Table.grid(padding=(0, 1))
    table.add_column(style="bold cyan", no_wrap=True)
    table.add_column()
    for label, value in _telemetry_rows(state):
        table.add_row(label, value)
    return Panel(table, title="telemetry", border_style="blue")


def _telemetry_rows(state: ViewState) -> list[tuple[str, str]]:
    tm = state.telemetry
    speed = "max" if state.speedup is None else f"{state.speedup:g}x"
    rows = [
        ("sim time", f"{state.t_s:.1f} s  (speed {speed})"),
        ("position", _position(tm)),
        ("target", _target(tm)),
        ("bearing", f"{_deg(tm.bearing_deg)} vs heading {_deg(tm.heading_deg)}"),
        ("on target", f"{tm.time_on_target_s:.1f} s"),
        ("p(wait|t)", "exempt" if tm.p_wait is None else f"{tm.p_wait:.3f}"),
        ("last draw", _draw(tm)),
        ("waypoints", f"{tm.arrivals} reached, {tm.skips} skipped  (mode {tm.mode})"),
        ("driven", f"{tm.driven_m:.0f} m, {tm.energy_j:.0f} J"),
        ("command", f"throttle {tm.throttle_us} µs, steering {tm.steering_us} µs"),
    ]
    return rows


def _position(tm: Telemetry) -> str:
    if tm.lat_deg is None or tm.lon_deg is None:
        return "no fix"
    text = f"{tm.lat_deg:.6f}, {tm.lon_deg:.6f}"
    if tm.east_m is not None and tm.north_m is not None:
        text += f"  (E {tm.east_m:.1f} m, N {tm.north_m:.1f} m)"
    return text


def _target(tm: Telemetry) -> str:
    if tm.target_index is None:
        return "none (mission complete)"
    distance = "?" if tm.distance_m is None else f"{tm.distance_m:.1f} m"
    return f"{tm.target_name} (#{tm.target_index})  {distance}"


def _deg(value: float | None) -> str:
    return "?" if value is None else f"{value:.0f}°"


def _draw(tm: Telemetry) -> str:
    draw = tm.last_draw
    if draw is None:
        return "none"
    verdict = "quit" if draw.quit else "wait"
    return f"t={draw.t_s:.0f} s  S={draw.survival:.3f}  u={draw.u:.3f}  -> {verdict}"


def render_map(state: ViewState, width: int, height: int) -> RenderableType:
    """A character map of route, waypoints and track, scaled to fit `width` x `height` cells.

    Waypoints are numbered 1-9 then A-Z and coloured by outcome (reached green, skipped red); the
    route is drawn with ``-``, the track with ``.`` and the latest fix with ``@``.
    """
    grid = [[" "] * width for _ in range(height)]
    styles: dict[tuple[int, int], str] = {}
    points = [(wp.lat_deg, wp.lon_deg) for wp in state.waypoints] + list(state.track)
    if not points or width < 2 or height < 2:
        return Text("(nothing to draw)", style="dim")
    to_cell = _cell_mapper(points, width, height)
    route = [to_cell(wp.lat_deg, wp.lon_deg) for wp in state.waypoints]
    for (c0, r0), (c1, r1) in itertools.pairwise(route):
        for col, row in _segment_cells(c0, r0, c1, r1):
            grid[row][col] = "-"
    for lat, lon in state.track:
        col, row = to_cell(lat, lon)
        grid[row][col] = "."
    for index, (wp, (col, row)) in enumerate(zip(state.waypoints, route, strict=True)):
        grid[row][col] = _WAYPOINT_LABELS[index % len(_WAYPOINT_LABELS)]
        styles[(row, col)] = _waypoint_style(wp, index, state.telemetry.target_index)
    if state.track:
        col, row = to_cell(*state.track[-1])
        grid[row][col] = "@"
        styles[(row, col)] = "bold yellow"
    return _grid_text(grid, styles)


def _waypoint_style(wp: WaypointView, index: int, target_index: int | None) -> str:
    style = _OUTCOME_STYLES.get(wp.outcome, "")
    return f"{style} reverse" if index == target_index else style


def _cell_mapper(points: Sequence[LatLon], width: int, height: int) -> _CellMapper:
    lat, lon = np.array(points, dtype=float).T
    frame = LocalFrame(float(lat.mean()), float(lon.mean()))
    east, north = frame.to_enu(lat, lon)
    span = max(float(np.ptp(east)) / (width - 1), float(np.ptp(north)) / _CHAR_ASPECT / (height - 1), 1e-9)
    return _CellMapper(frame, float(east.min()), float(north.max()), span, width, height)


class _CellMapper:
    """Maps lat/lon to (column, row) of the map with one metre scale for both axes."""

    def __init__(
        self, frame: LocalFrame, east0_m: float, north0_m: float, m_per_col: float, width: int, height: int
    ) -> None:
        self.frame, self.east0_m, self.north0_m = frame, east0_m, north0_m
        self.m_per_col, self.width, self.height = m_per_col, width, height

    def __call__(self, lat_deg: float, lon_deg: float) -> tuple[int, int]:
        east, north = self.frame.to_enu(lat_deg, lon_deg)
        col = round((float(east) - self.east0_m) / self.m_per_col)
        row = round((self.north0_m - float(north)) / _CHAR_ASPECT / self.m_per_col)
        return min(max(col, 0), self.width - 1), min(max(row, 0), self.height - 1)


def _segment_cells(c0: int, r0: int, c1: int, r1: int) -> list[tuple[int, int]]:
    steps = max(abs(c1 - c0), abs(r1 - r0), 1)
    return [(round(c0 + (c1 - c0) * i / steps), round(r0 + (r1 - r0) * i / steps)) for i in range(steps + 1)]


def _grid_text(grid: list[list[str]], styles: dict[tuple[int, int], str]) -> Text:
    text = Text(no_wrap=True)
    for row, cells in enumerate(grid):
        if row:
            text.append("\n")
        for col, char in enumerate(cells):
            text.append(char, style=styles.get((row, col), "dim" if char in ".-" else ""))
    return text


def render_view(
    state: ViewState, recent_events: Sequence[str] = (), map_size: tuple[int, int] = (56, 16)
) -> RenderableType:
    """The whole view: the tree on the left; telemetry, the map and recent events on the right.

    Args:
        state: What to draw.
        recent_events: Event lines (see `render_event_line`) to list under the map, oldest first.
        map_size: Width and height of the map in character cells.

    Returns:
        A renderable for a console or `rich.live.Live`.
    """
    right: list[RenderableType] = [
        render_telemetry(state),
        Panel(render_map(state, *map_size), title="map", border_style="blue"),
    ]
    if recent_events:
        right.append(Panel(Text("\n".join(recent_events), no_wrap=True), title="events", border_style="blue"))
    layout = Table.grid(expand=True, padding=(0, 1))
    layout.add_column(ratio=1)
    layout.add_column(ratio=1)
    layout.add_row(render_tree(state), Group(*right))
    return layout


def render_event_line(event: Event) -> str:
    """One plain line for an event: clock time, name and fields (``    12.0 s  arrival  waypoint=0``)."""
    fields = " ".join(f"{key}={_field(value)}" for key, value in event.fields.items())
    return f"{event.t_s:8.1f} s  {event.name:<16} {fields}".rstrip()


def _field(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)
