"""The settings and targets of the Borkowski reproduction: the settling bands, the paper's range
of gains, the FL baseline's setting and its overshoot limit, the hybrid's targets against FL
(issue 9), the on-course window where chatter is counted; the gain of the hybrid over FL and
the pair of starboard / port values the report prints.  Shared by the experiment
(:mod:`coursekeeper.reproduce.borkowski`, which re-exports them) and its report.
"""
from __future__ import annotations

import numpy as np

from ..units import DEG
from . import borkowski_fl
from .numbers import fmt as _fmt

BANDS = (("1deg", 1.0 * DEG), ("0.5deg", 0.5 * DEG))
PAPER_RANGE_PCT = (1.0, 28.0)

#: the FL's reference model of the fair baseline is searched by borkowski_fl.search (full run);
#: --quick runs only the best that search found (on the lattice borkowski_fl.AXES, interior on
#: every axis) and the previous best, the edge of the earlier 12-point sweep
FL_BEST = {"omega_d": 0.07, "r_max_deg_s": 0.8, "a_max_deg_s2": 0.10, "zeta": 1.0}
FL_QUICK = (FL_BEST, borkowski_fl.START)
#: the best FL is the fastest to the 1 deg band whose overshoot stays within this, deg
FL_OVERSHOOT_MAX_DEG = 1.0
#: targets of the hybrid against an FL (issue 9): settling at least this much shorter (%), at
#: most this many times the rudder travel, reversals at most a x FL + b, |offset| at most (deg)
TARGET_GAIN_PCT = 10.0
TARGET_TRAVEL_X = 2.0
TARGET_REV = (3.0, 10.0)
TARGET_OFFSET_DEG = 0.1
#: the on-course window where chatter is counted (s): the last 400 s of the run
ON_COURSE_S = (1200.0, 1600.0)


def _improvement(fl, hy):
    if fl is None or hy is None or not np.isfinite(fl) or not np.isfinite(hy) or fl <= 0:
        return float("nan")
    return 100.0 * (fl - hy) / fl


def _pair(xs, nd=1):
    """``"a / b"`` of the starboard and port values."""
    return " / ".join(_fmt(x, nd) for x in xs)
