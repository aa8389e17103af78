"""Monte-Carlo sweeps: autopilots x ships x sea states x headings x seeds, on Dask.

A sweep file (TOML, see README "Sweep files") names the grid.  Each **cell** (autopilot,
ship, sea state, heading) runs ``seeds`` runs; the runs of a cell are cut into **tasks** of
``runs_per_task`` seeds, and each task is one vectorised batch of the engine
(:func:`~coursekeeper.engine.simulate_batch`, metrics only), not one run.  Tasks run on a
Dask cluster: a local one by default (``workers`` processes, one thread each), or a remote
scheduler by address; ``workers = 0`` runs them in this process (same numbers).

With a ``route`` (docs/track.md, "Sweeps") each cell follows the route under the track
guidance, over a grid of **current directions** (``current_dirs_deg``, at ``current_kn``)
instead of headings, and the track metrics join the per-run metrics; a route run is not
vectorised (the guidance runs one ship at a time), so its tasks run their seeds one by one.

Every finished task is written at once to ``OUT/tasks/<cell>__<first seed>.npz`` (the metrics
of each run); a rerun skips the tasks already there, so a killed worker or an interrupted
sweep loses no finished cell, and the same seeds give the same numbers.  Then the statistics
per cell (mean, std, 5/50/95 percentiles) go to ``OUT/cells.csv`` and ``OUT/summary.md`` with
figures.
"""
from __future__ import annotations

import csv
import itertools
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .config import F, check_table, read_toml
from .errors import ConfigError
from .results import MISSING
from .units import DEG

#: per-run metrics kept by a sweep and summarised per cell
METRICS = ("heading_rms_deg", "heading_max_deg", "rudder_rms_deg", "rudder_travel_deg",
           "rudder_reversals", "delta_T_s", "J", "settling_s", "overshoot_deg",
           "track_offset_max_m", "xte_rms_m", "xte_max_m", "xte_steady_m", "time_to_track_s",
           "turn_overshoot_max_m")
#: the metrics of route cells only (NaN in the cells without a route)
TRACK_METRICS = METRICS[-5:]
STATS = ("mean", "std", "p05", "p50", "p95")

SWEEP_SCHEMA = {
    "name": F(str), "duration_s": F(float, 0, 1e6, "s", lo_open=True),
    "dt_s": F(float, 0, 10, "s", lo_open=True),
    "autopilot_dt_s": F(float, 0, 100, "s", lo_open=True),
    "seeds": F(int, 1, 10**8), "seed_base": F(int, 0, 2**62),
    "runs_per_task": F(int, 1, 10**6),
    "course_change_deg": F(float, -180, 180, "deg"), "course_change_t_s": F(float, 0, 1e6, "s"),
    "band_deg": F(float, 0, 90, "deg", lo_open=True),
    "heading_sigma_deg": F(float, 0, 90, "deg"), "rate_sigma_deg_s": F(float, 0, 90, "deg/s"),
    "route": F(str), "guidance": F(str), "current_kn": F(float, 0, 10, "kn"),
}
GRID_SCHEMA = {"autopilots": F(list), "ships": F(list), "sea_states": F(list),
               "headings_deg": F(list), "current_dirs_deg": F(list)}


@dataclass(frozen=True)
class SweepSpec:
    """A checked sweep: the grid and the scenario every cell shares (plain, picklable data)."""

    name: str = "sweep"
    autopilots: tuple = ("pid",)
    ships: tuple = ("fuji",)
    sea_states: tuple = (0,)
    headings_deg: tuple = (0.0,)
    duration_s: float = 600.0
    dt_s: float = 0.1
    autopilot_dt_s: float = 0.1
    seeds: int = 100
    seed_base: int = 0
    runs_per_task: int = 1000
    course_change_deg: float = 20.0
    course_change_t_s: float = 10.0
    band_deg: float = 1.0
    heading_sigma_deg: float = 0.5
    rate_sigma_deg_s: float = 0.05
    route: str | None = None
    guidance: str = "ilos"
    current_kn: float = 1.0
    current_dirs_deg: tuple = (90.0,)

    def cells(self) -> list[dict[str, Any]]:
        """The grid cells as dicts, in a fixed order (a route: current directions in place of
        headings)."""
        if self.route is not None:
            return [dict(autopilot=a, ship=s, sea_state=int(ss), heading_deg=math.nan,
                         current_dir_deg=float(c))
                    for a, s, ss, c in itertools.product(self.autopilots, self.ships,
                                                         self.sea_states, self.current_dirs_deg)]
        return [dict(autopilot=a, ship=s, sea_state=int(ss), heading_deg=float(h))
                for a, s, ss, h in itertools.product(self.autopilots, self.ships, self.sea_states,
                                                     self.headings_deg)]

    def tasks(self) -> list[tuple[dict[str, Any], range]]:
        """``(cell, seeds)`` pairs: each cell's seeds cut into batches of ``runs_per_task``
        (``range`` objects: a sweep of 10^8 seeds holds no list of them)."""
        end = self.seed_base + self.seeds
        return [(c, range(a, min(a + self.runs_per_task, end))) for c in self.cells()
                for a in range(self.seed_base, end, self.runs_per_task)]

    def as_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


