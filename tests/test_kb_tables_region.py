"""Knowledge-base tables (Borkowski §2.1) and Region cube (§2.2): interpolation, invariants,
fast builder = plain value iteration, save/load, tables from logs."""
import numpy as np
import pytest

from coursekeeper.errors import ConfigError
from coursekeeper.kb.controller import walk_check
from coursekeeper.kb.model import NorrbinYaw, fit_rbf
from coursekeeper.kb.region import (
    INF,
    KnowledgeBase,
    build_region,
    build_region_plain,
    check_region,
)
from coursekeeper.kb.tables import Grid, build_tables, inter, paper_inter, tables_from_log
from coursekeeper.steering import SteeringGear
from coursekeeper.units import DEG

MODEL = NorrbinYaw(K=0.05, T=20.0, n1=1.0, n3=15000.0)   # Mariner-like: 0.63 deg/s at 35 deg
GEAR = SteeringGear(35 * DEG, 2.5 * DEG, 1.0)
SMALL = Grid(dr=0.05 * DEG, de=0.5 * DEG, e_max=20 * DEG, ddelta=5 * DEG, e0=1.0 * DEG,
             r0=0.1 * DEG, m=(-1, 0, 1))


@pytest.fixture(scope="module")
def small_kb():
    tb = build_tables(MODEL, SMALL, GEAR)
    return KnowledgeBase(tb, build_region(tb))


def test_inter_exact_at_nodes_and_linear_between():
    assert inter(1.0, 1.0, 3.0, 5.0, 9.0) == 5.0
    assert inter(3.0, 1.0, 3.0, 5.0, 9.0) == 9.0
    assert inter(2.0, 1.0, 3.0, 5.0, 9.0) == 7.0
    # the paper's corrected formula: grid of 5 nodes, step 0.5 centred on 0
    # -> node 2 (1-based) = -0.5
    assert paper_inter(5.0, 9.0, -0.5, 0.5, 2, 5) == pytest.approx(5.0)
    assert paper_inter(5.0, 9.0, 0.0, 0.5, 2, 5) == pytest.approx(9.0)
    assert paper_inter(5.0, 9.0, -0.25, 0.5, 2, 5) == pytest.approx(7.0)


def test_table_prediction_exact_at_nodes_and_bilinear_between():
    tb = build_tables(MODEL, SMALL, GEAR)
    g = SMALL
    j, l = 7, 4
    r, d = g.r_nodes()[j], g.d_nodes()[l]
    p = tb.predict(r, d)
    assert np.allclose(p[:, 0], tb.R[j, l]) and np.allclose(p[:, 1], tb.Psi[j, l])
    assert np.allclose(p[:, 2], tb.Delta[j, l])
    # midway in r: the mean of the two nodes; a quarter in delta: linear weights
    pm = tb.predict(r + 0.5 * g.dr, d + 0.25 * g.ddelta)
    a = 0.5 * (tb._stack[j, l] + tb._stack[j + 1, l])
    b = 0.5 * (tb._stack[j, l + 1] + tb._stack[j + 1, l + 1])
    assert np.allclose(pm, 0.75 * a + 0.25 * b)


def test_tables_physics_zero_node_and_symmetry():
    tb = build_tables(MODEL, SMALL, GEAR)
    g = SMALL
    jz, lz, iz = g.n_r // 2, g.n_d // 2, g.m.index(0)
    assert tb.R[jz, lz, iz] == 0 and tb.Psi[jz, lz, iz] == 0 and tb.Delta[jz, lz, iz] == 0
    # odd model: R(-r, -d, -m) = -R(r, d, m)
    assert np.allclose(tb.R, -tb.R[::-1, ::-1, ::-1], atol=1e-15)
    # the rudder moves at most rate * dt
    assert np.all(np.abs(tb.Delta - g.d_nodes()[None, :, None])
                  <= GEAR.delta_rate_max * g.dt + 1e-12)


