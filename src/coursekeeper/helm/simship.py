"""A simulated ship on the wire: the core's ship and steering-gear models, integrated with the
engine's fixed-step RK4, sending heading (HDT, and HDG from a simulated magnetic compass),
rate of turn (ROT), rudder angle (RSA) and speed (VHW) and obeying rudder orders (ROR).

:class:`SimShip` is pure (no clock): :meth:`SimShip.advance_to` integrates to a ship time,
:meth:`SimShip.sentences` gives what the sensors send now.  :func:`serve` runs it in real time,
or ``time_factor`` times faster, on a transport; the ``coursekeeper sim-server`` command.

Faults for tests and demonstrations (:class:`Fault`): the heading feed ``cut``, ``freeze``,
``invalid`` (empty field), ``jump`` (an offset of the gyro) between two ship times.
"""
from __future__ import annotations

import csv
import math
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence, TextIO

import numpy as np

from ..errors import ConfigError
from ..models.base import CALM
from ..ops import SCALAR
from ..steering import SteeringGear
from ..units import DEG, wrap_2pi
from . import nmea
from .transports import Transport, wait

FAULT_KINDS = ("cut", "freeze", "invalid", "jump", "cut-all", "rudder-stuck")


@dataclass(frozen=True)
class Fault:
    """Sensor fault from ``t0`` to ``t1`` (s, ship time); ``value`` (rad) for ``jump``.
    ``rudder-stuck``: the gear ignores orders (the rudder stays where it is)."""
    kind: str
    t0: float
    t1: float
    value: float = 0.0

    @classmethod
    def parse(cls, text: str) -> "Fault":
        """``KIND@T0:DURATION`` or ``jump:DEG@T0:DURATION`` (degrees and seconds)."""
        try:
            head, when = text.split("@")
            kind, _, val = head.partition(":")
            t0, dur = (float(x) for x in when.split(":"))
            value = float(val) * DEG if val else 0.0
        except ValueError:
            raise ConfigError(f"--fault {text!r}: expected KIND@T0:DURATION (e.g. cut@20:5, "
                              f"jump:15@30:10); kinds {', '.join(FAULT_KINDS)}") from None
        if kind not in FAULT_KINDS:
            raise ConfigError(f"--fault {text!r}: kind {kind!r}; accepted {', '.join(FAULT_KINDS)}")
        if not (t0 >= 0 and dur > 0 and math.isfinite(t0 + dur) and math.isfinite(value)):
            raise ConfigError(f"--fault {text!r}: need T0 >= 0 and DURATION > 0 s")
        return cls(kind, t0, t0 + dur, value)


