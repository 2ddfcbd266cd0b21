"""Terrain id and on-sidewalk at one point in Python floats, for ground truth in logs."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from bt_nav.sim.world_model import WorldModel


@dataclass(frozen=True, slots=True)
class TerrainLookup:
    """Terrain id and on-sidewalk at one point in Python floats, equal to the world's own queries.

    A world with a terrain raster (`bt_nav.sim.world.World`: ``raster``, ``default_terrain_id``,
    ``sidewalk_id``) is read with the same cell arithmetic as its `terrain_at`; any other world is
    asked through its `WorldModel` methods.
    """

    world: WorldModel
    ids: npt.NDArray[np.uint8] | None = None
    east_min_m: float = 0.0
    north_max_m: float = 0.0
    resolution_m: float = 1.0
    rows: int = 0
    cols: int = 0
    default_id: int = 0
    sidewalk_id: int = 0

    @classmethod
    def of(cls, world: WorldModel) -> TerrainLookup:
        """The lookup for a world."""
        raster = getattr(world, "raster", None)
        default_id, sidewalk_id = (
            getattr(world, "default_terrain_id", None),
            getattr(world, "sidewalk_id", None),
        )
        if raster is None or not isinstance(default_id, int) or not isinstance(sidewalk_id, int):
            return cls(world)
        grid = raster.grid
        rows, cols = grid.shape
        return cls(
            world,
            raster.ids,
            grid.east_min_m,
            grid.north_max_m,
            grid.resolution_m,
            rows,
            cols,
            default_id,
            sidewalk_id,
        )

    def terrain(self, east_m: float, north_m: float) -> int:
        """Terrain id at a point (`WorldModel.terrain_at`)."""
        if self.ids is None:
            return int(self.world.terrain_at(np.array([east_m]), np.array([north_m]))[0])
        col = math.floor((east_m - self.east_min_m) / self.resolution_m)
        row = math.floor((self.north_max_m - north_m) / self.resolution_m)
        if 0 <= row < self.rows and 0 <= col < self.cols:
            return int(self.ids[row, col])
        return self.default_id

    def on_sidewalk(self, east_m: float, north_m: float) -> bool:
        """True where the ground is paved (`WorldModel.on_sidewalk`)."""
        if self.ids is None:
            return bool(self.world.on_sidewalk(np.array([east_m]), np.array([north_m]))[0])
        return self.terrain(east_m, north_m) == self.sidewalk_id
