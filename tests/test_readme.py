"""The README's and docs' examples work as pasted.

The convention (docs/index.md): a fenced ```sh block runs as is from the repository's folder;
``<!-- run: skip (reason) -->`` on the line before its fence skips it (Node, a network peer, a
second terminal, minutes); ```text is output or a synopsis.  Each page's blocks run in order
(a later block may read what an earlier one wrote under out/); ``.venv/bin/coursekeeper`` runs
in-process (the same ``main`` the executable calls, a fraction of the CPU of a new interpreter),
any other command in bash.  The Python API block of docs/api.md runs too.
"""
from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
CK = ".venv/bin/coursekeeper"
_FENCE = re.compile(r"^```(\S*)\s*$")
_SKIP = re.compile(r"^<!-- run: skip \((?P<why>[^)]+)\) -->$")
#: a line that is a command (what a bare ``` fence must not hide from this test)
_COMMAND = re.compile(r"^\s*(\.venv/bin/)?coursekeeper\s|^\s*(bash|make|python3?)\s")


def blocks(page: Path) -> list[dict]:
    """The fenced blocks of ``page``: language, first line number, text, skip reason."""
    lines = page.read_text().splitlines()
    out, i = [], 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        j = i + 1
        while j < len(lines) and not lines[j].startswith("```"):
            j += 1
        prev = next((ln.strip() for ln in reversed(lines[:i]) if ln.strip()), "")
        skip = _SKIP.match(prev)
        out.append({"lang": m.group(1), "line": i + 1, "text": "\n".join(lines[i + 1:j]),
                    "skip": skip["why"] if skip else None})
        i = j + 1
    return out


def commands(text: str) -> list[str]:
    """The block's commands: continuation lines joined, comment lines dropped."""
    out, cur = [], ""
    for raw in text.splitlines():
        if not cur and raw.lstrip().startswith("#"):
            continue
        cur += raw.rstrip()
        if cur.endswith("\\"):
            cur = cur[:-1] + " "
            continue
        if cur.strip():
            out.append(cur.strip())
        cur = ""
    assert not cur, f"a continuation line without a next line: {cur!r}"
    return out


def run_command(cmd: str, capsys) -> tuple[int, str]:
    argv = shlex.split(cmd, comments=True)
    if argv and argv[0] == CK:
        from coursekeeper.cli import main
        try:
            rc = main(argv[1:])
        except SystemExit as e:
            rc = int(e.code)
        cap = capsys.readouterr()
        return rc, cap.out + cap.err
    env = dict(os.environ, PATH=f"{ROOT / '.venv' / 'bin'}{os.pathsep}{os.environ['PATH']}",
               MPLBACKEND="Agg")
    p = subprocess.run(["bash", "-euo", "pipefail", "-c", cmd], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=120)
    return p.returncode, p.stdout + p.stderr


def _ids(pages):
    return [str(p.relative_to(ROOT)) for p in pages]


@pytest.mark.parametrize("page", PAGES, ids=_ids(PAGES))
def test_every_command_block_follows_the_convention(page: Path) -> None:
    """Commands are in ```sh blocks (or ```text for a synopsis), never in a bare fence; a skip
    marker says why; a block that runs calls .venv/bin/coursekeeper (what exists after `make
    demo`) and has no optional [parts] a paste would choke on."""
    for b in blocks(page):
        where = f"{page.relative_to(ROOT)}:{b['line']}"
        if b["lang"] == "":
            assert not any(_COMMAND.match(ln) for ln in b["text"].splitlines()), \
                f"{where}: a command in a bare ``` fence: mark it ```sh (runs) or ```text"
        if b["lang"] != "sh":
            continue
        if b["skip"] is not None:   # at sea, a second terminal: the reader adapts it
            assert len(b["skip"].strip()) >= 5, f"{where}: say why the block is skipped"
            continue
        for cmd in commands(b["text"]):
            first = shlex.split(cmd, comments=True)[:1]
            assert first != ["coursekeeper"], \
                f"{where}: {cmd!r}: write {CK} (what `make demo` installs)"
            if first == [CK]:
                assert not re.search(r"\s\[-", cmd), f"{where}: optional [--flag] parts in {cmd!r}"


RUN_PAGES = [p for p in PAGES if any(b["lang"] == "sh" and b["skip"] is None
                                     for b in blocks(p))]


@pytest.mark.parametrize("page", RUN_PAGES, ids=_ids(RUN_PAGES))
def test_every_sh_block_runs_as_pasted(page: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    ran = 0
    for b in blocks(page):
        if b["lang"] != "sh" or b["skip"] is not None:
            continue
        for cmd in commands(b["text"]):
            rc, out = run_command(cmd, capsys)
            assert rc == 0, f"{page.relative_to(ROOT)}:{b['line']}: {cmd}\n{out[-2000:]}"
            assert "Traceback" not in out, out
            ran += 1
    assert ran > 0


def test_the_readme_leads_with_the_two_commands() -> None:
    text = (ROOT / "README.md").read_text()
    first = blocks(ROOT / "README.md")[0]
    assert first["skip"] and first["lang"] == "sh" and commands(first["text"]) == [
        "make demo    # creates .venv, installs, runs `coursekeeper demo` -> table + figures "
        "in out/demo",
        "make test    # creates .venv, installs, runs ruff and mypy (make lint), then the tests "
        "on 2 cores"]
    assert text.index("## Two commands") < text.index("## A tour")
    # it leads: the two commands and the tour first; then the verdicts, the architecture
    # paragraph, the benchmark figures and the dependency table it must hold, in few lines
    assert len(text.splitlines()) <= 280
    # every docs page is in the index, and every link of the index exists
    index = (ROOT / "docs" / "index.md").read_text()
    linked = set(re.findall(r"\]\(([\w.-]+\.md)\)", index))
    pages = {p.name for p in (ROOT / "docs").glob("*.md")} - {"index.md"}
    assert linked == pages


def test_the_tour_leaves_nothing_untracked_outside_out() -> None:
    """What the tour writes is under out/, which .gitignore covers."""
    ignored = (ROOT / ".gitignore").read_text().split()
    assert "out/" in ignored
    for page in PAGES:
        for b in blocks(page):
            if b["lang"] != "sh" or b["skip"] is not None:
                continue
            for cmd in commands(b["text"]):
                argv = shlex.split(cmd, comments=True)
                for flag in ("--out", "--record", "--ship-out", "--log"):
                    if flag in argv:
                        dest = argv[argv.index(flag) + 1]
                        where = f"{page.relative_to(ROOT)}:{b['line']}"
                        assert dest.startswith("out/"), f"{where}: {flag} {dest} (under out/)"


def test_python_api_block_runs(tmp_path, monkeypatch, capsys) -> None:
    page = ROOT / "docs" / "api.md"
    code = next(b["text"] for b in blocks(page) if b["lang"] == "python")
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(code, str(page), "exec"), ns)
    out = capsys.readouterr().out
    assert "settled in" in out and "100 seeds" in out
    # seed 1 of the batch is the single run with seed 1 (the engine's batch identity)
    assert ns["batch"]["settling_s"][1] == pytest.approx(ns["m"]["settling_s"], rel=1e-12)
    assert (tmp_path / "run.npz").exists()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(pytest.main([__file__, "-q"]))
