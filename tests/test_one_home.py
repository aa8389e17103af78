"""One home per concept (issue 23, "Concepts written more than once"): the structure of the
source keeps each of these in one place, and the one place computes what independent
computations say.

Structure (read with :mod:`ast` from the files, nothing imported):

* **angle wrapping** -- ``units.wrap_pi`` / ``units.wrap_2pi`` are the one rule.  Anywhere else
  in the package, a ``%`` by two pi (``2 * math.pi``, ``2 * np.pi``, ``TWO_PI``, ``math.tau``,
  ``6.283...``), ``np.mod`` / ``np.remainder`` / ``math.fmod`` / ``math.remainder`` by two pi,
  and ``atan2(sin(a), cos(a))`` fail the test.  The compiled kernel's copies
  (``kernel/_scalar.py``, numba cannot call the dispatching ``units`` functions) are the one
  exception; ``tests/test_kernel.py`` holds them to the numpy loop bit for bit.
* **discretisation** -- ``scipy.linalg.expm`` and ``scipy.signal.cont2discrete`` are called in
  ``discrete`` only (its ``zoh`` and ``van_loan``), except the first-order hold of
  ``identification.response.foh_matrices`` (another discretisation, written out for speed),
  so that a second Van Loan or zero-order hold cannot be written without the test naming it.
* **the Riccati-and-gain step** -- ``solve_discrete_are`` is called once, in ``design.kalman``.
* **sample-and-hold timing** -- a due-time test ``t >= self.t_next - 1e-9`` is
  ``sensors.SampleClock``'s alone, except the helm's sentence repeat schedules
  (``helm.output``: HTD and ALR, an output period rather than a sensor's).
"""
from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from coursekeeper.discrete import van_loan, zoh
from coursekeeper.models import SteeringLimits, get_ship, lee_state_space
from coursekeeper.models.nomoto import speed_scaled
from coursekeeper.sensors import SampleClock
from coursekeeper.steering import SteeringGear
from coursekeeper.units import DEG, wrap_2pi, wrap_pi

PKG = Path(__file__).resolve().parents[1] / "src" / "coursekeeper"
FILES = {str(f.relative_to(PKG)): f for f in sorted(PKG.rglob("*.py"))}
TREES = {k: ast.parse(f.read_text(encoding="utf-8")) for k, f in FILES.items()}
#: every node of every file, walked once
NODES = {k: list(ast.walk(t)) for k, t in TREES.items()}

#: files allowed to wrap angles themselves (see the module docstring)
WRAP_HOMES = {"units.py", "kernel/_scalar.py"}
#: file -> the number of expm / cont2discrete calls it may make
DISCRETE_HOMES = {"discrete.py": 2, "identification/response.py": 1}
RICCATI_HOMES = {"design/kalman.py": 1}
DUE_TIME_HOMES = {"sensors.py": 1, "helm/output.py": 2}


def _is_two_pi(n: ast.AST) -> bool:
    """``n`` spells two pi: ``2 * math.pi`` (either order, 2 or 2.0), ``TWO_PI``, ``math.tau``,
    or a literal within 1e-6 of it."""
    if isinstance(n, ast.Constant) and isinstance(n.value, float):
        return abs(n.value - 2 * math.pi) < 1e-6
    if isinstance(n, ast.Name):
        return n.id in ("TWO_PI", "TAU", "tau")
    if isinstance(n, ast.Attribute):
        return n.attr in ("TWO_PI", "tau")
    if isinstance(n, ast.BinOp) and isinstance(n.op, ast.Mult):
        sides = (n.left, n.right)
        two = any(isinstance(s, ast.Constant) and s.value in (2, 2.0) for s in sides)
        pi = any((isinstance(s, ast.Attribute) and s.attr == "pi")
                 or (isinstance(s, ast.Name) and s.id in ("pi", "PI")) for s in sides)
        return two and pi
    return False


def _callee(n: ast.Call) -> str:
    f = n.func
    return f.attr if isinstance(f, ast.Attribute) else (f.id if isinstance(f, ast.Name) else "")


