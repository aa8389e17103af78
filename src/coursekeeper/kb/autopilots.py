"""Autopilots of Borkowski's system (the registry builds them by name ``kb``,
``fl-adaptive``, ``kb-hybrid`` with the factories of :mod:`.factories`).

* :class:`FLAutopilot` — the feedback-linearising adaptive autopilot alone (:mod:`.fl`);
* :class:`KBHybrid` — knowledge base (:mod:`.controller`) + FL + switch (:mod:`.switching`),
  with on-line identification (by default :class:`~coursekeeper.kb.model.ScaleIdentifier`,
  one time scale on the prior; with ``id_model="full"``
  :class:`~coursekeeper.kb.model.PEIdentifier`) on the data of every mode, which rebuilds
  the tables and the Region cube when the identified model has changed materially (relative
  change of ``|theta|`` or ``b`` above ``rebuild_tol``), and an optional rudder dither (off
  by default) to excite it.

The FL runs every ``dt`` (default 0.2 s); the KB decides every ``grid.dt`` (default 2 s) and
holds its order in between.  Neither reads the true plant state: only the measured heading,
yaw rate and rudder angle.
"""
from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..autopilots.base import Autopilot, Measurement, Value
from ..errors import ConfigError
from ..ops import SCALAR, Ops
from ..reference import ReferenceModel3
from ..rng import stream
from ..steering import SteeringGear
from ..units import DEG, KNOT, wrap_pi
from .controller import KBController
from .fl import FLAdaptive
from .model import (
    FroudeIdentifier,
    PEIdentifier,
    RBFYaw,
    ScaleIdentifier,
    YawModel,
    at_speed_ratio,
    project,
)
from .region import INF, KnowledgeBase
from .switching import FL, KB, Switch
from .tables import build_tables

#: identified models kept in KBHybrid.id_history (at 2 s periods: 5.6 h)
ID_HISTORY = 10_000
#: rebuild policies (KBHybrid ``rebuild_at``); the first is the default
REBUILD_AT = ("steady", "fl-start", "fl", "always")
#: on-line identifiers (KBHybrid ``id_model``); the first is the default
#: (scale: the one that meets issue 18's steering target on the Mariner from a halved and a
#: doubled model; full: f and b free, which the Mariner's closed-loop data never determine)
ID_MODELS = {"scale": ScaleIdentifier, "full": PEIdentifier, "froude": FroudeIdentifier}
#: "steady": KB periods in a row with the state in the zero region and the order moving by at
#: most STEADY_DORDER per period: a steady course (the zero region alone admits 5 deg of rudder,
#: and a KB with a wrong model cycles through it)
STEADY_PERIODS = 3
STEADY_DORDER = 0.5 * DEG
#: "steady": ship time (s) from the start of a build to the swap of the tables: the build runs in
#: a worker thread meanwhile (0.3-2.6 s of wall time for the default cube on a shared 2-core
#: machine), so that the 0.2 s steering period never waits for it at the helm
REBUILD_LEAD_S = 10.0
#: "steady": after this long (s) with a rebuild due and no steady course, the zero region alone
#: is safe enough: a KB whose wrong tables keep it cycling on course never holds still
REBUILD_WAIT_S = 120.0

#: speed scheduling of the tables (``schedule``): time constant (s) of the filter on the speed
#: measured on a steady course, the speed the tables are built for
SCHED_TAU = 30.0
#: ... and the default relative change of that speed from the tables' that rebuilds them
SCHED_TOL = 0.02

_BUILDER = None


def _builder():
    """The one worker thread that builds knowledge bases in the background (made on first use;
    builds queue behind each other)."""
    global _BUILDER
    if _BUILDER is None:
        from concurrent.futures import ThreadPoolExecutor
        _BUILDER = ThreadPoolExecutor(max_workers=1, thread_name_prefix="kb-rebuild")
    return _BUILDER


def _build_kb(model, grid, gear, t, clock):
    """Tables and cube from ``model``; returns ``(kb, wall seconds)``."""
    t0 = clock()
    tb = build_tables(model, grid, gear, source="on-line identified")
    kb = KnowledgeBase.build(tb, {"rebuilt_at_s": t})
    return kb, clock() - t0


#: gain of the observer's rudder-bias integrator (s): about a minute to learn a bias on the
#: Mariner (rate innovation ~ b h d / l_r, b ~ 0.0017 1/s^2)
INTEGRAL_L_D = 2.0
#: ... learnt only while the Region index of the state is at most this (near course)
INTEGRAL_K = 2


