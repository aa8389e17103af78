"""Which path a run took: the compiled kernel, or the numpy loop and why (docs/performance.md)."""
from coursekeeper.autopilots.registry import make_autopilot
from coursekeeper.engine import Scenario, simulate
from coursekeeper.models import get_ship

s = get_ship("fuji")
print(simulate(s, make_autopilot("pid", s), Scenario(duration=60.0)).meta["kernel"])
print(simulate(s, make_autopilot("kb", s), Scenario(duration=60.0), metrics_only=True)["kernel"])
