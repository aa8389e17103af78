"""The README's examples work as typed: the Python API block runs, every CLI line of the tour
parses with the real parser (flags and sub-commands that exist, values in range)."""
from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def _block(after: str, lang: str) -> str:
    text = README.read_text()
    m = re.search(re.escape(after) + r".*?```" + lang + r"\n(.*?)```", text, re.S)
    assert m, f"no ```{lang} block after {after!r} in README.md"
    return m.group(1)


def test_python_api_block_runs(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(_block("## Python API", "python"), str(README), "exec"), ns)
    out = capsys.readouterr().out
    assert "settled in" in out and "100 seeds" in out
    # seed 1 of the batch is the single run with seed 1 (the engine's batch identity)
    assert ns["batch"]["settling_s"][1] == pytest.approx(ns["m"]["settling_s"], rel=1e-12)
    assert (tmp_path / "run.npz").exists()


def _tour_commands() -> list[list[str]]:
    lines, cur = [], ""
    for raw in _block("## A tour of the CLI", "sh").splitlines():
        line = re.sub(r"\s+#.*$", "", raw).rstrip() if not raw.lstrip().startswith("#") else ""
        cur += " " + line.rstrip("\\").strip()
        if not line.endswith("\\"):
            if cur.strip():
                lines.append(cur.strip())
            cur = ""
    cmds = []
    for ln in lines:
        if not ln.startswith("coursekeeper "):
            continue
        ln = re.sub(r"\[[^\]]*\]", "", ln)  # optional parts: the line must work without them
        cmds.append(shlex.split(ln)[1:])
    return cmds


def test_every_tour_line_parses() -> None:
    from coursekeeper.cli import build_parser

    cmds = _tour_commands()
    assert len(cmds) >= 20
    for argv in cmds:
        try:
            args = build_parser().parse_args(argv)
        except SystemExit as e:  # pragma: no cover - the message is on stderr
            pytest.fail(f"README line does not parse: coursekeeper {' '.join(argv)} ({e})")
        assert getattr(args, "func", None), argv