def read_sweep(path: str | Path) -> SweepSpec:
    """Parse and check a sweep TOML file; errors name the file, section and field."""
    src = str(path)
    d = check_table(src, "", read_toml(path), {"sweep": F(dict), "grid": F(dict)},
                    required=("grid",))
    s = check_table(src, "sweep", d.get("sweep", {}), SWEEP_SCHEMA)
    g = check_table(src, "grid", d["grid"], GRID_SCHEMA, required=("autopilots", "ships"))
    from .autopilots.registry import AUTOPILOTS
    from .models import catalogue

    ship_names = {c["name"] for c in catalogue()}
    kw = dict(s)
    for key, check in (("autopilots", lambda v: isinstance(v, str) and v in AUTOPILOTS),
                       ("ships", lambda v: isinstance(v, str)
                        and (v in ship_names or v.endswith(".toml"))),
                       ("sea_states", lambda v: isinstance(v, int) and not isinstance(v, bool)
                        and 0 <= v <= 9),
                       ("headings_deg", lambda v: isinstance(v, (int, float))
                        and not isinstance(v, bool) and -360 <= v <= 360),
                       ("current_dirs_deg", lambda v: isinstance(v, (int, float))
                        and not isinstance(v, bool) and -360 <= v <= 360)):
        if key not in g:
            continue
        vals = g[key]
        if not vals:
            raise ConfigError(f"{src}: [grid] {key} is empty")
        bad = [v for v in vals if not check(v)]
        if bad:
            accepted = {"autopilots": ", ".join(AUTOPILOTS),
                        "ships": "built-in names or .toml files",
                        "sea_states": "integers 0..9 (WMO sea-state code)",
                        "headings_deg": "numbers in [-360, 360]",
                        "current_dirs_deg": "numbers in [-360, 360]"}[key]
            raise ConfigError(f"{src}: [grid] {key} = {bad[0]!r}: accepted {accepted}")
        kw[key] = tuple(vals)
    if "route" in kw:
        from .track.guidance import LAWS
        route = Path(kw["route"])
        if not route.is_absolute():   # relative to the sweep file, as written in it
            route = Path(src).parent / route
        kw["route"] = str(route)
        if kw.get("guidance", "ilos") not in LAWS:
            raise ConfigError(f"{src}: [sweep] guidance = {kw['guidance']!r}: accepted "
                              f"{', '.join(LAWS)}")
    else:
        for key in ("guidance", "current_kn", "current_dirs_deg"):
            if key in kw:
                raise ConfigError(f"{src}: {key} needs a route ([sweep] route = FILE)")
    spec = SweepSpec(**kw)
    return spec


