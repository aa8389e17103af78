"""Bad input at the CLI: exit 2 and one line ``error: ...`` naming the flag, file or field -
never a traceback, a usage block or a flag the user did not type.  Run in-process."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from coursekeeper.cli import main as _main
from coursekeeper.cli.common import unknown_choice


def main(argv: list[str]) -> int:
    """The CLI's exit code: returned, or raised by argparse as SystemExit."""
    try:
        return _main(argv)
    except SystemExit as e:
        return int(e.code)

DATA = Path(__file__).resolve().parents[1] / "src" / "coursekeeper" / "data"
TRIALS = str(DATA / "fuji_trials_synthetic.csv")


@pytest.fixture()
def files(tmp_path: Path) -> dict[str, str]:
    (tmp_path / "empty.csv").write_text("")
    (tmp_path / "garbage.bin").write_bytes(bytes(range(128, 256)) * 8)
    (tmp_path / "nan.toml").write_text('[ship]\nname = "fuji"\n[scenario]\nduration_s = nan\n')
    (tmp_path / "sigma.toml").write_text('[ship]\nname = "fuji"\n[sensors.heading]\n'
                                         'sigma_deg = -1\n')
    (tmp_path / "ship.toml").write_text('name = "s"\nmodel = "nomoto1"\nL_m = -5\nU_kn = 15\n'
                                        'K_1_s = 0.1\nT_s = 8\n')
    (tmp_path / "u_empty.csv").write_text("trial,kind,delta_rms_deg,u0_kn,u_kn\n1,spiral,10,15,\n")
    (tmp_path / "spiral.json").write_text("[1, 2]")
    (tmp_path / "sweep.toml").write_text('[sweep]\nseeds = 0\n[grid]\nautopilots = ["pid"]\n'
                                         'ships = ["fuji"]\nsea_states = [0]\nheadings_deg = [0]\n')
    return {k: str(tmp_path / k) for k in ("empty.csv", "garbage.bin", "nan.toml", "sigma.toml",
                                           "ship.toml", "u_empty.csv", "spiral.json",
                                           "sweep.toml")} | {"dir": str(tmp_path)}


#: (argv with {placeholders}, a text the one-line message must contain)
BAD = [
    # argparse range and type errors: one line, the flag named once
    (["simulate", "--duration", "-5"], "--duration -5 out of range"),
    (["simulate", "--duration", "nan"], "--duration 'nan' must be finite"),
    (["simulate", "--wind", "-1,30"], "--wind '-1,30'"),
    (["simulate", "--rudder", "-inf"], "--rudder '-inf' must be finite"),
    (["simulate", "--sea-state", "10"], "--sea-state 10 out of range"),
    (["identify", "nomoto", "x.csv", "--order", "3"], "--order: invalid choice"),
    (["simulatex"], "invalid choice: 'simulatex'"),
    (["simulate", "--bogus"], "unrecognized arguments: --bogus"),
    (["design", "observer", "--ship", "fuji", "--order", "2"], "--poles"),
    (["design", "observer", "--ship", "fuji", "--order", "2", "--poles", "-1e9,-0.5"],
     "--poles value -1e+09 out of range"),
    (["design", "observer", "--ship", "fuji", "--order", "2", "--poles", "-0.5,nan"],
     "--poles value nan"),
    (["design", "lqr", "--ship", "fuji", "--rho", "0"], "--rho 0 out of range"),
    (["maneuver", "zigzag", "--ship", "fuji", "--rudder", "nan"], "--rudder 'nan'"),
    # output places that cannot be written: before any work
    (["kb", "build", "--ship", "fuji", "--out", "/nonexistdir/k.npz"],
     "--out /nonexistdir/k.npz: folder /nonexistdir does not exist"),
    (["kb", "build", "--ship", "fuji", "--out", "{dir}/k.npz", "--grid", "dt=inf"],
     "--grid dt=inf: must be a finite number"),
    (["identify", "nomoto", "{empty.csv}", "--ship-out", "/nonexistdir/s.toml", "--L-m", "100"],
     "--ship-out /nonexistdir/s.toml: folder /nonexistdir does not exist"),
    (["identify", "nomoto", "{empty.csv}", "--ship-out", "s.toml"], "--ship-out needs --L-m"),
    # Dask scheduler addresses
    (["sweep", "{sweep.toml}", "--out", "{dir}/o", "--scheduler", "nonsense"],
     "--scheduler 'nonsense': expected [tcp://]HOST:PORT"),
    (["sweep", "{sweep.toml}", "--out", "{dir}/o", "--scheduler", "tcp://"],
     "--scheduler 'tcp://'"),
    (["sweep", "{sweep.toml}", "--out", "{dir}/o", "--scheduler", "http://x"],
     "protocol 'http' not accepted"),
    (["sweep", "{sweep.toml}", "--out", "{dir}/o", "--scheduler", "tcp://h:0"],
     "port '0': accepted a number 1..65535"),
    # missing files, folders, empty files, binary garbage
    (["identify", "nomoto", "{dir}/nofile.csv"], "nofile.csv: cannot read"),
    (["identify", "nomoto", "{dir}"], "cannot read: Is a directory"),
    (["identify", "nomoto", "{empty.csv}"], "empty.csv: no header line"),
    (["identify", "nomoto", "{garbage.bin}"], "garbage.bin: not a UTF-8 text file"),
    (["identify", "speed-loss", "{garbage.bin}"], "garbage.bin: not a UTF-8 text file"),
    (["identify", "norrbin", "{spiral.json}"], "spiral.json: expected a JSON object"),
    (["simulate", "--config", "{garbage.bin}"], "garbage.bin: not a UTF-8 text file"),
    (["simulate", "--ship", "{garbage.bin}"], "garbage.bin"),
    (["simulate", "--config", "{dir}/nofile.toml"], "nofile.toml: no such file"),
    (["kb", "build", "--ship", "fuji", "--out", "{dir}/k.npz", "--from-log", "{garbage.bin}"],
     "garbage.bin"),
    (["sweep", "{garbage.bin}", "--out", "{dir}/o"], "garbage.bin: not a UTF-8 text file"),
    # file fields
    (["simulate", "--config", "{nan.toml}"], "[scenario] duration_s = nan"),
    (["simulate", "--config", "{sigma.toml}"], "[sensors.heading] sigma_deg = -1"),
    (["simulate", "--ship", "{ship.toml}"], "ship.toml: L_m = -5"),
    (["identify", "speed-loss", "{u_empty.csv}"], "u_empty.csv:2: field u_kn is empty"),
    (["design", "lqr", "--ship", "fuji", "--trials", "{u_empty.csv}"], "field u_kn is empty"),
    (["sweep", "{sweep.toml}", "--out", "{dir}/o", "--workers", "0"], "[sweep] seeds = 0"),
]


