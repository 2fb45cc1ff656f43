"""The γ_s sources and the initial-state solver."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource

from drake_pinch.gamma import gamma_at, gamma_trajectory
from drake_pinch.metrics import wrap
from drake_pinch.profiles import profile_for
from drake_pinch.scenario import Gamma, ScenarioError, load_scenario
from drake_pinch.sim import build_diagram, initial_state


def _simulate_source(g, duration):
    b = DiagramBuilder()
    src = b.AddSystem(TrajectorySource(gamma_trajectory(g, duration)))
    log = LogVectorOutput(src.get_output_port(), b, 1e-3)
    d = b.Build()
    sim = Simulator(d)
    sim.AdvanceTo(duration)
    data = log.FindLog(sim.get_context())
    return data.sample_times(), data.data()[0]


def test_paper_transition_source():
    """γ_s = 90° until t = 2 s, then (π/2) e^{-10 (t - 2)} (the paper's 90° → 0°)."""
    t, g = _simulate_source(Gamma(kind="transition"), 5.0)
    expected = np.where(t < 2.0, np.pi / 2, np.pi / 2 * np.exp(-10 * (t - 2.0)))
    np.testing.assert_allclose(g, expected, atol=1e-9)
    assert g[np.searchsorted(t, 2.5)] == pytest.approx(np.pi / 2 * np.exp(-5), rel=1e-6)
    assert abs(g[-1]) < np.radians(0.01)


def test_general_transition_and_constant_sources():
    g = Gamma(kind="transition", from_deg=45.0, to_deg=90.0, t0=0.5, rate=4.0)
    t, v = _simulate_source(g, 3.0)
    np.testing.assert_allclose(v, [gamma_at(g, x) for x in t], atol=1e-9)
    t, v = _simulate_source(Gamma(kind="constant", gamma_deg=-30.0), 1.0)
    np.testing.assert_allclose(v, np.radians(-30.0))


@pytest.mark.parametrize("preset", ["paper-parallel", "paper-trapezoid", "paper-halfdisk",
                                    "paper-disk"])
def test_initial_state_presses_with_the_requested_force(preset):
    s = load_scenario(preset)
    pd = build_diagram(s, log=False)
    context = pd.diagram.CreateDefaultContext()
    init = initial_state(pd, context, s)
    # The achieved force, evaluated anew on the plant's own hydroelastic model.
    F = pd.backend.static_normal_forces(context, init.q, init.object_pose)
    np.testing.assert_allclose(F, s.initial.force, rtol=0.02)
    phi1, phi2 = init.q[:3].sum(), init.q[3:].sum()
    assert np.degrees(phi2 - phi1) == pytest.approx(95.0, abs=1e-9)
    assert init.object_pose[2] == 0.0
    # Each tip touches its own side of the object, at the requested height.
    profile = profile_for(s.object)
    c = pd.ports.contacts.Eval(pd.ports.contacts.get_system().GetMyContextFromRoot(context))
    assert np.all(c[[6, 13]] > 0)  # both tips are pressed in
    n1, n2 = c[4:6], c[11:13]
    assert n1[0] > 0 and n2[0] < 0  # finger 1 pushes rightward, finger 2 leftward
    # The interaction line is tilted: not an equilibrium (α(0) ≠ 0) unless the object is a disk.
    p1 = init.object_pose[:2] + profile.side_point(s.initial.contact_heights[0], -1)
    p2 = init.object_pose[:2] + profile.side_point(s.initial.contact_heights[1], 1)
    ang_n = np.arctan2([n1[1], n2[1]], [n1[0], n2[0]])
    phi0 = wrap(ang_n[1] - ang_n[0] - np.pi) / 2
    alpha = wrap(np.arctan2(*(p2 - p1)[::-1]) - (ang_n[0] + phi0))
    if preset != "paper-disk":
        assert abs(np.degrees(alpha)) > 5.0


def test_unreachable_start_pose_is_a_clear_error():
    s = load_scenario("paper-parallel")
    s.initial.object_position = [0.01, 0.2]
    pd = build_diagram(s, log=False)
    with pytest.raises(ScenarioError, match="unreachable start pose for finger 1"):
        initial_state(pd, pd.diagram.CreateDefaultContext(), s)
