"""Fuzzing the CLI's flags and the autopilots' ``--option KEY=VALUE``: whatever a user types,
the answer is a result (exit 0) or one line ``error: ...`` with exit 2 - never a traceback, never
"internal error" (exit 1).  In-process, short runs: the CPU stays at a few seconds."""
from __future__ import annotations

import argparse

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coursekeeper.autopilots.options import ADAPTIVE, COMMON, KB, check_options
from coursekeeper.cli import build_parser
from coursekeeper.cli import main as _main
from coursekeeper.errors import ConfigError


def run(argv: list[str], capsys) -> tuple[int, str]:
    try:
        rc = _main(argv)
    except SystemExit as e:
        rc = int(e.code)
    return rc, capsys.readouterr().err


def assert_refused(argv: list[str], capsys, *words: str) -> str:
    rc, err = run(argv, capsys)
    lines = [ln for ln in err.splitlines() if not ln.startswith("warning:")]
    assert rc == 2, (argv, rc, err)
    assert len(lines) == 1 and lines[0].startswith("error: "), (argv, err)
    assert "Traceback" not in err and "internal error" not in err, (argv, err)
    for w in words:
        assert w in lines[0], (argv, lines[0], w)
    return lines[0]


SIM = ["simulate", "--ship", "fuji", "--duration", "2"]

#: option values that were internal errors (issue 22) and other wrong kinds: (autopilot,
#: KEY=VALUE, words the message must contain: the option and the accepted form)
BAD_OPTIONS = [
    ("lqr-observer", "poles=[-0.3,", ("poles", "list of numbers")),
    ("lqr-observer", "poles=abc", ("poles", "list of numbers")),
    ("lqr-observer", "poles=[-0.3", ("poles", "list of numbers")),
    ("lqr-observer", "poles=[]", ("poles", "list of numbers")),
    ("lqr-observer", 'poles=["a"]', ("poles", "list of numbers")),
    ("lqr-observer", "poles=[-0.3,NaN]", ("poles", "list of numbers")),
    ("lqr-observer", "order=1.5", ("order", "integer")),
    ("lqr-observer", "order=true", ("order", "integer")),
    ("lqr-observer", "poles=[0.5]", ("poles",)),          # a design refusal, also one line
    ("pid", "wn=fast", ("wn", "finite number")),
    ("pid", "wn=[0.1]", ("wn", "finite number")),
    ("pid", "wn=true", ("wn", "finite number")),
    ("pid", "wn=Infinity", ("wn", "finite number")),
    ("pid", "zeta={}", ("zeta", "finite number")),
    ("pid", "schedule=maybe", ("schedule", "true or false")),
    ("pid", "ref=3", ("ref",)),
    ("lqr", "integral=2", ("integral", "true or false")),
    ("lqr", "rho=x", ("rho", "finite number")),
    ("lqr", "q_int=[1]", ("q_int", "finite number")),
    ("lqr", "trials=5", ("trials", "file name")),
    ("lqg", "sigma_w_deg=x", ("sigma_w_deg", "finite number")),
    ("lqg", "wave_filter=sometimes", ("wave_filter", "true or false")),
    ("state-feedback", "W=abc", ("W", "list of numbers")),
    ("state-feedback", "W=[1]", ("W",)),
    ("adaptive", "K_1_s=fast", ("K_1_s", "finite number")),
    ("adaptive", "law=3", ("law", "word")),
    ("kb", "identify=perhaps", ("identify", "true or false")),
    ("kb", "n_pr_lf=x", ("n_pr_lf", "integer")),
    ("kb-hybrid", "dither_deg=[1]", ("dither_deg", "finite number")),
    ("fl-adaptive", "theta0=abc", ("theta0", "list of numbers")),
    ("pid", "=3", ("KEY=VALUE",)),
    ("pid", "wn", ("KEY=VALUE",)),
]


@pytest.mark.parametrize("ap,opt,words", BAD_OPTIONS, ids=[f"{a}:{o}" for a, o, _ in BAD_OPTIONS])
def test_bad_option_value_is_one_line_exit_2(ap, opt, words, capsys) -> None:
    assert_refused(SIM + ["--autopilot", ap, "--option", opt], capsys, *words)


