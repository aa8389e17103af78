"""Autopilots: one small interface (:class:`Autopilot`), many laws."""
from .base import Autopilot, Measurement, OpenLoop
from .pid import PID
from .registry import AUTOPILOTS, make_autopilot
from .statefeedback import StateFeedback

__all__ = ["Autopilot", "Measurement", "OpenLoop", "PID", "StateFeedback", "AUTOPILOTS",
           "make_autopilot"]
