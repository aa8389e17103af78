"""The Region cube: minimum number of decisions to the zero region (Borkowski §2.2, Defs 1-3).

``Region[j, k, l]`` is the smallest ``k*`` such that the grid node ``(r_j, e_k, delta_l)`` lies
in ``O_k*``, the set of states from which at most ``k*`` decisions (each held for ``dt``) reach
the zero region ``O_0`` (eq 8); :data:`INF` where ``O_0`` cannot be reached within ``k_max``.

Successors use nearest-node rounding (docs/borkowski.md §2)::

    j' = round((R[j,l,i] - r_1)/dr),  k' = k + round(Psi[j,l,i]/de),  l' = round((Delta - d_1)/dd)

and ``Region = 1 + min_i Region[succ(n, i)]`` (Bellman / backward reachability).

Two builders that give the same cube:

* :func:`build_region` — breadth-first search on the reversed edges, level by level, with
  the heading axis packed 64 nodes to a machine word.  Since the heading shift
  ``round(Psi/de)`` does not depend on ``k``, the predecessors of a whole heading row are the
  successor row shifted by a constant: one 64-bit shift per word serves 64 nodes.  Work per
  level is ``n_r n_d n_dec ceil(n_e/64)`` word operations, linear in the number of nodes.
* :func:`build_region_plain` — straightforward numpy value iteration over the full cube (the
  reference, about 20x slower on the default grid).
"""
from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..autopilots.base import Value
from ..errors import DataError
from .tables import Grid, Tables

#: Region value of nodes from which O_0 is not reachable (INF + 1 stays representable)
INF = np.int32(2 ** 30)


@dataclass
class Successors:
    """Successor indices of every ``(j, l, i)`` (heading-independent) and their validity.

    Attributes
    ----------
    j, l : int arrays (n_r, n_d, n_dec)
        Nearest-node rate and rudder indices of the successor.
    s : int array (n_r, n_d, n_dec)
        Heading-index shift ``k' - k``.
    ok : bool array (n_r, n_d, n_dec)
        Table cell valid and successor rate/rudder on the grid.
    """

    j: np.ndarray
    l: np.ndarray
    s: np.ndarray
    ok: np.ndarray


def successors(tables: Tables) -> Successors:
    """Nearest-node successors of the tables (docs/borkowski.md §2)."""
    g = tables.grid
    with np.errstate(invalid="ignore"):
        j = np.rint((tables.R + g.r_max) / g.dr)
        l = np.rint((tables.Delta + g.delta_max) / g.ddelta)
        s = np.rint(tables.Psi / g.de)
    ok = tables.valid & np.isfinite(j) & np.isfinite(l) & np.isfinite(s)
    ok &= (j >= 0) & (j < g.n_r) & (l >= 0) & (l < g.n_d) & (np.abs(s) < g.n_e)
    z = np.zeros_like(j)
    j, l, s = (np.where(ok, a, z).astype(np.int64) for a in (j, l, s))
    return Successors(j, l, s, ok)


def zero_region(grid: Grid) -> np.ndarray:
    """Boolean cube ``(n_r, n_e, n_d)`` of O_0 (eq 8)."""
    mr, me, md = grid.zero_mask()
    return mr[:, None, None] & me[None, :, None] & md[None, None, :]


