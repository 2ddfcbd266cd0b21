"""World pictures are written as PNG files."""

from pathlib import Path

import numpy as np

from bt_nav.figure_style import FigureOutput
from bt_nav.sim.render import MapEvent, render_world_figure
from bt_nav.sim.world import load_world


def test_render_world_figure_writes_a_png(tmp_path: Path) -> None:
    world = load_world("aldrich")
    track = (np.linspace(-9, -1, 20), np.linspace(-39, -76, 20))
    events = [MapEvent("arrival", -6.8, -41.9, "WP1"), MapEvent("skip", -1.0, -76.0)]
    out = render_world_figure(
        world, tmp_path / "aldrich.png", track_enu=track, events=events, output=FigureOutput("png", 60)
    )
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert (width, height) == (480, 288)  # 8 x 4.8 in: the map, and its legend beside it
    assert len(data) > 10_000
