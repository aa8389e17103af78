"""The layer rules of docs/architecture.md, "Layers", checked against the import graph of the
package as the source states it (every ``import`` and ``from ... import``, at module level and
inside functions, plus the modules named to ``importlib.import_module``): no cycle between
modules or between subpackages, every module in a layer, no import from a lower layer except
the exceptions the page lists, and files, clocks and sockets only where the page allows.

The graph is read with :mod:`ast` from the files (nothing is imported), so a lazy import inside
a function counts like one at the top: a cycle hidden in a function body is still a cycle for a
reader and for the order in which modules can be understood and changed."""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
PKG = "coursekeeper"
DOC = ROOT / "docs" / "architecture.md"

#: the layers of docs/architecture.md, "Layers", lowest number first; a module belongs to the
#: layer of the longest prefix listed (``autopilots.registry`` before ``autopilots``)
LAYERS = {
    1: ("units", "errors", "ops", "rng", "eventlog", "alerts", "integrate", "discrete",
        "_version"),
    2: ("models", "steering", "sensors", "reference", "environment"),
    3: ("design", "autopilots", "kb"),
    4: ("engine", "kernel", "results", "metrics", "track"),
    5: ("maneuvers", "trials", "identification", "checks", "gym", "kb.trial"),
    6: ("config", "autopilots.registry", "kb.factories", "scenario", "track.steer"),
    7: ("", "__main__", "cli", "plots", "plots_maneuvers", "track.plots", "helm", "reproduce",
        "sweep"),
}

#: imports from a lower layer that docs/architecture.md lists as known exceptions
#: (importer, imported); an entry that no longer occurs fails the test, so that it is removed.
#: None is left: the last one, kb.autopilots -> engine (the KB's trial builders run a
#: simulation), went with the builders to kb.trial (Studies) and the factories to
#: kb.factories (Assembly) in issue 23
UPWARD: set[tuple[str, str]] = set()

#: module cycles that remain; remove each entry when its cycle is gone.  None is left: the
#: last ones (models.base <-> models.nomoto, config <-> models <-> the ship modules that
#: register themselves) were broken in issue 23.  A cycle not listed here fails the test.
KNOWN_CYCLES: set[frozenset[str]] = set()

#: subpackage cycles that remain (see KNOWN_CYCLES): none
KNOWN_SUBPACKAGE_CYCLES: set[frozenset[str]] = set()

#: where files, clocks and sockets may be used; a prefix covers its submodules
#: (docs/architecture.md, "Files, clocks and sockets")
ALLOWED = {
    "file": ("cli", "config", "plots", "plots_maneuvers", "helm", "reproduce", "results",
             "track.route", "trials", "identification", "kb.region", "sweep"),
    "clock": ("cli", "helm", "reproduce", "kb.region", "kb.autopilots", "sweep"),
    "socket": ("helm",),
}
CLOCK_FUNCS = {"time", "time_ns", "monotonic", "monotonic_ns", "perf_counter",
               "perf_counter_ns", "process_time", "sleep"}
FILE_FUNCS = {"read_text", "write_text", "read_bytes", "write_bytes", "savefig", "savez",
              "savez_compressed", "loadtxt", "savetxt", "genfromtxt"}
SOCKET_MODULES = {"socket", "socketserver", "select", "selectors", "aiohttp", "websockets",
                  "serial", "http", "urllib.request"}


def _modules() -> dict[str, Path]:
    out = {}
    for f in sorted((SRC / PKG).rglob("*.py")):
        parts = list(f.relative_to(SRC / PKG).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


MODULES = _modules()
TREES = {m: ast.parse(f.read_text(encoding="utf-8")) for m, f in MODULES.items()}


def _abs(name: str) -> str:
    return name[len(PKG) + 1:] if name.startswith(PKG + ".") else ("" if name == PKG else name)


def _known(name: str) -> str | None:
    """The module ``name`` (relative to the package) or its nearest enclosing package."""
    while name not in MODULES:
        if "." not in name:
            return "" if name == "" else None
        name = name.rsplit(".", 1)[0]
    return name


def _type_checking(tree: ast.AST) -> set[int]:
    """Nodes under ``if TYPE_CHECKING:`` (never run: not an import at run time)."""
    skip = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.If) and "TYPE_CHECKING" in ast.unparse(n.test):
            skip |= {id(x) for s in n.body for x in ast.walk(s)}
    return skip


