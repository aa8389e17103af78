"""Seeded random streams.  Every random source of a run draws from its own stream.

The stream of source ``name`` in a run with seed ``s`` is
``Generator(PCG64(SeedSequence(s, spawn_key=(crc32(name),))))``: independent of the other
sources, and identical whether the run is simulated alone or as one member of a batch.  The
global ``np.random`` state is never used.
"""
from __future__ import annotations

import itertools
import zlib
from typing import Any, Callable, Sequence

import numpy as np


def stream(seed: int, name: str) -> np.random.Generator:
    """The random stream of source ``name`` for a run with integer ``seed``."""
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed {seed!r}: must be a non-negative integer")
    key = zlib.crc32(name.encode("utf-8"))
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed), spawn_key=(key,))))


class NormalBlocks:
    """Standard normal draws for many runs, time step by time step, from per-run streams.

    ``next()`` returns an array over runs; run ``i`` sees exactly the sequence of
    ``stream(seeds[i], name)``, drawn ``block`` values at a time into a reused buffer (the
    same numbers as one large draw, without allocating ``n_runs x n_steps`` arrays: first
    touches of fresh memory are expensive on virtual machines).
    """

    #: draws per run and refill
    BLOCK = 512

    def __init__(self, seeds, name: str, block: int = BLOCK):
        self.gens = [stream(int(s), name) for s in seeds]
        self.block = block
        self.run_major = np.empty((len(self.gens), block))
        self.time_major = np.empty((block, len(self.gens)))
        self.i = block

    def next(self) -> np.ndarray:
        if self.i == self.block:
            rm = self.run_major
            for j, g in enumerate(self.gens):
                g.standard_normal(out=rm[j])
            tm, t = self.time_major, 64
            for a in range(0, rm.shape[0], t):
                tm[:, a:a + t] = rm[a:a + t].T
            self.i = 0
        v = self.time_major[self.i].copy()
        self.i += 1
        return v


def normals(seeds, name: str, n: int) -> np.ndarray:
    """Standard normal draws: shape ``(n,)`` for one seed, ``(len(seeds), n)`` for a sequence."""
    if np.ndim(seeds) == 0:
        return stream(int(seeds), name).standard_normal(n)
    out = np.empty((len(seeds), n))
    for i, s in enumerate(seeds):
        out[i] = stream(int(s), name).standard_normal(n)
    return out


def normal_source(seeds: int | Sequence[int], name: str) -> Callable[[], Any]:
    """An endless source of standard normal draws of source ``name``: each call returns the
    next draw, a float for one integer seed, an array over runs for a sequence of seeds.

    Drawn in blocks of :attr:`NormalBlocks.BLOCK` (the same numbers as one large draw), so a
    run of any length holds one block, not its whole noise record.
    """
    if np.ndim(seeds) != 0:
        return NormalBlocks(seeds, name).next
    g = stream(int(seeds), name)  # type: ignore[arg-type]
    blocks = map(lambda _: g.standard_normal(NormalBlocks.BLOCK).tolist(), itertools.repeat(None))
    return itertools.chain.from_iterable(blocks).__next__
