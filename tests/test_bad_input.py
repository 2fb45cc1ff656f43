"""Bad input: one readable message naming the field and what is allowed, exit code 2, no
traceback. A run that loses the grasp stops with status grasp_lost, exit 3, data kept."""

import json
import subprocess
import sys

import numpy as np
import pytest

from drake_pinch.cli import main
from drake_pinch.result import Result


def _run(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err
    return code, err


@pytest.mark.parametrize("yaml_text, expected", [
    ("object: {shape: banana}", "object.shape 'banana' is unknown; allowed: parallel"),
    ("tips: {radius: -0.01}", "tips.radius must be a positive number"),
    ("object: {mass: 0}", "object.mass must be a positive number"),
    ("controller: {f_d: 0}", "controller.f_d must be a positive number"),
    ("controller: {k_v: -0.005}", "controller.k_v must be a positive number"),
    ("simulation: {duration: 0}", "simulation.duration must be a positive number"),
    ("controller: {gamma: {gamma_deg: 200}}", "controller.gamma.gamma_deg must lie in (-180, 180)"),
    ("controller: {gamma: {gamma_deg: -120}}", "puts φ(0) outside (-180°, 180°)"),
    ("tips: {radiuss: 0.01}", "unknown field 'tips.radiuss'; allowed here:"),
    ("object: [1, 2", "is not valid YAML"),
    ("simulation: {backend: mujoco}", "simulation.backend 'mujoco' is unknown"),
    ("initial: {object_position: [0.01, 0.3]}", "unreachable start pose for finger 1"),
    ("fingers: {lengths: [0.04, 0.03]}", "fingers.lengths must have 3 entries"),
    ("object: {shape: polygon, vertices: [[0, 0], [0, 0.02], [0.02, 0]]}",
     "object.vertices: vertex 1 makes the polygon non-convex or clockwise"),
    ("object: {shape: polygon, vertices: [[0, 0, 1], [0.02, 0], [0, 0.02]]}",
     "object.vertices[0] must be [x, y]"),
])
def test_bad_scenario_files(tmp_path, capsys, yaml_text, expected):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml_text + "\n")
    code, err = _run(capsys, ["run", str(path), "--duration", "0.01", "--out",
                              str(tmp_path / "out"), "--no-progress"])
    assert code == 2
    assert expected in err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) <= 2


@pytest.mark.parametrize("argv, expected", [
    (["run", "no-such-preset"], "neither a preset (paper-disk, paper-halfdisk"),
    (["run", "missing.yaml"], "scenario file 'missing.yaml' does not exist"),
    (["run", "paper-parallel", "--duration", "-1"], "simulation.duration must be a positive"),
    (["run", "paper-parallel", "--gamma-deg", "180"], "controller.gamma.gamma_deg must lie"),
])
def test_bad_command_lines(tmp_path, capsys, argv, expected):
    code, err = _run(capsys, argv + ["--out", str(tmp_path / "o"), "--no-progress"])
    assert code == 2
    assert expected in err


def test_phi0_of_95_deg_at_gamma_0_runs(tmp_path, capsys):
    """The paper's own γ_s = 0 case starts at φ(0) = 95°, beyond the ±90° of Section 5's text:
    it must be accepted (V is positive definite on (-180°, 180°))."""
    code, _ = _run(capsys, ["run", "paper-parallel", "--gamma-deg", "0", "--duration", "0.02",
                            "--out", str(tmp_path / "o"), "--no-progress"])
    assert code == 0


def test_lost_grasp_stops_with_status_and_keeps_the_data(tmp_path, capsys):
    """With μ = 0.05 the trapezoid's faces (φ0 ≈ 12.5°, outside a 2.9° friction cone) cannot
    hold: the object is squeezed out; the run stops, exit 3, and the data up to then is kept."""
    path = tmp_path / "slippery.yaml"
    path.write_text("name: slippery\nobject: {shape: trapezoid}\ntips: {friction: 0.05}\n")
    out = tmp_path / "out"
    code, err = _run(capsys, ["run", str(path), "--duration", "3", "--out", str(out),
                              "--no-progress"])
    assert code == 3
    assert "lost contact" in err and "Traceback" not in err
    def no_nan(token):
        raise AssertionError(f"summary.json holds {token}: not strict JSON")

    summary = json.loads((out / "summary.json").read_text(), parse_constant=no_nan)
    assert summary["status"] == "grasp_lost"
    assert 0 < summary["status_time"] < 3.0
    r = Result.load(out)
    assert r.status == "grasp_lost"
    assert r.t[-1] >= summary["status_time"]
    assert len(r.t) > 10 and np.all(np.isfinite(r.finger_state))
    assert (out / "quicklook.png").stat().st_size > 10_000


def test_short_transition_run_and_summary_of_a_folder_without_summary_json(tmp_path, capsys):
    """A run that ends before the transition's t0 = 2 s; `summary` recomputes a lost json."""
    out = tmp_path / "short"
    code, err = _run(capsys, ["run", "paper-parallel", "--transition", "--duration", "0.05",
                              "--out", str(out), "--no-progress"])
    assert code == 0, err
    r = Result.load(out)
    np.testing.assert_allclose(r.gamma, np.pi / 2)
    (out / "summary.json").unlink()
    assert main(["summary", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["status"] == "ok" and printed["duration"] == pytest.approx(r.t[-1])


def test_debug_flag_after_the_subcommand(tmp_path, capsys):
    code, err = _run(capsys, ["run", "no-such-preset", "--debug"])
    assert code == 2 and "neither a preset" in err


def test_no_traceback_from_the_installed_command(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("object:\n  radius: -1\n")
    p = subprocess.run([sys.executable, "-m", "drake_pinch.cli", "run", str(bad)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert p.stderr.strip() == ("drake-pinch: error: object.radius must be a positive number, "
                                "got -1.0")
