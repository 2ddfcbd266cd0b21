"""Pure render functions: a `ViewState` and event lines in, a rich renderable sized to a console out.

Nothing here reads the clock, the tree or the blackboard, so the live view and replay draw the same
picture from the same state, and tests check it on a recording console of a fixed size.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence

from rich.console import Group, RenderableType
from rich.padding import Padding
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from bt_nav.blackboard.events import Event
from bt_nav.blackboard.mission import Tally
from bt_nav.view.layout import PANEL_BORDER, PANEL_SIDES, ViewGeometry, compute_geometry, feedback_lines
from bt_nav.view.map import SYMBOL_LEGEND, natural_width, render_legend, render_map
from bt_nav.view.state import Telemetry, TreeRow, ViewState

STATUS_STYLES = {"SUCCESS": "green", "FAILURE": "red", "RUNNING": "yellow", "INVALID": "dim"}
STATUS_GLYPHS = {"SUCCESS": "✔", "FAILURE": "✘", "RUNNING": "●", "INVALID": "·"}
_GLYPH_LEGEND = "✔ success  ✘ failure  ● running  · not ticked"
_BORDER = "blue"
_EVENT_INDENT = len("   0.0 s ")  # an event's wrapped lines start under its name


def render_tree(
    state: ViewState,
    width: int | None = None,
    height: int | None = None,
    wrapped: frozenset[int] = frozenset(),
) -> Panel:
    """The tree, one node a line: status glyph and colour, running branch in bold, feedback dimmed.

    The feedback of the rows in `wrapped` goes on lines of its own under them (see `feedback_lines`).
    """
    text = Text(no_wrap=True, overflow="ellipsis")
    for index, row in enumerate(state.tree):
        if index:
            text.append("\n")
        under = index in wrapped and width is not None
        text.append_text(_tree_line(row, feedback=not under))
        for part in feedback_lines(row, width - PANEL_SIDES) if under and width is not None else ():
            text.append("\n" + part, style="dim")
    fits = width is None or len(_GLYPH_LEGEND) + 4 <= width - PANEL_SIDES
    subtitle = Text(_GLYPH_LEGEND, style="dim") if fits else None
    return Panel(text, title="tree", subtitle=subtitle, border_style=_BORDER, width=width, height=height)


def _tree_line(row: TreeRow, feedback: bool = True) -> Text:
    style = STATUS_STYLES.get(row.status, "")
    line = Text("  " * row.depth)
    line.append(f"{STATUS_GLYPHS.get(row.status, '?')} ", style=style)
    line.append(row.name, style=f"bold {style} on grey15" if row.on_running_branch else style)
    line.append(f" {row.status}", style=style)
    if row.feedback and feedback:
        line.append(f"  {row.feedback}", style="dim")
    return line


def render_telemetry(
    state: ViewState, compact: bool = False, width: int | None = None, height: int | None = None
) -> Panel:
    """Position, target, patience and counters as a two-column table (shorter values when `compact`)."""
    table = Table.grid(padding=(0, 1))
    rows = telemetry_rows(state, compact)
    table.add_column(style="bold cyan", no_wrap=True, min_width=max(len(label) for label, _ in rows))
    table.add_column(no_wrap=True, overflow="ellipsis")
    for label, value in rows:
        table.add_row(label, value)
    return Panel(table, title="telemetry", border_style=_BORDER, width=width, height=height)


def telemetry_rows(state: ViewState, compact: bool = False) -> list[tuple[str, str]]:
    """The telemetry's (label, value) rows; `compact` fits them in about 40 columns."""
    tm = state.telemetry
    speed = "max" if state.speedup is None else f"{state.speedup:g}x"
    p_wait = "exempt" if tm.p_wait is None else f"{tm.p_wait:.3f}"
    counts = f"{Tally(tm.arrivals, tm.skips, tm.failures)} of {len(state.waypoints)}"
    if compact:
        draw = tm.last_draw
        verdict = "none" if draw is None else "quit" if draw.quit else "wait"
        return [
            ("time", f"{state.t_s:.1f} s ({speed}), {tm.mode}"),
            ("position", _position(tm, compact=True)),
            ("target", f"{'none (complete)' if tm.target_index is None else _target(tm)}, "
                       f"bearing {_deg(tm.bearing_deg)}"),
            ("heading", f"{_deg(tm.heading_deg)}, command {tm.throttle_us}/{tm.steering_us} µs"),
            ("patience", f"{tm.time_on_target_s:.1f} s on target, p {p_wait}"),
            ("last draw", "none" if draw is None else
             f"t={draw.t_s:.0f} S={draw.survival:.3f} u={draw.u:.3f} {verdict}"),
            ("waypoints", counts),
            ("driven", f"{tm.driven_m:.0f} m, {tm.energy_j:.0f} J"),
        ]  # fmt: skip
    return [
        ("sim time", f"{state.t_s:.1f} s  (speed {speed})"),
        ("position", _position(tm, compact=False)),
        ("target", _target(tm)),
        ("bearing", f"{_deg(tm.bearing_deg)} vs heading {_deg(tm.heading_deg)}"),
        ("on target", f"{tm.time_on_target_s:.1f} s"),
        ("p(wait|t)", p_wait),
        ("last draw", _draw(tm)),
        ("waypoints", f"{counts}  (mode {tm.mode})"),
        ("driven", f"{tm.driven_m:.0f} m, {tm.energy_j:.0f} J"),
        ("command", f"throttle {tm.throttle_us} µs, steering {tm.steering_us} µs"),
    ]


