"""The public API is annotated (issue 23, item 2): every public function of every public module,
and every public method (with ``__init__`` and properties) of its public classes, annotates each
parameter and its return (``__init__``: parameters only).

:data:`UNANNOTATED` lists what is not yet, by module; it can only shrink: an entry that is
annotated now, or gone, fails the test too, so it is taken off when its owner annotates it.
"""
import importlib
import inspect
import pkgutil
from typing import Any, Iterator

import coursekeeper

#: (module, qualified name) still lacking an annotation; take an entry off when it is annotated
UNANNOTATED: dict[str, tuple[str, ...]] = {
}


def _modules() -> Iterator[Any]:
    for info in pkgutil.walk_packages(coursekeeper.__path__, "coursekeeper."):
        if not any(p.startswith("_") for p in info.name.split(".")[1:]):
            yield importlib.import_module(info.name)


def _functions(mod: Any) -> Iterator[tuple[str, Any]]:
    """``(qualified name, function)`` of the module's public API, defined in the module."""
    for name, obj in vars(mod).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != mod.__name__:
            continue
        if inspect.isfunction(obj):
            yield name, obj
        elif inspect.isclass(obj):
            for attr, a in vars(obj).items():
                if attr.startswith("_") and attr != "__init__":
                    continue
                f = (a.__func__ if isinstance(a, (staticmethod, classmethod))
                     else a.fget if isinstance(a, property) else a)
                if inspect.isfunction(f) and f.__qualname__ == f"{obj.__qualname__}.{attr}":
                    yield f"{name}.{attr}", f


def _missing(f: Any) -> list[str]:
    """The parameters (and ``return``) of ``f`` without an annotation."""
    sig = inspect.signature(f)
    out = [n for i, (n, p) in enumerate(sig.parameters.items())
           if p.annotation is inspect.Parameter.empty and not (i == 0 and n in ("self", "cls"))]
    if sig.return_annotation is inspect.Signature.empty and f.__name__ != "__init__":
        out.append("return")
    return out


def _unannotated() -> tuple[dict[tuple[str, str], list[str]], set[tuple[str, str]]]:
    missing, seen = {}, set()
    for mod in _modules():
        for name, f in _functions(mod):
            seen.add((mod.__name__, name))
            m = _missing(f)
            if m:
                missing[(mod.__name__, name)] = m
    return missing, seen


def test_the_public_api_is_annotated():
    missing, seen = _unannotated()
    allowed = {(m, n) for m, names in UNANNOTATED.items() for n in names}
    assert len(seen) > 900                                      # the walk finds the API
    new = {k: v for k, v in missing.items() if k not in allowed}
    assert new == {}, "annotate these (parameters / return) or, if not yours, say so"
    stale = sorted(k for k in allowed if k not in missing)
    assert stale == [], "annotated or gone now: take them off UNANNOTATED"


def test_the_check_sees_a_missing_annotation():
    def f(a: int, b) -> int:
        return a

    def g(a: int):
        return a

    class C:
        def __init__(self, x: int) -> None:
            self.x = x

        @property
        def y(self):
            return self.x

    assert _missing(f) == ["b"] and _missing(g) == ["return"]
    assert _missing(C.__init__) == [] and _missing(vars(C)["y"].fget) == ["return"]
