"""Seeded noise for the simulator: named child streams per robot, drawn in fixed-size blocks.

Every random number comes from one seed per robot: `numpy.random.SeedSequence(seed)` is spawned into
named child streams (`STREAM_NAMES`: gps, compass, slip, sonar, camera), and each stream is drawn in
fixed-size blocks, a fixed number of values per event, so one stream's use never shifts another's, what
robot i sees never depends on the other robots of its batch, and the same seed gives the same trial.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from bt_nav.sim import gps
from bt_nav.sim.world_model import FloatArray

STREAM_NAMES = ("gps", "compass", "slip", "sonar", "camera")
"""Named random streams spawned from each robot's seed, in spawn order (never reorder)."""
BLOCK_STEPS = 256
"""Events drawn per refill of a noise block."""


class NoiseBlocks:
    """Per-robot random draws served one event at a time, refilled in blocks.

    Each robot has its own generator; a refill draws `BLOCK_STEPS` events of `width` values from
    every robot's generator, so what robot i sees never depends on the other robots.

    Args:
        generators: One generator per robot.
        width: Values per robot per event.
        kind: ``normal`` (standard normal) or ``uniform`` ([0, 1)).
    """

    def __init__(
        self, generators: Sequence[np.random.Generator], width: int, kind: Literal["normal", "uniform"]
    ) -> None:
        self._generators = generators
        self._width = width
        self._kind = kind
        self._block: FloatArray = np.empty((0, len(generators), width))
        self._next = 0

    def draw(self) -> FloatArray:
        """The next event's values, shape (N, width)."""
        if self._next >= self._block.shape[0]:
            self._fill()
        values: FloatArray = self._block[self._next]
        self._next += 1
        return values

    def keep(self, robots: Sequence[int]) -> None:
        """Keep only these robots (in this order); each keeps its place in its own stream."""
        self._generators = [self._generators[i] for i in robots]
        self._block = self._block[:, list(robots), :]

    def _fill(self) -> None:
        self._block = np.stack([self._refill(g) for g in self._generators], axis=1)
        self._next = 0

    def _refill(self, generator: np.random.Generator) -> FloatArray:
        shape = (BLOCK_STEPS, self._width)
        if self._kind == "normal":
            return generator.standard_normal(shape)
        return generator.random(shape)


def stream_seeds(seed: int) -> dict[str, np.random.SeedSequence]:
    """The named child seed sequences of one robot's seed (`STREAM_NAMES`)."""
    children = np.random.SeedSequence(seed).spawn(len(STREAM_NAMES))
    return dict(zip(STREAM_NAMES, children, strict=True))


@dataclass(slots=True)
class Streams:
    """The noise sources of a batch, one generator per robot per stream."""

    slip: NoiseBlocks
    gps_normal: NoiseBlocks
    gps_uniform: NoiseBlocks
    compass: NoiseBlocks
    sonar: NoiseBlocks
    camera_seeds: tuple[int, ...]

    def keep(self, robots: Sequence[int]) -> None:
        """Keep only these robots' streams (in this order)."""
        for blocks in (self.slip, self.gps_normal, self.gps_uniform, self.compass, self.sonar):
            blocks.keep(robots)
        self.camera_seeds = tuple(self.camera_seeds[i] for i in robots)

    @classmethod
    def from_seeds(cls, seeds: Sequence[int]) -> Streams:
        """One generator per robot and stream, from each robot's seed."""
        children = [stream_seeds(s) for s in seeds]

        def generators(name: str) -> list[np.random.Generator]:
            return [np.random.default_rng(c[name]) for c in children]

        gps_gens = generators("gps")
        return cls(
            slip=NoiseBlocks(generators("slip"), 3, "normal"),
            gps_normal=NoiseBlocks(gps_gens, gps.NORMALS_PER_FIX, "normal"),
            gps_uniform=NoiseBlocks(gps_gens, gps.UNIFORMS_PER_FIX, "uniform"),
            compass=NoiseBlocks(generators("compass"), 1, "normal"),
            sonar=NoiseBlocks(generators("sonar"), 3, "normal"),
            camera_seeds=tuple(int(c["camera"].generate_state(1)[0]) for c in children),
        )
