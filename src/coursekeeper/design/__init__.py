"""Controller and observer design (pure computation, SI and radians).

* :mod:`.lqr` - Lee's travel-time LQR (eqs 14-19), integral action (eqs 25-29), the costs J
  (eq 14) and Delta T (eq 13).
* :mod:`.observers` - Lee's functional observer (eqs 20-24), full-order Luenberger, the
  observer cost (eq 30).
* :mod:`.kalman` - steady-state Kalman filter (LQG baseline).
"""
from .kalman import KalmanDesign, kalman_continuous, kalman_discrete, zoh
from .lqr import (
                  LQRDesign,
                  design_model,
                  lqr,
                  lqr_for_ship,
                  quadratic_cost,
                  rho_of_ship,
                  travel_time_increase,
                  travel_time_lqr,
)
from .observers import (
                  FunctionalObserver,
                  LuenbergerObserver,
                  companion,
                  functional_observer,
                  inoue_coefficients,
                  luenberger,
)

__all__ = ["KalmanDesign", "kalman_continuous", "kalman_discrete", "zoh", "LQRDesign",
           "design_model", "lqr", "lqr_for_ship", "quadratic_cost", "rho_of_ship",
           "travel_time_increase", "travel_time_lqr", "FunctionalObserver", "LuenbergerObserver",
           "companion", "functional_observer", "inoue_coefficients", "luenberger"]
