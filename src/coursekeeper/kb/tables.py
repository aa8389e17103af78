"""Computer model of the ship dynamics: the tables R, Psi, Delta (Borkowski §2.1, eqs 1-7).

For every grid node ``(r_j, delta_l)`` and each of the ``n_dec`` neighbouring rudder orders
``order_i = clip(delta_l + m_i * ddelta_dec, +-delta_max)`` (eq 3) the tables hold the state
one decision period ``dt`` later, starting from heading 0::

    R[j, l, i]     = r(t + dt)                 (rad/s)
    Psi[j, l, i]   = psi(t + dt) - psi(t)      (rad)
    Delta[j, l, i] = delta(t + dt)             (rad)

The heading does not enter the yaw dynamics, so the tables need only ``(r, delta)``; the
heading error enters through the increment ``Psi`` (docs/borkowski.md §1).  Tables are built from a
model (:func:`build_tables`: RK4 vectorised over all nodes and decisions at once, with the
plant's own steering gear) or from recorded signals (:func:`tables_from_log`, docs/borkowski.md §1).

Between nodes they are read by bilinear interpolation (eqs 5-7 with the paper's ``inter``
typo corrected, :func:`inter` / :func:`paper_inter`).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from ..autopilots.base import Value
from ..errors import ConfigError, DataError
from ..integrate import rk4_step
from ..ops import ARRAY
from ..steering import SteeringGear
from ..units import DEG
from .model import YawModel

_TOL = 1e-12
#: with a far cube (Grid.far_de), the far cube decides where |e| > e_max - FAR_MARGIN (rad)
FAR_MARGIN = 5.0 * DEG


@dataclass(frozen=True)
class Grid:
    """Grids, decisions and zero region of the knowledge base (docs/borkowski.md §1).

    Parameters
    ----------
    dt : s
        Decision period (the order is held for ``dt``).
    r_max, dr : rad/s
        Rate-of-turn grid ``-r_max .. r_max`` step ``dr`` (eq 1; zero is a node).  1.25 deg/s by
        default: the KB's full-rudder turns of the Mariner overshoot its 0.62 deg/s steady rate
        to 1.07 deg/s, which left a +-1 deg/s grid and handed over to FL mid-turn.
    e_max, de : rad
        Heading-error grid ``-e_max .. e_max`` step ``de``.  The whole circle by default, so
        that the knowledge base steers whole course changes (with +-30 deg the FL turned the
        ship until 30 deg off course at its preset rate, and the hybrid was no faster than a
        well-tuned FL).
    delta_max, ddelta : rad
        Rudder grid ``-delta_max .. delta_max`` step ``ddelta`` (eq 2).
    m : tuple of int
        Decision multipliers: ``order_i = delta + m_i ddelta_dec`` (eq 3; ``n_delta = len(m)``).
    ddelta_dec : rad or None
        Decision step (None: ``ddelta``).
    r0, e0, delta0 : rad/s, rad, rad
        Half-widths of the zero region O_0 (eq 8, Definition 1).
    h : s
        RK4 step used to fill the tables from a model.
    k_max : int
        Largest region index searched (INF beyond).
    far_de : rad or None
        With a value, a non-uniform heading axis in two cubes: this grid's heading axis
        (``|e| <= e_max`` at ``de``) near course, and a second cube over the whole circle at the
        coarser step ``far_de`` (:meth:`far_grid`, the same tables) used where ``|e| >
        e_max - FAR_MARGIN`` (docs/borkowski.md §3).  None (default): one cube.
    """

    dt: float = 2.0
    r_max: float = 1.25 * DEG
    dr: float = 0.025 * DEG
    e_max: float = 180.0 * DEG
    de: float = 0.25 * DEG
    delta_max: float = 35.0 * DEG
    ddelta: float = 2.5 * DEG
    m: tuple = (-2, -1, 0, 1, 2)
    ddelta_dec: float | None = None
    r0: float = 0.05 * DEG
    e0: float = 0.5 * DEG
    delta0: float = 5.0 * DEG
    h: float = 0.1
    k_max: int = 400
    far_de: float | None = None

    def __post_init__(self):
        for name in ("dt", "r_max", "dr", "e_max", "de", "delta_max", "ddelta", "h"):
            if not (getattr(self, name) > 0):
                raise ConfigError(f"kb grid {name} = {getattr(self, name)!r}: must be > 0")
        for name, step in (("r_max", "dr"), ("e_max", "de"), ("delta_max", "ddelta")):
            q = getattr(self, name) / getattr(self, step)
            if abs(q - round(q)) > 1e-6 or round(q) < 1:
                raise ConfigError(f"kb grid {name}/{step} = {q:.6g}: must be a whole number "
                                  ">= 1 so that zero is a grid node (paper §2.1)")
        if self.far_de is not None:
            q = np.pi / self.far_de
            if not (self.far_de >= self.de) or abs(q - round(q)) > 1e-6 \
                    or not (self.e_max < np.pi - FAR_MARGIN):
                raise ConfigError(f"kb grid far_de = {self.far_de!r} rad: accepted de <= far_de "
                                  "with 180 deg / far_de a whole number, and e_max below "
                                  f"{180 - FAR_MARGIN / DEG:g} deg")
        if self.ddelta_dec is not None and not (self.ddelta_dec > 0):
            raise ConfigError(f"kb grid ddelta_dec = {self.ddelta_dec}: must be > 0")
        if len(self.m) < 1 or 0 not in self.m or len(set(self.m)) != len(self.m):
            raise ConfigError(f"kb grid m = {self.m}: distinct integers including 0")
        if not (1 <= self.k_max <= 10000):
            raise ConfigError(f"kb grid k_max = {self.k_max}: accepted 1..10000")
        q = self.dt / self.h
        if abs(q - round(q)) > 1e-9:
            raise ConfigError(f"kb grid dt/h = {q:g}: dt must be a whole multiple of h")
        for name in ("r0", "e0", "delta0"):
            if not (getattr(self, name) >= 0):
                raise ConfigError(f"kb grid {name} = {getattr(self, name)}: must be >= 0")

    def far_grid(self) -> "Grid | None":
        """The whole-circle grid of the far cube (``far_de``), None without one."""
        if self.far_de is None:
            return None
        return replace(self, e_max=np.pi, de=self.far_de, far_de=None)

    # ---- node values -------------------------------------------------------------------
    @property
    def n_r(self) -> int:
        return 2 * int(round(self.r_max / self.dr)) + 1

    @property
    def n_e(self) -> int:
        return 2 * int(round(self.e_max / self.de)) + 1

    @property
    def n_d(self) -> int:
        return 2 * int(round(self.delta_max / self.ddelta)) + 1

    @property
    def n_dec(self) -> int:
        return len(self.m)

    @property
    def shape(self) -> tuple[int, int, int]:
        """Shape of the Region cube ``(n_r, n_e, n_d)``."""
        return self.n_r, self.n_e, self.n_d

    @property
    def nodes(self) -> int:
        return self.n_r * self.n_e * self.n_d

    @property
    def step_dec(self) -> float:
        return self.ddelta if self.ddelta_dec is None else self.ddelta_dec

    def r_nodes(self) -> np.ndarray:
        return -self.r_max + self.dr * np.arange(self.n_r)

    def e_nodes(self) -> np.ndarray:
        return -self.e_max + self.de * np.arange(self.n_e)

    def d_nodes(self) -> np.ndarray:
        return -self.delta_max + self.ddelta * np.arange(self.n_d)

    def orders(self, delta: Value) -> np.ndarray:
        """Rudder orders of the decisions at rudder angle ``delta`` (rad), eq (3), clipped."""
        return np.clip(np.asarray(delta, float)[..., None] + self.step_dec * np.asarray(self.m),
                       -self.delta_max, self.delta_max)

    def zero_mask(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Boolean masks of O_0 on each axis ``(r, e, delta)`` (eq 8)."""
        return (np.abs(self.r_nodes()) <= self.r0 + _TOL, np.abs(self.e_nodes()) <= self.e0 + _TOL,
                np.abs(self.d_nodes()) <= self.delta0 + _TOL)

    def check_sizing(self, gear: SteeringGear) -> list[str]:
        """Warnings for the grid's sizing rules, docs/borkowski.md §1 (empty if all hold)."""
        w = []
        if self.step_dec * max(abs(x) for x in self.m) > gear.delta_rate_max * self.dt + 1e-12:
            w.append(f"largest decision {max(abs(x) for x in self.m) * self.step_dec / DEG:g} deg "
                     "exceeds what the gear reaches in dt "
                     f"({gear.delta_rate_max * self.dt / DEG:g} deg)")
        if self.delta_max > gear.delta_max + 1e-12:
            w.append("rudder grid wider than the steering gear's limit")
        if self.e0 < 2 * self.de - 1e-12 or self.r0 < 2 * self.dr - 1e-12:
            w.append("zero region narrower than two grid steps on the e or r axis")
        return w

    def to_dict(self) -> dict:
        d = asdict(self)
        d["m"] = list(self.m)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Grid":
        d = dict(d)
        d["m"] = tuple(int(x) for x in d["m"])
        return cls(**d)

    @classmethod
    def parse(cls, spec: str, **base: Any) -> "Grid":
        """Grid from ``"key=value,..."`` with values in degrees/seconds at this edge.

        Keys: ``dt, r_max_deg_s, dr_deg_s, e_max_deg, de_deg, delta_max_deg, ddelta_deg,
        r0_deg_s, e0_deg, delta0_deg, h, k_max, far_de_deg``; e.g. ``"dr_deg_s=0.05,de_deg=0.5"``.
        """
        kw = dict(base)
        conv = {"r_max_deg_s": ("r_max", DEG), "dr_deg_s": ("dr", DEG), "e_max_deg": ("e_max", DEG),
                "de_deg": ("de", DEG), "delta_max_deg": ("delta_max", DEG),
                "ddelta_deg": ("ddelta", DEG), "ddelta_dec_deg": ("ddelta_dec", DEG),
                "r0_deg_s": ("r0", DEG), "e0_deg": ("e0", DEG), "delta0_deg": ("delta0", DEG),
                "dt": ("dt", 1.0), "h": ("h", 1.0), "k_max": ("k_max", None),
                "far_de_deg": ("far_de", DEG)}
        for item in filter(None, (s.strip() for s in spec.split(","))):
            if "=" not in item:
                raise ConfigError(f"--grid item {item!r}: expected key=value")
            k, v = (s.strip() for s in item.split("=", 1))
            if k not in conv:
                raise ConfigError(f"--grid key {k!r}: accepted {', '.join(conv)}")
            name, f = conv[k]
            try:
                kw[name] = int(v) if f is None else float(v) * f
            except ValueError:
                raise ConfigError(f"--grid {k}={v!r}: not a number") from None
        return cls(**kw)