def default_reference(r_max: float = 0.5 * DEG, omega: float = 0.06) -> ReferenceModel3:
    """Reference model of the FL (docs/borkowski.md §4): ``omega = 0.06 rad/s``, ``zeta = 1``."""
    return ReferenceModel3(omega=omega, zeta=1.0, r_max=r_max, a_max=0.05 * DEG)


class HeadingObserver:
    """Model-based alpha-beta observer of ``(psi, r)`` for the knowledge base's look-ups.

    Predicts with the KB's own model ``r' = f(r) + b delta`` (the measured rudder angle is
    exact) and corrects with the gyro and rate-sensor innovations::

        psi_hat += h r_hat;  r_hat += h (f(r_hat) + b delta)
        psi_hat += l_psi nu_psi;  r_hat += l_rpsi nu_psi + l_r (r_m - r_hat)

    The Region cube is sharp at the zero region (e0 = 0.5 deg): a 0.5 deg gyro noise read raw
    puts the state in the wrong region every period (measured: rudder +-12 deg, 1.3 deg
    excursions); filtered, the KB behaves as in calm water.

    With ``l_d > 0`` it also estimates a constant rudder bias ``d`` (the ship behaves as the
    model with rudder ``delta + d``: an asymmetry, a steady wind, a model whose neutral rudder
    is off) by integrating the rate innovation, ``d += l_d (r_m - r_hat)``; the KB then decides
    in the model's rudder frame, which is the integral action that removes the standing offset.

    Parameters
    ----------
    model : YawModel
    h : s
    l_psi : -, l_rpsi : 1/s, l_r : -, l_d : s
        Observer gains per step.
    """

    def __init__(self, model: YawModel, h: float, l_psi: float = 0.3, l_rpsi: float = 0.01,
                 l_r: float = 0.2, l_d: float = 0.0):
        self.model, self.h = model, float(h)
        self.l_psi, self.l_rpsi, self.l_r = float(l_psi), float(l_rpsi), float(l_r)
        self.l_d = float(l_d)
        self.psi = self.r = self.d = 0.0

    def reset(self, psi: float, r: float) -> None:
        self.psi, self.r, self.d = float(psi), float(r), 0.0

    def update(self, psi_m: float, r_m: float, delta: float,
               learn_bias: bool = True) -> tuple[float, float]:
        h = self.h
        self.psi += h * self.r
        self.r += h * float(self.model.rdot(self.r, delta + self.d))
        nu = wrap_pi(psi_m - self.psi)
        nu_r = r_m - self.r
        self.psi += self.l_psi * nu
        self.r += self.l_rpsi * nu + self.l_r * nu_r
        if learn_bias:
            self.d += self.l_d * nu_r
        return self.psi, self.r


def _single_run_reset(ap, ops, n_runs, meas0, psi_set0):
    """Common start of a run of the (single-run) KB/FL autopilots: FL law at the ship's state."""
    if n_runs is not None:
        raise ConfigError(f"autopilot {ap.name!r} runs one ship at a time (not vectorised)")
    Autopilot.reset(ap, ops, n_runs, meas0, psi_set0)
    ap.law.reset(psi_set0 if meas0 is None else meas0.psi, 0.0 if meas0 is None else meas0.r)


class FLAutopilot(Autopilot):
    """Feedback-linearising adaptive autopilot with RBF approximator (Borkowski §2.4).

    Parameters
    ----------
    law : FLAdaptive
    dt : s
    """

    name = "fl-adaptive"
    vectorized = False
    internal_names = ("e", "psi_d", "r_d", "f_hat", "b_hat", "s")
    internal_units = ("rad", "rad", "rad/s", "rad/s^2", "-", "-")

    def __init__(self, law: FLAdaptive, dt: float = 0.2):
        super().__init__(dt)
        if abs(law.h - self.dt) > 1e-12:
            raise ConfigError(f"FL law step {law.h} s != autopilot dt {self.dt} s")
        self.law = law

    def reset(self, ops: Ops = SCALAR, n_runs: int | None = None,
              meas0: Measurement | None = None, psi_set0: Value = 0.0) -> None:
        _single_run_reset(self, ops, n_runs, meas0, psi_set0)
        self._set = psi_set0

    def step(self, t: float, meas: Measurement, psi_set: Value) -> Value:
        if psi_set != self._set:              # new set course: restart the reference bumplessly
            self.law.reinit(meas.psi, meas.r, meas.delta)
            self._set = psi_set
        return self.law.command(meas.psi, meas.r, meas.delta, float(psi_set))

    def internal_values(self) -> tuple[float, ...]:
        L = self.law
        return (L.e, L.psi_d, L.r_d, L.f_hat, L.b_hat, L.s)


