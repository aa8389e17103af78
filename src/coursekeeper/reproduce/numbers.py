"""How the reproduction reports print a number: one home for the Borkowski reports (the
hybrid's and the adaptive's), so that neither report module imports the other."""
from __future__ import annotations

import math


def fmt(x: float | None, nd: int = 1) -> str:
    """``x`` with ``nd`` decimals, "—" for None or a non-finite value, never "-0.0".

    Examples
    --------
    >>> fmt(-0.04), fmt(2.345, 2), fmt(None), fmt(float("nan"))
    ('0.0', '2.35', '—', '—')
    """
    if x is None or not math.isfinite(x):
        return "—"
    return f"{0.0 if abs(x) < 0.5 * 10.0 ** -nd else x:.{nd}f}"     # no "-0.00"
