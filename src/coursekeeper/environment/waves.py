"""Waves: sea-state code, wave spectra, encounter frequency and first-order wave yaw.

Sources
-------
* Sea-state code: WMO code 3700 / Douglas wind-sea scale (significant-height bands); the mean
  significant height and the most probable modal (peak) period of each code are the
  open-ocean North Atlantic values of the annual sea-state occurrence table of S. L. Bales,
  "Designing ships to the natural environment", Naval Engineers Journal 95(2), 1983 (from
  the hindcast climatology of Bales, Lee & Voelker 1981, DTNSRDC), reproduced in T. Perez,
  *Ship Motion Control* (Springer 2005) and used in Fossen's *Handbook of Marine Craft
  Hydrodynamics and Motion Control*.
* Spectra: modified Pierson-Moskowitz (ITTC two-parameter form in ``Hs, Tp``) and JONSWAP
  (Hasselmann et al. 1973, DNV-RP-C205 form with ``sigma = 0.07 / 0.09`` and the
  normalising factor ``A_gamma = 1 - 0.287 ln gamma``), Fossen (2021) §10.2.1; MSS
  ``waveSpectrum.m`` was checked for the form, not copied.
* Encounter frequency ``w_e = w - w^2 U cos(beta) / g`` (deep water), Fossen (2021) §10.2.2,
  with ``beta = 0`` following and ``beta = pi`` head seas.
* Linear wave-yaw approximation: the 2nd-order resonant shaping filter
  ``h(s) = K_w s / (s^2 + 2 lambda w0 s + w0^2)`` driven by unit white noise, Fossen (2021)
  §10.2.4 (and MSS's wave-filter examples).  Here ``w0`` is the peak of the *yaw* spectrum in
  encounter frequency, ``lambda`` is fitted by least squares to that spectrum and ``K_w`` is
  set so that the filter's output variance equals the spectrum's (``K_w^2 / (4 lambda w0) =
  m0``); Fossen matches the peak value instead (``K_w = 2 lambda w0 sigma``).
* Sum of sinusoids: ``psi_w(t) = sum_i |H(w_i)| a_i cos(w_e,i t + eps_i)``,
  ``a_i = sqrt(2 S(w_i) dw)`` with random phases (Fossen 2021 §10.2.3, "wave amplitude from
  the spectrum"), frequencies at random points inside equal-width bins to avoid a periodic
  record.

Yaw response to a wave (RAO) - our simplified model
---------------------------------------------------
A long-crested regular wave of amplitude ``a``, frequency ``w`` (wave number ``k = w^2/g``) and
encounter angle ``beta`` acting on a slender box hull: the Froude-Krylov lateral force per
unit length is ``rho g a k sin(beta) A_s e_T`` (section area ``A_s``, depth attenuation
``e_T = (1 - exp(-k T))/(k T)``), its phase along the hull ``exp(-i k x cos beta)``.  The yaw
moment integral over ``-L/2..L/2`` gives::

    |N| = rho g a k |sin beta| A_s e_T (L^2 / 2) |sin q - q cos q| / q^2,   q = k L cos(beta)/2

(zero in head, following and beam seas, largest in bow and quartering seas).  The yaw angle
at the encounter frequency follows from the yaw inertia ``I = m r_z^2 (1 + a66)`` and the
ship's own yaw damping ``I/T`` (Nomoto ``T``): ``|psi| = |N| / (I w_e sqrt(w_e^2 + 1/T^2))``.
With ``m = rho A_s L`` the densities and section area cancel::

    |psi/a| = g k |sin beta| e_T |sin q - q cos q| / (2 q^2 (r_z/L)^2 (1 + a66) L
              w_e sqrt(w_e^2 + 1/T^2))

Defaults ``r_z = 0.25 L``, ``a66 = 1`` (added inertia about equal to the ship's), draft
``T_draft = 0.055 L``.  Encounter frequencies below ``w_min`` (0.05 rad/s by default) are
treated as ``w_min``: such slow "waves" are a low-frequency disturbance that the autopilot

use its RAO table (MSS ``waveForceRAO``) through :class:`WaveYaw` with ``rao=``.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..discrete import van_loan
from ..errors import ConfigError
from ..rng import stream
from ..units import wrap_pi

G = 9.81  #: m/s^2

#: sea-state code -> (lower, upper significant height [m], mean Hs [m], modal period Tp [s]):
#: the WMO code's Hs bands and means, and the most probable modal periods of the open-ocean
#: North Atlantic in Bales (1983), "Designing ships to the natural environment", Naval
#: Engineers Journal 95(2) (reproduced in Perez, Ship Motion Control, 2005); code 1's 2 s is
#: a nominal value (the table gives none for codes 0-1).
SEA_STATES = {
    0: (0.0, 0.0, 0.0, float("nan")),
    1: (0.0, 0.1, 0.05, 2.0),
    2: (0.1, 0.5, 0.3, 7.5),
    3: (0.5, 1.25, 0.88, 7.5),
    4: (1.25, 2.5, 1.88, 8.8),
    5: (2.5, 4.0, 3.25, 9.7),
    6: (4.0, 6.0, 5.0, 12.4),
    7: (6.0, 9.0, 7.5, 15.0),
    8: (9.0, 14.0, 11.5, 16.4),
    9: (14.0, float("inf"), 14.0, 20.0),
}


def sea_state(code: int) -> tuple[float, float]:
    """``(Hs [m], Tp [s])`` of a WMO/Douglas sea-state code 0..9 (mean height, modal period).

    Periods: the most probable modal period of the North Atlantic in Bales (1983) (see
    :data:`SEA_STATES`).  Code 1's period (2 s) is a nominal value for ripples [E]; the table
    gives none.
    """
    if isinstance(code, bool) or int(code) != code or code not in SEA_STATES:
        raise ConfigError(f"sea state {code!r}: accepted an integer 0..9 (WMO code)")
    _, _, hs, tp = SEA_STATES[int(code)]
    return hs, tp


def sea_state_of(Hs: float) -> int:
    """The WMO code whose significant-height band holds ``Hs`` (m)."""
    if not Hs >= 0:
        raise ConfigError(f"Hs = {Hs}: must be >= 0 m")
    for c in range(1, 10):
        lo, hi, _, _ = SEA_STATES[c]
        if Hs <= hi:
            return c if Hs > 0 else 0
    return 9


def pierson_moskowitz(w: Any, Hs: float, Tp: float) -> np.ndarray:
    """Modified Pierson-Moskowitz spectrum ``S(w)`` (m^2 s/rad), one-sided, ``w`` in rad/s.

    ``S = 5/16 Hs^2 wp^4 w^-5 exp(-5/4 (wp/w)^4)``, ``wp = 2 pi / Tp``; integrates to
    ``Hs^2/16`` exactly.
    """
    w = np.asarray(w, dtype=float)
    wp = 2.0 * math.pi / Tp
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        S = 5.0 / 16.0 * Hs * Hs * wp ** 4 * w ** -5.0 * np.exp(-1.25 * (wp / w) ** 4)
    return np.where(w > 0, S, 0.0)


def jonswap(w: Any, Hs: float, Tp: float, gamma: float = 3.3,
            exact_norm: bool = False) -> np.ndarray:
    """JONSWAP spectrum (m^2 s/rad): ``A_gamma S_PM(w) gamma^exp(-(w-wp)^2/(2 sigma^2 wp^2))``.

    ``A_gamma = 1 - 0.287 ln(gamma)`` (DNV-RP-C205 eq 3.5.5.3) makes the area ``Hs^2/16`` to
    within ~1 % for ``1 <= gamma <= 7``; ``exact_norm=True`` scales by the numerically
    integrated area instead, so that it is exact.
    """
    if not (1.0 <= gamma <= 10.0):
        raise ConfigError(f"JONSWAP gamma = {gamma}: accepted 1..10")
    w = np.asarray(w, dtype=float)
    wp = 2.0 * math.pi / Tp
    sig = np.where(w <= wp, 0.07, 0.09)
    peak = gamma ** np.exp(-((w - wp) ** 2) / (2.0 * sig * sig * wp * wp))
    S = pierson_moskowitz(w, Hs, Tp) * peak
    if exact_norm:
        # the peak factor's share of the area, on a grid where the PM area is known exactly
        g = np.linspace(0.3 * wp, 4.0 * wp, 40001)
        sg = np.where(g <= wp, 0.07, 0.09)
        pm = pierson_moskowitz(g, 1.0, Tp)
        pk = gamma ** np.exp(-((g - wp) ** 2) / (2 * sg * sg * wp * wp))
        return S / (1.0 + np.trapezoid(pm * (pk - 1.0), g) * 16.0)
    return (1.0 - 0.287 * math.log(gamma)) * S


def spectrum(kind: str, w: Any, Hs: float, Tp: float, gamma: float = 3.3) -> np.ndarray:
    """``kind`` = ``"pm"`` or ``"jonswap"``."""
    if kind == "pm":
        return pierson_moskowitz(w, Hs, Tp)
    if kind == "jonswap":
        return jonswap(w, Hs, Tp, gamma)
    raise ConfigError(f"wave spectrum {kind!r}: accepted 'pm' or 'jonswap'")


def encounter_frequency(w: Any, U: float, beta: float) -> Any:
    """``w_e = w - w^2 U cos(beta) / g`` (rad/s), deep water; ``beta = 0`` following seas,
    ``pi`` head seas (Fossen 2021 eq 10.67).  May be negative in following seas (a wave
    overtaken by the ship)."""
    w = np.asarray(w, dtype=float)
    return w - w * w * U * np.cos(beta) / G


def yaw_rao(w: Any, beta: float, L: float, U: float, T_yaw: float | None = None,
            r_z: float = 0.25, a66: float = 1.0, draft: float = 0.055,
            w_min: float = 0.2) -> np.ndarray:
    """Amplitude of first-order wave yaw per metre of wave amplitude (rad/m) - see the module
    docstring for the model.  ``w`` wave frequency (rad/s), ``beta`` encounter angle (rad),
    ``L`` (m), ``U`` (m/s), ``T_yaw`` the Nomoto time constant (s, None: no damping), ``r_z``
    and ``draft`` as fractions of L."""
    w = np.asarray(w, dtype=float)
    k = w * w / G
    we_raw = np.abs(encounter_frequency(w, U, beta))
    we = np.maximum(we_raw, w_min)
    kT = k * draft * L
    eT = np.where(kT > 1e-9, (1.0 - np.exp(-kT)) / np.where(kT > 1e-9, kT, 1.0), 1.0)
    q = k * L * np.cos(beta) / 2.0
    aq = np.abs(q)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(aq > 1e-4, np.abs(np.sin(aq) - aq * np.cos(aq)) / (aq * aq), aq / 3.0)
    damp = 0.0 if not T_yaw else 1.0 / (T_yaw * T_yaw)
    num = G * k * np.abs(np.sin(beta)) * eT * f
    out = num / (2.0 * r_z * r_z * (1.0 + a66) * L * we * np.sqrt(we * we + damp))
    return np.where(we_raw >= w_min, out, 0.0)


@dataclass(frozen=True)
class ShapingFilter:
    """``h(s) = K_w s / (s^2 + 2 lam w0 s + w0^2)`` driven by unit-intensity white noise.

    Realisation ``x1' = x2``, ``x2' = -w0^2 x1 - 2 lam w0 x2 + K_w w``, output ``y = x2``.
    Output variance ``K_w^2 / (4 lam w0)``.

    Attributes
    ----------
    w0 : rad/s;  lam : -;  K_w : rad s^-1/2 (for a yaw output)
    """

    w0: float
    lam: float
    K_w: float

    @property
    def variance(self) -> float:
        return self.K_w ** 2 / (4.0 * self.lam * self.w0)

    def psd(self, w: Any) -> np.ndarray:
        """One-sided output spectrum ``|h(jw)|^2 / pi`` (unit^2 s/rad)."""
        w = np.asarray(w, dtype=float)
        den = (self.w0 ** 2 - w * w) ** 2 + (2 * self.lam * self.w0 * w) ** 2
        return (self.K_w * w) ** 2 / den / math.pi

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        A = np.array([[0.0, 1.0], [-self.w0 ** 2, -2.0 * self.lam * self.w0]])
        B = np.array([[0.0], [self.K_w]])
        return A, B, np.array([[0.0, 1.0]])

    def discrete(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact discretisation for white noise: ``x_(k+1) = Phi x_k + chol(Qd) n_k``,
        ``n_k ~ N(0, I)``; returns ``(Phi, Lq)`` with ``Lq Lq' = Qd`` (Van Loan)."""
        A, B, _ = self.state_space()
        Phi, Qd = van_loan(A, B, 1.0, dt)
        return Phi, np.linalg.cholesky(Qd + 1e-30 * np.eye(2))


