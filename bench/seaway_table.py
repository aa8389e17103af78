"""Rudder activity in a seaway: PID, LQR, LQG and LQG with the Kalman wave filter.

Measures the table of ``docs/seaway.md``: each ship on course 000 with waves of sea state
3-6 from 045 (bow seas, encounter angle 135 deg), wind of the matching Beaufort force from 060
(gusts 10 %), gyro noise 0.05 deg; 1200 s, 8 seeds per cell (batch mode).  Heading RMS is of
the low-frequency heading (what the autopilot should control), rudder figures are of the
actual rudder angle.  Run: ``.venv/bin/python bench/seaway_table.py [ship ...]``.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np

from coursekeeper.autopilots.registry import make_autopilot
from coursekeeper.engine import Scenario, simulate_batch
from coursekeeper.environment.seaway import Seaway
from coursekeeper.environment.waves import WaveField
from coursekeeper.environment.wind import Wind
from coursekeeper.metrics import compute_metrics
from coursekeeper.models import get_ship
from coursekeeper.sensors import Sensor
from coursekeeper.units import DEG, KNOT, wrap_pi

WIND_KN = {3: 12.0, 4: 18.0, 5: 24.0, 6: 30.0}   # Beaufort 4-7, the usual companions
RHO = {"mariner": 1.0}                            # LQ rudder weight where the ship has none


def cell(ship, ss, seeds=range(8), duration=1200.0):
    sw = Seaway(ship, WaveField.from_sea_state(ss, dir_from=45 * DEG),
                Wind(WIND_KN[ss] * KNOT, 60 * DEG), course=0.0)
    f = sw.wave_filter
    sc = Scenario(duration=duration, dt=0.1, disturbance=sw,
                  heading_sensor=Sensor(sigma=0.05 * DEG), log_every=5)
    lq = {"rho": RHO[ship.name]} if ship.name in RHO else {}
    lqr = "lqr-observer" if ship.model != "nomoto2" else "lqr"
    aps = [("PID", "pid", {}), ("LQR (integral)", lqr, {"integral": True, **lq}),
           ("LQG (integral)", "lqg", {"integral": True, **lq}),
           ("LQG + wave filter", "lqg", {"wave_filter": True, "wave_omega": f.w0,
                                         "wave_lambda": f.lam,
                                         "wave_sigma_deg": math.sqrt(f.variance) / DEG, **lq})]
    rows = []
    for label, name, opts in aps:
        ap = make_autopilot(name, ship, dict(opts))
        res = simulate_batch(ship, ap, sc, seeds=list(seeds))
        m = compute_metrics(res)
        d = res["delta"]
        psi_w = wrap_pi(res["psi_m"] - res["psi"])
        rows.append(dict(ship=ship.name, ss=ss, autopilot=label,
                         wave_yaw_std_deg=float(np.std(psi_w)) / DEG,
                         heading_rms_deg=float(np.mean(m["heading_rms_deg"])),
                         rudder_rms_deg=float(np.mean(m["rudder_rms_deg"])),
                         rudder_std_deg=float(np.mean(np.std(d, axis=1))) / DEG,
                         rudder_travel_deg_per_h=float(np.mean(m["rudder_travel_deg"]))
                         * 3600 / duration))
    return rows


def main(names):
    print("| ship | SS | wave yaw std (deg) | autopilot | heading RMS (deg) | rudder RMS (deg) "
          "| rudder std (deg) | rudder travel (deg/h) |")
    print("|---|---|---|---|---|---|---|---|")
    for nm in names:
        ship = get_ship(nm)
        for ss in (3, 4, 5, 6):
            t0 = time.time()
            for r in cell(ship, ss):
                print(f"| {r['ship']} | {r['ss']} | {r['wave_yaw_std_deg']:.2f} | "
                      f"{r['autopilot']} | "
                      f"{r['heading_rms_deg']:.3f} | {r['rudder_rms_deg']:.2f} | "
                      f"{r['rudder_std_deg']:.3f} | {r['rudder_travel_deg_per_h']:.0f} |")
            print(f"<!-- {nm} SS{ss}: {time.time() - t0:.1f} s -->", file=sys.stderr)


if __name__ == "__main__":
    main(sys.argv[1:] or ["fuji", "mariner"])
