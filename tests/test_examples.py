"""The diagram scripts of tools/examples, run as a user runs them (a subprocess each, short
durations through their flags), with assertions on the physics they report."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "tools" / "examples"


def _run(script: str, tmp_path: Path, *flags: str, tag: str = "") -> dict:
    out, js = tmp_path / f"{script}{tag}.png", tmp_path / f"{script}{tag}.json"
    p = subprocess.run([sys.executable, str(EXAMPLES / f"{script}.py"), *flags, "--out", str(out),
                        "--json", str(js)], capture_output=True, text=True, timeout=300,
                       env={**os.environ, "MPLBACKEND": "Agg"}, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    assert out.is_file() and out.stat().st_size > 10_000, "no plot"
    assert f"wrote {out}" in p.stdout
    return json.loads(js.read_text())


@pytest.mark.parametrize("backend", ["hydroelastic", "rolling"])
def test_polygon_contact_forces(tmp_path, backend):
    r = _run("polygon_contact_forces", tmp_path, "--backend", backend, "--duration", "1.5")
    assert r["t"] == pytest.approx(1.5)
    # The chamfered block settles in ~0.5 s (hydroelastic) to f_i = f_d; the rolling plant's
    # ±4 mm start rolls for longer: 2 % there. Tangential forces stay inside the friction cone.
    tol = 0.01 if backend == "hydroelastic" else 0.1
    np.testing.assert_allclose(r["f"], r["f_d"], atol=tol)
    assert all(abs(lam) < f for lam, f in zip(r["lambda"], r["f"]))


def test_sinusoid_gamma_is_followed(tmp_path):
    # γ_s = 20° sin(2π t / 4 s), compared from t = 1.5 s to 5 s (a full swing, -20° to 20°).
    # φ2 - φ1 lags γ_s + β_i by the grasp's time constant τ ≈ 0.1 s (measured: 3.3° deviation
    # ≈ ω A τ); 6° (τ ≈ 0.2 s) fails if γ_s were not followed: the swing is 40°.
    r = _run("sinusoid_gamma", tmp_path, "--duration", "5", "--period", "4",
             "--amplitude-deg", "20", "--settle", "1.5")
    assert r["gamma_swing_deg"] == pytest.approx(40.0, abs=0.1)
    assert r["rel_swing_deg"] == pytest.approx(40.0, abs=4.0)
    assert max(r["max_deviation_deg"]) < 6.0


def test_disturbance_moves_the_grasp_and_it_recovers(tmp_path):
    flags = ("--duration", "2.5", "--start", "1", "--length", "0.1", "--direction-deg", "90")
    pushed = _run("disturbance", tmp_path, *flags, "--force", "0.5", tag="push")
    still = _run("disturbance", tmp_path, *flags, "--force", "0", tag="still")
    # The logged pulse is the commanded one: 0.5 N for 0.1 s (one 4 ms step of slack).
    assert pushed["impulse_Ns"] == pytest.approx(0.05, abs=0.5 * 4e-3)
    assert still["impulse_Ns"] == 0.0
    # The push moves the object along +y (measured +0.7 mm) more than the settling alone does.
    assert pushed["along_m"] - still["along_m"] > 2e-4
    # The grasp held and came back to rest at f_d.
    assert pushed["min_f_after_push"] > 0.5 * pushed["f_d"]
    np.testing.assert_allclose(pushed["f_end"], pushed["f_d"], atol=0.01)
    assert pushed["speed_end"] < 1e-3


def test_disturbance_needs_a_multibody_plant(tmp_path):
    p = subprocess.run([sys.executable, str(EXAMPLES / "disturbance.py"), "--backend", "rolling",
                        "--duration", "0.1"], capture_output=True, text=True, timeout=120,
                       cwd=tmp_path)
    assert p.returncode == 2 and "is not a MultibodyPlant" in p.stderr
    assert "Traceback" not in p.stderr
