"""End to end on loopback: ``sim-server`` and ``pilot`` as separate processes, over UDP and TCP.

Both pairs run 5 times faster than real time (110 ship seconds in 22 wall seconds), at the
same time.  The UDP pair also cuts the gyro feed for 5 s after the turn, and its record is
replayed into a fresh pilot.  Processes are always killed in ``finally``.

These tests assert only what holds on a loaded machine, where a process may be stalled for a
while: the record replays exactly, the heading reaches the set course within a band in the
sim's own log, the alarms are raised and cleared, the programs stop cleanly.  The exact timing
(overshoot, alarm delays, an order every period) is tested in ship time in lockstep, in
tests/test_helm_realtime.py.
"""
import csv
import json
import math
import os
import select
import socket
import subprocess
import sys
import time

import pytest

from coursekeeper.cli.pilot import build_helm, config_from_meta
from coursekeeper.helm.record import load, orders, replay

X = 5.0  # time factor of the TCP pair (turn only)
X_CUT = 5.0  # of the UDP pair
T_PILOT = 110.0  # ship seconds (the turn is done in 61 s; tests/test_helm_realtime.py)
CUT = (80.0, 5.0)  # heading feed cut (ship time of the sim, ~ the pilot's)
TIMEOUT = 2.0  # heading timeout of the pilot


def free_port(kind):
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def cmd(*args):
    return [sys.executable, "-m", "coursekeeper", *args]


def wait_ready(proc, timeout=60.0, word=b"sim-server:"):
    """Wait for ``word`` on the program's stderr (its imports are done, its transport open).
    Reads the pipe unbuffered (a buffered readline could swallow the line select waits for);
    what was read is kept in ``proc.early_err``."""
    fd = proc.stderr.fileno()
    buf = getattr(proc, "early_err", b"")
    t_end = time.monotonic() + timeout
    while word not in buf and time.monotonic() < t_end:
        r, _, _ = select.select([fd], [], [], 0.1)
        if r:
            chunk = os.read(fd, 65536)
            buf += chunk
            if not chunk:
                break
        elif proc.poll() is not None:
            break
    proc.early_err = buf
    if word not in buf:
        raise AssertionError(f"{word.decode()} not seen: {buf.decode(errors='replace')}")


