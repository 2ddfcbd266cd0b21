"""The options every command that plays a device from the simulator takes (`phone-sim`, `mavlink-sim`)."""

from __future__ import annotations

from typing import Annotated

import typer

WorldOption = Annotated[str, typer.Option(help="World name or folder the robot drives in.")]
RouteOption = Annotated[str | None, typer.Option(help="Route whose start the robot takes (world default).")]
SeedOption = Annotated[int, typer.Option(help="Seed of the sensor noise.")]
RateOption = Annotated[float, typer.Option(min=1.0, max=100.0, help="Simulation steps per second.")]
DurationOption = Annotated[
    float | None, typer.Option(min=0.0, help="Stop after this many seconds (default: at Ctrl-C).")
]