class SimShip:
    """A ship model with its steering gear and sensors.

    Parameters
    ----------
    ship : ShipModel
    psi0 : rad
        Initial heading.
    dt : s
        RK4 step.
    heading_sigma : rad
        Gyro noise (a real gyro always moves in its last digit; the frozen-data check of the
        pilot relies on it only over long times).
    rate_sigma : rad/s
    variation : rad
        Magnetic variation (east positive) the simulated magnetic compass reports in HDG.
    compass_error : rad
        Extra error of the magnetic compass (to exercise the heading monitor).
    disturbance : object or None
        A :class:`~coursekeeper.engine.Scenario` disturbance (``reset``/``env(k, t)``), e.g.
        the seaway of :mod:`coursekeeper.environment`.
    faults : sequence of Fault
    talkers : dict
        Talker IDs of ``heading`` (HE), ``compass`` (HC), ``rate`` (TI), ``rudder`` (II),
        ``speed`` (VW).
    """

    def __init__(self, ship, psi0: float = 0.0, dt: float = 0.05, heading_sigma: float = 0.05 * DEG,
                 rate_sigma: float = 0.01 * DEG, variation: float = 2.0 * DEG,
                 compass_error: float = 0.0, disturbance=None, faults=(), seed: int = 0,
                 talkers: dict | None = None, send_compass: bool = True):
        if not (dt > 0):
            raise ConfigError(f"sim dt = {dt}: must be > 0 s")
        self.ship = ship
        self.gear = SteeringGear.of(ship)
        self.h = float(dt)
        self.x = ship.initial_state(psi0) + [0.0]
        self.t = 0.0
        self.k = 0
        self.delta_c = 0.0
        self.n_orders = 0
        self.heading_sigma, self.rate_sigma = heading_sigma, rate_sigma
        self.variation, self.compass_error = variation, compass_error
        self.faults = tuple(faults)
        self.rng = np.random.default_rng(seed)
        self.talkers = dict(heading="HE", compass="HC", rate="TI", rudder="II", speed="VW")
        self.talkers.update(talkers or {})
        self.send_compass = send_compass
        self.dist = disturbance
        self.env = CALM
        if disturbance is not None:
            disturbance.reset(seed, self.h, 10 ** 9)
            self.env = disturbance.env(0, 0.0)
        self._frozen = None
        n = ship.n_states
        rhs, rate = ship.rhs, self.gear.rate

        def F(z, dc, env):
            zd = rhs(z, z[n], env, SCALAR)
            zd.append(rate(dc, z[n], SCALAR))
            return zd
        self._F = F

    # ------------------------------------------------------------------ plant
    @property
    def psi(self):
        return wrap_2pi(self.x[self.ship.i_psi])

    @property
    def r(self):
        return self.x[self.ship.i_r]

    @property
    def delta(self):
        return self.x[-1]

    @property
    def u(self):
        return self.ship.speed(self.x, SCALAR)

    def order(self, delta_c: float) -> None:
        """A rudder order (rad); the gear saturates it (and ignores it while stuck)."""
        f = self._fault(self.t)
        if f is not None and f.kind == "rudder-stuck":
            self.delta_c = self.delta
            self.n_orders += 1
            return
        self.delta_c = max(-self.gear.delta_max, min(self.gear.delta_max, float(delta_c)))
        self.n_orders += 1

    def advance_to(self, t: float) -> None:
        """Integrate (RK4, as :mod:`coursekeeper.engine`) while a whole step fits before ``t``."""
        F, h, dc = self._F, self.h, self.delta_c
        hh, h6 = 0.5 * h, h / 6.0
        s = self.x
        while self.t + h <= t + 1e-9:
            env = self.env
            k1 = F(s, dc, env)
            k2 = F([a + hh * b for a, b in zip(s, k1)], dc, env)
            k3 = F([a + hh * b for a, b in zip(s, k2)], dc, env)
            k4 = F([a + h * b for a, b in zip(s, k3)], dc, env)
            s = [a + h6 * (b + 2.0 * (c + d) + e) for a, b, c, d, e in zip(s, k1, k2, k3, k4)]
            self.k += 1
            self.t = self.k * h
            if self.dist is not None:
                self.env = self.dist.env(self.k, self.t)
        self.x = s

    # ------------------------------------------------------------------ sensors
    def _fault(self, t):
        for f in self.faults:
            if f.t0 <= t < f.t1:
                return f
        return None

    def sentences(self) -> list[bytes]:
        """What the sensors send at the current ship time."""
        t, tk = self.t, self.talkers
        env = self.env
        psi_true = self.x[self.ship.i_psi] + env.psi_w
        r_true = self.r + env.r_w
        g = self.rng
        psi_g = psi_true + self.heading_sigma * g.standard_normal()
        r_m = r_true + self.rate_sigma * g.standard_normal()
        f = self._fault(t)
        if f is not None and f.kind == "rudder-stuck":
            f = None  # the sensors are fine
        out = []
        if f is None or f.kind not in ("cut", "cut-all"):
            if f is not None and f.kind == "freeze":
                if self._frozen is None:
                    self._frozen = nmea.hdt(psi_g, tk["heading"])
                out.append(self._frozen)
            elif f is not None and f.kind == "invalid":
                out.append(nmea.frame(f"{tk['heading']}HDT,,T"))
            else:
                out.append(nmea.hdt(psi_g + (f.value if f is not None else 0.0), tk["heading"]))
        if f is None or f.kind != "freeze":
            self._frozen = None
        if f is not None and f.kind == "cut-all":
            return out
        if self.send_compass:
            psi_c = psi_true + self.compass_error + 0.2 * DEG * g.standard_normal()
            out.append(nmea.hdg(psi_c - self.variation, self.variation, None, tk["compass"]))
        out.append(nmea.rot(r_m, tk["rate"]))
        out.append(nmea.rsa(self.delta, tk["rudder"]))
        out.append(nmea.vhw(self.u, self.psi, tk["speed"]))
        return out

    def handle(self, line: bytes) -> bool:
        """Obey a ROR line (True if it was a valid order); anything else is ignored."""
        try:
            s = nmea.parse(line)
        except nmea.NMEAError:
            return False
        if isinstance(s, nmea.RudderOrder) and s.valid:
            self.order(s.delta_c)
            return True
        return False


