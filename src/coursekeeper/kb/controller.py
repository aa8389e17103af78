"""The knowledge-base decision rule: vectors K, J, K* and the selection (Borkowski §2.3).

Every decision period ``dt``, for the measured ``(r, e, delta)`` with ``e = ssa(psi - psi_set)``:

1. predict the state one period ahead for each decision ``i`` by bilinear interpolation of the
   tables (eqs 5-7): ``r'_i, e'_i = e + Psi_i, delta'_i``;
2. ``K_i`` = Region index of the nearest node of the prediction (eq 10; INF off the grid);
3. near the zero region (``min K <= near_k``): the decision with the smallest ``J_i`` among those
   with ``K_i <= min K + j_slack`` (the paper: ``min K`` or ``min K + 1``);
4. far from it: among ``K_i = min K``, those with the largest ``K*_i`` (eq 12): the number of
   second-step decisions whose state at ``t + 2 dt`` has Region ``min K - 1`` (docs/borkowski.md
   §3; ``kstar="literal"`` counts those equal to the minimum of the second-step vector);
   ties broken by the smallest ``J_i``;
5. ``min K = INF``: no decision (the caller's fallback steers).

``J`` (eq 10, index 11):

* ``j_mode="literal"``: ``j_i = e'_i^2 + lam (r(t)/rate_max)^2 delta'_i^2`` as printed;
* ``j_mode="lookahead"``: ``J_i = ((e'_i + tau r'_i)/e0)^2 + lam (delta'_i/delta0)^2``
  (docs/borkowski.md §3, the heading ``tau`` seconds ahead; avoids the myopic hovering of the
  literal cost);
* ``j_mode="change"`` (default):
  ``J_i = ((e'_i + tau r'_i + tau^2/2 a'_i)/e0)^2 + lam ((delta'_i - delta)/delta0)^2``: lambda
  weighs the rudder *change*, as the paper reads it after eq (11) ("a compromise between course
  deviation (yawing) and change of rudder angle (load on the steering gear)").  The two
  other forms pull the rudder toward zero, not toward the rudder the ship needs on course (the
  Mariner needs about -1.1 deg), and the KB cycled between orders around it.
  ``a'_i = (R(r'_i, delta'_i; m = 0) - r'_i)/dt`` is the yaw acceleration with which the ship
  leaves the predicted state with its rudder held (a second read of the tables), so that the
  first term is the heading error ``tau`` seconds ahead to second order (``accel``, default on;
  where J selects, near O_0: far from it J only breaks ties between equally fast decisions).
  Without it a cost on the rudder *change* makes the order the sum of past ``e + tau r``: the
  rudder then answers the heading error and its integral but not the yaw rate, the loop on
  course is lightly damped (Mariner: a decaying swing with a period of about 45 s after each
  alteration, 6 of the run's 39 rudder reversals) and 0.5 deg of gyro noise kept it weaving
  (rudder +-5 deg, yaw rate +-0.1 deg/s).  The rudder enters the predicted acceleration
  directly, which gives the rudder the damping a PD law has.

Orders near the zero region (``orders``):

* ``"relative"``: the decisions of eq (3), ``delta + m_i ddelta_dec`` (2.5 deg steps by default);
* ``"fine"`` (default): when J selects (``min K <= near_k``), also the orders between them in
  steps of ``fine_step`` (:data:`FINE_STEP`), predicted by linear interpolation of the tables
  along the decision axis (the tables are linear in the order to within the gear's rate
  limit).  With 2.5 deg steps no decision holds the rudder the ship needs, and the KB chatters
  around it; with fine
  orders and the change-weighted J the choice is that of a quadratic cost of a continuous
  order, which has no dead band and so no standing offset.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..steering import SteeringGear
from ..units import DEG, wrap_pi
from .model import YawModel
from .region import INF, KnowledgeBase
from .tables import FAR_MARGIN, _rk4_tables

#: readings of J (module docstring); the first is the default
J_MODES = ("change", "lookahead", "literal")
#: default lambda of each reading of J (see KBController)
LAM_DEFAULT = {"change": 5.0, "lookahead": 0.5, "literal": 0.5}
#: default look-ahead time of each reading of J, s (see KBController; unused by "literal")
TAU_DEFAULT = {"change": 17.5, "lookahead": 20.0, "literal": 20.0}
#: order sets near the zero region (module docstring); the first is the default
ORDERS = ("fine", "relative")
#: step of the fine orders, rad.  0.01 deg (issue 18): with 0.1 deg the KB corrected a slowly
#: decaying heading error on course by 0.1 deg pulses (+0.1 for one 2 s period, back the next,
#: every 30-40 s): 103 reversals at 0.05 deg over the Mariner's 1600 s run against the tuned
#: FL's 13, 2.66 deg of rudder travel in the last 400 s; with 0.01 deg 28 (27 at 0.5 deg, the
#: manoeuvres') and 0.05 deg, the same settling times in the 1 deg band.  A real gear holds an
#: order change below its dead band: on course the rudder then stays where it is.
FINE_STEP = 0.01 * DEG


def _fast_path(region, g):
    """Flat cube and the per-axis scale, offset, size and stride of ``(r, e, delta)`` of grid
    ``g``: the nearest-node look-up of :meth:`KBController._lookup`."""
    return (np.ascontiguousarray(region).ravel(),
            np.array([1.0 / g.dr, 1.0 / g.de, 1.0 / g.ddelta]),
            np.array([g.r_max / g.dr, g.e_max / g.de, g.delta_max / g.ddelta]),
            np.array([g.n_r, g.n_e, g.n_d]), np.array([g.n_e * g.n_d, g.n_d, 1]))


@dataclass
class Decision:
    """One decision of the knowledge base.

    Attributes
    ----------
    i : int
        Index of the chosen decision (into ``grid.m``; for a fine order the nearest decision),
        -1 if none.
    order : rad
        Rudder order to hold for ``dt`` (nan if none).
    K, J : arrays (n_dec,)
        The vectors of eq (10) (K as int, INF off-grid).
    Kstar : array (n_dec,) or None
        Eq (12) where it was needed (far from O_0 with a tie), else None.
    kmin : int
    rule : str
        ``"J"`` (near O_0), ``"K"`` (unique min K), ``"K*"`` (tie resolved by K* and J), ``"none"``.
    """

    i: int
    order: float
    K: np.ndarray
    J: np.ndarray
    Kstar: np.ndarray | None
    kmin: int
    rule: str


class KBController:
    """Decision rule of Borkowski §2.3 on a :class:`KnowledgeBase`.

    Parameters
    ----------
    kb : KnowledgeBase
    rate_max : rad/s
        Rudder rate limit ``delta_dot_max`` of the literal J.
    j_mode : {"change", "lookahead", "literal"}
    lam : - or None
        Weight of the rudder term of J (lambda of eq 11); None: :data:`LAM_DEFAULT` of the
        ``j_mode``.  ``change``: 5, chosen on the Mariner's 90/90 deg experiment (smaller
        values reverse the rudder more often, larger ones settle later in the 0.5 deg band;
        docs/borkowski.md).  ``lookahead`` and ``literal``: 0.5 (0.1 used 40 % more rudder
        travel and, with 0.5 deg gyro noise, lost the 1 deg band in 2 of 4 seeds).
    tau : s or None
        Look-ahead time of the ``change`` and ``lookahead`` J; None: :data:`TAU_DEFAULT`.
        ``change``: 17.5 s, chosen on the Mariner with the acceleration term: 20 s settled
        6 % later in the 0.5 deg band after the port turn than before the term (171.0 against
        160.8 s), 15 s left less margin on the rudder under 0.5 deg gyro noise, and 25 s
        took 285 s to the 0.5 deg band (docs/borkowski.md §3).  ``lookahead``: 20 s.
    near_k : int
        ``min K <= near_k`` selects by J (``0``: inside O_0 only).
    j_slack : int
        J-mode candidates: ``K_i <= min K + j_slack`` (the paper's ``min K`` or ``min K + 1``:
        1, the default; our first prototype used 0, which settled 10-15 % slower in
        the 0.5 deg band on the Mariner).
    kstar : {"note", "literal"}
        Reading of eq (12) (see module docstring).
    orders : {"fine", "relative"}
        Orders considered when J selects (see module docstring).
    fine_step : rad
        Step of the fine orders (:data:`FINE_STEP`, 0.01 deg).
    accel : bool
        ``change`` J: include the predicted yaw acceleration in the heading ``tau`` ahead
        (module docstring; default True, False is the previous reading).
    """

    def __init__(self, kb: KnowledgeBase, rate_max: float, j_mode: str = "change",
                 lam: float | None = None, tau: float | None = None, near_k: int = 0,
                 j_slack: int = 1, kstar: str = "note", orders: str = "fine",
                 fine_step: float = FINE_STEP, accel: bool = True):
        if j_mode not in J_MODES:
            raise ConfigError(f"kb j_mode = {j_mode!r}: accepted {', '.join(J_MODES)}")
        if orders not in ORDERS:
            raise ConfigError(f"kb orders = {orders!r}: accepted {', '.join(ORDERS)}")
        if not (0 < fine_step <= 5 * DEG):
            raise ConfigError(f"kb fine_step = {fine_step} rad: accepted 0 < fine_step <= 5 deg")
        if not isinstance(accel, (bool, np.bool_)):
            raise ConfigError(f"kb accel = {accel!r}: accepted true, false")
        if kstar not in ("note", "literal"):
            raise ConfigError(f"kb kstar = {kstar!r}: accepted note, literal")
        if lam is None:
            lam = LAM_DEFAULT[j_mode]
        if tau is None:
            tau = TAU_DEFAULT[j_mode]
        if not (rate_max > 0) or lam < 0 or tau < 0 or near_k < 0 or j_slack < 0:
            raise ConfigError(f"kb rate_max={rate_max}, lam={lam}, tau={tau}, near_k={near_k}, "
                              f"j_slack={j_slack}: rate_max > 0, others >= 0")
        self.rate_max = float(rate_max)
        self.j_mode, self.lam, self.tau = j_mode, float(lam), float(tau)
        self.near_k, self.j_slack, self.kstar = int(near_k), int(j_slack), kstar
        self.orders, self.fine_step = orders, float(fine_step)
        self.accel = bool(accel) and j_mode == "change"
        self.set_kb(kb)

    def set_kb(self, kb: KnowledgeBase) -> None:
        """Use a (re)built knowledge base."""
        self.kb = kb
        g = kb.grid
        self._m = np.asarray(g.m, float) * g.step_dec
        self._dmax = g.delta_max
        self._e0 = max(g.e0, g.de)
        self._d0 = max(g.delta0, g.ddelta)
        # fast paths of the cube (and of the far cube, Grid.far_de, used beyond e_far)
        self._cubes = [_fast_path(kb.region, g)]
        self._e_far = math.inf
        if kb.far is not None:
            self._cubes.append(_fast_path(kb.far, g.far_grid()))
            self._e_far = g.e_max - FAR_MARGIN
        self._S = kb.tables._stack
        self._g = (g.r_max, g.dr, g.n_r - 2, g.delta_max, g.ddelta, g.n_d - 2)
        # fine orders: fractional decision positions mu (in units of the decision step) and the
        # constant matrix of their linear interpolation between neighbouring decisions
        mi = np.asarray(g.m, float)
        q = self.fine_step / g.step_dec
        n = int(math.floor((mi.max() - mi.min()) / q + 1e-9))
        self._mu = mi.min() + q * np.arange(n + 1)
        eye = np.eye(mi.size)
        o = np.argsort(mi)
        self._W = np.stack([np.interp(self._mu, mi[o], eye[o, i]) for i in range(mi.size)], 1)
        self._near = np.abs(self._mu[:, None] - mi[None, :]).argmin(axis=1)   # nearest decision
        # the table of the decision that holds the rudder, and tau^2 / (2 dt) of the J ahead
        self._R0 = np.ascontiguousarray(kb.tables.R[:, :, list(g.m).index(0)]).tolist()
        self._c_acc = 0.5 * self.tau * self.tau / g.dt

    def _cube(self, e):
        """The cube that decides at heading error ``e``: the far one beyond ``e_far``."""
        return self._cubes[1] if abs(e) > self._e_far else self._cubes[0]

    def _lookup(self, X, cube=None):
        """Region index of the nearest nodes of points ``X[..., (r, e, delta)]`` in ``cube``
        (default: the near one); INF off-grid."""
        flat_cube, scale, off, dims, strides = cube or self._cubes[0]
        idx = np.rint(X * scale + off).astype(np.intp)
        on = ((idx >= 0) & (idx < dims)).all(axis=-1)
        flat = np.where(on, idx @ strides, 0)
        return np.where(on, flat_cube[flat], INF)

    def _cell(self, r, delta):
        """Lower corner ``(j0, l0)`` of the table cell of one ``(r, delta)`` and the weights
        ``(wr, wd)`` of its bilinear read (off-grid points clamped to the edge cell)."""
        r_max, dr, jm, d_max, dd, lm = self._g
        x = (r + r_max) / dr
        y = (delta + d_max) / dd
        j0 = min(max(int(math.floor(x)), 0), jm)
        l0 = min(max(int(math.floor(y)), 0), lm)
        return j0, l0, min(max(x - j0, 0.0), 1.0), min(max(y - l0, 0.0), 1.0)

    def _predict1(self, r, delta):
        """Bilinear table read at one ``(r, delta)`` (eqs 5-7): array (n_dec, 3)."""
        j0, l0, wr, wd = self._cell(r, delta)
        B = self._S[j0:j0 + 2, l0:l0 + 2]
        return ((1.0 - wr) * (1.0 - wd)) * B[0, 0] + (wr * (1.0 - wd)) * B[1, 0] + \
            ((1.0 - wr) * wd) * B[0, 1] + (wr * wd) * B[1, 1]

    def region_of(self, r: float, e: float, delta: float) -> int:
        """Region index of a measured state (nearest node; INF off the grid)."""
        e = wrap_pi(e)
        return int(self._lookup(np.array([r, e, delta]), self._cube(e)))

    def _ahead(self, X, accel=True):
        """Heading error ``tau`` seconds after the predicted states ``X[:, (r', e', delta')]``:
        ``e' + tau r'`` and, with ``accel``, ``+ tau^2/2 a'`` (module docstring)."""
        ahead = X[:, 1] + self.tau * X[:, 0]
        if accel:
            ahead = ahead + self._c_acc * (self._held_rate(X[:, 0], X[:, 2]) - X[:, 0])
        return ahead

    def _held_rate(self, r, delta):
        """``R(r, delta; m = 0)`` at the points ``(r[q], delta[q])``: the table of the held rudder
        read bilinearly as :meth:`_predict1` reads the tables (a few points: a plain loop is
        faster than numpy's per-call overhead here)."""
        R0 = self._R0
        out = np.empty(len(r))
        for q, (rq, dq) in enumerate(zip(r.tolist(), delta.tolist())):
            j0, l0, wr, wd = self._cell(rq, dq)
            a, b = R0[j0][l0], R0[j0 + 1][l0]
            c, d = R0[j0][l0 + 1], R0[j0 + 1][l0 + 1]
            lo = a + wr * (b - a)
            out[q] = lo + wd * (c + wr * (d - c) - lo)
        return out

    def _J(self, r, delta, X, ahead):
        e1, d1 = X[:, 1], X[:, 2]
        if self.j_mode == "literal":
            return e1 * e1 + self.lam * (r / self.rate_max) ** 2 * d1 * d1
        a = ahead / self._e0
        b = (d1 - delta if self.j_mode == "change" else d1) / self._d0
        return a * a + self.lam * b * b

    def _fine(self, X, ahead, delta, r, cube):
        """The best fine order ``delta + mu ddelta_dec`` (predictions and heading ahead by linear
        interpolation of those of the decisions, ``X`` and ``ahead``, along the decision axis;
        reading the acceleration at each fine order instead changed no figure of the Mariner's
        runs): ``(nearest decision, order)``."""
        Xf = self._W @ X
        Kf = self._lookup(Xf, cube)
        Jf = self._J(r, delta, Xf, None if ahead is None else self._W @ ahead)
        jf = int(np.argmin(np.where(Kf <= Kf.min() + self.j_slack, Jf, np.inf)))
        order = delta + float(self._mu[jf]) * self.kb.grid.step_dec
        return int(self._near[jf]), min(max(order, -self._dmax), self._dmax)

    def decide(self, r: float, e: float, delta: float) -> Decision:
        """The decision for measured yaw rate ``r`` (rad/s), heading error ``e`` (rad) and rudder
        angle ``delta`` (rad)."""
        e = wrap_pi(e)
        X = self._predict1(r, delta)            # (n_dec, 3): r', dpsi, delta'
        X[:, 1] += e                            # -> e'
        r1, e1, d1 = X[:, 0], X[:, 1], X[:, 2]
        cube = self._cube(e)
        K = self._lookup(X, cube)
        kmin = int(K.min())
        near = kmin <= self.near_k
        # the acceleration term where J selects (near O_0); far from it J only breaks ties
        # between equally fast decisions, as before
        ahead = None if self.j_mode == "literal" else self._ahead(X, self.accel and near)
        J = self._J(r, delta, X, ahead)
        if kmin >= INF:
            return Decision(-1, float("nan"), K, J, None, kmin, "none")
        Kstar = None
        if near:
            if self.orders == "fine":
                i, order = self._fine(X, ahead, delta, r, cube)
                return Decision(i, order, K, J, None, kmin, "J")
            cand = K <= kmin + self.j_slack
            rule = "J"
        else:
            cand = K == kmin
            rule = "K"
            if cand.sum() > 1:
                rule = "K*"
                ic = np.nonzero(cand)[0]
                P2 = self.kb.tables.predict(r1[ic], d1[ic])       # (nc, n_dec, 3)
                P2[..., 1] += e1[ic, None]
                K2 = self._lookup(P2, cube)
                if self.kstar == "note":
                    ks = (K2 == kmin - 1).sum(axis=1)
                else:
                    ks = (K2 == K2.min(axis=1, keepdims=True)).sum(axis=1)
                Kstar = np.zeros(K.size, int)
                Kstar[ic] = ks
                cand = cand & (Kstar == ks.max())
        Jc = np.where(cand, J, np.inf)
        i = int(np.argmin(Jc))
        order = min(max(delta + self._m[i], -self._dmax), self._dmax)
        return Decision(i, float(order), K, J, Kstar, kmin, rule)


def walk_check(kb: KnowledgeBase, model: YawModel, gear: SteeringGear, n: int = 50,
               rng: np.random.Generator | None = None,
               max_steps: int | None = None,
               decide: Callable[[float, float, float], Decision] | None = None
               ) -> dict[str, Any]:
    """Drive the internal model from random finite nodes with the decision rule.

    See docs/borkowski.md §2.

    From node ``(r_j, e_k, delta_l)`` each period takes the decision ``decide(r, e, delta)``
    (default: :class:`KBController`, K then K*), holds that order
    for ``dt`` while the
    *model* (RK4, not the tables) moves, and counts the periods until the nearest node is in
    O_0.  Returns the start indices ``k0``, the step counts ``steps`` (-1: not reached) and
    their differences.
    """
    g = kb.grid
    rng = rng or np.random.default_rng(0)
    fin = np.argwhere((kb.region < INF) & (kb.region > 0))
    pick = fin[rng.choice(len(fin), size=min(n, len(fin)), replace=False)]
    r = g.r_nodes()[pick[:, 0]]
    e = g.e_nodes()[pick[:, 1]]
    d = g.d_nodes()[pick[:, 2]]
    k0 = kb.region[pick[:, 0], pick[:, 1], pick[:, 2]]
    max_steps = int(max_steps or (2 * k0.max() + 10))
    steps = np.full(len(pick), -1)
    done = np.zeros(len(pick), bool)
    if decide is None:
        ctl = KBController(kb, gear.delta_rate_max, j_slack=0)   # aim into O_0
        decide = ctl.decide
    for step in range(1, max_steps + 1):
        order = np.array([decide(r[q], e[q], d[q]).order if not done[q] else 0.0
                          for q in range(len(r))])
        order = np.where(np.isfinite(order), order, 0.0)
        r, dpsi, d = _rk4_tables(model, g, gear, r, d, order)
        e = e + dpsi
        now0 = kb.lookup(r, e, d) == 0
        hit = now0 & ~done
        steps[hit] = step
        done |= now0
        if done.all():
            break
    return {"k0": k0, "steps": steps, "diff": np.where(steps >= 0, steps - k0, np.iinfo(int).max)}