def _nodes(tree: ast.AST | list) -> list:
    return tree if isinstance(tree, list) else list(ast.walk(tree))


def wraps(tree: ast.AST | list) -> list[int]:
    """Line numbers of ad hoc angle wraps in ``tree`` (or its list of nodes)."""
    out = []
    for n in _nodes(tree):
        if isinstance(n, ast.BinOp) and isinstance(n.op, ast.Mod) and _is_two_pi(n.right):
            out.append(n.lineno)
        elif isinstance(n, ast.Call):
            name = _callee(n)
            if name in ("mod", "remainder", "fmod", "fmod_") and len(n.args) == 2 \
                    and _is_two_pi(n.args[1]):
                out.append(n.lineno)
            elif name in ("atan2", "arctan2") and len(n.args) == 2 and all(
                    isinstance(a, ast.Call) for a in n.args):
                s, c = n.args
                assert isinstance(s, ast.Call) and isinstance(c, ast.Call)
                if (_callee(s), _callee(c)) == ("sin", "cos") and s.args and c.args and \
                        ast.dump(s.args[0]) == ast.dump(c.args[0]):
                    out.append(n.lineno)
    return out


def calls(tree: ast.AST | list, names: set[str]) -> list[int]:
    return [n.lineno for n in _nodes(tree) if isinstance(n, ast.Call) and _callee(n) in names]


def due_times(tree: ast.AST | list) -> list[int]:
    """``t >= self.next_due - 1e-9`` (or ``- eps``): a time against a stored due time, the
    hand-written sample-and-hold test (a duration ``t - since >= delay`` is not one)."""
    out = []
    for n in _nodes(tree):
        if isinstance(n, ast.Compare) and isinstance(n.left, ast.Name) \
                and any(isinstance(o, ast.GtE) for o in n.ops):
            for r in n.comparators:
                if isinstance(r, ast.BinOp) and isinstance(r.op, ast.Sub) \
                        and isinstance(r.left, ast.Attribute) and (
                        (isinstance(r.right, ast.Constant) and r.right.value == 1e-9)
                        or (isinstance(r.right, ast.Name) and r.right.id in ("eps",
                                                                              "SAMPLE_EPS"))):
                    out.append(n.lineno)
    return out


# -- the detectors, on code that has what they look for ------------------------------------

@pytest.mark.parametrize("src", [
    "y = x % (2 * math.pi)", "y = x % (np.pi * 2.0)", "y = x % TWO_PI", "y = x % math.tau",
    "y = x % 6.283185307179586", "y = np.mod(x, 2 * np.pi)", "y = math.remainder(x, 2*math.pi)",
    "y = math.atan2(math.sin(b), math.cos(b))", "y = np.arctan2(np.sin(a + 1), np.cos(a + 1))",
])
def test_the_wrap_detector_sees_ad_hoc_wraps(src):
    assert wraps(ast.parse(src)) == [1]


@pytest.mark.parametrize("src", [
    "y = x % 360.0", "y = k % 2", "y = math.atan2(ve, vn)", "y = np.arctan2(np.sin(a), np.cos(b))",
    "y = wrap_pi(x)",
])
def test_the_wrap_detector_leaves_other_code(src):
    assert wraps(ast.parse(src)) == []


def test_the_due_time_detector():
    assert due_times(ast.parse("if t >= self._next - 1e-9:\n    pass")) == [1]
    assert due_times(ast.parse("if t >= self._next:\n    pass")) == []
    assert due_times(ast.parse("if t - self.since >= self.delay - 1e-9:\n    pass")) == []


# -- the rules --------------------------------------------------------------------------------

def test_one_angle_wrap_rule():
    found = {f: wraps(t) for f, t in NODES.items() if f not in WRAP_HOMES}
    assert {f: ls for f, ls in found.items() if ls} == {}
    assert wraps(NODES["units.py"]) == []        # units wraps by floor: the formula documented


def test_one_zoh_and_one_van_loan():
    n = {f: len(calls(t, {"expm", "cont2discrete"})) for f, t in NODES.items()}
    assert {f: k for f, k in n.items() if k} == DISCRETE_HOMES


