"""A stalled machine at the helm, in ship time: a gap in the ticks must not bump the rudder.
The Mariner holds its course with about -1.1 deg of rudder (its bias); a reset autopilot
forgets it and the heading swings while the integral is rebuilt (issue 18: 1.7-2.4 deg)."""
import math
from pathlib import Path

from coursekeeper.cli.pilot import build_helm
from coursekeeper.helm.loop import HelmConfig
from coursekeeper.helm.simship import SimConfig, SimShip
from coursekeeper.models import get_ship
from coursekeeper.units import DEG

#: a first-order model as commissioning writes it for the Mariner (10/10 zig-zag)
SHIP_FILE = """name = "commissioned"
model = "nomoto1"
L_m = 160.93
U_kn = 15
K_1_s = 0.0611
T_s = 32.0
delta_max_deg = 35
delta_rate_max_deg_s = 2.49
T_delta_s = 1
"""


def _sail(helm, gap: tuple[float, float] | None, t_end: float) -> dict:
    """``helm`` on the simulated calm Mariner at 10 Hz (ticks 1 ms after the sensors), AUTO 0
    at 0.5 s, no ticks within ``gap``; heading error and order at each tick (deg)."""
    sim = SimShip(get_ship("mariner"), SimConfig(psi0=0.0, heading_sigma=0.0, rate_sigma=0.0))
    out: dict = {"t": [], "e": [], "order": []}
    for k in range(int(t_end / 0.1)):
        t = 0.1 * k
        sim.advance_to(t)
        for ln in sim.sentences():
            helm.feed(ln, t + 0.001)
        if k == 5:
            helm.command(t + 0.001, "auto 0")
        if gap is not None and gap[0] <= t < gap[1]:
            continue
        for s in b"".join(helm.tick(t + 0.002)).split(b"\r\n"):
            if s[3:6] == b"ROR":
                sim.handle(s + b"\r\n")
        if k > 5:
            psi = sim.x[sim.ship.i_psi]
            out["t"].append(t)
            out["e"].append(math.degrees(math.remainder(psi, 2 * math.pi)))
            out["order"].append(helm.steering.order / DEG)
    out["reinit"] = helm.counts["autopilot_reinit"]
    return out


def _run(tmp: Path, gap: tuple[float, float] | None, t_end: float = 560.0) -> dict:
    """PID from the file on the simulated Mariner (:func:`_sail`)."""
    path = tmp / "ship.toml"
    path.write_text(SHIP_FILE)
    return _sail(build_helm("pid", str(path), HelmConfig(max_gap=2.0)), gap, t_end)


def _assert_bumpless(r: dict, gap: tuple[float, float]) -> None:
    """One re-initialisation at the gap; on course at the neutral rudder over the 30 s before
    it, and after it the order within 0.1 deg of that neutral, the heading within 0.05 deg."""
    assert r["reinit"] == 1
    before = [i for i, t in enumerate(r["t"]) if gap[0] - 30.0 <= t < gap[0]]
    after = [i for i, t in enumerate(r["t"]) if t >= gap[1]]
    neutral = sum(r["order"][i] for i in before) / len(before)
    assert -1.5 < neutral < -0.7  # the Mariner's bias: the rudder it needs on course
    assert max(abs(r["e"][i]) for i in before) < 0.02  # on course, no standing offset
    # after the stall: the order stays at the neutral rudder, the heading on course
    assert max(abs(r["order"][i] - neutral) for i in after) < 0.1
    assert max(abs(r["e"][i]) for i in after) < 0.05


def test_a_gap_in_the_ticks_does_not_bump_the_rudder(tmp_path: Path) -> None:
    r = _run(tmp_path, (330.0, 333.0), t_end=430.0)  # a 3 s stall after 330 s on course
    _assert_bumpless(r, (330.0, 333.0))


def test_a_gap_in_the_ticks_does_not_bump_the_adaptive_rudder() -> None:
    """The adaptive autopilot from a cold start (L and U only): after a 3 s stall it is stepped
    once with its state kept (the identified model, the law, its integral), so the order
    stays at the neutral rudder it had found."""
    helm = build_helm("adaptive", None, HelmConfig(max_gap=2.0), {"L_m": 160.93, "U_kn": 15.0})
    r = _sail(helm, (430.0, 433.0), 530.0)   # a 3 s stall at 430 s
    _assert_bumpless(r, (430.0, 433.0))   # measured: within 0.043 deg and 0.0055 deg
