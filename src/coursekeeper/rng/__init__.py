"""Seeded random streams.  Every random source of a run draws from its own stream.

Two kinds of stream, both keyed by the run's seed and the source's name:

* :func:`stream` -- a numpy ``Generator(PCG64(SeedSequence(s, spawn_key=(crc32(name),))))``
  for draws made once per run (wave phases, a sea's components, dither programs).
* :func:`normal_source` / :class:`NormalBlocks` -- the standard normal draws made step by step
  (sensor noise, gusts, a current's random walk).  Since issue 20 they come from a
  *counter-based* generator: draw ``j`` of source ``name`` in a run with seed ``s`` is a pure
  function of ``(s, name, j)`` (:func:`normal_at`), so that the compiled kernel computes it
  where it needs it, the numpy path in blocks of any size, and both get the same numbers bit
  for bit.

The counter-based generator: the 64-bit word of draw ``j`` is SplitMix64's output
``mix(base + (j + 1) * GOLDEN)`` (Steele, Lea, Flood 2014, "Fast splittable pseudorandom
number generators"; the finaliser is Stafford's "Mix13"), ``base = run_key(s, name)``; the word
gives a standard normal by the 256-layer ziggurat of Marsaglia & Tsang (2000, "The ziggurat
method for generating random variables"), laid out as numpy's own ``standard_normal``
(8 bits of layer, 1 of sign, 52 of abscissa).  98.5 % of the draws take the table path
(integer and IEEE operations only); the others (wedges and the tail beyond ``R``) take more
words from a second counter space, ``mix(base2 + ((j << 16) + a + 1) * GOLDEN)`` for
``a = 0, 1, ...`` with ``base2 = mix(base ^ RETRY_TAG)`` (:func:`retry_key`), and evaluate
``exp`` / ``log1p`` with the platform's libm (the C functions behind Python's :mod:`math`,
which numba's compiled code calls too).  The global ``np.random`` state is never used.
"""
from __future__ import annotations

import math
import zlib
from typing import Any, Callable, Sequence

import numpy as np

from ._tables import GOLDEN, M64, MASK52, MIX1, MIX2, RETRY_TAG, ZIG_FI, ZIG_KI, ZIG_R, ZIG_WI

__all__ = ["GOLDEN", "ZIG_FI", "ZIG_KI", "ZIG_R", "ZIG_WI", "NormalBlocks", "mix64",
           "normal_at", "normal_block", "normal_source", "normals", "retry_key", "run_key",
           "run_keys", "stream"]


def mix64(z: int) -> int:
    """SplitMix64's finaliser of a Python integer (taken modulo 2**64)."""
    z &= M64
    z = ((z ^ (z >> 30)) * MIX1) & M64
    z = ((z ^ (z >> 27)) * MIX2) & M64
    return z ^ (z >> 31)


def _check_seed(seed: Any) -> int:
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed {seed!r}: must be a non-negative integer")
    return int(seed)


def run_key(seed: int, name: str) -> int:
    """The 64-bit key ``base`` of the counter-based normals of source ``name`` in the run with
    ``seed`` (any non-negative integer): ``h = mix(crc32(name) + GOLDEN)``, then
    ``h = mix(h ^ limb)`` for each 64-bit limb of the seed from the lowest (at least one),
    and ``base = mix(h + GOLDEN)`` (``mix``: :func:`mix64`, arithmetic modulo 2**64)."""
    s = _check_seed(seed)
    h = mix64(zlib.crc32(name.encode("utf-8")) + GOLDEN)
    while True:
        h = mix64(h ^ (s & M64))
        s >>= 64
        if not s:
            return mix64(h + GOLDEN)


def retry_key(base: int) -> int:
    """The key of a run's second counter space (the ziggurat's retries)."""
    return mix64(base ^ RETRY_TAG)


def _mix64_array(z: np.ndarray) -> np.ndarray:
    """:func:`mix64` of every element of a uint64 array (in place; returned)."""
    z ^= z >> np.uint64(30)
    z *= np.uint64(MIX1)
    z ^= z >> np.uint64(27)
    z *= np.uint64(MIX2)
    z ^= z >> np.uint64(31)
    return z


