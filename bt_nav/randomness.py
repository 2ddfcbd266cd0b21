"""Seeded random streams: one seed for a whole trial, one independent named stream per consumer.

Streams are derived from (seed, name), not from the order in which consumers ask for them, so adding
a behaviour to a tree does not change the draws of the others.
"""

from __future__ import annotations

import random
import zlib

import numpy as np


class RandomStreams:
    """Named, reproducible numpy generators derived from one trial seed.

    Args:
        seed: The trial seed (a non-negative integer).
    """

    def __init__(self, seed: int) -> None:
        self.seed = int(seed)

    def generator(self, name: str) -> np.random.Generator:
        """A fresh generator for the stream `name`: the same (seed, name) always gives the same draws."""
        key = zlib.crc32(name.encode("utf-8"))
        return np.random.default_rng(np.random.SeedSequence(entropy=self.seed, spawn_key=(key,)))


def seed_everything(seed: int) -> None:
    """Seed Python's, numpy's legacy and torch's global generators, and make torch deterministic."""
    random.seed(seed)
    np.random.seed(seed % 2**32)  # legacy global state, for third-party code
    import torch

    torch.manual_seed(seed)
    torch.use_deterministic_algorithms(True, warn_only=True)
