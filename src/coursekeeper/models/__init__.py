"""Ship models and the built-in catalogue.

``get_ship(name)`` returns a fresh built-in model; ``catalogue()`` lists every built-in ship.
User ships in TOML files (a parametric model with its coefficients, or a built-in ship with its
own steering gear) are read by :mod:`coursekeeper.config` (``config.load_ship``, and
``config.get_ship`` / ``coursekeeper.get_ship``, which take a name or a path): files belong to
the assembly layer (docs/architecture.md, "Layers").
"""
from __future__ import annotations

from ..errors import ConfigError
from ..units import DEG, KNOT
from .base import CALM, Env, ShipModel, SpeedLoss, SteeringLimits
from .nomoto import Nomoto1, Nomoto2, lee_state_space
from .norrbin import FRIGATE_SPEED_RANGE, FRIGATE_TABLE, Norrbin, frigate_parameters
from .registry import BUILTIN, register

# Surge time constant T0 of FUJI (Lee gives none): m(1 + k_x)/X_u with m = 6.0e6 kg,
# k_x ~ 0.05 and X_u ~ 2 R/U ~ 65 kN s/m (R ~ 250 kN at 15 kn) gives ~ 100 s.
_FUJI_T0 = 100.0


def fuji() -> Nomoto2:
    """M/V FUJI, half load (Lee, Table 1 and §3): K = 0.16 1/s, T1 = 10, T2 = 4, T3 = 6 s."""
    return Nomoto2(
        "fuji", K=0.16, T1=10.0, T2=4.0, T3=6.0, L_m=125.0, U0=15 * KNOT,
        steering=SteeringLimits(35 * DEG, 2.5 * DEG, 1.0),
        speed_loss=SpeedLoss(T0=_FUJI_T0, K1=0.0, K2=2.0),
        source="Lee, Optimal Design of Automatic Steering System of Ships at Sea: eqs 15-16, "
               "Table 1; speed loss k_sigma = 2.0 (eq 10); T0 = 100 s estimated [E]",
        description="M/V FUJI 125 m, 15 kn, Nomoto 2nd order (half load)")


def fuji1() -> Nomoto1:
    """FUJI reduced to first order, T = T1 + T2 - T3 = 8 s."""
    s = fuji()
    return Nomoto1("fuji1", K=s.K, T=s.T1 + s.T2 - s.T3, L_m=s.L_m, U0=s.U0,
                   steering=s.steering, speed_loss=s.speed_loss,
                   source="FUJI (Lee) reduced to Nomoto 1st order, T = T1 + T2 - T3",
                   description="M/V FUJI, Nomoto 1st order")


def frigate(U: float = 9.0, follow_speed: bool = False) -> Norrbin:
    """Norrbin frigate of van Amerongen (1982), L = 100 m, data interpolated at ``U`` (m/s).

    Its design model at another speed (:meth:`~coursekeeper.models.ShipModel.at_speed`) comes
    from the same table.  ``follow_speed``: the plant's ``K, T, n3`` follow its surge speed
    (a frigate slowing from ``Scenario.u0`` to ``U`` steers as the table says at each speed).
    """
    K, T, n3 = frigate_parameters(U)
    return Norrbin(
        "frigate", K=K, T=T, n1=1.0, n3=n3, L_m=100.0, U0=U,
        steering=SteeringLimits(30 * DEG, 10 * DEG, 1.0),
        source="Norrbin (1963) model; frigate data [U K T n3] = [6 .08 20 .4; 9 .18 27 .6; "
               "12 .23 21 .3], n1 = 1 (van Amerongen 1982, via Fossen MSS frigate.m)",
        description=f"Frigate 100 m, Norrbin nonlinear, U = {U:g} m/s",
        speed_table=FRIGATE_TABLE, follow_speed=follow_speed, speed_range=FRIGATE_SPEED_RANGE)


def frigate_unstable(U: float = 9.0, loop_half_width_deg: float = 3.0) -> Norrbin:
    """A course-unstable Norrbin variant of the frigate (``n1 = -1``), for the spiral test.

    With ``n1 = -1`` the frigate's own ``n3 = 0.6 s^2`` would give a 74 deg/s turn at zero
    rudder, so ``n3`` is chosen instead to put the edges of the Dieudonné hysteresis loop at
    ``+-loop_half_width_deg`` of rudder: the loop edge is where ``dH/dr = 0``, i.e.
    ``r* = sqrt(1/(3 n3))`` and ``delta* = (2/3) r*/K``, so ``n3 = 1/(3 (1.5 K delta*)^2)``.
    An invented ship [E] - no published data - labelled as such in the catalogue.
    """
    s = frigate(U)
    r_star = 1.5 * s.K * loop_half_width_deg * DEG
    n3 = 1.0 / (3.0 * r_star * r_star)
    return Norrbin(
        "frigate-unstable", K=s.K, T=s.T, n1=-1.0, n3=n3, L_m=s.L_m, U0=s.U0,
        steering=s.steering,
        source="frigate K, T (van Amerongen 1982) with n1 = -1 and n3 set for a +-3 deg "
               "spiral loop: an invented course-unstable variant [E]",
        description=f"Frigate, course-unstable variant (n1 = -1, loop "
                    f"+-{loop_half_width_deg:g} deg)")


BUILTIN.update({
    "fuji": fuji,
    "fuji1": fuji1,
    "frigate": frigate,
    "frigate-unstable": frigate_unstable,
})


def _load_optional() -> None:
    # Ships defined in their own modules register themselves on import.
    from . import fossen, mariner, mmg  # noqa: F401


#: models a ship file describes by its coefficients (:func:`coursekeeper.config.ship_from_dict`)
PARAMETRIC_MODELS = ("nomoto1", "nomoto2", "norrbin")


def builtin_names() -> list[str]:
    """The names of the built-in ships, sorted (``coursekeeper ships`` lists them)."""
    _load_optional()
    return sorted(BUILTIN)


def get_ship(name: str) -> ShipModel:
    """A fresh built-in ship by name.  A ship file (a ``.toml`` path) is read by
    :func:`coursekeeper.config.get_ship` (``coursekeeper.get_ship``), which takes either."""
    if str(name).endswith(".toml"):
        raise ConfigError(f"{name}: a ship file is read by coursekeeper.get_ship or "
                          "coursekeeper.config.load_ship, not by coursekeeper.models.get_ship "
                          "(built-in ships only)")
    _load_optional()
    try:
        return BUILTIN[name]()
    except KeyError:
        raise ConfigError(f"unknown ship {name!r}; built-in ships: {', '.join(builtin_names())} "
                          "(or a path to a ship .toml file)") from None


def catalogue() -> list[dict]:
    """Catalogue entries of all built-in ships.

    Returns
    -------
    list of dict
        One entry per ship, sorted by name: ``name``, ``model``, length, speed and steering
        gear (SI and the units in the key names), source, description and the linear model.

    Examples
    --------
    >>> c = catalogue()
    >>> fuji = next(e for e in c if e["name"] == "fuji")
    >>> fuji["model"], fuji["L_m"], fuji["K"], fuji["T1"]
    ('nomoto2', 125.0, 0.16, 10.0)
    """
    _load_optional()
    return [BUILTIN[k]().info() for k in sorted(BUILTIN)]


__all__ = ["CALM", "Env", "ShipModel", "SpeedLoss", "SteeringLimits", "Nomoto1", "Nomoto2",
           "Norrbin", "lee_state_space", "frigate_parameters", "get_ship", "catalogue",
           "register", "BUILTIN", "builtin_names", "PARAMETRIC_MODELS"]