def test_option_kinds_convert_what_the_command_line_hands_over() -> None:
    # --option hands text over when JSON does not parse: "true" and "3" are still accepted
    assert check_options("pid", {"schedule": "true", "wn": 3}) == {"schedule": True, "wn": 3.0}
    assert check_options("lqr-observer", {"poles": -0.4, "order": 1.0}) == \
        {"poles": [-0.4], "order": 1}
    assert check_options("kb", {"identify": "no", "ref": {"omega": 1}}) == \
        {"identify": False, "ref": {"omega": 1}}
    # the same key has the kind of its autopilot: adaptive's identify is a word
    assert check_options("adaptive", {"identify": "always"}) == {"identify": "always"}
    obj = object()
    assert check_options("lqr", {"turn": obj})["turn"] is obj      # objects from code pass
    with pytest.raises(ConfigError, match="option identify = 'always'"):
        check_options("kb", {"identify": "always"})


#: options of every family with one kind, and the autopilots that take them (cheap to build;
#: the kb family builds a knowledge base in seconds, so its values are checked without a run)
_CHEAP = ("pid", "lqr", "lqr-observer", "lqg", "adaptive")
_KEYS = sorted(set(COMMON) | set(ADAPTIVE))
_NASTY = st.sampled_from(["", "[", "]", "[-0.3,", "{", "abc", "nan", "NaN", "Infinity",
                          "-Infinity", "1e400", "-1e400", "true", "null", "[[1]]", "[]",
                          '"x"', "0", "-1", "1e-300", "[1,2,3,4,5,6]", "[-0.5,-0.3]", "0.5",
                          "2", "-0.2", "1e9", "measured", "model", "always"])


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(ap=st.sampled_from(_CHEAP), key=st.sampled_from(_KEYS),
       value=st.one_of(_NASTY, st.text(max_size=8)))
def test_any_option_value_is_a_result_or_one_line_error(ap, key, value, capsys) -> None:
    rc, err = run(SIM + ["--autopilot", ap, "--option", f"{key}={value}"], capsys)
    assert rc in (0, 2), (ap, key, value, rc, err)
    assert "Traceback" not in err and "internal error" not in err, err
    if rc == 2:
        errors = [ln for ln in err.splitlines() if ln.startswith("error: ")]
        assert len(errors) == 1, err


@settings(max_examples=80, deadline=None, derandomize=True)
@given(key=st.sampled_from(sorted(KB)), value=st.one_of(
    _NASTY, st.text(max_size=6), st.integers(), st.floats(), st.lists(st.floats(), max_size=3)))
def test_kb_family_values_are_checked_or_converted(key, value) -> None:
    try:
        out = check_options("kb", {key: value})
    except ConfigError as e:
        assert str(e).startswith(f"autopilot 'kb' option {key} = ") and "accepted" in str(e)
        return
    kind = KB[key]
    v = out[key]
    assert {"number": isinstance(v, float), "integer": isinstance(v, int),
            "bool": isinstance(v, bool), "text": isinstance(v, str),
            "numbers": isinstance(v, list), "bool-or-table": isinstance(v, (bool, dict))}[kind]


def _typed_flags() -> list[tuple[list[str], str]]:
    """Every sub-command's flag that takes a checked value (a type function or choices)."""
    out = []

    def walk(p: argparse.ArgumentParser, prefix: list[str]) -> None:
        for a in p._actions:
            if isinstance(a, argparse._SubParsersAction):
                for name, sp in a.choices.items():
                    walk(sp, prefix + [name])
            elif a.option_strings and (a.type is not None or a.choices) and a.nargs is None:
                out.append((prefix, a.option_strings[-1]))
    walk(build_parser(), [])
    return out


_GARBAGE = ["abc", "nan", "-inf", "1e400", "", "[", "-1e300,", "1,2,3,4,5"]


def test_every_typed_flag_refuses_garbage_on_one_line(capsys) -> None:
    """Parsing only (no command runs): each checked flag of each sub-command, given values no
    flag accepts, exits 2 with one line naming the flag."""
    flags = _typed_flags()
    assert len(flags) >= 60
    parser = build_parser()
    for prefix, flag in flags:
        for bad in _GARBAGE:
            try:
                parser.parse_args(prefix + [flag, bad])
            except SystemExit as e:
                err = capsys.readouterr().err
                assert e.code == 2 and err.count("\n") == 1 and err.startswith("error: "), \
                    (prefix, flag, bad, err)
                assert flag in err or "invalid choice" in err, (prefix, flag, bad, err)
                continue
            capsys.readouterr()
            # accepted: only a string flag (a file, a name, an address) may take these
            act = next(a for a in _parser_of(prefix)._actions if flag in a.option_strings)
            assert act.type is None or act.type is str, (prefix, flag, bad)


def _parser_of(prefix: list[str]) -> argparse.ArgumentParser:
    p = build_parser()
    for name in prefix:
        sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
        p = sub.choices[name]
    return p


