"""repr() of the laws names their parameters in units that read back to the SI values
(docs/architecture.md, "Adding an autopilot"): no ``<... at 0x...>``."""
import re

import pytest

from coursekeeper.autopilots.base import ZigZagPilot
from coursekeeper.autopilots.registry import AUTOPILOTS, make_autopilot
from coursekeeper.models import get_ship
from coursekeeper.units import DEG, KNOT

UNIT = {"s": 1.0, "1/s": 1.0, "deg": DEG, "kn": KNOT, "": 1.0}


def _fields(text: str) -> dict[str, tuple[float, str]]:
    """``name=number unit`` pairs of a repr (lists and words left out)."""
    out = {}
    for m in re.finditer(r"(\w+)=(-?[\d.]+(?:e-?\d+)?)(?: ([a-z/0-9^]+))?(?=[,)])", text):
        out[m.group(1)] = (float(m.group(2)), m.group(3) or "")
    return out


def _read_back(ap, text):
    n = 0
    for name, (v, unit) in _fields(text).items():
        if unit in UNIT and hasattr(ap, name):
            assert v * UNIT[unit] == pytest.approx(float(getattr(ap, name)), rel=1e-3, abs=1e-9)
            n += 1
    return n


@pytest.mark.parametrize("name", [n for n in AUTOPILOTS if not n.startswith("kb")])
def test_every_law_shows_its_parameters_in_units(name):
    ap = make_autopilot(name, get_ship("fuji"))
    text = repr(ap)
    assert " at 0x" not in text and text.startswith(type(ap).__name__ + "(")
    assert f"dt={ap.dt:.4g} s" in text
    assert _read_back(ap, text) >= 1


def test_the_pid_repr_reads_back_to_its_gains():
    fuji = get_ship("fuji")
    ap = make_autopilot("pid", fuji, {"dt": 0.2})
    f = _fields(repr(ap))
    assert f["delta_max"] == (pytest.approx(fuji.steering.delta_max / DEG, rel=1e-4), "deg")
    assert f["Kd"][1] == "s" and f["Ki"][1] == "1/s"
    assert _read_back(ap, repr(ap)) == 8          # dt, Kp, Kd, Ki, Tf, delta_max, K, T


def test_a_turn_mode_and_the_zigzag_pilot():
    fuji = get_ship("fuji")
    ap = make_autopilot("none", fuji, turn_rate=0.5 * DEG)
    text = repr(ap)
    assert text.startswith("TurnShaped(OpenLoop('none'") and "r_max=0.5 deg/s" in text
    z = ZigZagPilot(10 * DEG, 20 * DEG, first=-1)
    assert repr(z) == "ZigZagPilot('zigzag', dt=0.1 s, rudder=10 deg, heading=20 deg, first=-1)"