def test_region_invariants(small_kb):
    rep = check_region(small_kb)
    assert rep["zero_ok"] and rep["successor_ok"] and rep["inf_ok"]
    g = SMALL
    assert small_kb.region[g.n_r // 2, g.n_e // 2, g.n_d // 2] == 0
    assert 0.5 < small_kb.finite_fraction <= 1.0


def test_fast_builder_equals_plain_value_iteration(small_kb):
    plain = build_region_plain(small_kb.tables)
    assert np.array_equal(plain, small_kb.region)
    # also with invalid cells and a truncated k_max
    tb = small_kb.tables
    tb.valid[3:6, 2, :] = False
    a = build_region(tb, k_max=7)
    b = build_region_plain(tb, k_max=7)
    tb.valid[:] = True
    assert np.array_equal(a, b) and a[a < INF].max() == 7


def test_model_walks_reach_zero_region_in_about_region_steps():
    """Default grid: the model (RK4, off-node states) driven by the decision rule reaches O_0
    in about Region steps; nearest-node rounding makes the cube slightly optimistic (+1..3)."""
    tb = build_tables(MODEL, Grid(), GEAR)
    kb = KnowledgeBase(tb, build_region(tb))
    rep = walk_check(kb, MODEL, GEAR, n=60, rng=np.random.default_rng(1))
    assert np.all(rep["steps"] >= 0)
    d = rep["diff"]
    assert 0 <= np.median(d) <= 2
    assert np.mean(np.abs(d) <= 4) >= 0.85


def test_save_load_roundtrip(small_kb, tmp_path):
    p = small_kb.save(tmp_path / "kb.npz")
    kb2 = KnowledgeBase.load(p)
    assert kb2.grid == small_kb.grid and np.array_equal(kb2.region, small_kb.region)
    assert np.array_equal(kb2.tables.R, small_kb.tables.R)


def test_grid_rejects_nodes_missing_zero():
    with pytest.raises(ConfigError):
        Grid(r_max=1.0 * DEG, dr=0.3 * DEG)
    with pytest.raises(ConfigError):
        Grid.parse("bogus=1")
    assert Grid.parse("de_deg=0.5").de == pytest.approx(0.5 * DEG)


def log_tables(n_blocks=1500):
    """A recorded random-decision log of the model (blocks of one KB period, each started on a
    node so that the bins are exact) -> ``(tables snapped, tables loose, model tables)``
    (bench/full_cases.py runs it with 3000 blocks)."""
    g = SMALL
    rng = np.random.default_rng(3)
    h, n_per = 0.1, int(round(g.dt / 0.1))
    from coursekeeper.kb.tables import _rk4_tables
    gs = Grid(**{**g.to_dict(), "m": g.m, "dt": h, "h": h})
    r, d, psi = 0.0, 0.0, 0.0
    T, P, Rr, D, O = [], [], [], [], []
    for _ in range(n_blocks):
        r = g.r_nodes()[np.argmin(np.abs(g.r_nodes() - r))]
        d = g.d_nodes()[np.argmin(np.abs(g.d_nodes() - d))]
        i = rng.integers(len(g.m)) if abs(r) < 0.8 * g.r_max else (0 if r > 0 else len(g.m) - 1)
        order = float(g.orders(d)[i])
        for q in range(n_per + 1):     # the block's last sample is its end state
            T.append(len(T) * h)
            P.append(psi)
            Rr.append(r)
            D.append(d)
            O.append(order)
            if q < n_per:
                ra, pa, da = _rk4_tables(MODEL, gs, GEAR, np.array([r]), np.array([d]),
                                         np.array([order]))
                r, psi, d = float(ra[0]), psi + float(pa[0]), float(da[0])
    fit = fit_rbf(np.array(Rr), np.array(D), h)
    log = [np.array(a) for a in (T, P, Rr, D, O)]
    tb = tables_from_log(*log, g, GEAR, fill_model=fit, snap_tol=1e-6)
    loose = tables_from_log(*log, g, GEAR, fill_model=fit)
    return tb, loose, build_tables(MODEL, g, GEAR)


def inner_unvisited(tb):
    """Bins the log did not visit, within the range it did (|r| < 0.4 deg/s, |delta| < 10 deg)."""
    g = tb.grid
    return ((tb.log_count == 0) & (np.abs(g.r_nodes())[:, None, None] < 0.4 * DEG)
            & (np.abs(g.d_nodes())[None, :, None] < 10 * DEG))


def test_tables_from_log_match_model_tables():
    """Recorded random-decision log of the model -> binned tables agree with model tables."""
    # 1500 blocks of 2 s (was 3000): 293 exact bins (was 387), fill error 0.015 deg (0.010)
    tb, loose, ref = log_tables(1500)
    g = SMALL
    have = tb.log_count > 0
    assert have.sum() > 50
    assert np.allclose(tb.R[have], ref.R[have], atol=1e-12)
    assert np.allclose(tb.Psi[have], ref.Psi[have], atol=1e-12)
    lh = loose.log_count > 0
    assert np.median(np.abs(loose.R[lh] - ref.R[lh])) < 0.5 * g.dr
    # filled bins come from the fitted model: close to the truth in the visited range
    inner = inner_unvisited(tb)
    assert np.max(np.abs(tb.R[inner] - ref.R[inner])) < 0.02 * DEG


def test_far_cube_two_cube_heading_axis(tmp_path):
    """Grid.far_de: the near cube (|e| <= e_max) plus a whole-circle cube at the coarse step
    on the same tables; the far cube holds the invariants of a cube, decides beyond
    e_max - 5 deg (where the near cube has no decision), round-trips through a file, and bad
    far steps are refused."""
    from coursekeeper.errors import DataError
    from coursekeeper.kb.controller import KBController
    g = Grid(dr=0.05 * DEG, de=0.5 * DEG, e_max=20 * DEG, ddelta=5 * DEG, e0=1.0 * DEG,
             r0=0.1 * DEG, m=(-1, 0, 1), far_de=2.0 * DEG)
    kb = KnowledgeBase.build(build_tables(MODEL, g, GEAR))
    fg = g.far_grid()
    assert kb.far.shape == fg.shape == (g.n_r, 181, g.n_d) and kb.region.shape == g.shape
    far = KnowledgeBase(KnowledgeBase.far_tables(kb.tables), kb.far)
    rep = check_region(far)
    assert rep["zero_ok"] and rep["successor_ok"] and rep["inf_ok"]
    np.testing.assert_array_equal(kb.far, build_region_plain(far.tables))
    ctl = KBController(kb, GEAR.delta_rate_max)
    near_only = KBController(KnowledgeBase(kb.tables, kb.region), GEAR.delta_rate_max)
    r, e, d = 0.3 * DEG, -90.0 * DEG, 10.0 * DEG
    assert near_only.decide(r, e, d).rule == "none"
    dec = ctl.decide(r, e, d)
    assert dec.rule != "none" and dec.order > d          # turn to starboard, toward course
    assert ctl.region_of(r, e, d) == int(far.lookup(r, e, d))
    assert ctl.region_of(0.0, 2 * DEG, 0.0) == int(kb.lookup(0.0, 2 * DEG, 0.0))
    kb2 = KnowledgeBase.load(kb.save(tmp_path / "two.npz"))
    np.testing.assert_array_equal(kb2.far, kb.far)
    assert kb2.grid == g
    import json
    KnowledgeBase(kb.tables, kb.region).save(tmp_path / "one.npz")
    with np.load(tmp_path / "one.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["grid"] = json.dumps(g.to_dict())           # a far grid, but no far cube
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(DataError, match="far cube"):
        KnowledgeBase.load(tmp_path / "bad.npz")
    for bad in (0.25 * DEG, 0.7 * DEG):                  # finer than de; 180 / 0.7 not whole
        with pytest.raises(ConfigError, match="far_de"):
            Grid(de=0.5 * DEG, e_max=20 * DEG, far_de=bad)
    with pytest.raises(ConfigError, match="far_de"):
        Grid(far_de=1.0 * DEG)                           # e_max 180: nothing far to cover
    assert Grid.parse("e_max_deg=30,far_de_deg=1").far_de == pytest.approx(1.0 * DEG)