def cell_scenario(spec: dict, cell: dict) -> tuple[Any, Any, Any]:
    """The ship, autopilot and :class:`~coursekeeper.engine.Scenario` of a sweep cell, from
    the scenario builder (:func:`coursekeeper.scenario.build`).  The waves of a cell are a
    JONSWAP sea of WMO code ``sea_state`` coming **from north** (so the cell's heading is the
    heading relative to the waves: 0 deg head seas, 180 deg following seas), first-order wave
    yaw at the encounter frequency; no wind or current.  A route cell follows the route
    (from its first waypoint, for the route's duration) in a current of ``current_kn``
    towards the cell's ``current_dir_deg``, the waves from north."""
    from .scenario import build

    if spec.get("route"):
        from .units import KNOT
        b = build(ship=cell["ship"], autopilot=cell["autopilot"],
                  options={"dt": spec["autopilot_dt_s"]}, dt=spec["dt_s"], route=spec["route"],
                  guidance=spec["guidance"], heading_sigma=spec["heading_sigma_deg"] * DEG,
                  rate_sigma=spec["rate_sigma_deg_s"] * DEG, sea_state=cell["sea_state"] or None,
                  wave_dir=0.0 if cell["sea_state"] else None,
                  current=(spec["current_kn"] * KNOT, cell["current_dir_deg"] * DEG))
        return b.ship, b.autopilot, b.scenario
    b = build(ship=cell["ship"], autopilot=cell["autopilot"],
              options={"dt": spec["autopilot_dt_s"]}, duration=spec["duration_s"],
              dt=spec["dt_s"], psi0=cell["heading_deg"] * DEG,
              course_change=spec["course_change_deg"] * DEG,
              course_change_at=spec["course_change_t_s"],
              heading_sigma=spec["heading_sigma_deg"] * DEG,
              rate_sigma=spec["rate_sigma_deg_s"] * DEG,
              sea_state=cell["sea_state"] or None,
              wave_dir=0.0 if cell["sea_state"] else None)
    return b.ship, b.autopilot, b.scenario


def cell_key(cell: dict) -> str:
    if "current_dir_deg" in cell:
        return (f"{cell['autopilot']}__{Path(cell['ship']).stem}__ss{cell['sea_state']}"
                f"__c{cell['current_dir_deg']:g}")
    return (f"{cell['autopilot']}__{Path(cell['ship']).stem}__ss{cell['sea_state']}"
            f"__h{cell['heading_deg']:g}")


def run_task(spec: dict, cell: dict, seeds: Sequence[int]) -> dict:
    """One task: the runs ``seeds`` of ``cell``, as one vectorised batch (metrics only).

    A plain top-level function of plain data, so Dask can ship it to any worker.  Returns the
    per-run metrics (arrays over ``seeds``) and the task's wall time.
    """
    from .engine import simulate, simulate_batch
    from .metrics import compute_metrics

    t0 = time.perf_counter()
    ship, ap, sc = cell_scenario(spec, cell)
    band = spec["band_deg"] * DEG
    plain = [k for k in METRICS if k not in TRACK_METRICS]
    if sc.course_source is not None:   # a route: one run at a time (the guidance is scalar)
        rows = [_route_run(ship, ap, sc, s, band) for s in seeds]
        out: dict = {k: np.array([r[k] for r in rows], dtype=float) for k in METRICS}
    elif ap.vectorized:
        m = simulate_batch(ship, ap, sc, seeds=seeds, metrics_only=True, band=band)
        out = {k: np.asarray(m[k], dtype=float) for k in plain}
    else:  # e.g. the knowledge-base autopilots: run by run, same seeds
        rows = [compute_metrics(simulate(ship, ap, sc, seed=s), band=band) for s in seeds]
        out = {k: np.array([r[k] for r in rows], dtype=float) for k in plain}
    for k in TRACK_METRICS:
        out.setdefault(k, np.full(len(seeds), np.nan))
    out["seeds"] = np.asarray(list(seeds))
    out["wall_s"] = time.perf_counter() - t0
    out["run_steps"] = len(seeds) * sc.n_steps
    return out


def _route_run(ship, ap, sc, seed: int, band: float) -> dict:
    """The metrics of one route run (the engine resets the guidance at its start)."""
    from .engine import simulate
    from .metrics import compute_metrics
    from .track.metrics import track_metrics

    m = compute_metrics(simulate(ship, ap, sc, seed=seed), band=band)
    tm = track_metrics(sc.course_source)
    m.update({k: (math.nan if tm[k] is None else tm[k]) for k in TRACK_METRICS[:-1]})
    m["turn_overshoot_max_m"] = max(tm["turn_overshoot_m"], default=math.nan)
    return m


@dataclass
class SweepResult:
    spec: SweepSpec
    per_cell: dict = field(default_factory=dict)  # cell key -> dict metric -> array over runs
    wall_s: float = 0.0
    run_steps: int = 0
    tasks_run: int = 0
    tasks_reused: int = 0


