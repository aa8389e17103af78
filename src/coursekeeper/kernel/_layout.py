"""The layout of the compiled loop's arrays: the integer codes of ships and autopilots, the rows
of the integer, float, metrics and leg state of the runs, and the tolerances of the schedules
(shared by the kernel's modules and its driver, :mod:`coursekeeper.kernel`).
"""
from __future__ import annotations

import math

TWO_PI = 2.0 * math.pi
INV_2PI = 1.0 / TWO_PI
PI = math.pi
EPS_SCHEDULE = 1e-9
EPS_LEG = 1e-9

# ships
NOMOTO1, NOMOTO2, NORRBIN, MARINER = 1, 2, 3, 4
# autopilots
PID, STATE_FEEDBACK, LQR, LQG, OBSERVER = 1, 2, 3, 4, 5

# integer state I
I_TICK, I_IC, I_IH, I_IR, I_NLOG, I_INIT, I_NBLK, I_FIRSTBLK, I_LEG = range(9)
# float state F
F_PSI_SET, F_T_NEXT = 0, 1
# metrics rows M
(M_E2, M_D2, M_SIG, M_EX, M_MU, M_MUMAX, M_EMAX, M_DMAX, M_TRAVEL,
 M_RD, M_REXT, M_RLO, M_RHI, M_RN,
 M_SE2, M_SD2, M_SSIG, M_SEX, M_CMU, M_STR, M_BMU,
 M_PE2, M_PD2, M_PSIG, M_PEX, M_PMU, M_PD,
 M_LE2, M_LD2, M_LSIG, M_LEX, M_MUCUR,
 M_E, M_U, M_SIN, M_COS, M_D, M_F0) = range(38)
# rows M_F0 .. M_F0 + 7: the last sample's psi, psi_set, delta, u, r, x, y, then its y_mu
N_FINAL_ROWS = 8
N_METRIC_ROWS = M_F0 + N_FINAL_ROWS
#: the width of the metrics array ``M`` of a chunk of up to MW_RUNS runs: off a power of two
#: (rows 2 kB apart share the cache's sets: measured 4x slower at 256 runs) and a constant
#: (rows at constant distances: the vectorised loop needs no runtime alias checks)
MW_RUNS = 256
MW = MW_RUNS + 8
# leg rows
L_SEEN, L_TURN, L_OVER, L_LASTOUT, L_ENDOUT, L_T0 = range(6)
N_LEG_ROWS = 6
