"""Stopping the pilot and ``commission`` from outside, on real processes over loopback TCP:
SIGTERM (systemd, Docker) and SIGHUP (a closed terminal) are handled as Ctrl-C is - the rudder
ordered amidships and the pilot in STANDBY, the summary printed, the record complete to the
last tick, exit 0 - and an interrupted commissioning leaves the rudder amidships, or with
``--on-interrupt return`` brings the ship back to the initial heading first, and says which.

The truth is the sim-server's: the orders it obeyed (its own count) and the true rudder
order and heading in its log.  Waits are bounded hang guards; nothing asserts how fast."""
import csv
import json
import os
import select
import signal
import socket
import subprocess
import sys
import time

import pytest

from coursekeeper.helm import nmea
from coursekeeper.helm.record import load, orders

X = 10.0  # time factor of the sim-server and the pilot
#: commissioning (which aborts on any alarm, NMEA INPUT OVERLOAD included, as it should) at
#: a gentler pace: x5 and 5 Hz, so that a stall of the shared machine does not overflow its
#: input budget (about 0.7 s of stall would)
X_COMM, RATE_COMM = 5.0, 5.0


def cmd(*args):
    return [sys.executable, "-m", "coursekeeper", *args]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(proc, word, timeout=90.0):
    """Read ``proc``'s stderr until ``word`` appears (kept in ``proc.err``); a hang guard."""
    fd = proc.stderr.fileno()
    buf = getattr(proc, "err", b"")
    t_end = time.monotonic() + timeout
    while word not in buf and time.monotonic() < t_end and proc.poll() is None:
        r, _, _ = select.select([fd], [], [], 0.1)
        if r:
            buf += os.read(fd, 65536)
    proc.err = buf
    assert word in buf, f"{word!r} not seen:\n{buf.decode(errors='replace')[-3000:]}"


def finish(proc, timeout=90.0):
    out, err = proc.communicate(timeout=timeout)
    return out, getattr(proc, "err", b"") + err