@dataclass(frozen=True)
class HybridConfig:
    """The options of :class:`KBHybrid` beyond its parts (the ``kb-hybrid`` and ``kb`` registry
    factories build it from their options of the same names; ``dither`` in rad here,
    ``dither_deg`` at the factory).  Checked on construction, except ``dither``'s bound, which
    depends on the gear (:class:`KBHybrid`).

    Parameters
    ----------
    identify : bool
        Run the on-line identifier (on the data of every mode: course changes and the KB's
        own decisions excite it) and rebuild tables + cube on material model changes.
    rebuild_at : str
        When the tables may be rebuilt from the identified model (identification itself runs
        in every mode):

        * ``"steady"`` (default): at a safe moment, for a KB that steers all the time.  A build
          starts once the model is determined (the gates below) at a safe moment
          (:meth:`_safe`: a steady course — the state in the zero region and the order still —
          or FL steering, or the zero region alone once a rebuild has waited
          ``REBUILD_WAIT_S``); it runs in a worker thread, and the new tables take over
          ``REBUILD_LEAD_S`` of ship time later at the next safe moment, bumplessly: the
          observer's rudder bias (the integral state) is carried over so that the new model
          predicts the same yaw acceleration as the old one at the swap (:meth:`_swap`).  In
          a simulation faster than real time the swap waits for the thread, so runs stay
          reproducible.
        * ``"fl"`` (the paper's "adaptation while FL steers"): every KB period while FL
          steers, built and swapped at once; with fine orders and integral action the KB
          steers the whole run and this never fires;
        * ``"fl-start"``: only at the first KB period of each FL phase (a set-course change, a
          KB -> FL hand-over);
        * ``"always"``: every KB period in any mode, built and swapped at once.
    id_forget : -
        Forgetting factor per identification window (2 s): memory ~ 400 s at 0.995.
    id_pe_min : -
        Persistent-excitation threshold of the identifier (:class:`PEIdentifier`).
    id_model : str
        ``"scale"`` (default): :class:`ScaleIdentifier`, the prior's shape kept and one time
        scale identified (with its 95 % interval); ``"full"``: :class:`PEIdentifier`, ``f``
        and ``b`` free (follows a ship whose steady-turn map changes, e.g. with its speed;
        on the Mariner its excitation check never lets it move); ``"froude"``:
        :class:`FroudeIdentifier`, a three-function ``f`` on rows normalised by the measured
        speed (needs ``U0``).
    U0 : m/s or None
        The design speed of the prior (the factories give the ship's).
    schedule : bool
        The tables follow the speed measured on a steady course (filter ``schedule_tau``, s):
        rebuilt from the model Froude-scaled to it (:meth:`_tables_model`) once it has moved
        by more than ``schedule_tol`` (relative) from the tables' speed, through the steady
        policy's worker thread and bumpless swap; ``sched_log`` lists ``(t, speed)``.
    id_sd_max : - or None
        Largest relative standard error of ``b`` (of the time scale, with ``"scale"``) at
        which the identifier moves; None: the identifier's default (0.03 full, 0.15 scale).
        On the Mariner the closed-loop data misfit the full model by more than 3 %
        (docs/borkowski.md §8), so its identifier stays put.
    id_cover_min : -
        Least information on ``f`` at +-0.2 and +-0.4 deg/s before a rebuild (turns to both
        sides in memory).
    dither : rad
        Amplitude of a rudder dither added to every order (0: off).  A random telegraph
        signal of +-``dither`` held for ``dither_hold`` s: it excites the identifier on a
        steady course; the budget is ``dither`` of extra rudder angle at any time.
    dither_hold : s
    dither_seed : int
        Seed of the dither's random stream.
    rebuild_tol : -
        Relative parameter change that triggers a rebuild.
    rebuild_min_s : s
        Least time between rebuilds.
    rebuild_gain : -
        A rebuild also needs the identified model's RMS prediction error on the last 60
        windows to be below ``rebuild_gain`` times that of the model the KB was built from.
    observer : bool
        Feed the KB (decisions, region indices) from a :class:`HeadingObserver` on the KB's
        model instead of the raw measurements (the FL always gets the raw ones, as alone).
    integral : bool
        Integral action of the KB (with ``observer``): the observer estimates a rudder bias
        (gain ``l_d = INTEGRAL_L_D``) and the KB decides on ``delta + d``, ordering its choice
        minus ``d``.  Without it the KB holds course about 0.08 deg off on the Mariner (its
        model's neutral rudder is not the ship's).
    adapt_fl_in_kb : bool
        Keep adapting the FL estimates while the KB steers (default False: the FL's tracking
        error means nothing while another law chooses the rudder).
    """

    identify: bool = True
    rebuild_tol: float = 0.1
    rebuild_min_s: float = 20.0
    adapt_fl_in_kb: bool = False
    rebuild_gain: float = 0.8
    observer: bool = True
    integral: bool = True
    id_forget: float = 0.995
    id_pe_min: float = 2.0
    dither: float = 0.0
    dither_hold: float = 4.0
    dither_seed: int = 0
    rebuild_at: str = "steady"
    id_cover_min: float = 0.1
    id_sd_max: float | None = None
    id_model: str = next(iter(ID_MODELS))
    U0: float | None = None
    schedule: bool = False
    schedule_tol: float = SCHED_TOL
    schedule_tau: float | None = None

    def __post_init__(self) -> None:
        if self.id_sd_max is not None and not (self.id_sd_max > 0):
            raise ConfigError(f"id_sd_max {self.id_sd_max}: accepted id_sd_max > 0")
        if self.id_model not in ID_MODELS:
            raise ConfigError(f"id_model {self.id_model!r}: accepted {', '.join(ID_MODELS)}")
        if (self.id_model == "froude" or self.schedule) and not (
                self.U0 is not None and self.U0 > 0):
            raise ConfigError(f"kb speed scheduling and id_model froude need the model's speed "
                              f"U0 > 0 m/s, got {self.U0}")
        if self.schedule and self.identify and self.id_model == "froude":
            raise ConfigError("kb options schedule and id_model=froude: the froude identifier "
                              "already builds its tables at the speed of its data; use one")
        if not (0 < self.schedule_tol <= 0.5):
            raise ConfigError(f"kb option schedule_tol = {self.schedule_tol}: accepted 0 < tol "
                              "<= 0.5")
        if self.schedule_tau is not None and not (self.schedule_tau > 0):
            raise ConfigError(f"kb option schedule_tau = {self.schedule_tau}: accepted > 0 s")
        if self.rebuild_at not in REBUILD_AT:
            raise ConfigError(f"rebuild_at {self.rebuild_at!r}: accepted "
                              f"{', '.join(REBUILD_AT)}")
        if not (self.id_cover_min >= 0) or not (int(self.dither_seed) >= 0):
            raise ConfigError(f"id_cover_min {self.id_cover_min}, dither_seed "
                              f"{self.dither_seed}: accepted id_cover_min >= 0, dither_seed >= 0")
        if not (self.dither >= 0.0) or not (self.dither_hold > 0):
            raise ConfigError(f"dither {self.dither / DEG:.3g} deg, hold {self.dither_hold} s: "
                              "accepted dither_deg >= 0, hold > 0 s")