@pytest.mark.parametrize("argv,needle", BAD, ids=[" ".join(a)[:60] for a, _ in BAD])
def test_bad_input_gives_one_line_and_exit_2(argv, needle, files, capsys,
                                             monkeypatch) -> None:
    monkeypatch.chdir(files["dir"])
    for k, v in files.items():
        argv = [a.replace("{" + k + "}", v) for a in argv]
    rc = main(argv)
    cap = capsys.readouterr()
    err = cap.err
    assert rc == 2, (argv, err)
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err and "usage:" not in err and "internal error" not in err
    assert needle in err, err
    flag = next((a for a in argv if a.startswith("--") and a in needle.split()[0:1]), None)
    if flag:  # named once, not "argument --x: --x ..."
        assert err.count(flag + " ") + err.count(flag + ":") == 1, err


def test_unknown_choice_names_the_origin_the_user_wrote() -> None:
    e = unknown_choice("scenario.toml: [autopilot] name", "bogus", ["pid", "lqr"])
    assert str(e) == "scenario.toml: [autopilot] name 'bogus': accepted pid, lqr"
    assert "--autopilot" not in str(e)


def test_identify_nomoto_on_noise_writes_nothing(tmp_path, capsys) -> None:
    import numpy as np

    rng = np.random.default_rng(7)
    a = rng.uniform(size=(400, 3))
    a[:, 0] = 0.5 * np.arange(400)
    log = tmp_path / "noise.csv"
    np.savetxt(log, a, delimiter=",", header="t_s,psi_deg,delta_deg", comments="")
    out = tmp_path / "fit"
    rc = main(["identify", "nomoto", str(log), "--order", "1", "--out", str(out),
               "--ship-out", str(tmp_path / "s.toml"), "--L-m", "100", "--U-kn", "15"])
    assert rc == 2 and "explains only" in capsys.readouterr().err
    assert not (tmp_path / "s.toml").exists() and not out.exists()


def test_children_started_during_cluster_startup_ignore_sigint_and_ctrl_c_is_kept() -> None:
    from coursekeeper.cli.sweep import _children_ignore_sigint

    code = "import signal; print(signal.getsignal(signal.SIGINT) == signal.SIG_IGN)"
    with pytest.raises(KeyboardInterrupt):
        with _children_ignore_sigint():
            child = subprocess.run([sys.executable, "-c", code], capture_output=True,
                                   text=True, check=True)
            # a Ctrl-C meanwhile: kept pending, delivered here once the block is lifted
            signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)
    assert child.stdout.strip() == "True"
    after = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True)
    assert after.stdout.strip() == "False"  # the block and the ignore are gone
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler or os.name != "posix"
