"""The terminal map: route, waypoint numbers, track and robot scaled to a box of cells, and its legend.

Waypoint n of the route is labelled with its number n (WPn in the paper) in as many cells as it needs;
a label that would touch another, or the robot, moves to the nearest free place beside its point.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
from rich.text import Text

from bt_nav.geo import LocalFrame
from bt_nav.view.state import LatLon, ViewState, WaypointView

OUTCOME_STYLES = {"reached": "bold green", "skipped": "bold red", "passed": "dim", "pending": "bold"}
ROUTE, TRACK, ROBOT = "-", ".", "@"
_CHAR_ASPECT = 2.0  # a terminal cell is about twice as tall as it is wide
Cell = tuple[int, int]  # (column, row)
_NOTHING = "(nothing to draw)"
_UNBOUNDED = 10_000  # columns a map of no north-south extent could fill


def render_map(state: ViewState, width: int, height: int) -> Text:
    """A character map of route, waypoints and track, scaled to fit `width` x `height` cells.

    Waypoint labels are their route numbers, coloured by outcome (reached green, skipped red, passed
    over dim, the target reversed); the route is drawn with ``-``, the track with ``.``, the robot ``@``.
    """
    points = [(wp.lat_deg, wp.lon_deg) for wp in state.waypoints] + list(state.track)
    if not points or width < 2 or height < 2:
        return Text(_NOTHING, style="dim")
    grid = [[" "] * width for _ in range(height)]
    styles: dict[Cell, str] = {}
    to_cell = _cell_mapper(points, width, height)
    route = [to_cell(wp.lat_deg, wp.lon_deg) for wp in state.waypoints]
    for (c0, r0), (c1, r1) in itertools.pairwise(route):
        for col, row in _segment_cells(c0, r0, c1, r1):
            grid[row][col] = ROUTE
    for lat, lon in state.track:
        col, row = to_cell(lat, lon)
        grid[row][col] = TRACK
    taken: set[Cell] = set()
    if state.track:
        robot = to_cell(*state.track[-1])
        grid[robot[1]][robot[0]] = ROBOT
        styles[robot] = "bold yellow"
        taken.add(robot)
    for index, (wp, anchor) in enumerate(zip(state.waypoints, route, strict=True)):
        label = str(index + 1)
        cells = _place_label(anchor, len(label), width, height, taken)
        style = _waypoint_style(wp, index, state.telemetry.target_index)
        for char, (col, row) in zip(label, cells, strict=True):
            grid[row][col] = char
            styles[(col, row)] = style
        taken.update(cells)
    return _grid_text(grid, styles)


def natural_width(state: ViewState, rows: int) -> int:
    """Columns the map fills at `rows` rows, so the layout gives it no more width than it can use.

    Its points' east-west extent at the scale their north-south extent takes in those rows (one metre
    scale for both axes), and a column for a label at the edge.
    """
    points = [(wp.lat_deg, wp.lon_deg) for wp in state.waypoints] + list(state.track)
    if not points:
        return len(_NOTHING)
    lat, lon = np.array(points, dtype=float).T
    east, north = LocalFrame(float(lat.mean()), float(lon.mean())).to_enu(lat, lon)
    north_span = float(np.ptp(north)) / _CHAR_ASPECT
    if north_span <= 0.0 or rows < 2:
        return _UNBOUNDED
    return math.ceil(float(np.ptp(east)) * (rows - 1) / north_span) + 2


SYMBOL_LEGEND = Text.assemble(
    (ROUTE, "dim"), " route  ", (TRACK, "dim"), " track  ", (ROBOT, "bold yellow"), " robot"
)
"""The map's line symbols, for the map panel's bottom border."""


def render_legend(state: ViewState, width: int) -> Text:
    """What the waypoint labels and their colours mean, wrapped at item boundaries to `width` cells."""
    items: list[Text] = []
    if state.waypoints:
        first, last = state.waypoints[0].name, state.waypoints[-1].name
        count = len(state.waypoints)
        items.append(Text.assemble(("1", "bold"), f" {first}") if count == 1 else
                     Text.assemble((f"1…{count}", "bold"), f" {first}…{last}"))  # fmt: skip
    items += [
        Text.assemble(("green", OUTCOME_STYLES["reached"]), " reached"),
        Text.assemble(("red", OUTCOME_STYLES["skipped"]), " skipped"),
        Text.assemble(("dim", OUTCOME_STYLES["passed"]), " passed"),
        Text.assemble(("inverse", "reverse"), " target"),
    ]
    return wrap_items(items, width)


def wrap_items(items: Sequence[Text], width: int, gap: str = "  ") -> Text:
    """The items on lines of at most `width` cells, `gap` between neighbours, never split."""
    out, line_len = Text(no_wrap=True, overflow="crop"), 0
    for item in items:
        if line_len and line_len + len(gap) + item.cell_len > width:
            out.append("\n")
            line_len = 0
        elif line_len:
            out.append(gap)
            line_len += len(gap)
        out.append_text(item)
        line_len += item.cell_len
    return out


_LABEL_REACH = 6
"""Farthest a label moves from its point, in cells along a row (half that across rows)."""


def _place_label(anchor: Cell, length: int, width: int, height: int, taken: set[Cell]) -> list[Cell]:
    """Cells for a label over `anchor`, or the nearest free spot with a blank cell either side of it."""
    col, row = anchor
    spots = [
        (
            abs(d_row) * 2 + max(start - col, col - (start + length - 1), 0),
            abs(d_row),
            abs(start - col),
            d_row,
            start,
        )
        for d_row in range(-_LABEL_REACH // 2, _LABEL_REACH // 2 + 1)
        for start in range(col - length + 1 - _LABEL_REACH, col + _LABEL_REACH + 1)
    ]
    for *_, d_row, start in sorted(spots):
        cells = [(start + i, row + d_row) for i in range(length)]
        if _free(cells, width, height, taken):
            return cells
    start = min(max(col, 0), width - length)
    return [(start + i, row) for i in range(length)]


def _free(cells: list[Cell], width: int, height: int, taken: set[Cell]) -> bool:
    (c0, row), c1 = cells[0], cells[-1][0]
    if c0 < 0 or c1 >= width or not 0 <= row < height:
        return False
    return not any((c, row) in taken for c in range(c0 - 1, c1 + 2))


def _waypoint_style(wp: WaypointView, index: int, target_index: int | None) -> str:
    style = OUTCOME_STYLES.get(wp.outcome, "")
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

    def __call__(self, lat_deg: float, lon_deg: float) -> Cell:
        east, north = self.frame.to_enu(lat_deg, lon_deg)
        col = round((float(east) - self.east0_m) / self.m_per_col)
        row = round((self.north0_m - float(north)) / _CHAR_ASPECT / self.m_per_col)
        return min(max(col, 0), self.width - 1), min(max(row, 0), self.height - 1)


def _segment_cells(c0: int, r0: int, c1: int, r1: int) -> list[Cell]:
    steps = max(abs(c1 - c0), abs(r1 - r0), 1)
    return [(round(c0 + (c1 - c0) * i / steps), round(r0 + (r1 - r0) * i / steps)) for i in range(steps + 1)]


def _grid_text(grid: list[list[str]], styles: dict[Cell, str]) -> Text:
    text = Text(no_wrap=True)
    for row, cells in enumerate(grid):
        if row:
            text.append("\n")
        for col, char in enumerate(cells):
            text.append(char, style=styles.get((col, row), "dim" if char in ROUTE + TRACK else ""))
    return text
