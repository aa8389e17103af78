import os
import signal
import subprocess
import sys

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

# Several tests press Ctrl-C (SIGINT) on the pilot, the sim-server or the sweep and check that
# they stop cleanly.  A job started in the background by a non-interactive shell (some CI
# runners, `cmd &`) inherits SIGINT *ignored*, and so would every program the tests start:
# Ctrl-C would do nothing and those tests would fail for a reason outside the code.  Restore
# the terminal's default here (a handled signal is reset to its default in an exec'ed child).
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


class CLIResult:
    """What a run of the ``coursekeeper`` command gave: exit status and the two streams."""

    def __init__(self, returncode: int, stdout: str, stderr: str) -> None:
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


@pytest.fixture
def cli(capsys):
    """``cli(argv)`` runs the ``coursekeeper`` command in this process: ``cli.main`` is the
    whole program (``python -m coursekeeper`` only adds ``sys.exit``), so the exit status and
    the streams are the command's; an exception escaping it fails the test, where a child would
    print a traceback.  ``cli(argv, real=True)`` starts the real program in a child process (a
    subprocess costs ~1.5 CPU-s of imports: kept for a few smoke tests)."""
    def run(argv, real: bool = False, timeout: float = 60.0) -> CLIResult:
        argv = [str(a) for a in argv]
        if real:
            p = subprocess.run([sys.executable, "-m", "coursekeeper", *argv],
                               capture_output=True, text=True, timeout=timeout)
            return CLIResult(p.returncode, p.stdout, p.stderr)
        from coursekeeper.cli import main

        capsys.readouterr()
        try:
            code = main(argv)
        except SystemExit as e:  # argparse's usage errors
            code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        out, err = capsys.readouterr()
        return CLIResult(code, out, err)

    return run


def _kernel_cache_fresh() -> bool:
    """Whether numba's cache holds the compiled kernel loop for the current source: the index
    of its driver (``_loop.advance``) at least as new as ``kernel/_loop.py`` (numba's own test,
    the source's stamp in the index, needs numba imported: 1.6 CPU-s)."""
    from pathlib import Path

    src = Path(__file__).resolve().parents[1] / "src" / "coursekeeper" / "kernel" / "_loop.py"
    if not src.exists():
        return True  # an installed package: nothing to judge, let numba do as it does
    where = os.environ.get("NUMBA_CACHE_DIR")
    pattern = "_loop.advance-*.nbi"
    found = (Path(where).rglob(pattern) if where else (src.parent / "__pycache__").glob(pattern))
    t_src = src.stat().st_mtime
    return any(p.stat().st_mtime >= t_src for p in found)


def pytest_configure(config) -> None:
    """With xdist, compile the kernel once in the controller before the workers start, when
    numba's cache lacks it (a fresh clone, a changed kernel): else every worker compiles the
    same loop at the same time (~25 CPU-s each) in its first kernel test.  A fresh cache costs
    a few file stats here."""
    if getattr(config, "workerinput", None) is not None or not config.getoption(
            "numprocesses", None) or _kernel_cache_fresh():
        return
    from coursekeeper.autopilots.registry import make_autopilot
    from coursekeeper.engine import Scenario, simulate
    from coursekeeper.models import get_ship

    ship = get_ship("fuji")
    simulate(ship, make_autopilot("pid", ship, {}), Scenario(duration=10.0))
