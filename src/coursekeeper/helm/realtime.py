"""The real-time edge of the pilot: :class:`RealTimeLoop` runs a :class:`~coursekeeper.helm.loop.Helm`
on a transport against a monotonic clock, timestamps what it reads, times every stage and
prints a status line; :func:`set_priority` raises the process's scheduling priority.
"""
from __future__ import annotations

import select
import sys
import time
from array import array

from ..errors import ConfigError
from .loop import Helm


def set_priority(kind: str) -> str:
    """Raise this process's scheduling priority: ``normal`` (nothing), ``high`` (nice -10) or
    ``realtime`` (SCHED_FIFO 10; Linux, root or CAP_SYS_NICE).  Returns what was done; an
    impossible request falls back to normal with the reason, it never stops the pilot."""
    import os

    if kind == "normal":
        return "normal priority"
    try:
        if kind == "high":
            os.setpriority(os.PRIO_PROCESS, 0, -10)
            return "nice -10"
        if kind == "realtime":
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
            return "SCHED_FIFO 10"
    except (OSError, AttributeError) as e:
        return f"normal priority ({kind} refused: {e})"
    raise ConfigError(f"priority {kind!r}: accepted normal, high, realtime")


class Ring:
    """Fixed-size float ring buffer (statistics without growing memory)."""

    def __init__(self, n=8192):
        self.a = array("d", [0.0]) * n
        self.n, self.i, self.full = n, 0, False

    def add(self, x):
        self.a[self.i] = x
        self.i += 1
        if self.i == self.n:
            self.i, self.full = 0, True

    def values(self):
        return list(self.a if self.full else self.a[:self.i])

    def percentile(self, q):
        v = sorted(self.values())
        if not v:
            return float("nan")
        return v[min(len(v) - 1, int(q / 100.0 * len(v)))]