class KBHybrid(Autopilot):
    """Knowledge base + FL adaptive autopilot with switching (Borkowski §2.3-2.4, Fig. 2).

    Parameters
    ----------
    kb : KnowledgeBase
        Built beforehand (from a model or a trial log).
    law : FLAdaptive
        The FL law (same tuning as the FL-alone autopilot for comparisons).
    gear : SteeringGear
        The plant's gear (used when tables are rebuilt).
    config : HybridConfig
        Identification, rebuilds, observer, dither and speed scheduling (its fields).
    controller : dict
        Options of :class:`KBController` (``j_mode, lam, tau, near_k, j_slack, kstar``).
    switch : Switch
    prior : RBFYaw or None
        The model the KB was built from (the identifier's start); required with ``identify``.
    dt : s
    """

    name = "kb-hybrid"
    repr_fields = Autopilot.repr_fields + (("U0", "kn", 1 / KNOT), ("n_kb", "", 1.0),
                                           ("integral", "", 1.0), ("identify", "", 1.0))
    vectorized = False
    internal_names = ("mode_kb", "region", "kmin", "e", "psi_d", "f_hat", "b_hat", "rebuilds")
    internal_units = ("-", "-", "-", "rad", "rad", "rad/s^2", "-", "-")

    def __init__(self, kb: KnowledgeBase, law: FLAdaptive, gear: SteeringGear,
                 config: HybridConfig | None = None, controller: dict | None = None,
                 switch: Switch | None = None, prior: RBFYaw | None = None, dt: float = 0.2,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        super().__init__(dt)
        c = HybridConfig() if config is None else config
        g = kb.grid
        q = g.dt / self.dt
        if abs(q - round(q)) > 1e-9 or round(q) < 1:
            raise ConfigError(f"kb decision period {g.dt} s must be a whole multiple of dt "
                              f"{self.dt} s")
        if abs(law.h - self.dt) > 1e-12:
            raise ConfigError(f"FL law step {law.h} s != autopilot dt {self.dt} s")
        if c.identify and prior is None:
            raise ConfigError("kb-hybrid with identify needs the prior model of its knowledge base")
        if c.schedule and prior is None:
            raise ConfigError("kb option schedule needs the prior model of its knowledge base")
        if not (c.dither <= 0.1 * gear.delta_max):
            raise ConfigError(f"dither {c.dither / DEG:.3g} deg, hold {c.dither_hold} s: accepted "
                              f"0 <= dither_deg <= {0.1 * gear.delta_max / DEG:.3g} (a tenth of "
                              "the rudder limit), hold > 0 s")
        self.config = c
        self.n_kb = int(round(q))
        self.kb0 = kb
        self.law = law
        self.gear = gear
        self.ctl_opts = dict(controller or {})
        self.ctl = KBController(kb, gear.delta_rate_max, **self.ctl_opts)
        self.switch = switch or Switch()
        self.prior = prior
        self.identify = bool(c.identify)
        self.rebuild_tol, self.rebuild_min_s = float(c.rebuild_tol), float(c.rebuild_min_s)
        self.rebuild_gain = float(c.rebuild_gain)
        self.id_forget, self.id_pe_min = float(c.id_forget), float(c.id_pe_min)
        self.id_sd_max = None if c.id_sd_max is None else float(c.id_sd_max)
        self.id_model, self.U0, self.schedule = c.id_model, c.U0, bool(c.schedule)
        self.schedule_tol = float(c.schedule_tol)
        self.schedule_tau = SCHED_TAU if c.schedule_tau is None else float(c.schedule_tau)
        self.rebuild_at = c.rebuild_at
        self.id_cover = np.array([-0.4, -0.2, 0.2, 0.4]) * DEG     # rad/s, see _maybe_rebuild
        self.id_cover_min = float(c.id_cover_min)
        self.dither, self.dither_hold = float(c.dither), float(c.dither_hold)
        self.dither_seed = int(c.dither_seed)
        self.use_observer = bool(c.observer) and prior is not None
        self.integral = bool(c.integral) and self.use_observer
        self.obs = (HeadingObserver(prior, self.dt, l_d=INTEGRAL_L_D if self.integral else 0.0)
                    if prior is not None and self.use_observer else None)
        self.adapt_fl_in_kb = bool(c.adapt_fl_in_kb)
        self.clock = clock

    def reset(self, ops: Ops = SCALAR, n_runs: int | None = None,
              meas0: Measurement | None = None, psi_set0: Value = 0.0) -> None:
        _single_run_reset(self, ops, n_runs, meas0, psi_set0)
        self.ctl.set_kb(self.kb0)
        self.switch.reset()
        self.mode = self.switch.mode
        self._set = psi_set0
        self._tick = 0
        self._order = 0.0 if meas0 is None else meas0.delta
        self.k_now = int(INF)
        self.kmin = int(INF)
        self.rebuilds = 0
        self.rebuild_s: list[float] = []
        self.switch_log: list[tuple] = []   # (t, new mode, order before, order after)
        self._last_rebuild_t = -math.inf
        # (t, identified [theta..., b], b_info, b_sd, the same at U0, observer's rudder bias
        # rad, the scale's 95 % interval widened and plain and its residuals' lag-1
        # autocorrelation, or None) every KB period, in any mode: the model, the
        # excitation check's two figures, the model at the design speed (id_model=froude), the
        # KB's integral state and the time-scale identifier's interval (widened for its
        # residuals' autocorrelation), the last ID_HISTORY of them (43 200 periods a day)
        self.id_history: deque[tuple] = deque(maxlen=ID_HISTORY)
        self._fl_start = False
        self._steady = 0                    # KB periods in a row in the zero region
        self._meas_delta = self._order      # measured rudder at the present KB period
        self._kb_state = (0.0, 0.0, self._order)   # (r, e, delta) the KB decides on
        # (future, model, t started, speed) of a build under way
        self._pending: tuple | None = None
        self._due_since = None              # ship time since which a rebuild has been due
        # per swap of the steady policy (rad): (t, order held before, order with the new
        # tables, the same had the bias not been carried over, the order the old tables would
        # have given, whether the KB steered)
        self.swaps: list[tuple] = []
        self.rebuild_t: list[float] = []    # ship times of the rebuilds (s)
        self.rebuild_errors: list[str] = []  # builds that failed (the old tables kept)
        self._u_tab = self.U0               # speed (m/s) the tables are built for
        self._u_on: float | None = None     # filtered speed measured on a steady course
        self.sched_log: list[tuple] = []    # (t, speed of the new tables m/s) per reschedule
        if self.identify:
            assert self.prior is not None, "identification starts from a prior model"
            sd: dict[str, float] = {} if self.id_sd_max is None else {"b_sd_max": self.id_sd_max}
            if self.id_model == "froude" and self.U0 is not None:      # checked > 0 above
                sd["U0"] = self.U0
            self.idf = ID_MODELS[self.id_model](self.prior, self.dt, window_s=self.kb0.grid.dt,
                                                forget=self.id_forget, pe_min=self.id_pe_min,
                                                **sd)
            self._built_from = self.prior.params().copy()
            self._kb_model = self.prior.copy()
        self._prev_out = self._order
        self._dither_rng = stream(self.dither_seed, "kb-dither")
        self._dither_v, self._dither_next, self._dither_x = 0.0, 0.0, 0.0
        if self.obs is not None:
            assert self.prior is not None       # an observer is built on a prior only
            self.obs.model = self.prior
            self.obs.reset(self.law.psi_d, 0.0 if meas0 is None else meas0.r)

    def _bias(self) -> float:
        """The observer's rudder bias the KB decides on (0 without integral action)."""
        return self.obs.d if (self.integral and self.obs is not None) else 0.0

    def _rebuild_now(self) -> bool:
        """May a build start at this KB period (``rebuild_at``)?"""
        if self.rebuild_at == "always":
            return True
        if self.mode != FL:
            return False
        if self.rebuild_at == "fl":
            return True
        now, self._fl_start = self._fl_start, False
        return now

    def _safe(self, t: float | None = None) -> bool:
        """A safe moment to change the tables: FL steers (the tables do not choose the rudder),
        or a steady course: the state in the zero region and the order moving by at most
        ``STEADY_DORDER`` per period for ``STEADY_PERIODS`` KB periods; or, once a rebuild has
        been due for ``REBUILD_WAIT_S`` at ship time ``t``, the zero region alone."""
        if self.mode == FL or self._steady >= STEADY_PERIODS:
            return True
        return (t is not None and self._due_since is not None and self.k_now == 0
                and t - self._due_since >= REBUILD_WAIT_S)

    def _rebuild_due(self, t) -> bool:
        """The identified model has moved materially from the KB's, is determined (both sides)
        and predicts fresh data better than the KB's model."""
        p = self.idf.model.params()
        ref = self._built_from
        th_rel = np.linalg.norm(p[:-1] - ref[:-1]) / max(float(np.linalg.norm(ref[:-1])), 1e-12)
        b_rel = abs(p[-1] - ref[-1]) / abs(ref[-1])
        if not (max(th_rel, b_rel) > self.rebuild_tol
                and t - self._last_rebuild_t >= self.rebuild_min_s):
            return False
        # the data must determine f on both sides (a model right for starboard turns only
        # would spoil the tables for port ones), and the identified model must predict
        # fresh data better than the KB's
        cover = getattr(self.idf, "determines_f", None)
        if cover is not None and not cover(self.id_cover, self.id_cover_min):
            return False
        return len(self.idf._rows) >= 10 and (
            self.idf.residual(self.idf.model)
            < self.rebuild_gain * self.idf.residual(self._kb_model))

    def _maybe_rebuild(self, t):
        """Build from the identified model and swap at once if a rebuild is due (the ``fl``,
        ``fl-start`` and ``always`` policies)."""
        if self._rebuild_due(t):
            m = self.idf.model.copy()
            kb, wall_s = _build_kb(self._tables_model(m, self._u_tab), self.kb0.grid,
                                   self.gear, t, self.clock)
            self._swap(t, m, kb, wall_s, u=self._u_tab)

    def _tables_model(self, model, u):
        """The model the tables are built from: ``model`` (at the design speed ``U0``) at the
        speed ``u`` (m/s) by Froude scaling (:func:`~coursekeeper.kb.model.at_speed_ratio`:
        ``f_u(r) = q^2 f(r / q)``, ``b_u = q^2 b``, ``q = u / U0``) with ``schedule``; else
        ``model`` itself."""
        if not self.schedule or u is None or abs(u / self.U0 - 1.0) < 1e-12:
            return model
        q = u / self.U0
        # slower: f_u on [-span, span] would read f beyond its centres, where it is only
        # extrapolated (the stand-in's 10 kn model came out 12 % off on +-0.3 deg/s); fit
        # where it is known and let the basis extrapolate beyond, as the model itself does
        span = float(np.max(np.abs(model.centres))) * min(1.0, q)
        return project(at_speed_ratio(model, q), model, span)

    def _due(self, t):
        """``(model at U0, speed)`` of tables to build now, or None: the identified model when
        a rebuild is due (:meth:`_rebuild_due`), else with ``schedule`` the present model at
        the steady-course speed once that has moved by more than ``schedule_tol`` from the
        tables'."""
        u = self._u_on if (self.schedule and self._u_on is not None) else self._u_tab
        if self.identify and self.rebuild_at == "steady" and self._rebuild_due(t):
            return self.idf.model.copy(), u
        if (self.schedule and u is not None and self._u_tab is not None
                and abs(u / self._u_tab - 1.0) > self.schedule_tol):
            base = self._kb_model if self.identify else self.prior
            assert base is not None, "schedule needs the prior model (checked on construction)"
            return base.copy(), u
        return None

    def _swap(self, t, model, kb, wall_s, u=None):
        """The tables of ``model`` take over.  Bumpless: while the KB steers, the observer's
        rudder bias ``d`` is carried over so that the new model predicts the yaw acceleration
        the old one did at the observer's state, ``f_new(r) + b_new (delta + d_new) = f_old(r)
        + b_old (delta + d_old)``; on a steady course both then hold the rudder the ship needs.
        While FL steers (the ship may be turning, where the models differ most and the bias is
        not learnt) it is carried on course instead: the new model with ``d_new`` holds course
        at the rudder the old one did, ``-f_new(0)/b_new - d_new = -f_old(0)/b_old - d_old``
        (carried at a turn's state, a doubled model's bias came out at -11.5 deg)."""
        self.ctl.set_kb(kb)
        self.rebuild_s.append(wall_s)
        self._built_from = model.params().copy()
        tm = self._tables_model(model, u)
        if self.obs is not None:
            o, d = self.obs, self._meas_delta
            acc = float(o.model.rdot(o.r, d + o.d))
            if self.integral and self.mode == KB:
                o.d = (acc - float(tm.f(o.r))) / tm.b - d
            elif self.integral:
                held = -float(o.model.f(0.0)) / o.model.b - o.d
                o.d = -float(tm.f(0.0)) / tm.b - held
            o.model = tm
        if u is not None and u != self._u_tab:
            self.sched_log.append((float(t), float(u)))
            self._u_tab = u
        self._kb_model = model.copy()
        self._last_rebuild_t = t
        self.rebuild_t.append(float(t))
        self.rebuilds += 1

    def _steady_rebuild(self, t):
        """The ``steady`` policy, at a KB period before the decision: start a build when one is
        due at a safe moment; swap a finished one ``REBUILD_LEAD_S`` later at a safe moment."""
        if self._pending is None:
            due = self._due(t)
            if due is None:
                self._due_since = None
                return
            if self._due_since is None:
                self._due_since = t
            if self._safe(t):
                m, u = due
                fut = _builder().submit(_build_kb, self._tables_model(m, u), self.kb0.grid,
                                        self.gear, t, self.clock)
                self._pending = (fut, m, t, u)
            return
        fut, m, t0, u = self._pending
        if t - t0 < REBUILD_LEAD_S - 1e-9 or not self._safe(t):
            return
        self._pending = None
        self._due_since = None
        held = self._order
        r_k, e, d_kb = self._kb_state
        bias_old = self._bias()
        would = self.ctl.decide(r_k, e, d_kb + bias_old).order - bias_old
        try:
            built = fut.result()            # waits only when ship time runs ahead of the thread
        except Exception as exc:            # noqa: BLE001 - the old tables keep steering
            self.rebuild_errors.append(f"{t:.1f} s: {type(exc).__name__}: {exc}")
            return
        self._swap(t, m, built[0], built[1], u=u)
        bias = self._bias()
        new = self.ctl.decide(r_k, e, d_kb + bias).order - bias
        no_carry = self.ctl.decide(r_k, e, d_kb + bias_old).order - bias_old
        self.swaps.append((t, held, new, no_carry, would, self.mode == KB))

    def step(self, t: float, meas: Measurement, psi_set: Value) -> Value:
        psi, r, d = meas.psi, meas.r, meas.delta
        psi_set = float(psi_set)                # one ship at a time (not vectorised)
        self._dither_share()
        if psi_set != self._set:
            self.law.reinit(psi, r, d)
            self._set = psi_set
            self._fl_start = True
        kb_tick = self._tick % self.n_kb == 0
        self._tick += 1
        if self.obs is not None:
            # the bias is learnt near course only: in a turn the KB's model errors (its fit is
            # poor beyond 20 deg of rudder) would wind it up (measured: 1.1-1.6 deg overshoot)
            psi_k, r_k = self.obs.update(psi, r, d, learn_bias=self.k_now <= INTEGRAL_K)
        else:
            psi_k, r_k = psi, r
        e = wrap_pi(psi_k - psi_set)
        bias = self._bias()     # the KB decides in its model's frame
        # ... and on the rudder it ordered: the dither's share of the measured angle (the gear's
        # answer to the dither alone) is taken out, else every decision "holds" the dithered
        # rudder and the orders random-walk by the dither (measured on the Mariner: rudder
        # +-5 deg on course from a 0.5 deg dither; a halved-model KB then never settled)
        d_kb = d - self._dither_x
        old = self.mode
        if kb_tick and ((self.identify and self.rebuild_at == "steady") or self.schedule):
            self._meas_delta, self._kb_state = d, (r_k, e, d_kb)
            self._steady_rebuild(t)
            bias = self._bias()
        if kb_tick:
            dec = self.ctl.decide(r_k, e, d_kb + bias)
            self.kmin = dec.kmin
            self.k_now = self.ctl.region_of(r_k, e, d_kb + bias)
            self.mode = self.switch.update(self.k_now, dec.kmin)
            prev = self._order
            if self.mode == KB:
                dm = self.gear.delta_max
                self._order = min(max(dec.order - bias, -dm), dm)
            steady = self.k_now == 0 and abs(self._order - prev) <= STEADY_DORDER
            self._steady = self._steady + 1 if steady else 0
            if self.schedule and self._steady >= STEADY_PERIODS and meas.u > 0:
                # the speed the tables follow: measured on a steady course only (a turn's own
                # speed loss belongs to the ship's dynamics, which the model already holds)
                a = min(1.0, self.kb0.grid.dt / self.schedule_tau)
                self._u_on = meas.u if self._u_on is None else self._u_on + a * (
                    meas.u - self._u_on)
        if self.mode == FL:
            if old == KB:                   # bumpless KB -> FL
                self.law.reinit(psi, r, d)
                self._fl_start = True
            out = self.law.command(psi, r, d, psi_set, adapt=True)
        else:
            if self.adapt_fl_in_kb:
                self.law.command(psi, r, d, psi_set, adapt=True)
            out = self._order
        if self.identify:                   # every mode: the KB's own decisions excite too
            self.idf.update(r, d, meas.u)
            if kb_tick:
                self._meas_delta = d
                if self.rebuild_at != "steady" and self._rebuild_now():
                    self._maybe_rebuild(t)
                ci = ((*self.idf.interval(), *self.idf.interval(widen=False), self.idf.lag1())
                      if isinstance(self.idf, ScaleIdentifier) else None)
                self.id_history.append((t, self.idf.model.params(), self.idf.b_info,
                                        self.idf.b_sd, self.idf.model_u0.params(),
                                        self._bias(), ci))
        if self.dither > 0:
            out = self._dithered(t, out)
        if self.mode != old:
            self.switch_log.append((t, self.mode, self._prev_out, out))
        self._prev_out = out
        return out

    def _dithered(self, t, out):
        """``out`` plus the dither (a random telegraph of +-dither, new sign every hold),
        within the rudder limit."""
        if t >= self._dither_next:
            self._dither_v = self.dither * (1.0 if self._dither_rng.random() < 0.5 else -1.0)
            self._dither_next = t + self.dither_hold
        dm = self.gear.delta_max
        return min(dm, max(-dm, out + self._dither_v))

    def _dither_share(self):
        """Advance the dither's share of the rudder angle by one step: the gear's law driven
        by the dither alone (the gear is linear below its rate limit, so the measured angle is
        the answer to the orders plus this)."""
        if self.dither > 0:
            self._dither_x += self.dt * float(self.gear.rate(self._dither_v, self._dither_x,
                                                             SCALAR))

    def internal_values(self) -> tuple[float, ...]:
        L = self.law
        k = float(self.k_now) if self.k_now < INF else float("nan")
        km = float(self.kmin) if self.kmin < INF else float("nan")
        return (1.0 if self.mode == KB else 0.0, k, km, L.e, L.psi_d, L.f_hat, L.b_hat,
                float(self.rebuilds))
