"""A real Signal K server for the tests and the bench (no test functions here).

:func:`install_server` installs the signalk-server version pinned in ``.signalk/package.json``
and ``.signalk/package-lock.json`` (committed) with ``npm ci`` into ``.signalk/node_modules``
(git-ignored), once per machine: a second call finds the stamp and does nothing.
:class:`SignalKServer` runs it with a throw-away configuration folder:

* loopback only: the server has no bind-address setting, so a preload script makes every
  ``listen()`` without a host bind 127.0.0.1; its extra listeners (Signal K over TCP on 8375,
  NMEA 0183 over TCP on 10110, the MFD announcements, mDNS) are switched off;
* security on (``tokensecurity``): one admin user given by ``ADMINUSER`` (the server's documented
  way to create the admin without the first-run page; the password is random), read-only
  access without a token off, a token from ``POST /signalk/v1/auth/login``; the secret key is
  kept across :meth:`SignalKServer.restart`, so a token stays valid;
* an NMEA 0183 TCP client data provider (``pipedProviders``, ``providers/simple`` with
  ``type: NMEA0183``, ``subOptions.type: tcp``) when ``nmea_tcp`` is given: its id is
  :data:`PROVIDER_ID`, so paths it feeds carry ``$source`` ``sim.<talker>``;
* plugins from local folders: linked into the configuration's ``node_modules`` (what
  ``npm install FOLDER`` does, without npm) and enabled with ``plugin_config``.

Every wait is bounded (a hang guard, not a speed assertion); :meth:`SignalKServer.log` gives
the server's output for failure messages.
"""
from __future__ import annotations

import fcntl
import hashlib
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import time
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
SK_DIR = REPO / ".signalk"  #: package.json + package-lock.json committed, node_modules not
PROVIDER_ID = "sim"  #: id of the NMEA 0183 TCP provider: ``$source`` is ``sim.<talker>``
ADMIN = "admin"
INSTALL_TIMEOUT_S = 900.0  #: npm ci (about 70 s on the development machine)
START_TIMEOUT_S = 90.0  #: until GET /signalk answers (6-14 s measured)
STOP_TIMEOUT_S = 15.0

#: makes every listen() without a host bind the loopback interface (the server has no setting)
LOOPBACK_JS = r"""
const net = require('net');
const orig = net.Server.prototype.listen;
net.Server.prototype.listen = function (...args) {
  if (typeof args[0] === 'number' || (typeof args[0] === 'string' && /^\d+$/.test(args[0]))) {
    if (typeof args[1] !== 'string') args.splice(1, 0, '127.0.0.1');
  } else if (args[0] && typeof args[0] === 'object' && args[0].fd === undefined
             && args[0].path === undefined && !args[0].host) {
    args[0] = Object.assign({}, args[0], { host: '127.0.0.1' });
  }
  return orig.apply(this, args);
};
"""


def node_or_skip() -> None:
    """Skip the calling test when node or npm is not on PATH (CI has both: it runs there)."""
    import pytest

    missing = [x for x in ("node", "npm") if shutil.which(x) is None]
    if missing:
        pytest.skip(f"node/npm not found: {' and '.join(missing)} not on PATH; the Signal K "
                    "tests need Node.js >= 18 with npm (https://nodejs.org)")


def _lock_digest(folder: Path = SK_DIR) -> str:
    h = hashlib.sha256()
    for name in ("package.json", "package-lock.json"):
        h.update((folder / name).read_bytes())
    return h.hexdigest()


def server_bin() -> Path:
    return SK_DIR / "node_modules" / "signalk-server" / "bin" / "signalk-server"