def fit_shaping_filter(w: Any, S: Any) -> ShapingFilter:
    """Fit :class:`ShapingFilter` to a one-sided spectrum sampled at ``w`` (rad/s).

    ``w0`` at the spectrum's peak, ``K_w`` from the variance ``m0 = int S dw``, ``lam`` by
    least squares on the shape (bounded 0.01..2).
    """
    from scipy.optimize import minimize_scalar
    w, S = np.asarray(w, float), np.asarray(S, float)
    m0 = float(np.trapezoid(S, w))
    if not m0 > 0:
        raise ConfigError("shaping filter: the spectrum has no energy")
    w0 = float(w[np.argmax(S)])

    def filt(lam):
        return ShapingFilter(w0, lam, math.sqrt(4.0 * lam * w0 * m0))

    res = minimize_scalar(lambda lam: float(np.sum((filt(lam).psd(w) - S) ** 2)),
                          bounds=(0.01, 2.0), method="bounded", options={"xatol": 1e-4})
    return filt(float(res.x))


class _Phasors:
    """The sinusoids of every run as rotating phasors ``z = exp(i (w_e t + eps))``, advanced
    by one complex multiplication per component and step (``z <- z exp(i w_e dt)``) instead of
    a cosine and a sine: about 10x cheaper in batch mode.  Rows are runs; every operation is
    elementwise or a reduction along a row, so a run gives the same numbers alone or in a
    batch.  Rounding drifts the phase by ~1e-16 rad per step; going back in time or far
    ahead restarts from the exact phase."""

    def __init__(self, comps, dt: float, k: int = 0):
        self.we = np.array([c[0] for c in comps])
        self.a = np.array([c[1] for c in comps])
        self.ph = np.array([c[2] for c in comps])
        self.aw = self.a * self.we
        self.dt = float(dt)
        self.rot = np.exp(1j * (self.we * self.dt))
        self._set(k)

    def _set(self, k: int):
        self.k = k
        self.z = np.exp(1j * (self.we * (k * self.dt) + self.ph))

    def at(self, k: int):
        """``(psi_w, r_w)`` arrays over runs at step ``k``."""
        if k < self.k or k - self.k > 100000:
            self._set(k)
        while self.k < k:
            np.multiply(self.z, self.rot, out=self.z)
            self.k += 1
        return np.sum(self.z.real * self.a, axis=1), -np.sum(self.z.imag * self.aw, axis=1)


