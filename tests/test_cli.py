"""`drake-pinch run`, `summary` and `list` end to end (bad input: test_bad_input.py)."""

import json

import pytest

from drake_pinch import metrics
from drake_pinch.cli import main
from drake_pinch.result import Result, file_sha256
from drake_pinch.scenario import preset_names


def test_run_writes_result_summary_and_quicklook_and_summary_reads_them(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", "paper-parallel", "--gamma-deg", "30", "--duration", "0.3",
                 "--no-progress", "--out", str(out)])
    stdout = capsys.readouterr().out
    assert code == 0, stdout
    assert sorted(p.name for p in out.iterdir()) == ["quicklook.png", "result.npz",
                                                     "summary.json"]
    r = Result.load(out)
    assert r.status == "ok" and r.t[-1] == pytest.approx(0.3, abs=0.01)
    assert r.scenario.controller.gamma.gamma_deg == 30.0
    summary = json.loads((out / "summary.json").read_text())
    # summary.json is the summary of the saved time series (nothing else feeds it), paired
    # with that result.npz by its hash.
    assert summary.pop(metrics.HASH_KEY) == file_sha256(out / "result.npz")
    recomputed = json.loads(json.dumps(metrics.summarize(r)))
    assert summary == recomputed
    report = metrics.format_report(summary)
    assert report in stdout and stdout.startswith("Equilibrium at t = 0.300 s (hydroelastic)")
    # `summary` prints the same report, and the same JSON.
    assert main(["summary", str(out)]) == 0
    assert capsys.readouterr().out.strip() == report
    assert main(["summary", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == summary


def test_list_names_every_preset(capsys):
    assert main(["list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [ln.split()[0] for ln in lines] == preset_names()
    assert "paper-halfdisk" in preset_names() and len(lines) >= 4