TELEMETRY_ROWS = (10, 8)
"""Rows of the full and of the compact telemetry."""


def _position(tm: Telemetry, compact: bool) -> str:
    local = None if tm.east_m is None or tm.north_m is None else f"E {tm.east_m:.1f} m, N {tm.north_m:.1f} m"
    if tm.lat_deg is None or tm.lon_deg is None:
        return "no fix"
    if compact:
        return local or f"{tm.lat_deg:.5f}, {tm.lon_deg:.5f}"
    return f"{tm.lat_deg:.6f}, {tm.lon_deg:.6f}" + (f"  ({local})" if local else "")


def _target(tm: Telemetry) -> str:
    if tm.target_index is None:
        return "none (mission complete)"
    distance = "?" if tm.distance_m is None else f"{tm.distance_m:.1f} m"
    return f"{tm.target_name}  {distance}"


def _deg(value: float | None) -> str:
    return "?" if value is None else f"{value:.0f}°"


def _draw(tm: Telemetry) -> str:
    draw = tm.last_draw
    if draw is None:
        return "none"
    verdict = "quit" if draw.quit else "wait"
    return f"t={draw.t_s:.0f} s  S={draw.survival:.3f}  u={draw.u:.3f}  -> {verdict}"


def closing_summary(state: ViewState, end: Event, start_s: float = 0.0) -> str:
    """The line a run ends on: how it ended, after how long, waypoints reached and skipped, distance, energy.

    Args:
        state: The state the mission ended in.
        end: The ``mission_end`` event.
        start_s: Clock time of ``mission_start``.
    """
    tm = state.telemetry
    how = str(end.fields.get("reason", "ended"))
    if "error" in end.fields:
        how += f" ({end.fields['error']})"
    return (
        f"mission {how} after {end.t_s - start_s:.1f} s: reached {tm.arrivals} of {len(state.waypoints)}, "
        f"skipped {tm.skips}{f', failed {tm.failures}' if tm.failures else ''}; driven {tm.driven_m:.0f} m, "
        f"{tm.energy_j:.0f} J"
    )


def view_geometry(state: ViewState, width: int, height: int, footer_height: int = 0) -> ViewGeometry:
    """The panel sizes `render_view` uses for this state on a `width` x `height` console."""
    return compute_geometry(
        width, height, state.tree, TELEMETRY_ROWS,
        lambda legend_width: len(render_legend(state, legend_width).split()),
        lambda rows: natural_width(state, rows), footer_height,
    )  # fmt: skip


def event_lines(events: Sequence[str], width: int, rows: int) -> list[str]:
    """The newest events whole on at most `rows` lines of `width` cells, each wrapped under its name.

    Args:
        events: Event lines (see `bt_nav.view.feed`), oldest first.
        width: Cells a line may take.
        rows: Lines to fill; when the newest event alone needs more, its first `rows` lines.
    """
    shown: list[str] = []
    indent = " " * min(_EVENT_INDENT, width // 3)
    for event in reversed(events):
        lines = textwrap.wrap(event, max(width, 1), subsequent_indent=indent)
        if len(shown) + len(lines) > rows:
            return shown or lines[:rows]
        shown = lines + shown
    return shown


def render_view(
    state: ViewState,
    recent_events: Sequence[str] = (),
    size: tuple[int, int] = (120, 40),
    footer: Sequence[str] = (),
) -> RenderableType:
    """The whole view, exactly `size` cells: tree and events on the left; telemetry, map, legend on the right.

    Args:
        state: What to draw.
        recent_events: Event lines (see `bt_nav.view.feed`) oldest first; the latest that fit are shown.
        size: Console width and height in cells.
        footer: Lines under both columns (the closing summary, replay controls).

    Returns:
        A renderable for a console or `rich.live.Live`.
    """
    geo = view_geometry(state, *size, footer_height=len(footer))
    left: list[RenderableType] = [render_tree(state, geo.tree_width, geo.tree_height, geo.wrapped)]
    telemetry = render_telemetry(state, geo.compact, None, geo.telemetry_height)
    right: list[RenderableType] = []
    (left if geo.telemetry_left else right).append(telemetry)
    if geo.events_height:
        shown = event_lines(recent_events, geo.tree_width - PANEL_SIDES, geo.events_height - PANEL_BORDER)
        events = Text("\n".join(shown) or "none yet", no_wrap=True, overflow="ellipsis")
        left.append(_panel(events, "events", geo.tree_width, geo.events_height))
    if geo.map_size[1] > 0:
        map_text = render_map(state, *geo.map_size)
        right.append(_panel(map_text, "map", geo.right_width, geo.map_size[1] + 2, SYMBOL_LEGEND))
    if geo.legend_height:
        right.append(Padding(render_legend(state, geo.inner_right_width), (0, 0, 0, 2)))
    columns = Table.grid(padding=0)
    columns.add_column(width=geo.tree_width)
    columns.add_column(width=geo.right_width)
    columns.add_row(Group(*left), Group(*right))
    if not footer:
        return columns
    return Group(columns, Text("\n".join(footer), no_wrap=True, overflow="ellipsis", style="bold"))


def _panel(body: RenderableType, title: str, width: int, height: int, subtitle: Text | None = None) -> Panel:
    return Panel(body, title=title, subtitle=subtitle, border_style=_BORDER, width=width, height=height)