def imports_of(mod: str) -> set[str]:
    """The package's modules that ``mod`` imports anywhere in its file."""
    tree = TREES[mod]
    is_pkg = MODULES[mod].name == "__init__.py"
    here = mod if is_pkg else mod.rpartition(".")[0]
    skip = _type_checking(tree)
    out: set[str | None] = set()
    dynamic = False
    for n in ast.walk(tree):
        if id(n) in skip:
            continue
        if isinstance(n, ast.Import):
            out |= {_known(_abs(a.name)) for a in n.names if a.name.split(".")[0] == PKG}
        elif isinstance(n, ast.ImportFrom):
            if n.level:
                base = here
                for _ in range(n.level - 1):
                    base = base.rpartition(".")[0]
                pkg = ".".join(p for p in (base, n.module or "") if p)
            elif (n.module or "").split(".")[0] == PKG:
                pkg = _abs(n.module or "")
            else:
                continue
            for a in n.names:
                sub = f"{pkg}.{a.name}" if pkg else a.name
                out.add(sub if sub in MODULES else _known(pkg))
        elif isinstance(n, ast.Attribute) and n.attr == "import_module":
            dynamic = True
    if dynamic:     # importlib.import_module: the module names the file spells as strings
        for n in ast.walk(tree):
            if isinstance(n, ast.Constant) and isinstance(n.value, str):
                name = n.value.split(":")[0]
                if re.fullmatch(r"[\w.]+", name):
                    cands = [_abs(name)] if name.startswith(PKG + ".") else \
                        [".".join(p for p in (here, name.lstrip(".")) if p)]
                    out |= {c for c in cands if c in MODULES}
    out.discard(None)
    out.discard(mod)
    return {m for m in out if m is not None}


GRAPH = {m: imports_of(m) for m in MODULES}


def _cycles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """The strongly connected components with more than one node (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = set()
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.add(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(frozenset(comp))
    return out


def layer_of(mod: str) -> int | None:
    best: tuple[int, int] | None = None
    for n, prefixes in LAYERS.items():
        for p in prefixes:
            if mod == p or (p and mod.startswith(p + ".")):
                if best is None or len(p) > best[0]:
                    best = (len(p), n)
    return None if best is None else best[1]


def unit_of(mod: str) -> str:
    """The subpackage (or top-level module) ``mod`` belongs to; the assembly point
    ``autopilots.registry`` is a unit of its own (its layer is above the laws')."""
    if mod == "autopilots.registry":
        return mod
    return mod.split(".")[0]


def _uses(mod: str) -> set[str]:
    kinds = set()
    for n in ast.walk(TREES[mod]):
        if isinstance(n, (ast.Import, ast.ImportFrom)):
            names = [a.name for a in n.names] if isinstance(n, ast.Import) else \
                ([] if n.level else [n.module or ""])
            if any(nm in SOCKET_MODULES or nm.split(".")[0] in SOCKET_MODULES
                   for nm in names):
                kinds.add("socket")
        elif isinstance(n, ast.Call):
            f = n.func
            if isinstance(f, ast.Name) and f.id == "open":
                kinds.add("file")
            elif isinstance(f, ast.Attribute):
                if f.attr in FILE_FUNCS or f.attr == "open" or (
                        f.attr in ("save", "load") and isinstance(f.value, ast.Name)
                        and f.value.id in ("np", "numpy", "json")):
                    kinds.add("file")
        if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) \
                and n.value.id == "time" and n.attr in CLOCK_FUNCS:
            kinds.add("clock")
    return kinds