def test_one_riccati_and_gain_step():
    n = {f: len(calls(t, {"solve_discrete_are"})) for f, t in NODES.items()}
    assert {f: k for f, k in n.items() if k} == RICCATI_HOMES


def test_one_sample_and_hold_timing():
    n = {f: len(due_times(t)) for f, t in NODES.items()}
    assert {f: k for f, k in n.items() if k} == DUE_TIME_HOMES


def test_one_steering_gear():
    assert SteeringLimits is SteeringGear
    fuji = get_ship("fuji")
    assert SteeringGear.of(fuji) == fuji.steering          # the ship's gear, as it is
    from coursekeeper.models import Nomoto1
    gear = SteeringGear(30 * DEG, 3 * DEG, 2.0, dead_band=0.5 * DEG)
    ship = Nomoto1("db", K=0.05, T=30.0, L_m=80.0, U0=6.0, steering=gear)
    assert SteeringGear.of(ship) == gear                   # its dead band too
    assert SteeringGear.of(ship, delta_max=20 * DEG).dead_band == 0.5 * DEG


# -- the one homes compute what independent computations say --------------------------------

A2 = np.array([[0.0, 1.0], [-0.64, -0.16]])     # a lightly damped oscillator (the wave model)
G2 = np.array([[0.0], [0.3]])


def _gauss(f, dt: float, n: int = 12) -> np.ndarray:
    """``int_0^dt f(s) ds`` by n-point Gauss-Legendre (exact to rounding for these smooth
    integrands over a fraction of their period)."""
    x, w = np.polynomial.legendre.leggauss(n)
    return sum(wi * f(0.5 * dt * (xi + 1.0)) for xi, wi in zip(x, w)) * (0.5 * dt)


def test_zoh_is_the_integral_of_the_exponential():
    dt = 0.7
    Phi, Gam = zoh(A2, G2, dt)
    ref = _gauss(lambda s: expm(A2 * s) @ G2, dt)
    assert np.allclose(Phi, expm(A2 * dt), rtol=0, atol=1e-13)
    assert np.allclose(Gam, ref, rtol=0, atol=1e-12)


def test_van_loan_is_the_noise_integral():
    dt, Qc = 0.9, np.array([[2.5]])
    Phi, Qd = van_loan(A2, G2, Qc, dt)
    ref = _gauss(lambda s: expm(A2 * s) @ G2 @ Qc @ G2.T @ expm(A2.T * s), dt)
    assert np.allclose(Phi, expm(A2 * dt), rtol=0, atol=1e-13)
    assert np.allclose(Qd, ref, rtol=0, atol=1e-12)
    # exactly symmetric, as documented: on Lee's 3-state FUJI model the product Phi E12 is
    # not (by ~1e-25), and the Riccati solver and Cholesky take Qd as symmetric
    A3, B3, _ = lee_state_space(*get_ship("fuji").nomoto2())
    Qd3 = van_loan(A3, B3, [[1e-5]], 0.5)[1]
    assert (Qd == Qd.T).all() and (Qd3 == Qd3.T).all()


def test_wrap_rules_at_their_edges():
    assert wrap_pi(math.pi) == -math.pi and wrap_pi(-math.pi) == -math.pi
    assert wrap_2pi(-1 * DEG) == pytest.approx(359 * DEG, abs=1e-15)
    assert wrap_2pi(361 * DEG) == pytest.approx(1 * DEG, abs=1e-15)
    a = np.linspace(-20.0, 20.0, 4001)
    assert np.allclose(np.cos(wrap_pi(a)), np.cos(a), atol=1e-12)
    assert np.allclose(np.sin(wrap_2pi(a)), np.sin(a), atol=1e-12)
    assert ((wrap_2pi(a) >= 0) & (wrap_2pi(a) < 2 * math.pi)).all()