def test_linear_course_unstable_ship_refuses_steady_turn_manoeuvres(capsys) -> None:
    """The tanker (Nomoto 2, T1 < 0) has no steady turn: the spiral overflowed after 17.6 s
    and the pull-out printed 905 deg/s.  Both are refused at once, saying why."""
    for kind in ("spiral", "pull-out"):
        assert_refused(["maneuver", kind, "--ship", "tanker"], capsys,
                       "course-unstable", "no steady turn")


def test_a_diverging_run_is_an_error_not_an_overflow(capsys) -> None:
    """Any run whose heading leaves the floats (here a user ship, course-unstable and linear,
    held at 30 deg rudder) stops with one line, not OverflowError in the compass wrap."""
    from coursekeeper.autopilots.base import OpenLoop
    from coursekeeper.engine import Scenario, simulate
    from coursekeeper.errors import DivergedError
    from coursekeeper.models import get_ship
    from coursekeeper.models.nomoto import Nomoto1
    fuji = get_ship("fuji1")
    ship = Nomoto1("u", K=-0.5, T=-2.0, L_m=100.0, U0=8.0, steering=fuji.steering)
    with pytest.raises(DivergedError, match="no longer finite"):
        simulate(ship, OpenLoop.constant(0.5, 0.1), Scenario(duration=4000.0, dt=0.1))


def test_the_set_course_is_drawn_on_the_headings_branch() -> None:
    """A heading unwrapped to -5 deg and a set course logged as 355 deg are one line in the
    figure (issue 22: the route's set course was drawn 360 deg above the heading)."""
    import numpy as np

    from coursekeeper.plots import on_branch
    from coursekeeper.units import DEG
    psi = np.array([10.0, -5.0, -30.0, 365.0, 725.0]) * DEG
    psi_set = np.array([10.0, 355.0, 330.0, 4.0, 0.0]) * DEG
    assert np.allclose(on_branch(psi, psi_set) / DEG, [10.0, -5.0, -30.0, 364.0, 720.0])


def test_a_design_failure_on_user_options_is_a_config_error_naming_them() -> None:
    """What only the design finds (here a factory's ValueError) is one line naming the options
    given, never an internal error."""
    from coursekeeper.autopilots.registry import _checked
    from coursekeeper.models import get_ship

    def factory(ship, o):
        raise ValueError("singular matrix")

    with pytest.raises(ConfigError, match=r"autopilot 'x' with wn = 2.0 on ship 'fuji': "
                                          "singular matrix"):
        _checked("x", factory)(get_ship("fuji"), {"wn": 2.0, "dt": 0.1})
    with pytest.raises(ConfigError, match="^named$"):   # the library's own errors pass as they are
        _checked("x", lambda s, o: (_ for _ in ()).throw(ConfigError("named")))(None, {})


def test_an_open_loop_rudder_on_a_route_is_refused(capsys) -> None:
    """It ran open loop (xte RMS 934.6 m) without a word."""
    assert_refused(["simulate", "--ship", "mariner", "--route", "examples/route.rtz",
                    "--rudder", "10"], capsys, "--route", "open-loop")


def test_runs_that_cannot_show_anything_say_so(capsys, tmp_path) -> None:
    """docs/scheduling.md's run gave all metrics 0 silently: nothing moved the ship, and the
    frigate's speed (hence its scheduled gains) cannot change in simulate."""
    argv = ["simulate", "--ship", "frigate", "--autopilot", "lqr", "--rho", "1", "--integral",
            "--option", "schedule=true", "--duration", "60"]
    rc, err = run(argv, capsys)
    assert rc == 0 and "nothing moved the ship" in err and "stays at its design speed" in err
    rc, err = run(argv + ["--course-change", "10"], capsys)
    assert rc == 0 and "nothing moved" not in err and "stays at its design speed" in err
    # started at another speed, the frigate's speed moves (back to its design speed): no warning
    (tmp_path / "slow.toml").write_text('[ship]\nname = "frigate"\n[scenario]\nu0_kn = 12\n')
    rc, err = run(argv + ["--course-change", "10", "--config", str(tmp_path / "slow.toml")],
                  capsys)
    assert rc == 0 and err == ""
    # FUJI slows in turns (Lee's speed loss, K2 = 2): its schedule moves, no warning
    rc, err = run(["simulate", "--ship", "fuji", "--autopilot", "lqr", "--option",
                   "schedule=true", "--course-change", "10", "--duration", "60"], capsys)
    assert rc == 0 and err == ""
