"""The architecture document and the interfaces it describes: its examples run (doctest), every
section the code cites exists, the interfaces are abstract where they should be, and the
doctested Examples of the entry points hold."""
import doctest
import importlib
import re
from pathlib import Path

import pytest

from coursekeeper import (
    checks,
    engine,
    integrate,
    maneuvers,
    metrics,
    reference,
    results,
    scenario,
    trials,
    units,
)
from coursekeeper.autopilots import base, registry
from coursekeeper.autopilots.base import Autopilot, OpenLoop
from coursekeeper.environment.seaway import Seaway
from coursekeeper.kb import trial as kb_trial
from coursekeeper.models import base as models_base
from coursekeeper.models import get_ship
from coursekeeper.models.base import Disturbance, ShipModel
from coursekeeper.reproduce import numbers
from coursekeeper.track import geo

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"

#: modules whose docstring Examples are run here (the entry points documented with Examples)
DOCTEST_MODULES = (registry, base, engine, integrate, reference, scenario, geo, numbers)
#: and those of part 23b (the entry points' Returns and Examples; units: show_fields)
DOCTEST_MODULES += (metrics, results, units, models_base, maneuvers, trials, checks)
#: and of issue 23 (part 23d): the KB's trial builders, the design functions (imported by
#: name: ``coursekeeper.design.lqr`` is also the function the package exports) and the
#: package's entry points in config, sensors and models
DOCTEST_MODULES += (kb_trial,) + tuple(importlib.import_module(f"coursekeeper.{m}") for m in (
    "design.lqr", "design.kalman", "design.observers", "config", "sensors", "models",
    "autopilots.surge"))


def test_architecture_examples_run():
    r = doctest.testfile(str(DOC), module_relative=False, optionflags=doctest.ELLIPSIS)
    assert r.attempted >= 20 and r.failed == 0


@pytest.mark.parametrize("mod", DOCTEST_MODULES, ids=lambda m: m.__name__)
def test_docstring_examples_run(mod):
    r = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert r.attempted > 0 and r.failed == 0


def test_every_cited_section_exists():
    headings = {m.group(1).strip() for m in re.finditer(r"^#+ (.+)$", DOC.read_text(), re.M)}
    cited = []
    for f in list((ROOT / "src").rglob("*.py")) + list((ROOT / "tests").rglob("*.py")):
        for m in re.finditer(r'docs/architecture\.md,\s+"([^"]+)"', f.read_text()):
            cited.append((f.name, " ".join(m.group(1).split())))
    assert cited
    assert [c for c in cited if c[1] not in headings] == []


def test_interfaces_are_abstract():
    with pytest.raises(TypeError):
        Autopilot()                        # step is abstract
    with pytest.raises(TypeError):
        ShipModel("x", 100.0, 5.0, get_ship("fuji").steering, "")   # rhs, nomoto2

    class NoStep(Autopilot):
        pass
    with pytest.raises(TypeError):
        NoStep()


def test_attributes_of_the_laws():
    from coursekeeper.autopilots.registry import make_autopilot
    fuji = get_ship("fuji")
    true_state = {n: make_autopilot(n, fuji).needs_true_state
                  for n in ("none", "pid", "state-feedback", "lqr", "lqr-observer", "lqg")}
    assert true_state == {"none": False, "pid": False, "state-feedback": True, "lqr": True,
                          "lqr-observer": False, "lqg": False}
    # a turn mode keeps what the inner law needs
    assert make_autopilot("state-feedback", fuji, turn_rate=0.01).needs_true_state
    assert not OpenLoop.constant(0.1).needs_true_state


def test_the_seaway_is_a_disturbance():
    assert isinstance(Seaway.__new__(Seaway), Disturbance)