# ---- interpolation (eqs 5-7) -------------------------------------------------------------
def inter(x: Value, xa: Value, xb: Value, ya: Value, yb: Value) -> Value:
    """Linear interpolation ``ya + (yb - ya) (x - xa) / (xb - xa)`` (the intended ``inter``)."""
    return ya + (yb - ya) * (x - xa) / (xb - xa)


def paper_inter(x1: Value, x2: Value, x3: Value, x4: Value, x5: Value, x6: Value) -> Value:
    """The paper's ``inter(x1..x6)`` with the misplaced bracket corrected (docs/borkowski.md §1).

    ``x1, x2``: table values at the lower and the next node; ``x3``: the measured value;
    ``x4``: grid step; ``x5``: 1-based index of the lower node; ``x6``: grid size (odd, centred
    on zero).  The lower node's value is ``x4 (x5 - (x6 + 1)/2)``, so::

        inter = (x2 - x1) (x3 - x4 (x5 - (x6 + 1)/2)) / x4 + x1
    """
    return (x2 - x1) * (x3 - x4 * (x5 - (x6 + 1) / 2.0)) / x4 + x1


@dataclass
class Tables:
    """The tables R, Psi, Delta of one grid (Borkowski §2.1), shape ``(n_r, n_d, n_dec)``.

    Attributes
    ----------
    grid : Grid
    R : rad/s
    Psi : rad
    Delta : rad
    valid : bool
        False where a table cell could not be filled (its successor is INF).
    source : str
        How the tables were made (model name, log file).
    """

    grid: Grid
    R: np.ndarray
    Psi: np.ndarray
    Delta: np.ndarray
    valid: np.ndarray
    source: str = ""
    #: samples of a recorded log behind each entry (:func:`tables_from_log`), else None
    log_count: np.ndarray | None = None

    def __post_init__(self):
        g = self.grid
        shp = (g.n_r, g.n_d, g.n_dec)
        for nm in ("R", "Psi", "Delta", "valid"):
            if getattr(self, nm).shape != shp:
                raise DataError(f"table {nm} has shape {getattr(self, nm).shape}, grid needs {shp}")
        self._stack = np.ascontiguousarray(np.stack([self.R, self.Psi, self.Delta], axis=-1))

    def predict(self, r: Value, delta: Value) -> np.ndarray:
        """State one period ahead for every decision, by bilinear interpolation (eqs 5-7).

        Parameters
        ----------
        r : rad/s, scalar or array (n,)
        delta : rad, same shape

        Returns
        -------
        array (..., n_dec, 3): ``r(t+dt)``, ``psi(t+dt) - psi(t)``, ``delta(t+dt)``.
        Off-grid inputs are clamped to the grid edge (callers check the range).
        """
        g = self.grid
        x = (np.asarray(r, float) + g.r_max) / g.dr
        y = (np.asarray(delta, float) + g.delta_max) / g.ddelta
        j0 = np.clip(np.floor(x).astype(np.intp), 0, g.n_r - 2)
        l0 = np.clip(np.floor(y).astype(np.intp), 0, g.n_d - 2)
        wr = np.clip(x - j0, 0.0, 1.0)[..., None, None]
        wd = np.clip(y - l0, 0.0, 1.0)[..., None, None]
        S = self._stack
        a = S[j0, l0]
        b = S[j0 + 1, l0]
        c = S[j0, l0 + 1]
        d = S[j0 + 1, l0 + 1]
        lo = a + wr * (b - a)      # inter along r at the lower rudder node
        hi = c + wr * (d - c)      # ... and at the next one (n4 = n3 + n_delta)
        return lo + wd * (hi - lo)  # inter along delta (eq 5)

    def save_arrays(self, prefix: str = "t_") -> dict[str, np.ndarray]:
        return {prefix + "R": self.R, prefix + "Psi": self.Psi, prefix + "Delta": self.Delta,
                prefix + "valid": self.valid}


