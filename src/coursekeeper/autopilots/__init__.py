"""Autopilots: one small interface (:class:`Autopilot`), many laws."""
from .base import Autopilot, Measurement, OpenLoop
from .pid import PID
from .statefeedback import StateFeedback

#: the registry (build a law by name: ``autopilots.registry.make_autopilot``) is not
#: re-exported: it names every law package and sits above them (docs/architecture.md, "Layers")
__all__ = ["Autopilot", "Measurement", "OpenLoop", "PID", "StateFeedback"]