def wait_for_client(transport: Transport, timeout_s: float,
                    clock: Callable[[], float] = time.monotonic,
                    waiter: Callable[[Sequence[Transport], float], bool] = wait) -> list[bytes]:
    """Block until a peer shows up (a TCP client connects or a datagram is accepted); returns
    the lines it sent.  :class:`ConfigError` after ``timeout_s`` seconds of ``clock``."""
    t_end = clock() + timeout_s
    while clock() < t_end:
        lines = transport.poll()
        if lines or transport.peer_seen:
            return lines
        waiter([transport], 0.05)
    raise ConfigError(f"no client within {timeout_s:g} s")


def serve(sim: SimShip, transport: Transport, rate_hz: float = 10.0, time_factor: float = 1.0,
          duration: float | None = None, log_path: Any = None, status_every: float = 0.0,
          out: TextIO = sys.stderr, clock: Callable[[], float] = time.monotonic,
          waiter: Callable[[Sequence[Transport], float], bool] = wait) -> dict:
    """Run ``sim`` on ``transport``: sentences at ``rate_hz`` (ship time), orders obeyed on
    receipt, until ``duration`` (s, ship time) or KeyboardInterrupt.  Returns counts.
    The ship's clock starts at the call (see :func:`wait_for_client`); ``clock`` and
    ``waiter`` (:func:`~coursekeeper.helm.transports.wait`) are injectable, so that a test can
    run the ship and the pilot on one fake clock."""
    if not (0 < rate_hz <= 100):
        raise ConfigError(f"--rate {rate_hz}: accepted 0 < rate <= 100 Hz")
    if not (0 < time_factor <= 100):
        raise ConfigError(f"--time-factor {time_factor}: accepted 0 < factor <= 100")
    period = 1.0 / rate_hz
    logf = writer = None
    if log_path:
        try:
            logf = open(log_path, "w", newline="")
        except OSError as e:
            raise ConfigError(f"--log {log_path}: cannot write: {e.strerror}") from None
        writer = csv.writer(logf)
        writer.writerow(["t_s", "psi_deg", "r_deg_s", "delta_deg", "delta_c_deg", "u_kn"])
    counts = {"sent": 0, "orders": 0, "ignored": 0}
    t0 = clock()
    next_emit, next_status = 0.0, 0.0
    try:
        while True:
            now = (clock() - t0) * time_factor
            if duration is not None and now >= duration:
                break
            lines = transport.poll()
            if lines:
                sim.advance_to(now)
                for ln in lines:
                    if sim.handle(ln):
                        counts["orders"] += 1
                    else:
                        counts["ignored"] += 1
            if now >= next_emit:
                sim.advance_to(next_emit)
                data = b"".join(sim.sentences())
                transport.send(data)
                counts["sent"] += 1
                if writer is not None:
                    writer.writerow([f"{sim.t:.3f}", f"{sim.psi / DEG:.4f}", f"{sim.r / DEG:.5f}",
                                     f"{sim.delta / DEG:.4f}", f"{sim.delta_c / DEG:.4f}",
                                     f"{sim.u / 0.514444:.3f}"])
                next_emit += period
                if next_emit < now - period:  # far behind (suspended?): skip, do not burst
                    next_emit = now + period
            if status_every and now >= next_status:
                print(f"sim t={now:8.1f}s HDG {sim.psi / DEG:6.2f} deg ROT {sim.r / DEG * 60:+7.1f}"
                      f" deg/min RUD {sim.delta / DEG:+6.2f} ORD {sim.delta_c / DEG:+6.2f} deg"
                      f" orders {counts['orders']}", file=out, flush=True)
                next_status = now + status_every
            wait_s = (next_emit - (clock() - t0) * time_factor) / time_factor
            waiter([transport], min(wait_s, 0.05))
    finally:
        if logf is not None:
            logf.close()
    return counts