def run_sweep(spec: SweepSpec, out: Path, workers: int = 2, scheduler: str | None = None,
              progress: bool = True) -> SweepResult:
    """Run (or resume) a sweep into folder ``out`` and write its summary.

    ``workers = 0`` and no scheduler: tasks run in this process.  Otherwise a Dask
    ``LocalCluster(n_workers=workers, threads_per_worker=1)``, or the scheduler at
    ``scheduler`` (e.g. ``tcp://10.0.0.5:8786``).
    """
    out = Path(out)
    tdir = out / "tasks"
    tdir.mkdir(parents=True, exist_ok=True)
    (out / "sweep.json").write_text(json.dumps(spec.as_dict(), indent=2))
    tasks = spec.tasks()
    todo, done_files = [], {}
    for cell, seeds in tasks:
        f = tdir / f"{cell_key(cell)}__{seeds[0]}.npz"
        if _valid_task_file(f, seeds):
            done_files[f] = (cell, seeds)
        else:
            todo.append((cell, seeds, f))
    res = SweepResult(spec, tasks_reused=len(done_files))
    t0 = time.perf_counter()
    sd = spec.as_dict()
    bar = _Progress(len(tasks), len(done_files), enabled=progress)
    try:
        if todo and workers == 0 and scheduler is None:
            for cell, seeds, f in todo:
                r = run_task(sd, cell, seeds)
                _save_task(f, r)
                res.run_steps += int(r["run_steps"])
                bar.tick()
        elif todo:
            _run_on_dask(sd, todo, res, bar, workers, scheduler)
    finally:
        bar.close()
    res.wall_s = time.perf_counter() - t0
    res.tasks_run = len(todo)
    # gather every task file of this sweep (fresh and reused) per cell
    for cell, seeds in tasks:
        f = tdir / f"{cell_key(cell)}__{seeds[0]}.npz"
        with np.load(f) as z:
            part = {k: z[k] for k in METRICS}
        acc = res.per_cell.setdefault(cell_key(cell), {"cell": cell, **{k: [] for k in METRICS}})
        for k in METRICS:
            acc[k].append(part[k])
    for acc in res.per_cell.values():
        for k in METRICS:
            acc[k] = np.concatenate(acc[k])
    write_summary(res, out)
    return res


#: Dask settings of the local cluster a sweep starts: no statistical profiler (it samples
#: every thread every 10 ms), the event-loop watchdog and the memory monitor once a second
#: (not every 20 and 100 ms), the system monitor every 5 s: CPU a sweep's processes spend for
#: nothing it reads.  Workers started by hand take the same from the environment
#: (docs/performance.md).  The worker
#: processes are forked from this one once it has loaded the engine and the compiled kernel
#: (:func:`_warm`), instead of spawned afresh: each spawned worker paid ~3 CPU-s of imports
#: and kernel loading, a forked one ~0.1 s (bench/sweep.py); the environment variable
#: ``DASK_DISTRIBUTED__WORKER__MULTIPROCESSING_METHOD=spawn`` takes the spawned ones back.
WORKER_CONFIG = {"distributed.worker.profile.enabled": False,
                 "distributed.admin.tick.interval": "1s",
                 "distributed.worker.memory.monitor-interval": "1s",
                 # the system monitor (the dashboard's CPU, memory and network samples) every
                 # 5 s, not 0.5 s; no active memory manager (a sweep keeps no data on workers):
                 # an idle local cluster of 2 workers 0.86 -> 0.61 CPU-s per 30 s measured
                 "distributed.admin.system-monitor.interval": "5s",
                 "distributed.scheduler.active-memory-manager.start": False}
#: how the local cluster starts its workers, unless the environment says otherwise
WORKER_START = "fork"


def _warm(sd: dict, cell: dict) -> None:
    """Load in this process what every task needs (the engine, the cell's blocks and the
    compiled kernel from numba's cache), so that forked workers start with it: one task of
    two runs and ten steps."""
    short = dict(sd, duration_s=10 * sd["dt_s"], course_change_t_s=0.0)
    run_task(short, cell, [0, 1])


def _local_config() -> dict:
    """:data:`WORKER_CONFIG` and the start method (:data:`WORKER_START`, unless the
    environment names one)."""
    cfg: dict = dict(WORKER_CONFIG)
    if "DASK_DISTRIBUTED__WORKER__MULTIPROCESSING_METHOD" not in os.environ:
        cfg["distributed.worker.multiprocessing-method"] = WORKER_START
    return cfg


def local_cluster(sd: dict, cell: dict, workers: int) -> Any:
    """The local Dask cluster of a sweep: ``workers`` processes of one thread, started after
    this process has run ``cell`` briefly (:func:`_warm`) and with :func:`_local_config`."""
    import dask
    from distributed import LocalCluster

    _warm(sd, cell)
    with dask.config.set(_local_config()):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                            dashboard_address=None, silence_logs=40)