def npm_ci(folder: Path, check: Path) -> Path:
    """``npm ci`` in ``folder`` (from its committed package-lock.json) unless already done (a
    stamp in its node_modules holds the digest of package.json and the lock file, and
    ``check`` exists); returns ``check``.  Concurrent callers wait on a file lock.  Raises
    RuntimeError with npm's output on failure."""
    stamp = folder / "node_modules" / ".coursekeeper-installed"
    digest = _lock_digest(folder)
    if stamp.is_file() and stamp.read_text() == digest and check.exists():
        return check
    with open(folder / ".install.lock", "w") as lk:
        fcntl.flock(lk, fcntl.LOCK_EX)
        if stamp.is_file() and stamp.read_text() == digest and check.exists():
            return check
        npm = shutil.which("npm")
        if npm is None:
            raise RuntimeError("npm not found on PATH")
        try:
            p = subprocess.run([npm, "ci", "--no-audit", "--no-fund", "--loglevel=error"],
                               cwd=folder, capture_output=True, text=True,
                               timeout=INSTALL_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            raise RuntimeError(f"npm ci in {folder}: more than {INSTALL_TIMEOUT_S:g} s") from None
        if p.returncode != 0 or not check.exists():
            raise RuntimeError(f"npm ci in {folder} failed (exit {p.returncode}):\n"
                               + (p.stdout + p.stderr)[-4000:])
        stamp.write_text(digest)
    return check


def install_server() -> Path:
    """``npm ci`` of the pinned signalk-server into ``.signalk/`` unless already done
    (:func:`npm_ci`); returns the server's start script."""
    return npm_ci(SK_DIR, server_bin())


def free_port() -> int:
    """A TCP port free on 127.0.0.1 just now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_until(pred: Any, timeout: float, what: str, log: Any = None) -> Any:
    """Poll ``pred()`` until it gives a true value (returned), for at most ``timeout`` wall
    seconds: a hang guard, not a speed assertion.  AssertionError naming ``what``, with
    ``log()`` (e.g. the server's output) appended when given."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        v = pred()
        if v:
            return v
        time.sleep(0.05)
    raise AssertionError(f"{what}: not within {timeout:g} s (hang guard)"
                         + ("" if log is None else "\n" + log()))


def _plugin_name(folder: Path) -> str:
    try:
        return json.loads((folder / "package.json").read_text())["name"]
    except (OSError, ValueError, KeyError) as e:
        raise RuntimeError(f"plugin {folder}: no package.json with a name ({e})") from None


class SignalKServer:
    """A signalk-server on 127.0.0.1 with a throw-away configuration under ``tmp``.

    Parameters
    ----------
    tmp : folder for the configuration (``tmp/signalk-config``) and the log
    nmea_tcp : (host, port) of an NMEA 0183 TCP server to read (e.g. ``sim-server --listen
        tcp-listen://127.0.0.1:PORT``), or None
    plugins : folders of local npm packages (Signal K plugins) to load
    plugin_config : ``{plugin id: configuration}`` written to
        ``plugin-config-data/<plugin id>.json`` as ``{"enabled": true, "configuration": ...}``
        (a value that has ``"enabled"`` is written as given)
    port : HTTP port; 0 picks a free one (kept across :meth:`restart`)
    """

    def __init__(self, tmp: Path, nmea_tcp: tuple[str, int] | None = None,
                 plugins: list[Path] | tuple = (), plugin_config: dict | None = None,
                 port: int = 0):
        self.tmp = Path(tmp)
        self.config_dir = self.tmp / "signalk-config"
        self.nmea_tcp = nmea_tcp
        self.plugins = [Path(p).resolve() for p in plugins]
        self.plugin_config = dict(plugin_config or {})
        self.port = port or free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.ws_url = f"ws://127.0.0.1:{self.port}/signalk/v1/stream"
        self.token = ""
        self.password = secrets.token_hex(12)
        self.proc: subprocess.Popen | None = None
        self.log_path = self.tmp / "signalk-server.log"
        self._log_f: Any = None
        self.start_s: float | None = None  #: wall seconds of the last start (for the bench)
        self._write_config()

    # ------------------------------------------------------------ configuration
    def settings(self) -> dict:
        """The ``settings.json`` written (see the signalk-server docs on settings)."""
        providers = []
        if self.nmea_tcp is not None:
            host, port = self.nmea_tcp
            providers.append({"id": PROVIDER_ID, "enabled": True, "pipeElements": [
                {"type": "providers/simple", "options": {
                    "logging": False, "type": "NMEA0183",
                    "subOptions": {"type": "tcp", "host": host, "port": int(port),
                                   "validateChecksum": True}}}]})
        return {"interfaces": {"tcp": False, "nmea-tcp": False, "mfd_webapp": False,
                               "appstore": False},
                "mdns": False, "ssl": False, "port": self.port,
                "security": {"strategy": "./tokensecurity"},
                "pipedProviders": providers}

    def _write_config(self) -> None:
        c = self.config_dir
        (c / "plugin-config-data").mkdir(parents=True, exist_ok=True)
        (c / "node_modules").mkdir(exist_ok=True)
        (c / "settings.json").write_text(json.dumps(self.settings(), indent=2))
        (c / "package.json").write_text(json.dumps(
            {"name": "signalk-server-config", "version": "0.0.1", "private": True,
             "dependencies": {_plugin_name(p): f"file:{p}" for p in self.plugins}}, indent=2))
        (c / "security.json").write_text(json.dumps(
            {"secretKey": secrets.token_hex(64), "users": [], "devices": [],
             "allow_readonly": False, "expiration": "1d", "acls": [],
             "allowNewUserRegistration": False, "allowDeviceAccessRequests": False},
            indent=2))
        for p in self.plugins:
            link = c / "node_modules" / _plugin_name(p)
            link.parent.mkdir(parents=True, exist_ok=True)
            if link.is_symlink() or link.exists():
                link.unlink()
            link.symlink_to(p, target_is_directory=True)
        for pid, conf in self.plugin_config.items():
            body = conf if isinstance(conf, dict) and "enabled" in conf else \
                {"enabled": True, "configuration": conf}
            (c / "plugin-config-data" / f"{pid}.json").write_text(json.dumps(body, indent=2))
        (self.tmp / "loopback.js").write_text(LOOPBACK_JS)

    # ------------------------------------------------------------ process
    def start(self) -> None:
        """Start the server and wait (bounded) until it answers and a token is issued."""
        if self.proc is not None:
            return
        script = install_server()
        env = dict(os.environ, PORT=str(self.port), ADMINUSER=f"{ADMIN}:{self.password}",
                   SIGNALK_DISABLE_SERVER_UPDATES="1", HOME=str(self.tmp),
                   NODE_OPTIONS="--max-old-space-size=256")
        env.pop("SSLPORT", None)
        self._log_f = open(self.log_path, "ab")
        t0 = time.monotonic()
        self.proc = subprocess.Popen(
            ["node", "-r", str(self.tmp / "loopback.js"), str(script), "-c",
             str(self.config_dir)], cwd=self.tmp, env=env, stdin=subprocess.DEVNULL,
            stdout=self._log_f, stderr=subprocess.STDOUT, start_new_session=True)
        deadline = t0 + START_TIMEOUT_S
        while True:
            if self.proc.poll() is not None:
                code = self.proc.returncode
                self._reap()
                raise RuntimeError(f"signalk-server exited ({code}) at start:\n"
                                   + self.log()[-4000:])
            try:
                status, _ = self.get("/signalk", auth=False)
                if status == 200:
                    break
            except OSError:
                pass
            if time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f"signalk-server not answering after {START_TIMEOUT_S:g} s:\n"
                                   + self.log()[-4000:])
            time.sleep(0.25)
        self.start_s = time.monotonic() - t0
        status, body = self.post("/signalk/v1/auth/login",
                                 {"username": ADMIN, "password": self.password}, auth=False)
        if status != 200 or not isinstance(body, dict) or "token" not in body:
            self.stop()
            raise RuntimeError(f"login refused ({status}: {body}):\n" + self.log()[-4000:])
        self.token = body["token"]

    def stop(self) -> None:
        """SIGTERM the server's process group; SIGKILL after :data:`STOP_TIMEOUT_S`."""
        p = self.proc
        if p is None:
            return
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            try:
                p.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                p.wait(STOP_TIMEOUT_S)
        self._reap()

    def _reap(self) -> None:
        self.proc = None
        if self._log_f is not None:
            self._log_f.close()
            self._log_f = None

    def restart(self) -> None:
        """Stop and start on the same port and configuration (tokens stay valid)."""
        self.stop()
        self.start()

    @property
    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def log(self) -> str:
        """What the server printed so far (stdout and stderr, all starts)."""
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def __enter__(self) -> "SignalKServer":
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------ HTTP
    def request(self, method: str, path: str, body: Any = None, auth: bool = True,
                timeout: float = 10.0) -> tuple[int, Any]:
        """``(status, JSON body or text)``; an HTTP error status is returned, not raised."""
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.url + path, data=data, method=method)
        if data is not None:
            req.add_header("Content-Type", "application/json")
        if auth and self.token:
            req.add_header("Authorization", f"Bearer {self.token}")
        try:
            with urllib.request.urlopen(req, timeout=timeout) as r:
                status, raw = r.status, r.read()
        except urllib.error.HTTPError as e:
            status, raw = e.code, e.read()
        text = raw.decode("utf-8", "replace")
        try:
            return status, json.loads(text)
        except ValueError:
            return status, text

    def get(self, path: str, auth: bool = True) -> tuple[int, Any]:
        return self.request("GET", path, None, auth)

    def put(self, path: str, body: Any, auth: bool = True) -> tuple[int, Any]:
        return self.request("PUT", path, body, auth)

    def post(self, path: str, body: Any, auth: bool = True) -> tuple[int, Any]:
        return self.request("POST", path, body, auth)

    def delete(self, path: str, auth: bool = True) -> tuple[int, Any]:
        return self.request("DELETE", path, None, auth)
