"""Where each panel of the view goes on a console of a given size: a split computed from the content.

The map needs only the width its route's shape fills at the height it gets, so the tree panel on the
left gets what the map and the telemetry above it leave: room for every line's `glyph name STATUS` and,
where the console has it, `FEEDBACK_CELLS` of feedback, so the patience node's "patience ran out after
68 s" stays readable. Feedback of a node ticked this tick that still does not fit goes on lines of its own
under the node (the deepest first), as far as the events panel under the tree keeps `EVENTS_MIN_HEIGHT`.
On the right the telemetry (compact when the tree needs the width), then the map and its legend. When
the map's width leaves the left column room for the tree and the full telemetry, the telemetry moves
under the tree and the map gets the full height.
"""

from __future__ import annotations

import textwrap
from collections.abc import Callable
from dataclasses import dataclass

from bt_nav.view.state import TreeRow

PANEL_BORDER = 2
"""Cells a panel's border and padding take across its height (top and bottom lines)."""
PANEL_SIDES = 4
"""Cells a panel's border and padding take across its width."""
FULL_TELEMETRY_WIDTH = 60
"""Narrowest column that shows the telemetry in full (lat/lon, words); below it, compact."""
COMPACT_TELEMETRY_WIDTH = 43
"""Width of the compact telemetry panel: its longest rows whole, with a blank cell to spare."""
FEEDBACK_CELLS = 28
"""Feedback cells the tree panel makes room for beside its widest line when the console has them."""
FEEDBACK_MIN = 16
"""Feedback cells beside the widest line below which the telemetry is compact, to widen the tree."""
MIN_MAP_WIDTH = 30
"""Narrowest map, inside its panel: room for its border's symbol legend, whatever the route's shape."""
EVENTS_MIN_HEIGHT = 6
"""Height of the events panel that wrapped tree feedback leaves it at least (four event lines)."""
_LIVE = frozenset({"RUNNING", "SUCCESS", "FAILURE"})


@dataclass(frozen=True, slots=True)
class ViewGeometry:
    """Sizes, in cells, of every part of the view.

    Args:
        width: Console width.
        height: Console height.
        tree_width: Width of the left column (tree and events panels).
        tree_height: Height of the tree panel.
        events_height: Height of the events panel (0: none).
        telemetry_height: Height of the telemetry panel.
        compact: True when the telemetry is shown in its compact form.
        telemetry_left: True when the telemetry sits in the left column, under the tree.
        map_size: Width and height of the map itself, inside its panel.
        legend_height: Lines of the legend under the map.
        footer_height: Lines under both columns (summary, replay status).
        wrapped: Indices of the tree rows whose feedback goes on lines of its own under the row.
    """

    width: int
    height: int
    tree_width: int
    tree_height: int
    events_height: int
    telemetry_height: int
    compact: bool
    telemetry_left: bool
    map_size: tuple[int, int]
    legend_height: int
    footer_height: int
    wrapped: frozenset[int] = frozenset()

    @property
    def right_width(self) -> int:
        """Width of the right column."""
        return self.width - self.tree_width

    @property
    def inner_right_width(self) -> int:
        """Width of the right column inside a panel (the map's and the legend's width)."""
        return self.right_width - PANEL_SIDES


def tree_label_width(row: TreeRow) -> int:
    """Cells of a tree line without its feedback: indent, glyph, name and status."""
    return 2 * row.depth + 2 + len(row.name) + 1 + len(row.status)


def tree_line_width(row: TreeRow) -> int:
    """Cells of a whole tree line, feedback included."""
    return tree_label_width(row) + (2 + len(row.feedback) if row.feedback else 0)


