"""Metrics against independent computations; results round-trip through CSV and NPZ."""
import numpy as np
import pytest

from coursekeeper.autopilots import PID, StateFeedback
from coursekeeper.engine import Scenario, simulate, simulate_batch
from coursekeeper.metrics import MetricsAccumulator, compute_metrics
from coursekeeper.models import get_ship
from coursekeeper.results import SimResult, load_csv
from coursekeeper.sensors import heading_sensor, rate_sensor
from coursekeeper.units import DEG, wrap_pi


@pytest.fixture(scope="module")
def run():
    ship = get_ship("fuji")
    sc = Scenario(duration=300.0, heading_sensor=heading_sensor(0.5), rate_sensor=rate_sensor(0.05),
                  course_changes=((0.0, 0.0), (20.0, 30 * DEG), (150.0, 10 * DEG)))
    return simulate(ship, StateFeedback([0.5, 0.586, 12.35]), sc, seed=4)


def test_metrics_match_independent_numpy(run):
    r, m = run, compute_metrics(run)
    t, e, d, u = r.t, wrap_pi(r["psi"] - r["psi_set"]), r["delta"], r["u"]
    T = t[-1] - t[0]
    assert m["heading_rms_deg"] == pytest.approx(np.sqrt(np.trapezoid(e**2, t) / T) / DEG,
                                                 rel=1e-12)
    assert m["rudder_rms_deg"] == pytest.approx(np.sqrt(np.trapezoid(d**2, t) / T) / DEG, rel=1e-12)
    assert m["J"] == pytest.approx(0.5 * np.trapezoid(e**2 + 4.0 * d**2, t), rel=1e-12)
    U0 = get_ship("fuji").U0
    assert m["delta_T_s"] == pytest.approx(np.trapezoid(0.5 * e**2 + 1 - u / U0, t), rel=1e-12)
    assert m["track_offset_m"] == pytest.approx(np.trapezoid(u * np.sin(e), t), rel=1e-10)
    assert m["extra_distance_m"] == pytest.approx(np.trapezoid(u * (1 - np.cos(e)), t), rel=1e-10)
    assert m["rudder_travel_deg"] == pytest.approx(np.abs(np.diff(d)).sum() / DEG, rel=1e-12)
    # reversals by a plain if/else loop: a move back by > 0.5 deg from the furthest point
    assert m["rudder_reversals"] == _plain_reversals(d / DEG, 0.5)
    # settling per leg by a plain loop
    for leg, (t0, t1) in zip(m["legs"], [(0, 20), (20, 150), (150, 1e9)]):
        idx = [i for i in range(len(t)) if t0 - 1e-9 <= t[i] < t1 - 1e-9]
        outs = [i for i in idx if abs(e[i]) > 1 * DEG]
        expect = 0.0 if not outs else t[outs[-1]] + 0.1 - t[idx[0]]
        assert leg["settling_s"] == pytest.approx(expect, abs=1e-9)
    assert m["settling_s"] == pytest.approx(max(lg["settling_s"] for lg in m["legs"][1:]))


def _plain_reversals(d_deg, th):
    direction, ext, lo, hi, n = 0, d_deg[0], d_deg[0], d_deg[0], 0
    for x in d_deg:
        if direction == 0:
            lo, hi = min(lo, x), max(hi, x)
            if x - lo > th:
                direction, ext = 1, x
            elif hi - x > th:
                direction, ext = -1, x
        elif direction == 1:
            if x > ext:
                ext = x
            elif ext - x > th:
                direction, ext, n = -1, x, n + 1
        else:
            if x < ext:
                ext = x
            elif x - ext > th:
                direction, ext, n = 1, x, n + 1
    return n


def _rudder_only(t, delta):
    return SimResult(t, {"psi": 0 * t, "psi_set": 0 * t, "delta": delta, "u": 0 * t + 7.0}, {},
                     {"scenario": {"course_changes": [(0.0, 0.0)]}, "U0": 7.0})


