"""CPU time per test, per test phase and per fixture, children included (no test functions here).

A pytest plugin, off unless named: ``PYTHONPATH=tests python -m pytest -p _cputime -n 3``.
Each process (each xdist worker) writes ``$CPUTIME_OUT/<worker>.json`` (default
``out/cputime``); ``python tests/_cputime.py [DIR] [N]`` prints the N costliest tests, the
files and the module fixtures.  CPU time is ``time.process_time()`` (every thread of the
process) plus ``RUSAGE_CHILDREN`` (child processes waited for: the CLI, sim-server, pilot,
Signal K server and dask processes a test starts), the measure that a loaded machine does not
inflate the way it inflates wall time.
"""
from __future__ import annotations

import collections
import glob
import json
import os
import resource
import sys
import time
from typing import Any

import pytest

_REC: dict[str, Any] = {"tests": {}, "fixtures": []}


def _now() -> tuple[float, float, float]:
    c = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time(), c.ru_utime + c.ru_stime, time.perf_counter()


def _add(item: pytest.Item, phase: str, a: tuple, b: tuple) -> None:
    _REC["tests"].setdefault(item.nodeid, {})[phase] = [y - x for x, y in zip(a, b)]


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_setup(item: pytest.Item) -> Any:
    a = _now()
    yield
    _add(item, "setup", a, _now())


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item: pytest.Item) -> Any:
    a = _now()
    yield
    _add(item, "call", a, _now())


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_teardown(item: pytest.Item) -> Any:
    a = _now()
    yield
    _add(item, "teardown", a, _now())


@pytest.hookimpl(hookwrapper=True)
def pytest_fixture_setup(fixturedef: Any, request: Any) -> Any:
    a = _now()
    yield
    b = _now()
    _REC["fixtures"].append([fixturedef.argname, fixturedef.scope, request.node.nodeid,
                             *(y - x for x, y in zip(a, b))])


def pytest_sessionfinish(session: pytest.Session) -> None:
    if not _REC["tests"]:
        return  # the xdist controller: its children are the workers, counted by themselves
    out = os.environ.get("CPUTIME_OUT", "out/cputime")
    os.makedirs(out, exist_ok=True)
    _REC["total"] = list(_now()[:2])
    with open(os.path.join(out, os.environ.get("PYTEST_XDIST_WORKER", "main") + ".json"),
              "w") as f:
        json.dump(_REC, f)


def report(folder: str, n: int = 60) -> None:
    """Print the ``n`` costliest tests (CPU-s, wall-s, per phase), then per file, then the
    costliest fixture set-ups (a fixture's time includes the fixtures it requests)."""
    tests: dict[str, dict] = {}
    fixtures: list = []
    total = [0.0, 0.0]
    for f in sorted(glob.glob(os.path.join(folder, "*.json"))):
        r = json.load(open(f))
        tests.update(r["tests"])
        fixtures += r["fixtures"]
        total = [total[0] + r["total"][0], total[1] + r["total"][1]]
    print(f"processes {total[0]:.1f} CPU-s, their children {total[1]:.1f} CPU-s")
    rows = sorted(((sum(p[0] + p[1] for p in v.values()), sum(p[2] for p in v.values()), k,
                    {ph: round(p[0] + p[1], 2) for ph, p in v.items()})
                   for k, v in tests.items()), reverse=True)
    print(f"{len(rows)} tests: {sum(r[0] for r in rows):.1f} CPU-s, "
          f"{sum(r[1] for r in rows):.1f} wall-s")
    for cpu, wall, k, ph in rows[:n]:
        print(f"{cpu:7.2f} {wall:7.2f} {k} {ph}")
    files: dict[str, list] = collections.defaultdict(lambda: [0.0, 0.0])
    for cpu, wall, k, _ in rows:
        files[k.split("::")[0]][0] += cpu
        files[k.split("::")[0]][1] += wall
    print("\nper file (CPU-s, wall-s)")
    for fn, (c, w) in sorted(files.items(), key=lambda x: -x[1][0])[:n]:
        print(f"{c:7.2f} {w:7.2f} {fn}")
    print("\nfixture set-ups (CPU-s, wall-s)")
    for a in sorted(fixtures, key=lambda x: -(x[3] + x[4]))[:25]:
        print(f"{a[3] + a[4]:7.2f} {a[5]:7.2f} {a[0]} [{a[1]}] {a[2]}")


if __name__ == "__main__":
    report(sys.argv[1] if len(sys.argv) > 1 else "out/cputime",
           int(sys.argv[2]) if len(sys.argv) > 2 else 60)
