"""Acceptance on the hydroelastic backend (default settings, values at t = 5 s): the equilibrium
manifold of Section 4 — t1t2 ∥ c1c2, f_ci = f_d, φ2 - φ1 = γ_s + β_i (eq. 27-28) — reached from
the paper's non-equilibrium start, and kept through the γ_s transition."""

import numpy as np
import pytest

from drake_pinch.metrics import series, summarize

pytestmark = pytest.mark.slow  # 5 s hydroelastic runs


def _check(result, angle_tol_deg, parallel_tol_deg, force_tol=0.02, speed_tol=1e-3):
    assert result.status == "ok", result.status_message
    assert result.t[-1] == pytest.approx(5.0, abs=0.01)
    ser = series(result)
    f_d = result.scenario.controller.f_d
    np.testing.assert_array_less(np.abs(ser.f_c[-1] - f_d), force_tol)
    assert abs(np.degrees(ser.parallelism[-1])) <= parallel_tol_deg
    np.testing.assert_array_less(np.abs(np.degrees(ser.residual27[-1])), angle_tol_deg)
    assert np.max(np.abs(ser.qdot[-1])) <= speed_tol
    # The start is not an equilibrium: the interaction line starts tilted (α(0) ≠ 0).
    assert abs(np.degrees(ser.alpha[1])) > 5.0
    return ser


@pytest.mark.parametrize("gamma_deg", [0.0, 45.0, 90.0])
def test_parallel_object_reaches_the_equilibrium(case, gamma_deg):
    r = case("paper-parallel", gamma_deg=gamma_deg)
    ser = _check(r, angle_tol_deg=0.2, parallel_tol_deg=0.1)
    # Parallel faces (φ0 = 0): φ2 - φ1 → γ_s itself (Remark 3).
    assert np.degrees(ser.rel[-1]) == pytest.approx(gamma_deg, abs=0.2)
    summary = summarize(r)
    assert summary["equilibrium_ok"], summary["equilibrium"]


def test_parallel_object_transition_keeps_the_grasp(case):
    r = case("paper-parallel", transition=True)
    ser = _check(r, angle_tol_deg=0.2, parallel_tol_deg=0.1)
    assert np.degrees(r.gamma[-1]) == pytest.approx(0.0, abs=1e-6)
    assert np.degrees(r.gamma[np.searchsorted(r.t, 1.9)]) == pytest.approx(90.0)
    # The tips stayed pressed on their faces all along, and the force angles stayed bounded.
    assert np.all(ser.dx[1:] > 0.5e-3)
    fa = summarize(r)["max_force_angle_deg"]
    assert np.isfinite(fa) and fa < 45.0


@pytest.mark.parametrize("preset", ["paper-trapezoid", "paper-halfdisk"])
def test_non_parallel_objects_at_45_deg(case, preset):
    r = case(preset, gamma_deg=45.0)
    ser = _check(r, angle_tol_deg=0.3, parallel_tol_deg=0.3)
    assert abs(np.degrees(ser.phi0[-1])) > 5.0  # the faces really are not parallel


def test_halfdisk_transition_keeps_the_grasp(case):
    """Grasp kept and forces at f_d after 90° → 0°. The angle relations are held to 1° (measured:
    0.58°), not the 0.3° of the other cases: Section 4 assumes a concentrated contact force at
    r - Δx from the tip centre (assumption iii), while the hydroelastic patch spans ~40° of the
    arc; its tangential force then acts on the tip with a lever 4 % shorter than r - Δx
    (6.95 mm against 7.24 mm, from the plant's contact wrench), a torque deficit of ≈ 0.35° of
    φ (README, "Known deviation"). The residual shrinks with the patch (0.40° at E = 1 MPa)."""
    r = case("paper-halfdisk", transition=True)
    ser = _check(r, angle_tol_deg=1.0, parallel_tol_deg=0.5)
    assert np.all(ser.dx[1:] > 0.5e-3)
    assert np.isfinite(summarize(r)["max_force_angle_deg"])


def test_user_polygon_object(tmp_path):
    """A convex polygon given in YAML runs through the same pipeline (generated SDFormat and
    prism mesh): its vertical faces are held like the parallel object's."""
    from drake_pinch.scenario import load_scenario
    from drake_pinch.sim import simulate

    path = tmp_path / "hexagon.yaml"
    path.write_text(
        "name: hexagon\n"
        "object:\n  shape: polygon\n  mass: 0.03\n"
        "  vertices: [[0.0, -0.02], [0.012, -0.012], [0.012, 0.012], [0.0, 0.02],\n"
        "             [-0.012, 0.012], [-0.012, -0.012]]\n"
        "controller: {gamma: {kind: constant, gamma_deg: 45}}\n"
        "simulation: {duration: 3.0, progress: false}\n")
    r = simulate(load_scenario(path))
    assert r.status == "ok", r.status_message
    ser = series(r)
    np.testing.assert_array_less(np.abs(ser.f_c[-1] - 4.0), 0.02)
    assert abs(np.degrees(ser.parallelism[-1])) <= 0.1
    np.testing.assert_array_less(np.abs(np.degrees(ser.residual27[-1])), 0.2)
    assert summarize(r)["equilibrium_ok"]