def _run_on_dask(sd: dict, todo: list, res: "SweepResult", bar: "_Progress", workers: int,
                 scheduler: str | None) -> None:
    """The tasks on a Dask cluster, at most a few per worker in flight (a sweep of 10^5
    tasks does not build 10^5 futures at once); each result is saved as it comes."""
    from distributed import Client, as_completed

    cluster = None
    if scheduler is None:
        cluster = local_cluster(sd, todo[0][0], workers)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as e:
            raise ConfigError(f"--scheduler {scheduler}: cannot connect ({e})") from None
    try:
        window = 4 * max(1, workers if scheduler is None else
                         len(client.scheduler_info().get("workers", {})) or 1)
        pending = iter(todo)
        futs = {}

        def submit_next(ac=None) -> None:
            for cell, seeds, f in itertools.islice(pending, 1):
                fut = client.submit(run_task, sd, cell, seeds, pure=False, retries=2)
                futs[fut] = f
                if ac is not None:
                    ac.add(fut)

        for _ in range(window):
            submit_next()
        ac = as_completed(list(futs))
        for fut in ac:
            r = fut.result()
            _save_task(futs.pop(fut), r)  # at once: a later failure cannot lose it
            res.run_steps += int(r["run_steps"])
            bar.tick()
            submit_next(ac)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _valid_task_file(f: Path, seeds) -> bool:
    if not f.exists():
        return False
    try:
        with np.load(f) as z:
            return list(z["seeds"]) == list(seeds) and all(k in z.files for k in METRICS)
    except Exception:  # a file cut by a kill: run the task again
        return False


def _save_task(f: Path, r: dict) -> None:
    tmp = f.with_name(f.name + ".part.npz")
    np.savez(tmp, **{k: np.asarray(v) for k, v in r.items()})  # type: ignore[arg-type]
    tmp.replace(f)  # atomic: a half-written file is never taken for a finished task


class _Progress:
    def __init__(self, total, done, enabled=True):
        self.total, self.done, self.enabled = total, done, enabled and total > 0
        self.closed = False
        self.t0 = time.perf_counter()
        self._show()

    def tick(self):
        self.done += 1
        self._show()

    def _show(self):
        if not self.enabled:
            return
        n = 30 * self.done // max(self.total, 1)
        sys.stderr.write(f"\r[{'#' * n}{'.' * (30 - n)}] {self.done}/{self.total} tasks "
                         f"{time.perf_counter() - self.t0:6.1f} s")
        sys.stderr.flush()

    def close(self):
        if self.enabled and not self.closed:
            sys.stderr.write("\n")
            sys.stderr.flush()
        self.closed = True


def cell_stats(values: np.ndarray) -> dict:
    """mean, std, 5/50/95 % percentiles over the finite values; ``n_nan`` counts the others
    (e.g. runs that never settled)."""
    v = np.asarray(values, dtype=float)
    fin = v[np.isfinite(v)]
    if fin.size == 0:
        return {**{s: math.nan for s in STATS}, "n_nan": int(v.size)}
    p05, p50, p95 = np.percentile(fin, [5, 50, 95])
    return {"mean": float(fin.mean()), "std": float(fin.std(ddof=1)) if fin.size > 1 else 0.0,
            "p05": float(p05), "p50": float(p50), "p95": float(p95),
            "n_nan": int(v.size - fin.size)}


