"""CLI contract of `coursekeeper kb build` and `coursekeeper reproduce borkowski --quick`."""
import json

import pytest

from coursekeeper.cli import main
from coursekeeper.kb.region import KnowledgeBase

SMALL = "dr_deg_s=0.05,de_deg=0.5,e_max_deg=20,ddelta_deg=5,e0_deg=1,r0_deg_s=0.1"


def test_kb_build_from_ship_json(tmp_path, capsys):
    out = tmp_path / "kb.npz"
    assert main(["kb", "build", "--ship", "mariner", "--grid", SMALL, "--out", str(out),
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d) >= {"nodes", "k_max", "finite_fraction", "build_s"}
    kb = KnowledgeBase.load(out)
    assert d["nodes"] == kb.region.size and d["k_max"] == kb.k_max and 0 < d["finite_fraction"] <= 1


def test_kb_build_from_log(tmp_path, capsys):
    from coursekeeper.kb.trial import trial_log
    from coursekeeper.models import get_ship
    from coursekeeper.steering import SteeringGear
    ship = get_ship("mariner")
    log = trial_log(ship, SteeringGear.of(ship), duration=600.0).to_npz(tmp_path / "trial.npz")
    out = tmp_path / "kb.npz"
    assert main(["kb", "build", "--ship", "mariner", "--grid", SMALL, "--from-log", str(log),
                 "--out", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["log_bins"] > 0 and d["finite_fraction"] > 0.3


def test_kb_build_errors_are_one_line(tmp_path, capsys):
    assert main(["kb", "build", "--ship", "mariner", "--grid", "bogus=1", "--out",
                 str(tmp_path / "x.npz")]) == 2
    assert capsys.readouterr().err.startswith("error: --grid key 'bogus'")


@pytest.mark.slow
def test_reproduce_borkowski_quick(tmp_path, capsys):
    assert main(["reproduce", "borkowski", "--out", str(tmp_path), "--quick"]) == 0
    err = capsys.readouterr().err.splitlines()     # progress: one whole line per stage
    assert [ln.split("]")[0] for ln in err[:-1]] == [f"reproduce borkowski: [{i}/3"
                                                      for i in (1, 2, 3)]
    assert err[-1].startswith("reproduce borkowski: done in ")
    res = json.loads((tmp_path / "results.json").read_text())
    assert (tmp_path / "fig3.png").stat().st_size > 10000
    assert "Mariner" in (tmp_path / "report.md").read_text()
    assert len(res["alterations"]) == 2
    for a in res["alterations"]:
        for who in ("fl", "hybrid"):
            assert set(a["settling_s"][who]) == {"1deg", "0.5deg"}
        assert a["improvement_pct"]["1deg"] > 0
