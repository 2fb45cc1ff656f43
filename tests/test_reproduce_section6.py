"""`drake-pinch reproduce` on the rolling backend (the curved object's cases, which feed
Figs. 5-16): every figure and both tables are written, from real runs."""

import csv

import pytest

from drake_pinch.backends import backend_class
from drake_pinch.cli import main

pytestmark = pytest.mark.slow  # two rolling runs of 36-52 s


def test_reproduce_writes_the_figures_and_tables(tmp_path, capsys, monkeypatch):
    from drake_pinch.result import Result

    loads = []  # Result.load calls in this process (the cases run in spawned workers)
    original = Result.load
    monkeypatch.setattr(Result, "load", staticmethod(lambda d: loads.append(d) or original(d)))
    out = tmp_path / "repro"
    code = main(["reproduce", "--backend", "rolling", "--out", str(out), "--jobs", "2",
                 "--only", "halfdisk-gamma0-rolling", "halfdisk-transition-rolling"])
    err = capsys.readouterr().err
    assert code == 0, err
    # The figures and tables load each case once (the tables read summary.json alone).
    assert sorted(p.name for p in loads) == ["halfdisk-gamma0-rolling",
                                             "halfdisk-transition-rolling"]
    for stem in ("fig02_configurations_rolling", "fig03_ellipses_rolling", "fig04_alpha",
                 "fig05_velocities", "fig06_errors", "fig07_lines", "fig08_grasping_force",
                 "fig09_angles", "fig10_force_angles", "fig11_deformation",
                 "fig12_transition_configurations", "fig13_velocities", "fig14_errors",
                 "fig15_force_angles", "fig16_angles"):
        assert (out / f"{stem}.png").stat().st_size > 10_000, stem
    rows = list(csv.DictReader(open(out / "summary.csv")))
    assert {r["case"] for r in rows} == {"halfdisk-gamma0", "halfdisk-transition"}
    for r in rows:
        assert r["status"] == "ok"
        # The paper's model: contact forces at f_d = 4 N at the end of the runs.
        assert abs(float(r["f_c1 [N]"]) - 4.0) < 1e-3
        # Each case runs until settled (or to the cap), and says why when it did not.
        assert (r["verdict"] == "reached") == (r["why not settled"] == "")
        assert float(r["ended at [s]"]) <= backend_class("rolling").section6["duration"] + 1e-9
    by_case = {r["case"]: r for r in rows}
    # γ_s = 0°: in tolerance from ~18.5 s, then the half-disk still rolls (τ ≈ 3 s) until it
    # turns by less than 1e-3° in 10 s: settled and stopped at ~36 s, before the cap.
    g0 = by_case["halfdisk-gamma0"]
    assert g0["verdict"] == "reached", g0["why not settled"]
    assert 15.0 < float(g0["settling time [s]"]) < 25.0 < float(g0["ended at [s]"]) < 40.0
    assert "1 of 2 cases settled" in err or "2 of 2 cases settled" in err
    assert "| halfdisk-gamma0 | rolling | ok |" in (out / "summary.md").read_text()