def _allowed(mod: str, kind: str) -> bool:
    return any(mod == p or mod.startswith(p + ".") for p in ALLOWED[kind])


# -- the graph reader itself, on known pieces of the package -------------------------------


def test_the_graph_sees_function_local_and_dynamic_imports():
    # cli.kb's run_build imports the KB's trial builders inside the function
    assert "kb.trial" in GRAPH["cli.kb"]
    # the registry names the laws' modules as strings for importlib
    assert {"autopilots.pid", "autopilots.lqr"} <= GRAPH["autopilots.registry"]
    # relative imports resolve against the package (from .link import ... in helm.signalk)
    assert "helm.link" in GRAPH["helm.signalk"]
    # a cycle made of lazy imports is found
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [frozenset("abc")]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_the_io_reader_sees_files_clocks_and_sockets():
    assert _uses("helm.transports") >= {"socket", "clock"}
    assert "file" in _uses("trials") and "file" in _uses("config")
    assert _uses("units") == set()


# -- the rules ------------------------------------------------------------------------------


def test_no_new_module_cycle():
    cycles = set(_cycles(GRAPH))
    assert cycles - KNOWN_CYCLES == set(), "new import cycle(s)"
    assert KNOWN_CYCLES - cycles == set(), "a known cycle is gone: remove it from KNOWN_CYCLES"


def test_no_new_subpackage_cycle():
    units: dict[str, set[str]] = {}
    for m, deps in GRAPH.items():
        units.setdefault(unit_of(m), set()).update(unit_of(d) for d in deps)
    for u, deps in units.items():
        deps.discard(u)
    cycles = set(_cycles(units))
    assert cycles - KNOWN_SUBPACKAGE_CYCLES == set(), "new subpackage cycle(s)"
    assert KNOWN_SUBPACKAGE_CYCLES - cycles == set(), "a known subpackage cycle is gone"


def test_every_module_is_in_a_layer():
    assert [m for m in MODULES if layer_of(m) is None] == []


def test_every_layer_name_is_in_the_doc():
    text = DOC.read_text(encoding="utf-8")
    layers = text.split("## Layers", 1)[1].split("\n## ", 1)[0]
    named = set(re.findall(r"`([a-z_.]+)`", layers))
    listed = {p for ps in LAYERS.values() for p in ps if p and p != "__main__"}
    assert listed - named == set()


def _upward(graph: dict[str, set[str]]) -> set[tuple[str, str]]:
    return {(m, d) for m, deps in graph.items() for d in deps
            if (layer_of(d) or 0) > (layer_of(m) or 0)}   # unplaced: test_every_module_...


def test_imports_go_up_the_layers_only():
    upward = _upward(GRAPH)
    assert upward - UPWARD == set(), "import(s) from a lower layer"
    assert UPWARD - upward == set(), "a listed exception is gone: remove it from UPWARD"


def test_the_kb_laws_do_not_run_a_simulation():
    """The last upward import, kb.autopilots -> engine, is gone for good: the laws' module
    reaches neither the engine nor the KB's trial builders and factories above it, and were
    the import to come back (even inside a function) the rule would name it."""
    assert {"engine", "kb.trial", "kb.factories"} & GRAPH["kb.autopilots"] == set()
    assert (layer_of("kb.autopilots"), layer_of("kb.trial"), layer_of("kb.factories")) == \
        (3, 5, 6)
    back = {**GRAPH, "kb.autopilots": GRAPH["kb.autopilots"] | {"engine"}}
    assert _upward(back) - UPWARD == {("kb.autopilots", "engine")}


@pytest.mark.parametrize("kind", sorted(ALLOWED))
def test_files_clocks_sockets_only_where_allowed(kind):
    users = {m for m in MODULES if kind in _uses(m)}
    assert sorted(m for m in users if not _allowed(m, kind)) == []
    # every allowance is used (a stale allowance widens the rule silently)
    assert sorted(p for p in ALLOWED[kind]
                  if not any(m == p or m.startswith(p + ".") for m in users)) == []
