"""Unit conversions and the one angle-wrapping rule of the package.

Everything inside the package is SI and radians; these helpers are used at the edges.  Each
takes a float (one run) or a numpy array (a batch) and gives back the same kind.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

KNOT = 1852.0 / 3600.0  #: metres per second in one knot
DEG = math.pi / 180.0  #: radians in one degree
TWO_PI = 2.0 * math.pi
_INV_2PI = 1.0 / TWO_PI


def deg2rad(x: Any) -> Any:
    """Degrees to radians (scalar or array)."""
    return x * DEG


def rad2deg(x: Any) -> Any:
    """Radians to degrees (scalar or array)."""
    return x / DEG


def kn2ms(x: Any) -> Any:
    """Knots to metres per second."""
    return x * KNOT


def ms2kn(x: Any) -> Any:
    """Metres per second to knots."""
    return x / KNOT


def wrap_pi(a: Any) -> Any:
    """Smallest signed angle: wrap ``a`` (rad) into ``[-pi, pi)``.

    This is the single wrapping rule of the package (Fossen's ``ssa``).  Every heading error,
    innovation and metric goes through it, so ``wrap_pi(deg2rad(1) - deg2rad(359))`` is
    ``+2 deg``, never ``-358 deg``.  Works on floats and numpy arrays.

    The formula ``a - 2 pi floor((a + pi) / (2 pi))`` is evaluated with the same IEEE
    operations for floats and arrays (so a batch member equals its single run bit for bit) and
    is ~8x cheaper than ``np.mod`` on arrays.

    Returns
    -------
    float or ndarray
        ``a`` plus the multiple of ``2 pi`` that brings it into ``[-pi, pi)``.

    Examples
    --------
    >>> import numpy as np
    >>> round(wrap_pi(1 * DEG - 359 * DEG) / DEG, 9)          # +2 deg, never -358 deg
    2.0
    >>> (wrap_pi(np.array([3 * np.pi, -np.pi, np.pi])) / np.pi).tolist()
    [-1.0, -1.0, -1.0]
    """
    if isinstance(a, np.ndarray):
        return a - TWO_PI * np.floor((a + math.pi) * _INV_2PI)
    return a - TWO_PI * math.floor((a + math.pi) * _INV_2PI)


def wrap_2pi(a: Any) -> Any:
    """Wrap a heading (rad) into ``[0, 2 pi)`` as a compass shows it.

    Returns
    -------
    float or ndarray
        ``a`` plus the multiple of ``2 pi`` that brings it into ``[0, 2 pi)``.

    Examples
    --------
    >>> round(wrap_2pi(-10 * DEG) / DEG, 9), wrap_2pi(2 * math.pi)
    (350.0, 0.0)
    """
    if isinstance(a, np.ndarray):
        return a - TWO_PI * np.floor(a * _INV_2PI)
    return a - TWO_PI * math.floor(a * _INV_2PI)


def show_fields(obj: Any, fields: Sequence[tuple[str, str, float]]) -> str:
    """``name=value unit, ...`` of ``obj``'s attributes ``fields`` for a ``repr`` (the laws'
    :attr:`~coursekeeper.autopilots.base.Autopilot.repr_fields`, the ships' ``repr_fields``).

    Each field is ``(attribute, unit, factor)``: the SI value times ``factor`` is shown with
    ``unit``; a dotted attribute (``"steering.delta_max"``) is shown by its last name.  Numbers
    to 4 significant digits, arrays as lists; an attribute that is None or missing is left out.

    Returns
    -------
    str
        The fields joined by ``", "``.

    Examples
    --------
    >>> class G:
    ...     delta_max, W, on = 0.6108652381980153, [1.0, 20.5], True
    >>> show_fields(G(), (("delta_max", "deg", 1 / DEG), ("W", "", 1.0), ("on", "", 1.0)))
    'delta_max=35 deg, W=[1, 20.5], on=True'
    """
    out = []
    for attr, unit, scale in fields:
        v = obj
        for part in attr.split("."):
            v = getattr(v, part, None)
        if v is None:
            continue
        if isinstance(v, (bool, str, np.bool_)):
            text = repr(v) if isinstance(v, str) else str(bool(v))
        elif np.ndim(v) == 0:
            text = f"{float(v) * scale:.4g}"
        else:
            text = "[" + ", ".join(f"{x * scale:.4g}" for x in np.ravel(v)) + "]"
        out.append(f"{attr.rsplit('.', 1)[-1]}={text}{' ' + unit if unit else ''}")
    return ", ".join(out)