def test_sample_clock_holds_between_samples():
    c = SampleClock(0.5)
    ts = [k * 0.1 for k in range(21)]
    assert [round(t, 9) for t in ts if c.due(t)] == [0.0, 0.5, 1.0, 1.5, 2.0]
    every = SampleClock(0.0)
    assert all(every.due(t) for t in ts)
    late = SampleClock(1.0, first=2.0)
    assert [t for t in (0.0, 1.0, 2.0, 2.5, 3.0) if late.due(t)] == [2.0, 3.0]
    with pytest.raises(Exception, match="sample period"):
        SampleClock(-1.0)


def test_nomoto_scaling_keeps_the_non_dimensional_model():
    fuji = get_ship("fuji")
    K, T1, T2, T3 = fuji.nomoto2()
    for U in (4.0, 6.0, 9.0):
        d = fuji.at_speed(U)
        Kd, T1d, T2d, T3d = d.nomoto2()
        assert Kd * fuji.L_m / U == pytest.approx(K * fuji.L_m / fuji.U0, rel=1e-14)
        for a, b in ((T1d, T1), (T2d, T2), (T3d, T3)):
            assert a * U / fuji.L_m == pytest.approx(b * fuji.U0 / fuji.L_m, rel=1e-14)
    assert speed_scaled(2.0, 0.1, 10.0, -4.0) == (0.2, 5.0, -2.0)


def test_sample_clock_waits_a_whole_period_after_a_late_sample():
    # a call that comes late (0.6 for a sample due at 0.4) starts the next period there: no
    # burst of samples to catch up
    c = SampleClock(0.4)
    assert [t for t in (0.0, 0.3, 0.6, 0.9, 1.2) if c.due(t)] == [0.0, 0.6, 1.2]


def test_sil_ship_sends_gnss_fixes_at_its_rate():
    from coursekeeper.helm.simship import SimConfig, SimShip
    for rate in (1.0, 2.0, 5.0):
        sim = SimShip(get_ship("fuji"), SimConfig(gnss_rate=rate, seed=1))
        n = 0
        for k in range(41):              # 0 .. 4 s of ship time, every 0.1 s
            sim.advance_to(0.1 * k)
            n += sum(s[3:6] == b"GGA" for s in sim.sentences())
        # two receivers, a fix each per period, the first at t = 0
        assert n == 2 * (int(round(4.0 * rate)) + 1)


def test_track_source_takes_position_fixes_at_the_sensor_rate():
    from coursekeeper.engine import simulate
    from coursekeeper.scenario import build
    from coursekeeper.track.route import Route
    leg = Route.from_ne("straight", [[0.0, 0.0], [3000.0, 0.0]])
    for rate in (1.0, 2.0):
        b = build(ship="fuji", route=leg, gnss_sigma=1.0, gnss_rate=rate, duration=20.0)
        simulate(b.ship, b.autopilot, b.scenario, seed=b.seed)
        pos = b.track.alarms.pos
        # a fix every 1/rate s checked by the alarms (the one at t = 0 goes to the engagement)
        assert sum(pos.counts.values()) == int(round(20.0 * rate))


def test_norrbin_without_a_table_scales_by_nomotos_rule():
    from coursekeeper.models import Norrbin
    s = Norrbin("n", K=0.1, T=20.0, n1=1.0, n3=0.5, L_m=100.0, U0=8.0,
                steering=SteeringGear(35 * DEG, 3 * DEG, 1.0))
    d = s.at_speed(4.0)                              # half the speed
    assert (d.K, d.T, d.n3) == pytest.approx((0.05, 40.0, 2.0), rel=1e-14)


def test_adaptive_law_re_refers_its_model_by_nomotos_rule():
    from coursekeeper.autopilots.adaptive import Adaptive, prior_ship
    ap = Adaptive(prior_ship(100.0, 8.0, K=0.1, T=20.0))
    K, T, U = ap.K_hat, ap.T_hat, ap.U_id
    ap._rescale_model(0.5 * U)                               # the ship slows to half speed
    assert (ap.K_hat, ap.T_hat, ap.U_id) == pytest.approx((0.5 * K, 2.0 * T, 0.5 * U),
                                                          rel=1e-14)