def build_region_plain(tables: Tables, k_max: int | None = None, return_sweeps: bool = False
                       ) -> np.ndarray | tuple[np.ndarray, int]:
    """Region cube by plain value iteration (the reference builder, docs/borkowski.md §2).

    ``Region <- min(Region, 1 + min_i Region[succ(n, i)])`` over the full cube until nothing
    changes.  Returns the cube ``(n_r, n_e, n_d)`` int32 (and the number of sweeps).
    """
    g = tables.grid
    k_max = g.k_max if k_max is None else k_max
    sc = successors(tables)
    n_r, n_e, n_d, n_dec = g.n_r, g.n_e, g.n_d, g.n_dec
    n_rows = n_r * n_d
    S = int(np.max(np.abs(sc.s))) if sc.ok.any() else 0
    # layout (row = j*n_d + l, k); one extra INF row for invalid successors; INF padding in k
    V = np.full((n_rows + 1, n_e + 2 * S), INF, dtype=np.int32)
    V[:n_rows, S:S + n_e] = np.where(zero_region(g), 0, INF).transpose(0, 2, 1).reshape(n_rows, n_e)
    srow = np.where(sc.ok, sc.j * n_d + sc.l, n_rows).reshape(n_rows, n_dec)
    sk = (np.arange(n_e)[None, None, :] + S + sc.s.reshape(n_rows, n_dec)[:, :, None])
    sweeps = 0
    while True:
        best = V[srow[:, :, None], sk].min(axis=1)
        cand = np.where(best >= INF, INF, best + 1)
        cur = V[:n_rows, S:S + n_e]
        new = np.minimum(cur, np.where(cand > k_max, INF, cand)).astype(np.int32)
        sweeps += 1
        if np.array_equal(new, cur):
            break
        V[:n_rows, S:S + n_e] = new
    cube = V[:n_rows, S:S + n_e].reshape(n_r, n_d, n_e).transpose(0, 2, 1).copy()
    return (cube, sweeps) if return_sweeps else cube


class _BitBFS:
    """Precomputed gather indices of the bit-packed reverse BFS (see module docstring)."""

    def __init__(self, tables: Tables):
        g = tables.grid
        sc = successors(tables)
        self.grid = g
        n_r, n_e, n_d, n_dec = g.n_r, g.n_e, g.n_d, g.n_dec
        n_rows = n_r * n_d
        W = (n_e + 63) // 64
        self.n_rows, self.W = n_rows, W
        srow = np.where(sc.ok, sc.j * n_d + sc.l, -1).reshape(n_rows, n_dec)
        s = sc.s.reshape(n_rows, n_dec)
        # predecessor bit k of a row is successor-row bit k + s: a right shift by s of the
        # multi-word number; word w = (in[w+Q] >> b) | (in[w+Q+1] << (64-b)), Q = s // 64.
        Q = np.floor_divide(s, 64)
        b = (s - 64 * Q).astype(np.uint64)
        w = np.arange(W)[None, None, :]
        Z = (n_rows + 1) * W            # index of a zero word
        wa = w + Q[:, :, None]
        wb = wa + 1
        base = (srow * W)[:, :, None]
        good = (srow >= 0)[:, :, None]
        self.ia = np.where(good & (wa >= 0) & (wa < W), base + wa, Z).astype(np.intp)
        self.ib = np.where(good & (wb >= 0) & (wb < W), base + wb, Z).astype(np.intp)
        self.bR = np.broadcast_to(b[:, :, None], self.ia.shape).copy()
        self.bL = (np.uint64(63) - self.bR)
        # words of the valid heading bits (padding bits beyond n_e count as visited)
        bits = np.zeros(W * 64, bool)
        bits[:n_e] = True
        self.valid_words = _pack(bits[None, :])[0]

    def run(self, zero: np.ndarray, k_max: int):
        g = self.grid
        n_rows, W = self.n_rows, self.W
        F = np.zeros((n_rows + 1) * W + 1, np.uint64)
        Fr = F[:n_rows * W].reshape(n_rows, W)
        z = np.zeros((n_rows, W * 64), bool)
        z[:, :g.n_e] = zero.transpose(0, 2, 1).reshape(n_rows, g.n_e)
        Fr[:] = _pack(z)
        visited = Fr | ~self.valid_words[None, :]
        n_planes = max(1, int(k_max).bit_length())
        planes = np.zeros((n_planes, n_rows, W), np.uint64)
        ia, ib, bR, bL = self.ia, self.ib, self.bR, self.bL
        one = np.uint64(1)
        level = 0
        while level < k_max:
            B = (F[ia] >> bR) | ((F[ib] << bL) << one)
            new = np.bitwise_or.reduce(B, axis=1)
            new &= ~visited
            if not new.any():
                break
            level += 1
            visited |= new
            Fr[:] = new
            for p in range(n_planes):
                if (level >> p) & 1:
                    planes[p] |= new
        # decode: value = sum of plane bits, INF where never visited
        reached = _unpack(visited, g.n_e)
        val = np.zeros((n_rows, g.n_e), np.int32)
        for p in range(n_planes):
            if (level >> p) or p == 0:
                val += _unpack(planes[p], g.n_e).astype(np.int32) << p
        val[~reached] = INF
        return val.reshape(g.n_r, g.n_d, g.n_e).transpose(0, 2, 1).copy(), level