def write_summary(res: SweepResult, out: Path) -> None:
    """``cells.csv`` (one row per cell, metric_stat columns), ``summary.md`` and figures."""
    out = Path(out)
    rows = []
    for acc in res.per_cell.values():
        c = acc["cell"]
        row = {"autopilot": c["autopilot"], "ship": c["ship"], "sea_state": c["sea_state"],
               "heading_deg": c["heading_deg"],
               "current_dir_deg": c.get("current_dir_deg", math.nan),
               "n_runs": len(acc[METRICS[0]])}
        for k in METRICS:
            st = cell_stats(acc[k])
            for s in STATS:
                row[f"{k}_{s}"] = st[s]
            row[f"{k}_n_nan"] = st["n_nan"]
        rows.append(row)
    with open(out / "cells.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    figs = _plots(rows, out)
    sp = res.spec
    speed = (f", {res.run_steps / res.wall_s / 1e6:.2f} M run-steps/s."
             if res.wall_s > 0 and res.run_steps else ".")
    lines = [f"# Sweep {sp.name}", "",
             f"{len(rows)} cells x {sp.seeds} seeds (from {sp.seed_base}), {sp.duration_s:g} s at "
             f"{sp.dt_s:g} s; course change {sp.course_change_deg:g} deg at "
             f"{sp.course_change_t_s:g} s; "
             f"gyro noise {sp.heading_sigma_deg:g} deg, "
             f"rate noise {sp.rate_sigma_deg_s:g} deg/s.", "",
             f"Tasks run now: {res.tasks_run}, reused from earlier runs: {res.tasks_reused}; "
             f"wall time {res.wall_s:.1f} s" + speed,
             "", "Mean ± std over the runs of each cell (p95 in brackets); settling into a "
             f"{sp.band_deg:g} deg band (runs that never settle are counted, not averaged).", "",
             "| autopilot | ship | sea state | heading deg | runs | heading RMS deg | "
             "rudder RMS deg | "
             "rudder travel deg | ΔT s | settling s | overshoot deg |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    f2 = lambda r, k: f"{r[k + '_mean']:.3g} ± {r[k + '_std']:.2g} [{r[k + '_p95']:.3g}]"
    for r in rows:
        never = f" ({r['settling_s_n_nan']} never)" if r["settling_s_n_nan"] else ""
        lines.append(f"| {r['autopilot']} | {r['ship']} | {r['sea_state']} | "
                     f"{r['heading_deg']:g} | "
                     f"{r['n_runs']} | {f2(r, 'heading_rms_deg')} | {f2(r, 'rudder_rms_deg')} | "
                     f"{f2(r, 'rudder_travel_deg')} | {f2(r, 'delta_T_s')} | "
                     f"{f2(r, 'settling_s')}{never} | {f2(r, 'overshoot_deg')} |")
    if sp.route is not None:
        lines += ["", f"Route {sp.route} with {sp.guidance} guidance in a {sp.current_kn:g} kn "
                  "current (docs/track.md, \"Metrics\"): cross-track error in metres.", "",
                  "| autopilot | ship | sea state | current towards deg | runs | xte RMS | "
                  "xte max | xte steady | time to track s | largest turn overshoot |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            lines.append(f"| {r['autopilot']} | {r['ship']} | {r['sea_state']} | "
                         f"{r['current_dir_deg']:g} | {r['n_runs']} | "
                         + " | ".join(f2(r, k) if math.isfinite(r[k + "_mean"]) else MISSING
                                      for k in TRACK_METRICS) + " |")
    lines += ["", "Figures: " + ", ".join(f"[{p.name}]({p.name})" for p in figs), "",
              "Per-run metrics of every task: `tasks/*.npz` (a rerun reuses them).", ""]
    (out / "summary.md").write_text("\n".join(lines))


def _plots(rows, out: Path):
    from .plots import _plt, save
    plt = _plt()
    figs = []
    ships = sorted({r["ship"] for r in rows})
    pairs = [("delta_T_s", "travel-time increase ΔT [s]"),
             ("rudder_travel_deg", "rudder travel [deg]")]
    if all(math.isfinite(r["xte_steady_m_mean"]) for r in rows):
        pairs.append(("xte_steady_m", "steady cross-track error [m]"))
    for metric, label in pairs:
        fig, axes = plt.subplots(1, len(ships), figsize=(5 * len(ships), 4), squeeze=False)
        for ax, ship in zip(axes[0], ships):
            for i, ap in enumerate(sorted({r["autopilot"] for r in rows})):
                sel = sorted((r for r in rows if r["ship"] == ship and r["autopilot"] == ap),
                             key=lambda r: (r["sea_state"], r["heading_deg"]))
                if not sel:
                    continue
                # one point per sea state: mean over headings of the cell means
                ss = sorted({r["sea_state"] for r in sel})
                m = [np.mean([r[metric + "_mean"] for r in sel if r["sea_state"] == s]) for s in ss]
                sd = [np.mean([r[metric + "_std"] for r in sel if r["sea_state"] == s]) for s in ss]
                ax.errorbar(ss, m, yerr=sd, marker="o", capsize=3, color=f"C{i}", label=ap)
            ax.set_title(ship)
            ax.set_xlabel("sea state (WMO)")
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
        figs.append(save(fig, out / f"{metric}_vs_sea_state.png"))
    return figs