def sim_server(port, log, heading="30", x=X, rate=10.0):
    p = subprocess.Popen(cmd("sim-server", "--ship", "fuji", "--listen",
                             f"tcp-listen://127.0.0.1:{port}", "--heading", heading,
                             "--time-factor", str(x), "--rate", str(rate), "--duration", "3000",
                             "--log", str(log)),
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    wait_for(p, b"sim-server:")
    return p


def stop_sim(sim):
    """Ctrl-C the sim-server; returns the number of orders it says it obeyed."""
    time.sleep(1.0)  # let it read what the pilot sent last (bounded, not a speed bound)
    sim.send_signal(signal.SIGINT)
    _, err = finish(sim)
    words = err.decode().split("stopped at")[-1].split()
    return int(words[words.index("orders") - 1])


def sim_log(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def kill_all(procs):
    for p in procs:
        if p.poll() is None:
            p.kill()
        p.wait(10)


@pytest.mark.slow
def test_sigterm_stops_the_pilot_as_ctrl_c_does(tmp_path):
    port, rec, log = free_port(), tmp_path / "rec.jsonl", tmp_path / "sim.csv"
    procs = [sim_server(port, log)]
    try:
        pilot = subprocess.Popen(cmd(
            "pilot", "--connect", f"tcp://127.0.0.1:{port}", "--set", "40", "--time-factor",
            str(X), "--record", str(rec), "--status-every", "0.2", "--json"),
            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        procs.append(pilot)
        wait_for(pilot, b"AUTO  ")  # steering (its status line)
        time.sleep(1.0)
        pilot.send_signal(signal.SIGTERM)
        out, err = finish(pilot)
        obeyed = stop_sim(procs[0])
    finally:
        kill_all(procs)
    assert pilot.returncode == 0, err.decode()[-3000:]
    assert b"Traceback" not in err
    text = err.decode()
    assert "pilot: SIGTERM: stopping; rudder ordered amidships, STANDBY" in text
    assert "pilot: stopped;" in text
    summ = json.loads(out)  # the summary, printed
    _, events = load(rec)
    ticks = [e for e in events if e["k"] == "tick"]
    tx = [e for e in events if e["k"] == "tx"]
    rec_orders = [o for e in tx for o in orders(e["s"])]
    # the record holds every tick and every order: the ticks' orders and the last one
    assert len(ticks) == summ["counts"]["ticks"] > 50
    assert len(rec_orders) == summ["counts"]["orders"] + 1
    assert tx[-1]["t"] >= ticks[-1]["t"] and events[-1] is tx[-1]
    last = [nmea.parse(s) for s in tx[-1]["s"].split("\r\n") if s]
    assert [x.delta_c for x in last if isinstance(x, nmea.RudderOrder)] == [0.0]
    assert [x.steer_mode for x in last if isinstance(x, nmea.HeadingControl)] == ["M"]
    # every order on the wire was recorded, and the last one the ship obeyed is amidships
    assert obeyed == len(rec_orders)
    assert float(sim_log(log)[-1]["delta_c_deg"]) == 0.0


def test_sighup_stops_a_pilot_that_does_not_steer_cleanly(tmp_path):
    """A pilot with no peer (nothing to steer on): SIGHUP, exit 0, the summary, nothing
    sent (it never steered: no order to take back)."""
    pilot = subprocess.Popen(cmd("pilot", "--connect", f"tcp://127.0.0.1:{free_port()}",
                                 "--status-every", "0", "--json"),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        wait_for(pilot, b"cannot connect")
        pilot.send_signal(signal.SIGHUP)
        out, err = finish(pilot)
    finally:
        kill_all([pilot])
    assert pilot.returncode == 0 and b"Traceback" not in err, err.decode()
    assert b"pilot: stopped;" in err and b"amidships" not in err
    assert json.loads(out)["counts"]["orders"] == 0


def _commission(port, out, *flags):
    return subprocess.Popen(cmd(
        "commission", "--connect", f"tcp://127.0.0.1:{port}", "--out", str(out), "--L-m",
        "125", "--yes", "--time-factor", str(X_COMM), "--rate", str(RATE_COMM),
        "--status-every", "0.2", "--json", *flags),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE)


@pytest.mark.slow
@pytest.mark.parametrize("how", ["amidships", "return"])
def test_an_interrupted_commissioning_leaves_the_ship_safe_and_says_how(tmp_path, how):
    port, log = free_port(), tmp_path / "sim.csv"
    procs = [sim_server(port, log, x=X_COMM, rate=RATE_COMM)]
    try:
        p = _commission(port, tmp_path / "out", "--on-interrupt", how)
        procs.append(p)
        wait_for(p, b"RUDDER")  # the zig-zag runs
        time.sleep(1.0)
        p.send_signal(signal.SIGTERM if how == "amidships" else signal.SIGINT)
        out, err = finish(p, 180.0)
        stop_sim(procs[0])
    finally:
        kill_all(procs)
    text = err.decode()
    assert p.returncode == 1 and "Traceback" not in text, text[-3000:]
    res = json.loads(out)
    sig = "SIGTERM" if how == "amidships" else "SIGINT"
    assert res["aborted"] and res["stopped_by"] == sig and "interrupted" in res["reason"]
    assert "the rudder ordered amidships and the pilot in STANDBY" in text
    rows = sim_log(log)
    assert float(rows[-1]["delta_c_deg"]) == 0.0  # the ship's last order: amidships
    if how == "amidships":
        assert res["left"] == "amidships" and res["returned"] is None
    else:  # back on the initial heading first (the ship's own heading says so)
        assert res["left"] == "returned, then amidships" and res["returned"] is True
        psi0 = res["initial_heading_deg"]
        assert abs((float(rows[-1]["psi_deg"]) - psi0 + 180) % 360 - 180) < 2.5
        assert "back on the initial heading: True" in text