def _cos2_draw(g: np.random.Generator, n: int) -> np.ndarray:
    """``n`` angles in (-pi/2, pi/2) with density ``(2/pi) cos^2`` (inverse CDF on a grid)."""
    x = np.linspace(-math.pi / 2, math.pi / 2, 2001)
    cdf = (x + math.pi / 2 + 0.5 * np.sin(2 * x)) / math.pi
    return np.interp(g.random(n), cdf, x)


@dataclass(frozen=True)
class WaveField:
    """A long-crested sea: significant height, peak period, spectrum kind, and direction.

    Parameters
    ----------
    Hs : m
    Tp : s
    kind : "pm" | "jonswap"
    gamma : JONSWAP peak enhancement
    dir_from : rad
        Direction the waves come from (earth frame, compass: 0 = from north).
    """

    Hs: float
    Tp: float
    kind: str = "jonswap"
    gamma: float = 3.3
    dir_from: float = 0.0

    def __post_init__(self):
        if not (self.Hs >= 0 and math.isfinite(self.Hs)):
            raise ConfigError(f"waves Hs = {self.Hs}: must be >= 0 m")
        if self.Hs > 0 and not (self.Tp > 0):
            raise ConfigError(f"waves Tp = {self.Tp}: must be > 0 s")
        spectrum(self.kind, [1.0], 1.0, 10.0, self.gamma)

    @classmethod
    def from_sea_state(cls, code: int, dir_from: float = 0.0, kind: str = "jonswap",
                       gamma: float = 3.3) -> "WaveField":
        hs, tp = sea_state(code)
        return cls(hs, tp if hs > 0 else 10.0, kind, gamma, dir_from)

    def S(self, w: Any) -> np.ndarray:
        return spectrum(self.kind, w, self.Hs, self.Tp, self.gamma)

    def beta(self, psi: float) -> float:
        """Encounter angle for ship heading ``psi`` (rad): ``pi`` when the waves come from
        ahead (head seas), ``0`` from astern (following seas)."""
        b = self.dir_from + math.pi - psi
        return -wrap_pi(-b)    # in (-pi, pi]: head seas pi