def _rk4_tables(model, grid: Grid, gear: SteeringGear, r0, d0, order):
    """Integrate ``psi' = r, r' = model.rdot(r, delta), delta' = gear.rate`` over ``dt``."""
    h = grid.h
    n = int(round(grid.dt / h))

    def F(z, order, _):
        r, d = z[1], z[2]
        return [r, model.rdot(r, d), gear.rate(order, d, ARRAY)]

    z = [np.zeros_like(r0), r0.copy(), d0.copy()]
    for _ in range(n):
        z = rk4_step(F, z, h, order)
    psi, r, d = z
    return r, psi, d


def build_tables(model: YawModel, grid: Grid = Grid(), gear: SteeringGear = SteeringGear(),
                 source: str = "model") -> Tables:
    """Fill R, Psi, Delta from an internal model (docs/borkowski.md §1).

    One RK4 integration (step ``grid.h``) over all ``n_r * n_d * n_dec`` starts at once.

    Parameters
    ----------
    model : YawModel
        ``rdot(r, delta)`` vectorised (rad/s^2), e.g. :class:`~coursekeeper.kb.model.RBFYaw`.
    grid : Grid
    gear : SteeringGear
        The plant's steering gear (the same limits as the ship's, docs/borkowski.md §1).
    """
    R0, D0 = np.meshgrid(grid.r_nodes(), grid.d_nodes(), indexing="ij")
    R0 = np.repeat(R0[:, :, None], grid.n_dec, axis=2)
    D0 = np.repeat(D0[:, :, None], grid.n_dec, axis=2)
    order = np.broadcast_to(grid.orders(grid.d_nodes())[None], R0.shape)
    R, P, D = _rk4_tables(model, grid, gear, R0, D0, order)
    valid = np.isfinite(R) & np.isfinite(P) & np.isfinite(D)
    return Tables(grid, R, P, D, valid, source)