def run_keys(seeds: Sequence[int] | np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
    """:func:`run_key` and :func:`retry_key` of every seed, as two uint64 arrays: computed on
    arrays when every seed is below 2**64 (one limb), else seed by seed; the same numbers."""
    a = np.asarray(seeds)
    if a.ndim == 1 and a.dtype.kind in "iu" and (a.size == 0 or a.min() >= 0):
        h = _mix64_array(a.astype(np.uint64) ^ np.uint64(mix64(
            zlib.crc32(name.encode("utf-8")) + GOLDEN)))
        bases = _mix64_array(h + np.uint64(GOLDEN))
        return bases, _mix64_array(bases ^ np.uint64(RETRY_TAG))
    keys = [run_key(s, name) for s in seeds]
    return (np.array(keys, np.uint64).reshape(len(keys)),
            np.array([retry_key(k) for k in keys], np.uint64).reshape(len(keys)))


def _uniform(w: int) -> float:
    return (w >> 11) * (1.0 / 9007199254740992.0)


def _slow(w: int, base2: int, j: int) -> float:
    """The ziggurat's rare path for draw ``j`` whose first word ``w`` missed the table:
    wedge tests and the tail, on words ``a = 1, 2, ...`` of the retry space ``base2``."""
    a = 0

    def word() -> int:
        nonlocal a
        a += 1
        return mix64(base2 + (((j << 16) + a) & M64) * GOLDEN)

    while True:
        idx, neg, rabs = w & 0xFF, (w >> 8) & 1, (w >> 9) & MASK52
        x = rabs * float(ZIG_WI[idx])
        if neg:
            x = -x
        if rabs < int(ZIG_KI[idx]):
            return x
        if idx == 0:
            while True:
                xx = -(1.0 / ZIG_R) * math.log1p(-_uniform(word()))
                yy = -math.log1p(-_uniform(word()))
                if yy + yy > xx * xx:
                    return -(ZIG_R + xx) if neg else ZIG_R + xx
        f0, f1 = float(ZIG_FI[idx - 1]), float(ZIG_FI[idx])
        if (f0 - f1) * _uniform(word()) + f1 < math.exp(-0.5 * x * x):
            return x
        w = word()


def normal_at(seed: int, name: str, j: int) -> float:
    """Draw ``j`` (from 0) of the standard normals of source ``name`` in the run with
    ``seed``: the definition, one draw at a time, in plain Python."""
    base = run_key(seed, name)
    w = mix64(base + (j + 1) * GOLDEN)
    return _slow(w, retry_key(base), j)


def normal_block(bases: np.ndarray, retries: np.ndarray, j0: int, n: int,
                 out: np.ndarray | None = None) -> np.ndarray:
    """Draws ``j0 .. j0 + n - 1`` of runs with keys ``bases`` and retry keys ``retries``
    (uint64 arrays, :func:`run_key`, :func:`retry_key`), time-major: ``(n, len(bases))``,
    into ``out`` if given.  Compiled (:mod:`coursekeeper.rng._compiled`, loaded on first use):
    the numbers of :func:`normal_at`, bit for bit."""
    from ._compiled import fill
    if out is None:
        out = np.empty((n, len(bases)))
    fill(np.array([bases, retries], np.uint64), j0, out)
    return out


def _block_numpy(base: int, retry: int, j0: int, n: int) -> np.ndarray:
    """Draws ``j0 .. j0 + n - 1`` of one run in plain numpy (the table path vectorised, the
    rare path by :func:`_slow`): what a single run's source uses, so that a real-time loop
    (the helm's simulated ship) never waits for numba to load or compile."""
    J = np.arange(j0 + 1, j0 + n + 1, dtype=np.uint64)
    W = J * np.uint64(GOLDEN) + np.uint64(base)
    W ^= W >> np.uint64(30)
    W *= np.uint64(MIX1)
    W ^= W >> np.uint64(27)
    W *= np.uint64(MIX2)
    W ^= W >> np.uint64(31)
    idx = (W & np.uint64(0xFF)).astype(np.intp)
    rabs = (W >> np.uint64(9)) & np.uint64(MASK52)
    X = rabs.astype(np.float64) * ZIG_WI[idx]
    np.negative(X, out=X, where=(W & np.uint64(0x100)) != 0)
    for b in np.flatnonzero(rabs >= ZIG_KI[idx]):
        X[b] = _slow(int(W[b]), retry, j0 + int(b))
    return X


class NormalBlocks:
    """Standard normal draws for many runs, time step by time step, from per-run streams.

    ``next()`` returns an array over runs; run ``i`` sees exactly the draws
    ``normal_at(seeds[i], name, 0), normal_at(seeds[i], name, 1), ...``, computed ``block``
    steps at a time (the numbers do not depend on the block).
    """

    #: draws per run and refill (a batch of many runs: :attr:`BATCH_BLOCK`)
    BLOCK = 512
    BATCH_BLOCK = 64

    def __init__(self, seeds: Sequence[int], name: str, block: int | None = None):
        self.bases, self.retries = run_keys(seeds, name)
        n = len(self.bases)
        if block is None:
            block = self.BLOCK if n < 64 else self.BATCH_BLOCK
        self.block = block
        self.time_major = np.empty((block, n))
        self.i = block
        self.j = 0

    def next(self) -> np.ndarray:
        if self.i == self.block:
            normal_block(self.bases, self.retries, self.j, self.block, out=self.time_major)
            self.j += self.block
            self.i = 0
        v = self.time_major[self.i].copy()
        self.i += 1
        return v


def stream(seed: int, name: str) -> np.random.Generator:
    """The random stream of source ``name`` for a run with integer ``seed``."""
    key = zlib.crc32(name.encode("utf-8"))
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(_check_seed(seed),
                                                                      spawn_key=(key,))))


def normals(seeds: int | Sequence[int], name: str, n: int) -> np.ndarray:
    """The first ``n`` draws of :func:`normal_source`: shape ``(n,)`` for one seed,
    ``(len(seeds), n)`` for a sequence."""
    one = np.ndim(seeds) == 0
    ss: Sequence[int] = [int(seeds)] if one else list(seeds)  # type: ignore[arg-type]
    keys = [run_key(s, name) for s in ss]
    X = normal_block(np.array(keys, np.uint64),
                     np.array([retry_key(k) for k in keys], np.uint64), 0, n)
    return X[:, 0].copy() if one else np.ascontiguousarray(X.T)


def normal_source(seeds: int | Sequence[int], name: str) -> Callable[[], Any]:
    """An endless source of standard normal draws of source ``name``: each call returns the
    next draw, a float for one integer seed, an array over runs for a sequence of seeds.

    Computed in blocks of :attr:`NormalBlocks.BLOCK` draws, so a run of any length holds one
    block, not its whole noise record; one seed in plain numpy (:func:`_block_numpy`: no numba
    to load in a real-time loop), a sequence by the compiled generator.
    """
    if np.ndim(seeds) != 0:
        return NormalBlocks(seeds, name).next   # type: ignore[arg-type]
    base = run_key(int(seeds), name)  # type: ignore[arg-type]
    retry = retry_key(base)

    def draws() -> Any:
        j = 0
        while True:
            yield from _block_numpy(base, retry, j, NormalBlocks.BLOCK).tolist()
            j += NormalBlocks.BLOCK
    return draws().__next__
