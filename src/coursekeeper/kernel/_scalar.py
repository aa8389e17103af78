"""The compiled loop's scalar rules: the heading wrap (the library's
``a - 2 pi floor((a + pi) / 2 pi)``, :func:`coursekeeper.units.wrap_pi`, whose dispatching
form numba cannot call), saturation and sign, as the numpy path computes them.
"""
from __future__ import annotations

import math

from numba import njit

from ._layout import (
    INV_2PI,
    PI,
    TWO_PI,
)


@njit(cache=True, error_model="numpy")
def wrap_pi(a):
    return a - TWO_PI * math.floor((a + PI) * INV_2PI)


@njit(cache=True, error_model="numpy")
def wrap_2pi(a):
    return a - TWO_PI * math.floor(a * INV_2PI)


@njit(cache=True, error_model="numpy")
def sat(x, lim):
    return -lim if x < -lim else (lim if x > lim else x)


@njit(cache=True, error_model="numpy")
def sign(x):
    return 1.0 if x > 0 else (-1.0 if x < 0 else (0.0 if x == 0 else x))