class RealTimeLoop:
    """Runs a :class:`Helm` on a transport in real time (or ``time_factor`` times faster).

    Ticks follow a monotonic schedule at ``rate_hz`` (ship time).  With ``sync='heading'``
    the schedule locks onto the primary heading sentence, so that the order answers the
    heading at once instead of waiting for the clock: a new heading at least 0.6 of a period
    after the last tick runs a tick at once and restarts the schedule from it; one that comes
    less than half a period after it holds the next clock tick back until a period after the
    heading (this is how the lock is found); with no heading, the clock ticks a quarter period
    after the due time.  Once locked the ticks inherit the heading source's timing; a heading
    at a rate that is not the loop's (or a multiple of it) gives irregular spacing: use
    ``sync='clock'`` then.

    Parameters
    ----------
    helm : Helm
    transport : Transport
    time_factor : -
        Ship seconds per wall second (simulation only; it must match the sim-server's).
    recorder : Recorder or None
    schedule : list of (t [s ship], command text)
        Local commands issued at given ship times (e.g. a course change for a test).
    local_control : bool
        Read local commands from standard input.
    status_every : s (wall); 0: no status line
    """

    def __init__(self, helm: Helm, transport, time_factor: float = 1.0, recorder=None,
                 schedule=(), local_control: bool = False, status_every: float = 1.0,
                 sync: str = "heading", out=sys.stderr, clock=time.monotonic,
                 stats_after: float = 0.0):
        if not (0 < time_factor <= 100):
            raise ConfigError(f"--time-factor {time_factor}: accepted 0 < factor <= 100")
        if sync not in ("heading", "clock"):
            raise ConfigError(f"sync {sync!r}: accepted heading, clock")
        self.helm, self.tr, self.X = helm, transport, float(time_factor)
        self.rec = recorder
        self.schedule = sorted(schedule)
        self.local = local_control
        self.status_every = status_every
        self.sync = sync
        self.stats_after = stats_after  # ship time before which timings are not kept (warm-up)
        self.out = out
        self.clock = clock
        self.stage = {k: Ring() for k in ("read", "estimate", "decide", "command", "total")}
        self.spacing = Ring()
        self.latency = Ring()
        self.overruns = 0
        self.late_ticks = 0
        self.outliers = []  # (t ship, what, value): latency > 2 ms, |spacing - period| > 5 ms
        self._last_warn = -1e9
        self.stop = False

    def _warn(self, now, text):
        if now - self._last_warn >= 1.0:
            print(f"pilot: warning: {text}", file=self.out, flush=True)
            self._last_warn = now

    def _stdin(self, t):
        try:
            r, _, _ = select.select([sys.stdin], [], [], 0)
            if not r:
                return
            line = sys.stdin.readline()
        except (OSError, ValueError):
            self.local = False
            return
        if not line:
            self.local = False  # EOF: no more local control
            return
        if line.strip() in ("quit", "q", "exit"):
            self.stop = True
            return
        if self.rec is not None:
            self.rec.cmd(t, line.strip())
        reply = self.helm.command(t, line)
        if reply and reply != "ok":
            print(reply, file=self.out, flush=True)

    def _timings(self, t, period, r0, r1, e1, d1, c1, rx_heading, last_tick):
        st = self.stage
        st["read"].add(r1 - r0)
        st["estimate"].add(e1 - r1)
        st["decide"].add(d1 - e1)
        st["command"].add(c1 - d1)
        st["total"].add(c1 - r0)
        out = self.outliers
        if rx_heading is not None:
            self.latency.add(c1 - rx_heading)
            if c1 - rx_heading > 0.002 and len(out) < 100:
                out.append((round(t, 3), "latency_ms", round((c1 - rx_heading) * 1e3, 3)))
        if last_tick is not None:
            self.spacing.add(r1 - last_tick)
            if abs(r1 - last_tick - period) > 0.005 and len(out) < 100:
                out.append((round(t, 3), "spacing_ms", round((r1 - last_tick) * 1e3, 3)))

    def run(self, duration: float | None = None) -> dict:
        """Run until ``duration`` (s, ship time), :attr:`stop`, or KeyboardInterrupt."""
        from .transports import wait

        helm, tr, X, clock = self.helm, self.tr, self.X, self.clock
        period = helm.cfg.dt / X  # wall seconds per tick
        t0 = clock()
        ship = lambda w: (w - t0) * X
        next_tick = t0
        last_tick = None
        next_status = t0
        rx_heading_wall = None
        sched = list(self.schedule)
        budget = 0.5 * period
        grace = 0.25 * period if self.sync == "heading" else 0.0
        try:
            while not self.stop:
                now = clock()
                if duration is not None and ship(now) >= duration:
                    break
                timeout = next_tick + grace - now
                if timeout > 0:
                    wait([tr], min(timeout, 0.25))
                r0 = clock()
                lines = tr.poll()
                if lines:
                    tr_s = ship(r0)
                    rec = self.rec
                    for ln in lines:
                        if rec is not None:
                            rec.rx(tr_s, ln)
                        helm.feed(ln, tr_s)
                    if helm.new_heading:
                        rx_heading_wall = r0
                while sched and sched[0][0] <= ship(r0):
                    ts, text = sched.pop(0)
                    if self.rec is not None:
                        self.rec.cmd(ship(r0), text)
                    helm.command(ship(r0), text)
                if self.local:
                    self._stdin(ship(r0))
                r1 = clock()
                by_heading = False
                if grace and helm.new_heading and last_tick is not None:
                    since = r1 - last_tick
                    if since >= 0.6 * period:
                        by_heading = True
                    else:
                        if since < 0.5 * period:  # out of phase: hold the clock for the next
                            next_tick = max(next_tick, r1 + period)
                        helm.new_heading = False
                if not (by_heading or r1 >= next_tick + grace):
                    continue
                # ---------------------------------------------------------- one tick
                late = r1 - next_tick - grace
                if late > period:
                    self.late_ticks += 1
                    self._warn(r1, f"tick {late * 1e3:.1f} ms late (period {period * 1e3:.1f} ms)")
                t = ship(r1)
                if self.rec is not None:
                    self.rec.tick(t)
                helm.estimate(t)
                e1 = clock()
                helm.decide(t)
                d1 = clock()
                data = b"".join(helm.outputs(t))
                if data:
                    tr.send(data)
                    if self.rec is not None:
                        self.rec.tx(t, data)
                c1 = clock()
                if t >= self.stats_after:  # after the warm-up
                    self._timings(t, period, r0, r1, e1, d1, c1, rx_heading_wall, last_tick)
                rx_heading_wall = None
                last_tick = r1
                if c1 - r0 > budget:
                    self.overruns += 1
                    self._warn(c1, f"overrun: tick took {(c1 - r0) * 1e3:.1f} ms "
                               f"(budget {budget * 1e3:.1f} ms)")
                if by_heading:  # locked onto the heading
                    next_tick = r1 + period
                else:
                    next_tick += period
                    if next_tick + grace <= r1:  # missed ticks: skip them, do not burst
                        next_tick = r1 + period
                if c1 >= next_status:
                    if self.status_every:
                        print(helm.status_line(t), file=self.out, flush=True)
                    if self.rec is not None:
                        self.rec.flush()
                    next_status = c1 + (self.status_every or 1.0)
        except KeyboardInterrupt:
            pass
        finally:
            if self.rec is not None:
                self.rec.flush()
        return self.stats()

    def stats(self) -> dict:
        ms = lambda ring, q: ring.percentile(q) * 1e3
        P = self.helm.cfg.dt / self.X
        jit = [abs(s - P) for s in self.spacing.values()]
        jit.sort()
        pick = lambda q: (jit[min(len(jit) - 1, int(q / 100 * len(jit)))] * 1e3) if jit else None
        return {"stage_p99_ms": {k: ms(v, 99) for k, v in self.stage.items()},
                "stage_p50_ms": {k: ms(v, 50) for k, v in self.stage.items()},
                "latency_p50_ms": ms(self.latency, 50), "latency_p99_ms": ms(self.latency, 99),
                "jitter_p50_ms": pick(50), "jitter_p99_ms": pick(99),
                "jitter_max_ms": (jit[-1] * 1e3) if jit else None,
                "overruns": self.overruns, "late_ticks": self.late_ticks,
                "outliers": list(self.outliers), "samples": len(self.spacing.values()),
                "transport": dict(self.tr.stats)}
