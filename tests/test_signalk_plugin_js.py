"""The Signal K plugin (``signalk/``) as the npm package it is: its own unit tests
(``npm test``: ``node --test`` against a fake pilot and a fake server, every provider method
and every malformed reply) and its lint (``npm run lint``: eslint), with the development
dependencies installed by ``npm ci`` from the committed ``signalk/package-lock.json``.
Skipped, saying why, without node and npm."""
import shutil
import subprocess

from _signalk import REPO, node_or_skip, npm_ci

PLUGIN = REPO / "signalk"


def _npm(*args):
    node_or_skip()
    npm_ci(PLUGIN, PLUGIN / "node_modules" / "eslint" / "package.json")
    return subprocess.run([shutil.which("npm"), *args], cwd=PLUGIN, capture_output=True,
                          text=True, timeout=300)


def test_the_plugin_s_own_tests_pass():
    p = _npm("test", "--silent")
    out = p.stdout + p.stderr
    assert p.returncode == 0, out[-6000:]
    assert "# fail 0" in out and "# pass " in out
    assert int(out.split("# pass ")[1].split()[0]) >= 20  # every method, every bad reply


def test_the_plugin_is_lint_clean():
    p = _npm("run", "lint", "--silent")
    assert p.returncode == 0, (p.stdout + p.stderr)[-6000:]