def _pack(bits: np.ndarray) -> np.ndarray:
    """Bool (rows, W*64) -> uint64 (rows, W), bit k of the row = bit k%64 of word k//64."""
    by = np.packbits(bits, axis=1, bitorder="little")
    return by.view("<u8").astype(np.uint64, copy=False)


def _unpack(words: np.ndarray, n: int) -> np.ndarray:
    by = np.ascontiguousarray(words.astype("<u8", copy=False)).view(np.uint8)
    return np.unpackbits(by, axis=1, bitorder="little")[:, :n].astype(bool)


def build_region(tables: Tables, k_max: int | None = None) -> np.ndarray:
    """Region cube ``(n_r, n_e, n_d)`` int32 by bit-packed reverse BFS (fast builder)."""
    g = tables.grid
    k_max = g.k_max if k_max is None else k_max
    cube, _ = _BitBFS(tables).run(zero_region(g), k_max)
    return cube


@dataclass
class KnowledgeBase:
    """Tables plus Region cube: the knowledge base of Borkowski §2.2.

    Attributes
    ----------
    tables : Tables
    region : int32 array (n_r, n_e, n_d)
    build_s : s
        Wall-clock time of the cube build (information only).
    meta : dict
        Provenance (ship, model, log file).
    far : int32 array (n_r, n_e_far, n_d) or None
        The far cube of a grid with ``far_de`` (whole circle at the coarse heading step, same
        tables; :meth:`Grid.far_grid`), else None.
    """

    tables: Tables
    region: np.ndarray
    build_s: float = 0.0
    meta: dict = field(default_factory=dict)
    far: np.ndarray | None = None

    @property
    def grid(self) -> Grid:
        return self.tables.grid

    @classmethod
    def build(cls, tables: Tables, meta: dict | None = None,
              clock: Callable[[], float] = time.perf_counter) -> "KnowledgeBase":
        t0 = clock()
        cube = build_region(tables)
        far = cls.far_tables(tables)
        cube_far = None if far is None else build_region(far)
        return cls(tables, cube, clock() - t0, dict(meta or {}), cube_far)

    @staticmethod
    def far_tables(tables: Tables) -> Tables | None:
        """The tables on the far cube's grid (the same arrays), None without a far cube."""
        g = tables.grid.far_grid()
        if g is None:
            return None
        return Tables(g, tables.R, tables.Psi, tables.Delta, tables.valid, tables.source)

    @property
    def k_max(self) -> int:
        f = self.region[self.region < INF]
        return int(f.max()) if f.size else 0

    @property
    def finite_fraction(self) -> float:
        return float(np.mean(self.region < INF))

    def index(self, r: Value, e: Value, delta: Value
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Nearest-node indices ``(j, k, l)`` and an on-grid flag (rad/s, rad, rad)."""
        g = self.grid
        j = np.rint((np.asarray(r) + g.r_max) / g.dr).astype(np.intp)
        k = np.rint((np.asarray(e) + g.e_max) / g.de).astype(np.intp)
        l = np.rint((np.asarray(delta) + g.delta_max) / g.ddelta).astype(np.intp)
        on = (j >= 0) & (j < g.n_r) & (k >= 0) & (k < g.n_e) & (l >= 0) & (l < g.n_d)
        return j, k, l, on

    def lookup(self, r: Value, e: Value, delta: Value) -> np.ndarray:
        """Region index of the nearest node of ``(r, e, delta)``; INF off the grid."""
        j, k, l, on = self.index(r, e, delta)
        g = self.grid
        v = self.region[np.clip(j, 0, g.n_r - 1), np.clip(k, 0, g.n_e - 1),
                        np.clip(l, 0, g.n_d - 1)]
        return np.where(on, v, INF)

    def summary(self) -> dict:
        far = 0 if self.far is None else int(self.far.size)
        out: dict = {"nodes": int(self.region.size) + far, "k_max": self.k_max,
                     "finite_fraction": self.finite_fraction, "build_s": self.build_s,
                     "shape": list(self.region.shape)}
        if self.far is not None:
            out["far_shape"] = list(self.far.shape)
        return out

    # ---- save / load ------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write grid, tables, cube and provenance to ``.npz`` (SI units)."""
        path = Path(path)
        arrays: dict = dict(self.tables.save_arrays())
        if self.far is not None:
            arrays["region_far"] = self.far
        np.savez_compressed(path, region=self.region, grid=json.dumps(self.grid.to_dict()),
                            meta=json.dumps(self.meta, default=str), source=self.tables.source,
                            build_s=self.build_s, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> "KnowledgeBase":
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                grid = Grid.from_dict(json.loads(str(z["grid"])))
                tb = Tables(grid, z["t_R"], z["t_Psi"], z["t_Delta"], z["t_valid"].astype(bool),
                            str(z["source"]))
                far = z["region_far"].astype(np.int32) if "region_far" in z.files else None
                kb = cls(tb, z["region"].astype(np.int32), float(z["build_s"]),
                         json.loads(str(z["meta"])), far)
        except (OSError, KeyError, ValueError) as e:
            raise DataError(f"{path}: not a knowledge-base file: {e}") from None
        if kb.region.shape != grid.shape:
            raise DataError(f"{path}: region shape {kb.region.shape} != grid {grid.shape}")
        fg = grid.far_grid()
        far_shape = None if kb.far is None else kb.far.shape
        if far_shape != (None if fg is None else fg.shape):
            raise DataError(f"{path}: far cube {far_shape} does not match the grid's far_de "
                            f"({None if fg is None else fg.shape})")
        return kb


def check_region(kb: KnowledgeBase) -> dict:
    """Invariants of the cube (docs/borkowski.md §2); raises nothing, returns a report.

    * ``zero_ok``: O_0 nodes have index 0 and no other node has;
    * ``successor_ok``: every finite node ``v >= 1`` has a successor with ``v - 1`` and none lower;
    * ``inf_ok``: INF nodes have no finite successor within ``k_max - 1``.
    """
    g = kb.grid
    reg = kb.region
    sc = successors(kb.tables)
    zero = zero_region(g)
    n_e = g.n_e
    k = np.arange(n_e)[None, :, None, None]
    kk = k + sc.s[:, None, :, :]                        # (n_r, n_e, n_d, n_dec)
    ok = sc.ok[:, None, :, :] & (kk >= 0) & (kk < n_e)
    jj = np.broadcast_to(sc.j[:, None, :, :], ok.shape)
    ll = np.broadcast_to(sc.l[:, None, :, :], ok.shape)
    sv = np.where(ok, reg[jj, np.clip(kk, 0, n_e - 1), ll], INF)
    best = sv.min(axis=-1)
    fin = reg < INF
    pos = fin & (reg >= 1)
    return {
        "zero_ok": bool(np.all(reg[zero] == 0) and np.all(reg[~zero] != 0)),
        "successor_ok": bool(np.all(best[pos] == reg[pos] - 1)),
        "inf_ok": bool(np.all(best[~fin] >= g.k_max)),
        "n_finite": int(fin.sum()),
    }
