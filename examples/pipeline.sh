#!/usr/bin/env bash
# The identification pipeline of docs/identification.md, end to end:
#
#   trial logs -> identified Nomoto model + speed-loss rho -> travel-time LQR -> simulation
#
# The "trials" are SYNTHETIC, not measured: the zig-zag is simulated from the built-in ship
# FUJI (Lee: K = 0.16 1/s, T1 = 10, T2 = 4, T3 = 6 s, k_sigma = 2.0) and the speed-loss trials
# are the shipped file src/coursekeeper/data/fuji_trials_synthetic.csv (simulated from FUJI
# with 0.03 kn of speed-log noise).  With a real ship, replace step 1 by your own logs.
#
# Usage: bash examples/pipeline.sh [OUT_DIR]   (default out/pipeline)
# The executable: $COURSEKEEPER if set, else this repository's .venv/bin/coursekeeper (made by
# `make demo`), else `coursekeeper` on the PATH.
set -euo pipefail

HERE=$(cd "$(dirname "$0")" && pwd)
if [[ -n "${COURSEKEEPER:-}" ]]; then
    CK=$COURSEKEEPER
elif [[ -x "$HERE/../.venv/bin/coursekeeper" ]]; then
    CK="$HERE/../.venv/bin/coursekeeper"
elif command -v coursekeeper > /dev/null; then
    CK=coursekeeper
else
    echo "error: coursekeeper not found: run 'make demo' (creates .venv) or set COURSEKEEPER" >&2
    exit 2
fi
OUT=${1:-out/pipeline}
TRIALS="$HERE/../src/coursekeeper/data/fuji_trials_synthetic.csv"
mkdir -p "$OUT"

# 1. "Sea trial": a 20/20 zig-zag of the ship, logged (t_s, psi_deg, r_deg_s, delta_deg, ...)
$CK maneuver zigzag --ship fuji --rudder 20 --out "$OUT/zigzag" > /dev/null

# 2. Identification: Nomoto 2nd order from the zig-zag (output error, 95 % intervals, fit.png)
#    and k_sigma from the speed-loss trials (Lee eq 10) into the identified ship file
$CK identify nomoto "$OUT/zigzag/trajectory.csv" --order 2 --out "$OUT/fit" \
    --ship-out "$OUT/identified.toml" --name fuji-identified --L-m 125 \
    --trials "$TRIALS" --json > "$OUT/identified.json"

# 3. Design: travel-time LQR on the identified model, rho = 2 k_sigma from its [speed_loss]
$CK design lqr --ship "$OUT/identified.toml" --json > "$OUT/lqr.json"

# 4. Simulation: the designed autopilot on the identified ship, 20 deg course change in
#    sea state 4, waves from 45 deg off the bow
$CK simulate --ship "$OUT/identified.toml" --autopilot lqr --course-change 20 \
    --sea-state 4 --wave-dir 45 --seed 1 --duration 600 --out "$OUT/sim" --json > "$OUT/sim.json"

echo "identified: $OUT/identified.toml  LQR: $OUT/lqr.json  simulation: $OUT/sim/"
