"""The adaptive autopilot at a stalled helm, in ship time: a gap in the ticks must not bump
the rudder (as tests/test_helm_gap.py for the PID from a file).  From a cold start (L and U
only) on the calm Mariner, which needs about -1.1 deg of rudder to go straight: after a 3 s
stall the autopilot is stepped once with its state kept (the identified model, the law, its
integral), so the order stays at the neutral rudder it had found."""
import math

from coursekeeper.cli.pilot import build_helm
from coursekeeper.helm.loop import HelmConfig
from coursekeeper.helm.simship import SimConfig, SimShip
from coursekeeper.models import get_ship
from coursekeeper.units import DEG


def _run(gap, t_end, opts):
    """The adaptive cold start on the simulated Mariner at 10 Hz (ticks 1 ms after the
    sensors), no ticks within ``gap``; heading error and order at each tick (deg)."""
    sim = SimShip(get_ship("mariner"), SimConfig(psi0=0.0, heading_sigma=0.0, rate_sigma=0.0))
    helm = build_helm("adaptive", None, HelmConfig(max_gap=2.0), dict(opts))
    out: dict = {"t": [], "e": [], "order": []}
    for k in range(int(t_end / 0.1)):
        t = 0.1 * k
        sim.advance_to(t)
        for ln in sim.sentences():
            helm.feed(ln, t + 0.001)
        if k == 5:
            helm.command(t + 0.001, "auto 0")
        if gap[0] <= t < gap[1]:
            continue
        for s in b"".join(helm.tick(t + 0.002)).split(b"\r\n"):
            if s[3:6] == b"ROR":
                sim.handle(s + b"\r\n")
        if k > 5:
            out["t"].append(t)
            out["e"].append(math.degrees(math.remainder(sim.x[sim.ship.i_psi], 2 * math.pi)))
            out["order"].append(helm.steering.order / DEG)
    out["reinit"] = helm.counts["autopilot_reinit"]
    out["adaptation"] = helm.ap.adaptation()
    return out


def test_a_gap_in_the_ticks_does_not_bump_the_adaptive_rudder():
    r = _run((430.0, 433.0), 530.0, {"L_m": 160.93, "U_kn": 15.0})   # a 3 s stall at 430 s
    assert r["reinit"] == 1
    before = [i for i, t in enumerate(r["t"]) if 400.0 <= t < 430.0]
    after = [i for i, t in enumerate(r["t"]) if t >= 433.0]
    neutral = sum(r["order"][i] for i in before) / len(before)
    assert -1.5 < neutral < -0.7  # the Mariner's bias: the rudder it needs on course
    assert max(abs(r["e"][i]) for i in before) < 0.02  # on course, no standing offset
    # after the stall: the order stays at the neutral rudder, the heading on course
    # (measured: within 0.043 deg and 0.0055 deg)
    assert max(abs(r["order"][i] - neutral) for i in after) < 0.1
    assert max(abs(r["e"][i]) for i in after) < 0.05
