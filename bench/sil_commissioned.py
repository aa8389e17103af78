"""SIL study: does a pilot commissioned on the Mariner steer as well as an LQG (issue 18)?

In one process, in ship time (no sockets, no wall clock): the ``sim-server`` ship of
``--ship mariner`` (its sensors, gear and seaway, built by ``sim_server.build_ship``) and the
pilot's :class:`~coursekeeper.helm.loop.Helm` exchange NMEA sentences at 10 Hz exactly as over
UDP (the sentences pass through the same parser and the same ROR handling).

1. ``commission`` runs its 10/10 zig-zag (6 reversals) on the calm ship, with the pilot not told
   the ship, and writes ``ship.toml`` (:func:`coursekeeper.cli.commission._identify`).
2. Each autopilot steers the ship from the moment it engages on its present heading:

   * LQG (Lee, ``integral``) designed on the Mariner's published Nomoto fit (K, T1, T2, T3 =
     0.185 1/s, 118, 7.8, 18.5 s; rho = 4, Lee's FUJI value): the reference;
   * the same LQG at rho = 1 (the criterion, not the model: what rho alone costs here);
   * LQG, PID and adaptive from the commissioned file; adaptive cold (from L and U only, its
     defaults: its designs at Lee's rho = 2 k_sigma of the prior k_sigma = 2, i.e. 4, until its
     speed log determines k_sigma; its start law at 1), the same with a wrong prior (k_sigma 1
     or 4: rho 2 or 8), with its designs at rho = 1 (the former default), and at rho = 1 with
     its reference at rest at engaging.  The PID three
     ways: on a Kalman filter of the file's model with Lee's LQR gains on the file's Nomoto-1
     model (``kalman=true, gains=lqr``: the commissioned PID), on the same filter with
     Fossen's pole-placement gains, and plain (rate sensor, no filter).

   Measured on the true heading: RMS of the error over 400-1300 s in sea state 4 (and over
   its thirds, 400-700, 700-1000, 1000-1300 s: where an excess lies), the mean error after
   300 s in calm water (a standing offset), the overshoot of a 30 deg change.

Run: ``.venv/bin/python bench/sil_commissioned.py [--out DIR] [--seeds 1-5] [--cases WORDS]``;
prints a table and writes ``DIR/report.md`` (default ``out/sil-commissioned``).  About 10 s of
CPU per run: (seeds + 2) runs per case.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from coursekeeper.cli import build_parser
from coursekeeper.cli.pilot import _config, build_helm
from coursekeeper.cli.sim_server import build_ship
from coursekeeper.units import DEG

PUBLISHED = """name = "mariner-published-nomoto"
model = "nomoto2"
L_m = 160.93
U_kn = 15
K_1_s = 0.185
T1_s = 118
T2_s = 7.8
T3_s = 18.5
delta_max_deg = 35
delta_rate_max_deg_s = 2.5
T_delta_s = 1
source = "Mariner, published linear Nomoto fit (MSS, Fossen)"
"""
DT = 0.1
#: RMS window after engaging, s (and its thirds); offset window start, s; the 30 deg change,
#: at s
WINDOW = (400.0, 1300.0)
THIRDS = ((400.0, 700.0), (700.0, 1000.0), (1000.0, 1300.0))
OFFSET_FROM = 300.0
CHANGE_AT = 100.0


def _sim(sea: int | None, seed: int, heading: float = 30.0) -> Any:
    argv = ["sim-server", "--ship", "mariner", "--listen", "udp://127.0.0.1:1",
            "--heading", f"{heading:g}", "--seed", str(seed)]
    if sea:
        argv += ["--sea-state", str(sea)]
    return build_ship(build_parser().parse_args(argv))[1]


def _exchange(sim: Any, helm: Any, t: float) -> None:
    sim.advance_to(t)
    for ln in sim.sentences():
        helm.feed(ln, t + 0.001)
    for s in b"".join(helm.tick(t + 0.002)).split(b"\r\n"):
        if s[3:6] == b"ROR":
            sim.handle(s + b"\r\n")


def commission(out: Path) -> dict:
    """The commissioning zig-zag on the calm sim-server Mariner; its JSON result."""
    from coursekeeper.cli.commission import _identify, build

    args = build_parser().parse_args(["commission", "--connect", "udp://127.0.0.1:1", "--out",
                                      str(out), "--L-m", "160.93", "--yes"])
    comm, _ = build(args)
    sim = _sim(None, 1)
    k = 0
    while comm.program.phase != "done" and k < 30000:
        _exchange(sim, comm, DT * k)
        k += 1
    pr = comm.program
    if pr.aborted:
        raise SystemExit(f"commissioning aborted: {pr.reason}")
    out.mkdir(parents=True, exist_ok=True)
    base = {"initial_heading_deg": pr.psi0 / DEG % 360, "max_deviation_deg": pr.max_dev / DEG,
            "trial_s": pr.t_end - pr.t_start, "returned": pr.returned}
    return _identify(args, pr, out, base)


def steer(ap: str, ship_model: str | None, opts: dict, sea: int | None, seed: int,
          change: float = 0.0, t_end: float = 1300.0) -> dict:
    """One pilot run from engaging on the present heading; true heading error (deg)."""
    args = build_parser().parse_args(["pilot", "--connect", "udp://127.0.0.1:1"])
    helm = build_helm(ap, ship_model, _config(args), dict(opts))
    sim = _sim(sea, seed)
    t_eng, psi0 = 5.0, None
    ts, es = [], []
    t0 = time.process_time()
    for k in range(int(t_end / DT) + 1):
        t = DT * k
        if abs(t - t_eng) < 1e-9:
            psi0 = sim.x[sim.ship.i_psi]
            helm.command(t + 0.001, f"auto {math.degrees(psi0) % 360:.3f}")
        if psi0 is not None and change and abs(t - t_eng - CHANGE_AT) < 1e-9:
            helm.command(t + 0.001, f"auto {(math.degrees(psi0) + change) % 360:.3f}")
        _exchange(sim, helm, t)
        if psi0 is not None:
            target = psi0 + (change * DEG if change and t >= t_eng + CHANGE_AT else 0.0)
            ts.append(t - t_eng)
            es.append(math.degrees(math.remainder(sim.x[sim.ship.i_psi] - target, 2 * math.pi)))
    t_a, e = np.array(ts), np.array(es)
    w = (t_a >= WINDOW[0]) & (t_a <= WINDOW[1])
    res = {"rms_deg": float(np.sqrt(np.mean(e[w] ** 2))),
           "thirds_deg": [float(np.sqrt(np.mean(e[(t_a >= a) & (t_a <= b)] ** 2)))
                          for a, b in THIRDS],
           "offset_deg": float(np.mean(e[t_a >= OFFSET_FROM])),
           "cpu_s": time.process_time() - t0}
    ad = getattr(helm.ap, "adaptation", None)
    if ad is not None:      # the adaptive's weight at the end, and where it came from
        a = ad()
        res["rho_law"], res["speed_loss"] = a["design"]["rho"], a["speed_loss"]
    if change:
        after = e[t_a >= CHANGE_AT]
        res["overshoot_deg"] = float(max(0.0, np.max(np.sign(change) * after)))
    return res


#: the cases: name, autopilot, ship model ("published", "file" or None), options
CASES = (("LQG on the published Nomoto fit", "lqg", "published", {"rho": 4.0, "integral": True}),
         ("LQG (rho = 1) on the published Nomoto fit", "lqg", "published",
          {"rho": 1.0, "integral": True}),
         ("LQG from the commissioned file", "lqg", "file", {"integral": True}),
         ("PID from the file: Kalman filter, LQR gains", "pid", "file",
          {"kalman": True, "gains": "lqr"}),
         ("PID from the file: Kalman filter, Fossen's gains", "pid", "file", {"kalman": True}),
         ("PID from the file: plain (rate sensor)", "pid", "file", {}),
         ("adaptive from the commissioned file", "adaptive", "file", {}),
         ("adaptive cold (L, U only; defaults: prior k_sigma 2, rho 4)", "adaptive", None,
          {"L_m": 160.93, "U_kn": 15.0}),
         ("adaptive cold, prior k_sigma = 1 (rho 2)", "adaptive", None,
          {"L_m": 160.93, "U_kn": 15.0, "k_sigma": 1.0}),
         ("adaptive cold, prior k_sigma = 4 (rho 8)", "adaptive", None,
          {"L_m": 160.93, "U_kn": 15.0, "k_sigma": 4.0}),
         ("adaptive cold, designs at rho = 1 (the former default)", "adaptive", None,
          {"L_m": 160.93, "U_kn": 15.0, "rho": 1.0}),
         ("adaptive cold, rho = 1, reference at rest at engaging", "adaptive", None,
          {"L_m": 160.93, "U_kn": 15.0, "rho": 1.0, "engage_at_rest": True}))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="out/sil-commissioned")
    p.add_argument("--seeds", default="1", help="sea seeds, e.g. 1-5 or 1,3 (default 1)")
    p.add_argument("--cases", default="", help="only the cases whose names contain one of "
                   "these comma-separated words (the reference always runs)")
    a = p.parse_args(argv)
    seeds = _seeds(a.seeds)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    pub = out / "mariner-published.toml"
    pub.write_text(PUBLISHED)
    c = commission(out / "commissioned")
    files = {"published": str(pub), "file": c["ship_file"], None: None}
    words = [w for w in a.cases.split(",") if w]
    rows = []
    for i, (name, ap, model, opts) in enumerate(CASES):
        if i and words and not any(w.lower() in name.lower() for w in words):
            continue
        r: dict[str, Any] = {"name": name}
        runs = [steer(ap, files[model], opts, 4, s) for s in seeds]
        r["rms"] = [x["rms_deg"] for x in runs]
        # the adaptive's law at the end: its weight, and where its k_sigma came from
        r["rho_law"] = [x.get("rho_law") for x in runs]
        r["k_from"] = sorted({(x.get("speed_loss") or {}).get("from") or "-" for x in runs})
        r["thirds"] = [x["thirds_deg"] for x in runs]
        r["offset_deg"] = steer(ap, files[model], opts, None, 1)["offset_deg"]
        r["overshoot_deg"] = steer(ap, files[model], opts, None, 1, change=30.0)["overshoot_deg"]
        ref = rows[0]["rms"] if rows else r["rms"]
        r["x"] = [v / w for v, w in zip(r["rms"], ref)]
        ref3 = rows[0]["thirds"] if rows else r["thirds"]
        # per third, the ratio of the summed squares over the seeds (x LQG of each third)
        r["x3"] = [math.sqrt(sum(v[i] ** 2 for v in r["thirds"]) /
                             sum(w[i] ** 2 for w in ref3)) for i in range(len(THIRDS))]
        rows.append(r)
        print(f"{name:50s} rms " + " ".join(f"{v:.4f}" for v in r["rms"]) + " deg, x LQG "
              + " ".join(f"{x:.2f}" for x in r["x"]) + f", offset {r['offset_deg']:+.4f} deg, "
              f"overshoot {r['overshoot_deg']:.2f} deg; thirds x LQG "
              + " ".join(f"{x:.2f}" for x in r["x3"]) + _law_text(r), flush=True)
    L = ["# SIL: a pilot commissioned on the Mariner against an LQG", "",
         f"Commissioned file: order {c['order']}, {c['model']}; gear rate "
         f"{c['rudder_rate_deg_s']:.3f} deg/s (the gear: 2.5); speed loss "
         + (f"k_sigma {c['speed_loss']['k_sigma']:.3f} 1/rad^2" if c["speed_loss"] else "none")
         + ".", "",
         f"Sea state 4 (sim-server's, waves from 045), true-heading RMS over "
         f"{WINDOW[0]:.0f}-{WINDOW[1]:.0f} s after engaging, seeds "
         f"{', '.join(map(str, seeds))}; x LQG: against the reference on the same seed; calm: "
         f"mean error after {OFFSET_FROM:.0f} s; a 30 deg change {CHANGE_AT:.0f} s after "
         "engaging; by thirds: 400-700 / 700-1000 / 1000-1300 s, the root of the summed "
         "squares over the seeds against the reference's.", "",
         "| autopilot | RMS, sea state 4 [deg] | x LQG (per seed) | worst x | within 20 % "
         "| x LQG by thirds | offset, calm [deg] | overshoot, 30 deg [deg] | law's rho at the "
         "end (k_sigma from) |",
         "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        worst = max(r["x"])
        L.append(f"| {r['name']} | {' / '.join(f'{v:.4f}' for v in r['rms'])} | "
                 f"{' / '.join(f'{x:.2f}' for x in r['x'])} | {worst:.2f} | "
                 f"{'yes' if worst <= 1.2 else '**no**'} | "
                 f"{' / '.join(f'{x:.2f}' for x in r['x3'])} | {r['offset_deg']:+.4f} | "
                 f"{r['overshoot_deg']:.2f} | {_law_text(r).strip('; ') or '-'} |")
    (out / "report.md").write_text("\n".join(L) + "\n")
    print(f"wrote {out / 'report.md'}")
    return 0


def _law_text(r: dict) -> str:
    """The adaptive's law's weight at the end of each seed's run and where k_sigma came from
    ("k_sigma": the prior or the option, "speed log": determined on line); "" otherwise."""
    if not any(v is not None for v in r["rho_law"]):
        return ""
    return ("; rho " + " / ".join(f"{v:g}" for v in r["rho_law"]) + " (k_sigma from "
            + ", ".join(r["k_from"]) + ")")


def _seeds(text: str) -> list[int]:
    """``1-5`` or ``1,3,4``."""
    if "-" in text:
        lo, hi = text.split("-")
        return list(range(int(lo), int(hi) + 1))
    return [int(x) for x in text.split(",")]


if __name__ == "__main__":
    sys.exit(main())