def test_reversals_count_changes_of_direction_by_more_than_half_a_degree():
    t = np.arange(0.0, 200.0, 0.1)
    rng = np.random.default_rng(5)
    # 5 periods of a 10 deg sine: 10 extremes (t = 10, 30, ..., 190 s), each turned by far
    # more than 0.5 deg: 10 reversals; noise of 0.4 deg peak to peak changes nothing
    sine = 10 * DEG * np.sin(2 * np.pi * t / 40.0)
    noisy = sine + rng.uniform(-0.2, 0.2, t.size) * DEG
    assert compute_metrics(_rudder_only(t, sine))["rudder_reversals"] == 10
    assert compute_metrics(_rudder_only(t, noisy))["rudder_reversals"] == 10
    # the old rule (any change of direction above 0.001 deg) counted the noise
    raw = np.sign(np.diff(noisy))
    assert np.sum(raw[1:] * raw[:-1] < 0) > 500
    # a square wiggle of 0.4 deg is no reversal; of 0.6 deg every change but the first
    # (the first movement, t = 10 s) is one
    sq = np.where((t // 10) % 2 == 0, 0.0, 1.0) * DEG
    assert compute_metrics(_rudder_only(t, 0.4 * sq))["rudder_reversals"] == 0
    assert compute_metrics(_rudder_only(t, 0.6 * sq))["rudder_reversals"] == 19 - 1
    assert compute_metrics(_rudder_only(t, noisy))["rudder_reversals"] == \
        _plain_reversals(noisy / DEG, 0.5)


def test_streaming_in_blocks_equals_one_pass(run):
    one = compute_metrics(run)
    acc = MetricsAccumulator([(0.0, 0.0), (20.0, 30 * DEG), (150.0, 10 * DEG)], 1 * DEG, 4.0,
                             get_ship("fuji").U0)
    for i in range(0, len(run.t), 97):
        sl = slice(i, i + 97)
        acc.update(run.t[sl], run["psi"][sl], run["psi_set"][sl], run["delta"][sl], run["u"][sl])
    blk = acc.result()
    for k, v in one.items():
        if k != "legs":
            assert blk[k] == pytest.approx(v, rel=1e-11, abs=1e-12), k
    for a, b in zip(one["legs"], blk["legs"]):
        for k in a:
            assert b[k] == pytest.approx(a[k], rel=1e-11, abs=1e-12)


def test_batch_metrics_only_equal_single_run_metrics():
    ship = get_ship("fuji")
    sc = Scenario(duration=150.0, heading_sensor=heading_sensor(0.5), rate_sensor=rate_sensor(0.05),
                  course_changes=((0.0, 0.0), (10.0, 20 * DEG)))
    ap = PID.for_ship(ship)
    mb = simulate_batch(ship, ap, sc, seeds=[1, 2, 3], metrics_only=True, max_bytes=1e5)  # chunked
    for i, s in enumerate([1, 2, 3]):
        ms = compute_metrics(simulate(ship, PID.for_ship(ship), sc, seed=s))
        for k in ("J", "delta_T_s", "heading_rms_deg", "settling_s", "rudder_reversals"):
            assert mb[k][i] == pytest.approx(ms[k], rel=1e-12), k


def test_overshoot_and_settling_on_known_signal():
    t = np.arange(0, 100.1, 0.1)
    psi_set = np.where(t >= 10, 20 * DEG, 0.0)
    psi = np.where(t < 10, 0.0, 20 * DEG * (1 - np.exp(-(t - 10) / 10))
                   + 3 * DEG * np.sin(np.pi * (t - 10) / 40) * (t < 50))
    res = SimResult(t, {"psi": psi, "psi_set": psi_set, "delta": 0 * t, "u": 0 * t + 7.0},
                    {}, {"scenario": {"course_changes": [(0.0, 0.0), (10.0, 20 * DEG)]}, "U0": 7.0})
    m = compute_metrics(res)
    e = psi - psi_set
    i = t >= 10
    assert m["overshoot_deg"] == pytest.approx(max(e[i].max(), 0) / DEG, rel=1e-12)
    last = t[i][np.abs(e[i]) > 1 * DEG][-1]
    assert m["settling_s"] == pytest.approx(last + 0.1 - 10.0, abs=1e-9)


def test_csv_and_npz_round_trip(run, tmp_path):
    run.to_npz(tmp_path / "r.npz")
    back = SimResult.load(tmp_path / "r.npz")
    for k in run.signals:
        np.testing.assert_array_equal(back[k], run[k])
    assert back.meta["seed"] == 4
    run.to_csv(tmp_path / "r.csv")
    header = (tmp_path / "r.csv").read_text().splitlines()[1].split(",")
    for col in ("t_s", "psi_deg", "psi_set_deg", "r_deg_s", "delta_deg", "delta_c_deg", "u_m_s",
                "x_m", "y_m"):
        assert col in header
    c = load_csv(tmp_path / "r.csv")
    np.testing.assert_allclose(c["r"], run["r"], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(wrap_pi(c["psi"] - run["psi"]), 0, atol=3e-9)  # 10 digits of degrees
    assert c.units["r"] == "rad/s"


def test_bad_csv_names_file_line_and_field(tmp_path):
    from coursekeeper.errors import DataError
    p = tmp_path / "bad.csv"
    p.write_text("t_s,psi_deg\n0,1\n0.1,abc\n")
    with pytest.raises(DataError, match=r"bad.csv:3: field 'psi_deg' = 'abc'"):
        load_csv(p)
    p.write_text("t_s,psi_deg\n0,1,2\n")
    with pytest.raises(DataError, match=r"bad.csv:2: 3 fields"):
        load_csv(p)