def feedback_lines(row: TreeRow, inner_width: int) -> list[str]:
    """A row's feedback on lines of its own, `inner_width` wide, under the node's name.

    Less indented when that puts it on one line, but never left of half the row's indent.
    """
    indent = max(min(2 * row.depth + 2, inner_width - len(row.feedback)), min(row.depth, inner_width // 3))
    return [" " * indent + part for part in textwrap.wrap(row.feedback, max(inner_width - indent, 1))]


def wrap_rows(tree: tuple[TreeRow, ...], inner_width: int, spare_lines: int) -> frozenset[int]:
    """The rows whose feedback is cut on one line and goes under them in at most `spare_lines` lines.

    Only nodes ticked this tick qualify (a not-ticked node's feedback is stale); the deepest first (the
    leaves and decorators that do the work, such as the patience decorator), then the running ones,
    then the later rows (where a priority selector's working branch is).
    """
    cut = [i for i, row in enumerate(tree) if row.status in _LIVE and row.feedback
           and tree_line_width(row) > inner_width]  # fmt: skip
    chosen: set[int] = set()
    for index in sorted(cut, key=lambda i: (-tree[i].depth, tree[i].status != "RUNNING", -i)):
        lines = len(feedback_lines(tree[index], inner_width))
        if lines <= spare_lines:
            chosen.add(index)
            spare_lines -= lines
    return frozenset(chosen)


def compute_geometry(
    width: int,
    height: int,
    tree: tuple[TreeRow, ...],
    telemetry_rows: tuple[int, int],
    legend_lines: Callable[[int], int],
    map_width: Callable[[int], int],
    footer_height: int = 0,
) -> ViewGeometry:
    """Split a `width` x `height` console between the panels.

    Args:
        width: Console width in cells.
        height: Console height in lines.
        tree: The tree rows to draw.
        telemetry_rows: Rows of the full and of the compact telemetry.
        legend_lines: Lines the legend needs at a given width.
        map_width: Columns the map's route fills at a given number of rows.
        footer_height: Lines reserved under both columns.
    """
    labels = max((tree_label_width(row) for row in tree), default=10) + PANEL_SIDES
    needed = labels + len(" …")  # every node's name and status whole
    roomy = labels + 2 + FEEDBACK_CELLS  # and room for feedback
    readable = labels + 2 + FEEDBACK_MIN
    body = max(height - footer_height, 0)
    tree_base = min(len(tree) + PANEL_BORDER, body)
    full_height = telemetry_rows[0] + PANEL_BORDER

    def map_panel(lines: int) -> int:
        """Width of a map panel as wide as its route at the height `lines` leave it (legend under it)."""
        inner = max(map_width(max(lines - PANEL_BORDER - 1, 1)), MIN_MAP_WIDTH)  # a one-line legend first
        return max(map_width(max(lines - PANEL_BORDER - legend_lines(inner), 1)), MIN_MAP_WIDTH) + PANEL_SIDES

    wide_right = map_panel(body)
    wide = body - tree_base >= full_height and width - wide_right >= max(roomy, FULL_TELEMETRY_WIDTH)
    if wide:
        tree_width = width - wide_right
        compact = False
    else:
        compact = width - FULL_TELEMETRY_WIDTH < readable
        telemetry_width = COMPACT_TELEMETRY_WIDTH if compact else FULL_TELEMETRY_WIDTH
        lines_left = body - telemetry_rows[1 if compact else 0] - PANEL_BORDER
        right = max(telemetry_width, min(map_panel(lines_left), width - roomy))
        tree_width = max(width - right, min(needed, width // 2))
    right = width - tree_width
    compact = compact or (not wide and right < FULL_TELEMETRY_WIDTH)
    telemetry_height = min(telemetry_rows[1 if compact else 0] + PANEL_BORDER, body)
    under_tree = body - (telemetry_height if wide else 0)
    wrapped = wrap_rows(tree, tree_width - PANEL_SIDES, under_tree - tree_base - EVENTS_MIN_HEIGHT)
    extra = sum(len(feedback_lines(tree[i], tree_width - PANEL_SIDES)) for i in wrapped)
    tree_height = min(tree_base + extra, body)
    left_rest = under_tree - tree_height
    events_height = left_rest if left_rest > PANEL_BORDER else 0
    right_rest = body - (0 if wide else telemetry_height)
    legend_height = legend_lines(right - PANEL_SIDES)
    if right_rest < legend_height + PANEL_BORDER + 1:  # no room for a map: neither it nor its legend
        legend_height = 0
    map_rows = right_rest - legend_height - PANEL_BORDER
    return ViewGeometry(
        width=width,
        height=height,
        tree_width=tree_width,
        tree_height=tree_height,
        events_height=events_height,
        telemetry_height=telemetry_height,
        compact=compact,
        telemetry_left=wide,
        map_size=(max(right - PANEL_SIDES, 0), max(map_rows, 0)),
        legend_height=legend_height,
        footer_height=footer_height,
        wrapped=wrapped,
    )