def start_pair(tmp, name, listen, connect, faults=(), X=X):
    """A sim-server and a pilot on one link.  ``--wait-client`` is a hang guard: on a loaded
    machine (load 13 on 2 cores, measured) the pilot's start-up took more than 30 s and the
    sim-server gave up before the test began."""
    sim_log, rec = tmp / f"{name}_sim.csv", tmp / f"{name}.jsonl"
    sim = subprocess.Popen(cmd("sim-server", "--ship", "fuji", "--listen", listen,
                               "--time-factor", str(X), "--duration", str(T_PILOT + 60),
                               "--wait-client", "120", "--log", str(sim_log),
                               *[a for f in faults for a in ("--fault", f)]),
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    procs = [sim]
    try:
        wait_ready(sim)
        pilot = subprocess.Popen(cmd("pilot", "--connect", connect, "--autopilot", "pid",
                                     "--ship-model", "fuji", "--set", "30", "--time-factor",
                                     str(X), "--duration", str(T_PILOT), "--record", str(rec),
                                     "--heading-timeout", str(TIMEOUT), "--status-every", "0",
                                     "--json"),
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        procs.append(pilot)
    except BaseException:
        for p in procs:
            p.kill()
        raise
    return procs, sim_log, rec


def finish(procs, timeout=180.0):
    sim, pilot = procs
    try:
        out, err = pilot.communicate(timeout=timeout)
        assert pilot.returncode == 0, err.decode()
        return json.loads(out)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=10)
            for f in (p.stdout, p.stderr):
                if f:
                    f.close()


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("helm_e2e")
    pu, pt = free_port(socket.SOCK_DGRAM), free_port(socket.SOCK_STREAM)
    all_procs = []
    try:
        udp = start_pair(tmp, "udp", f"udp://127.0.0.1:{pu}", f"udp://127.0.0.1:{pu}",
                         faults=[f"cut@{CUT[0]:g}:{CUT[1]:g}"], X=X_CUT)
        all_procs += udp[0]
        tcp = start_pair(tmp, "tcp", f"tcp-listen://127.0.0.1:{pt}", f"tcp://127.0.0.1:{pt}")
        all_procs += tcp[0]
        res = {"udp": (finish(udp[0]), udp[1], udp[2]), "tcp": (finish(tcp[0]), tcp[1], tcp[2])}
    finally:
        for p in all_procs:
            if p.poll() is None:
                p.kill()
    return res


def sim_trace(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    t = [float(r["t_s"]) for r in rows]
    psi = [math.remainder(float(r["psi_deg"]), 360.0) for r in rows]
    return t, psi


@pytest.mark.parametrize("kind", ["udp", "tcp"])
def test_course_change_30_deg_reaches_the_set_course(runs, kind):
    summary, sim_log, _ = runs[kind]
    t, psi = sim_trace(sim_log)
    assert t[-1] > 100.0
    info = f"{kind}: loop {summary['loop']['late_ticks']} late ticks, events {summary['events']}"
    done = [ti for ti, p in zip(t, psi) if abs(p - 30.0) <= 2.0]
    assert done and done[0] < CUT[0], info  # the turn completes
    assert max(psi) <= 30.0 + 5.0, info  # (no overshoot at all: in lockstep, in ship time)
    end = [p for ti, p in zip(t, psi) if T_PILOT - 10.0 <= ti <= T_PILOT]
    assert end and all(abs(p - 30.0) < 3.0 for p in end), info
    assert summary["psi_set_deg"] == pytest.approx(30.0)
    assert summary["counts"]["orders"] > 100
    assert sum(summary["rejected"].values()) == 0


def test_heading_cut_raises_the_failure_alarm_and_steering_recovers(runs):
    summary, sim_log, rec = runs["udp"]
    hist = summary["alarm_history"]
    # (a slow start of the sim-server can give one more, at t ~ 2 s: only the cut's counts)
    raised = [t for t, n, e in hist if n == "002" and e == "raised" and t > CUT[0]]
    cleared = [t for t, n, e in hist if n == "002" and e == "cleared" and t > CUT[0]]
    assert raised and cleared and cleared[0] > raised[0]
    _, events = load(rec)
    hdt = [e["t"] for e in events if e["k"] == "rx" and "HDT" in e["s"]]
    last_before = max(t for t in hdt if t < raised[0])
    assert raised[0] - last_before >= TIMEOUT  # never before the timeout
    # safe action during the failure: rudder ordered amidships
    fail_orders = [o for e in events if e["k"] == "tx" and raised[0] < e["t"] < cleared[0]
                   for o in orders(e["s"])]
    assert fail_orders and all(o.startswith("$AGROR,0.0,") for o in fail_orders)
    # recovery: the alarm cleared after good data came back, steering goes on to the set course
    after = [o for e in events if e["k"] == "tx" and e["t"] > cleared[0] for o in orders(e["s"])]
    assert after and any(not o.startswith("$AGROR,0.0,") for o in after)
    t, psi = sim_trace(sim_log)
    assert abs(psi[-1] - 30.0) < 3.0


def test_replayed_log_gives_the_same_rudder_orders(runs):
    _, _, rec = runs["udp"]
    meta, events = load(rec)
    assert meta["autopilot"] == "pid" and meta["time_factor"] == X_CUT
    helm = build_helm("pid", meta["ship_model"], config_from_meta(meta))
    res = replay(events, helm)
    assert res["ticks"] > 100 and res["orders"] == res["recorded_orders"] > 100
    assert res["mismatches"] == 0
    # the CLI says the same, at an accelerated pace
    p = subprocess.run(cmd("pilot", "--replay", str(rec), "--replay-speed", "1000"),
                       capture_output=True, timeout=120)
    assert p.returncode == 0 and b"0 ticks differ" in p.stderr


def test_ctrl_c_and_local_quit_stop_cleanly():
    """SIGINT to both programs, and 'quit' on the pilot's standard input: exit 0, no
    traceback; a pilot whose TCP server is not there says so once and keeps trying."""
    import signal

    port = free_port(socket.SOCK_STREAM)
    dead = free_port(socket.SOCK_STREAM)
    sim = subprocess.Popen(cmd("sim-server", "--ship", "fuji", "--listen",
                               f"tcp-listen://127.0.0.1:{port}"),
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    procs = [sim]
    try:
        wait_ready(sim)
        a = subprocess.Popen(cmd("pilot", "--connect", f"tcp://127.0.0.1:{port}", "--status-every",
                                 "0"), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        procs.append(a)
        b = subprocess.Popen(cmd("pilot", "--connect", f"tcp://127.0.0.1:{port}",
                                 "--local-control", "--status-every", "0.1", "--json"),
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        procs.append(b)
        c = subprocess.Popen(cmd("pilot", "--connect", f"tcp://127.0.0.1:{dead}",
                                 "--duration", "3", "--status-every", "0"),
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        procs.append(c)
        wait_ready(a, word=b"connected to")  # running its loop (Ctrl-C is caught there)
        wait_ready(b, word=b"AUTO  ")  # steering on the sim's heading (its status line)
        b.stdin.write(b"set 10\nfly away\n+5\nquit\n")
        b.stdin.flush()
        out_b, err_b = b.communicate(timeout=120)
        for p in (a, sim):
            p.send_signal(signal.SIGINT)
        _, err_a = a.communicate(timeout=120)
        _, err_s = sim.communicate(timeout=120)
        _, err_c = c.communicate(timeout=120)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=10)
    for p, err in ((a, err_a), (b, err_b), (sim, err_s), (c, err_c)):
        assert p.returncode == 0, err.decode()
        assert b"Traceback" not in err
    summ = json.loads(out_b)
    assert summ["psi_set_deg"] == pytest.approx(15.0)
    assert summ["counts"]["commands_rejected"] == 1 and b"? fly away" in err_b
    assert b"stopped" in err_a and b"stopped" in err_s
    said = [ln for ln in err_c.decode().splitlines() if "cannot connect" in ln]
    assert said == [f"pilot: cannot connect to tcp://127.0.0.1:{dead}: connection refused "
                    "(retrying every 1 s)"]
