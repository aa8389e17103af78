"""The one integrator step of the library: classical fixed-step Runge-Kutta (RK4).

The state is a list of values, each a float (one run) or a numpy array over runs (batch), as
everywhere in the core (see :mod:`coursekeeper.ops`); the step is written with plain
arithmetic only, in a fixed order, so that a batch member is bit for bit its single run.
"""
from __future__ import annotations

from typing import Any, Callable, Sequence


def rk4_step(f: Callable[[Any, Any, Any], list], x: Sequence[Any], h: float, u: Any = None,
             w: Any = None) -> list:
    """One RK4 step of ``x' = f(x, u, w)`` over ``h`` (s), the inputs ``u`` and ``w`` (e.g.
    the rudder order and the environment) held over the step.  Returns the new state list.

    (Two fixed input slots rather than ``*args``: the call is on the hot path of every
    single run, and Python's argument unpacking costs ~10 % of a step there.)

    Examples
    --------
    >>> x = [1.0]
    >>> for _ in range(10):
    ...     x = rk4_step(lambda z, u, w: [-z[0]], x, 0.1)
    >>> round(x[0], 5)   # exp(-1) = 0.36787944...
    0.36788
    """
    hh, h6 = 0.5 * h, h / 6.0
    k1 = f(x, u, w)
    k2 = f([a + hh * b for a, b in zip(x, k1)], u, w)
    k3 = f([a + hh * b for a, b in zip(x, k2)], u, w)
    k4 = f([a + h * b for a, b in zip(x, k3)], u, w)
    return [a + h6 * (b + 2.0 * (c + d) + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4)]