def tables_from_log(t: np.ndarray, psi: np.ndarray, r: np.ndarray, delta: np.ndarray,
                    order: np.ndarray, grid: Grid = Grid(),
                    gear: SteeringGear = SteeringGear(), fill_model: YawModel | None = None,
                    min_count: int = 1,
                    snap_tol: float = 0.5, source: str = "log") -> Tables:
    """Tables from recorded signals (docs/borkowski.md §1; Borkowski 2017's inference engine).

    For every window ``[t, t + dt]`` of the log during which the order was constant, the start
    is binned to the nearest ``(r_j, delta_l)`` node and to the decision ``i`` whose offset
    ``m_i ddelta_dec`` is nearest to ``order - delta`` (only when it is within half a decision
    step); the end states are averaged per bin.  Empty bins come from ``fill_model`` (e.g. a
    :func:`~coursekeeper.kb.model.fit_rbf` fit to the same log) or are marked invalid.

    Parameters
    ----------
    t : s, shape (n,), uniform sampling
    psi : rad (continuous or wrapped; increments are wrapped)
    r : rad/s
    delta : rad (measured rudder angle)
    order : rad (rudder order)
    fill_model : YawModel or None
    min_count : int
        Samples a bin needs to be taken from the log rather than from ``fill_model``.
    snap_tol : -
        Use only window starts within ``snap_tol`` grid steps of their node in ``r`` and
        ``delta`` (0.5: every start; smaller values trade data for accuracy).
    """
    from ..units import wrap_pi
    t = np.asarray(t, float)
    if t.size < 3:
        raise DataError("log too short for knowledge-base tables")
    h = float(np.median(np.diff(t)))
    if not (h > 0) or np.max(np.abs(np.diff(t) - h)) > 1e-6 * max(1.0, h) + 1e-9:
        raise DataError("log time stamps must be uniformly spaced")
    n = int(round(grid.dt / h))
    if abs(n * h - grid.dt) > 1e-6 * grid.dt or n < 1:
        raise DataError(f"log sample period {h:g} s does not divide the decision period "
                        f"{grid.dt:g} s")
    psi, r, delta, order = (np.asarray(a, float) for a in (psi, r, delta, order))
    N = t.size - n
    # order constant over the window: no change in order within [s, s + n)
    ch = np.concatenate([[0], np.cumsum(np.abs(np.diff(order)) > 1e-9)])
    const = ch[n - 1:n - 1 + N] == ch[:N] if n > 1 else np.ones(N, bool)
    s = np.nonzero(const)[0]
    xj = (r[s] + grid.r_max) / grid.dr
    xl = (delta[s] + grid.delta_max) / grid.ddelta
    j = np.rint(xj).astype(int)
    l = np.rint(xl).astype(int)
    rel = (order[s] - delta[s]) / grid.step_dec
    m = np.asarray(grid.m)
    i = np.argmin(np.abs(rel[:, None] - m[None, :]), axis=1)
    ok = (np.abs(rel - m[i]) <= 0.5) & (np.abs(xj - j) <= snap_tol + 1e-9)
    ok &= ((np.abs(xl - l) <= snap_tol + 1e-9) & (j >= 0) & (j < grid.n_r) & (l >= 0)
           & (l < grid.n_d))
    s, j, l, i = s[ok], j[ok], l[ok], i[ok]
    shp = (grid.n_r, grid.n_d, grid.n_dec)
    flat = np.ravel_multi_index((j, l, i), shp)
    cnt = np.bincount(flat, minlength=np.prod(shp)).reshape(shp)
    sums = [np.bincount(flat, w, minlength=np.prod(shp)).reshape(shp)
            for w in (r[s + n], wrap_pi(psi[s + n] - psi[s]), delta[s + n])]
    have = cnt >= max(1, min_count)
    with np.errstate(invalid="ignore", divide="ignore"):
        avg = [np.where(have, x / np.maximum(cnt, 1), np.nan) for x in sums]
    if fill_model is not None:
        base = build_tables(fill_model, grid, gear)
        R = np.where(have, avg[0], base.R)
        P = np.where(have, avg[1], base.Psi)
        D = np.where(have, avg[2], base.Delta)
        valid = np.ones(shp, bool)
    else:
        R, P, D = (np.where(have, a, 0.0) for a in avg)
        valid = have
    tb = Tables(grid, R, P, D, valid, source)
    tb.log_count = cnt
    return tb
