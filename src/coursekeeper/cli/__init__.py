"""Command-line interface ``coursekeeper``.

Each sub-command lives in its own module ``coursekeeper.cli.<name>`` with a function
``register(subparsers)`` that adds its parser and sets ``func(args) -> int``.  Library errors
(:class:`~coursekeeper.errors.CourseKeeperError`) become a one-line ``error: ...`` and exit
code 2; never a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import os
import re
import sys

from .._version import __version__
from ..errors import CourseKeeperError

#: sub-command modules, in the order of ``coursekeeper --help``
COMMANDS = ("demo", "ships", "simulate", "maneuver", "design", "identify", "reproduce", "kb",
            "sweep", "sim_server", "pilot", "commission")


#: values that start with "-" but are numbers, not flags: -1, -.5, -1e9, -inf, -nan and
#: comma lists such as -0.9,-0.5 or -1,30 (argparse alone knows only -1 and -0.5)
_NEGATIVE = re.compile(r"^-(\d+\.?\d*|\.\d+)(e[-+]?\d+)?([,\s].*)?$|^-(inf|nan)([,\s].*)?$", re.I)


class _Parser(argparse.ArgumentParser):
    """argparse with the project's one-line errors: ``error: MESSAGE (see PROG --help)``, and
    negative numbers and lists taken as values (``--wind -1,30`` reaches the range check)."""

    def __init__(self, *a, **kw) -> None:
        super().__init__(*a, **kw)
        self._negative_number_matcher = _NEGATIVE

    def error(self, message: str):
        self.exit(2, f"error: {one_line_usage_error(message)} (see {self.prog} --help)\n")


_ARGUMENT = re.compile(r"^argument (?P<flag>[^:]+): (?P<rest>.*)$", re.S)


def one_line_usage_error(message: str) -> str:
    """argparse's message on one line, the flag named once.

    argparse writes ``argument --duration: --duration -5 out of range``: the type functions of
    :mod:`.common` already name their flag, so the ``argument X:`` prefix is dropped when the
    rest starts with the flag; otherwise it becomes ``X: ...``.
    """
    message = " ".join(message.split())
    m = _ARGUMENT.match(message)
    if m:
        flags, rest = m["flag"], m["rest"]
        names = flags.split("/")
        if any(rest.startswith(n + " ") or rest.startswith(n + ":") for n in names):
            return rest
        return f"{names[-1]}: {rest}"
    return message


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="coursekeeper", description="Design, simulate, verify and run ship "
                "heading autopilots.  SI inside; degrees and knots at this edge.")
    p.add_argument("--version", action="version", version=f"coursekeeper {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"coursekeeper.cli.{name}")
        except ModuleNotFoundError as e:
            if e.name == f"coursekeeper.cli.{name}":
                continue
            raise
        mod.register(sub)
    return p


def _binary_argument(argv: list[str] | None) -> str:
    """The first file named on the command line that is not UTF-8 text (or "an input file")."""
    for a in (sys.argv[1:] if argv is None else argv):
        p = a.split("=", 1)[-1]
        try:
            if os.path.isfile(p):
                with open(p, "rb") as fh:
                    fh.read().decode("utf-8")
        except UnicodeDecodeError:
            return p
        except OSError:
            continue
    return "an input file"


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except CourseKeeperError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except UnicodeDecodeError:  # a reader that did not say which file: find it
        print(f"error: {_binary_argument(argv)}: not a UTF-8 text file", file=sys.stderr)
        return 2
    except OSError as e:  # a file or folder the user named: one line, no traceback
        where = f"{e.filename}: " if e.filename else ""
        print(f"error: {where}{e.strerror or e}", file=sys.stderr)
        return 2
    except Exception as e:  # a bug: say so on one line; the traceback on request
        if os.environ.get("COURSEKEEPER_DEBUG"):
            raise
        print(f"error: internal error {type(e).__name__}: {e} (a bug, please report it; "
              "COURSEKEEPER_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