class WaveYaw:
    """First-order wave yaw ``(psi_w, r_w)`` for a ship at speed ``U`` and heading ``psi``.

    Parameters
    ----------
    field : WaveField
    L : m;  U : m/s;  psi : rad (the heading that sets the encounter angle; held for the run)
    T_yaw : s or None
        Nomoto time constant for the yaw damping of the RAO.
    method : "sinusoids" | "filter"
        Sum of sinusoids at the encounter frequencies, or the fitted 2nd-order shaping filter
        driven by white noise (its ``r_w`` is the noise-free part ``-w0^2 x1 - 2 lam w0 x2`` of
        ``d psi_w/dt``: white noise has no finite derivative).
    n_components : int
        Number of sinusoids.
    rao : callable or None
        ``rao(w, beta) -> |psi/a|`` (rad/m) instead of :func:`yaw_rao`.
    gain : -
        Multiplies the yaw (1 by default).
    spreading : bool
        Short-crested sea: wave energy spread over directions ``theta`` within +-90 deg of the
        mean with the density ``(2/pi) cos^2 theta`` (Fossen 2021 §10.2.3, ITTC).  Each
        sinusoid gets its own direction drawn from that density.  Without spreading
        (long-crested) the box-hull RAO gives no yaw in exact head, following or beam seas.

    Random numbers: stream ``"waves"`` of each run's seed (:func:`coursekeeper.rng.stream`).
    """

    def __init__(self, field: WaveField, L: float, U: float, psi: float = 0.0,
                 T_yaw: float | None = None, method: str = "sinusoids", n_components: int = 100,
                 rao: Callable[[Any, float], Any] | None = None, gain: float = 1.0,
                 w_range: tuple[float, float] = (0.2, 3.5), spreading: bool = True):
        if method not in ("sinusoids", "filter"):
            raise ConfigError(f"wave method {method!r}: accepted 'sinusoids' or 'filter'")
        if not (isinstance(n_components, int) and 1 <= n_components <= 10000):
            raise ConfigError(f"wave n_components = {n_components!r}: accepted 1..10000")
        self.field, self.L, self.U, self.psi = field, float(L), float(U), float(psi)
        self.method, self.n = method, n_components
        self.gain = float(gain)
        self.spreading = bool(spreading)
        self.blend_s = 60.0  #: s, cross-fade of the sinusoids at a heading change
        self.beta = field.beta(psi)
        T = None if T_yaw is None else abs(float(T_yaw))
        self._rao = rao or (lambda w, b: yaw_rao(w, b, self.L, self.U, T))
        wp = 2.0 * math.pi / field.Tp
        self.w_lo, self.w_hi = w_range[0] * wp, w_range[1] * wp
        self.filter = self._fit() if field.Hs > 0 else None
        self._beta0, self._filter0 = self.beta, self.filter   # restored by start()

    def yaw_spectrum(self, n_bins: int = 400,
                     n_w: int = 20000) -> tuple[np.ndarray, np.ndarray]:
        """Spectrum of ``psi_w`` in encounter frequency: ``(w_e grid [rad/s], S [rad^2 s])``,
        mapped from the wave spectrum by energy conservation (bins over ``|w_e|``)."""
        w = np.linspace(self.w_lo, self.w_hi, n_w)
        dw = w[1] - w[0]
        th, wt = self._directions()
        W, B = np.meshgrid(w, self.beta + th)
        var = (self.gain * self._rao(W, B)) ** 2 * self.field.S(W) * dw * wt[:, None]
        we = np.abs(encounter_frequency(W, self.U, B))
        var, we = var.ravel(), we.ravel()
        edges = np.linspace(0.0, max(we.max(), 1e-6) * 1.001, n_bins + 1)
        h, _ = np.histogram(we, bins=edges, weights=var)
        mid = 0.5 * (edges[1:] + edges[:-1])
        return mid, h / (edges[1] - edges[0])

    def variance(self) -> float:
        """Variance of ``psi_w`` (rad^2) from the spectrum."""
        w = np.linspace(self.w_lo, self.w_hi, 20000)
        th, wt = self._directions()
        return float(sum(c * np.trapezoid((self.gain * self._rao(w, self.beta + t)) ** 2
                                          * self.field.S(w), w) for t, c in zip(th, wt)))

    def _directions(self, n: int = 61):
        """Direction offsets (rad) and weights summing to 1 of the spreading function."""
        if not self.spreading:
            return np.zeros(1), np.ones(1)
        th = np.linspace(-math.pi / 2, math.pi / 2, n + 2)[1:-1]
        wt = np.cos(th) ** 2
        return th, wt / wt.sum()

    def _fit(self) -> ShapingFilter | None:
        we, S = self.yaw_spectrum()
        if not np.any(S > 0):
            return None
        return fit_shaping_filter(we, S)

    # ---- realisations -------------------------------------------------------------------
    def _draw(self, seed: int):
        """Random part of run ``seed``: frequencies (rad/s), phases (rad), direction offsets."""
        g = stream(seed, "waves")
        edges = np.linspace(self.w_lo, self.w_hi, self.n + 1)
        dw = edges[1] - edges[0]
        w = edges[:-1] + dw * g.random(self.n)
        phase = 2.0 * math.pi * g.random(self.n)
        dth = _cos2_draw(g, self.n) if self.spreading else np.zeros(self.n)
        return w, phase, dth, dw

    def _encounter(self, draw, beta):
        w, _, dth, dw = draw
        b = beta + dth
        amp = self.gain * self._rao(w, b) * np.sqrt(2.0 * self.field.S(w) * dw)
        return encounter_frequency(w, self.U, b), amp

    def components(self, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(w_e [rad/s], amplitude [rad], phase [rad])`` of the sinusoids of run ``seed``."""
        draw = self._draw(seed)
        we, amp = self._encounter(draw, self.beta)
        return we, amp, draw[1]

    def start(self, seeds: Any, dt: float) -> None:
        """Prepare a run (``seeds`` an int) or a batch (a list), on the initial heading."""
        self.dt = float(dt)
        self.batch = np.ndim(seeds) != 0
        self.seeds = [int(s) for s in (seeds if self.batch else [seeds])]
        self.beta, self.filter = self._beta0, self._filter0
        self._old: tuple[float, _Phasors] | None = None   # the bank being faded out
        if self.field.Hs == 0:
            self._mode = "calm"
            return
        if self.method == "sinusoids":
            self._mode = "sin"
            self._draws = [self._draw(s) for s in self.seeds]
            self._comp = [self._encounter(d, self.beta) + (d[1],) for d in self._draws]
            self._bank = _Phasors(self._comp, self.dt)
        else:
            self._mode = "filter"
            from ..rng import NormalBlocks
            self._nz = [NormalBlocks(self.seeds, "waves_w1"), NormalBlocks(self.seeds, "waves_w2")]
            z = np.array([stream(s, "waves_x0").standard_normal(2) for s in self.seeds]).T
            self._k = 0
            if self.filter is None:   # no wave yaw on this heading (yet)
                self._x1 = self._x2 = 0.0 * z[0]
                return
            self._Phi, self._Lq = self.filter.discrete(self.dt)
            # stationary start: x0 ~ N(0, P) with P the steady covariance of the filter
            Lp = np.linalg.cholesky(self._stationary_cov())
            # elementwise, not a matrix product: BLAS may round differently for other widths
            self._x1 = Lp[0, 0] * z[0]
            self._x2 = Lp[1, 0] * z[0] + Lp[1, 1] * z[1]

    def set_heading(self, psi: float, k: int) -> None:
        """The ship is on heading ``psi`` (rad) from plant step ``k`` on: new encounter angle,
        frequencies and amplitudes.  The sum of sinusoids cross-fades linearly from the old
        to the new components over ``blend_s`` (60 s: about the time of a turn), so the
        record stays continuous; the shaping filter is refitted and keeps its state."""
        beta = self.field.beta(psi)
        if beta == self.beta or self._mode == "calm":
            self.beta = beta
            return
        self.beta = beta
        t = k * self.dt
        if self._mode == "sin":
            comp = []
            for d, (we0, _, ph0) in zip(self._draws, self._comp):
                we, amp = self._encounter(d, beta)
                comp.append((we, amp, ph0 + (we0 - we) * t))
            self._bank.at(k)
            self._old = (t, self._bank)
            self._comp = comp
            self._bank = _Phasors(comp, self.dt, k)
        else:
            while self._k < k:
                self.at(self._k + 1)
            self.filter = self._fit()
            if self.filter is not None:
                self._Phi, self._Lq = self.filter.discrete(self.dt)

    def _stationary_cov(self):
        import scipy.linalg as sla
        assert self.filter is not None      # called only for a filtered sea
        A, B, _ = self.filter.state_space()
        return sla.solve_continuous_lyapunov(A, -B @ B.T)

    def at(self, k: int) -> tuple[Any, Any]:
        """``(psi_w, r_w)`` at plant step ``k`` (steps must be visited in order for the
        filter method); floats for one run, arrays over runs in a batch."""
        if self._mode == "calm":
            return 0.0, 0.0
        if self._mode == "sin":
            p, r = self._bank.at(k)
            if self._old is not None:   # cross-fade from the previous heading's components
                t_c, old = self._old
                sw = (k * self.dt - t_c) / self.blend_s
                if sw >= 1.0:
                    self._old = None
                else:
                    po, ro = old.at(k)
                    r = sw * r + (1.0 - sw) * ro + (p - po) / self.blend_s
                    p = sw * p + (1.0 - sw) * po
        else:
            if self.filter is None:
                while self._k < k:     # keep the noise streams in step
                    self._nz[0].next(), self._nz[1].next()
                    self._k += 1
                z = 0.0 * self._x1
                return (z.copy(), z.copy()) if self.batch else (0.0, 0.0)
            while self._k < k:
                n1, n2 = self._nz[0].next(), self._nz[1].next()
                F, Lq = self._Phi, self._Lq
                x1 = F[0, 0] * self._x1 + F[0, 1] * self._x2 + Lq[0, 0] * n1
                x2 = F[1, 0] * self._x1 + F[1, 1] * self._x2 + Lq[1, 0] * n1 + Lq[1, 1] * n2
                self._x1, self._x2 = x1, x2
                self._k += 1
            f = self.filter
            p = self._x2
            r = -f.w0 * f.w0 * self._x1 - 2.0 * f.lam * f.w0 * self._x2
        if self.batch:
            return p.copy(), np.asarray(r).copy()
        return float(p[0]), float(np.asarray(r)[0])
