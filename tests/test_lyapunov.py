"""drake_pinch.backends.lyapunov: the Lyapunov function of eq. (32)-(33) as a Drake system.

V is checked term by term against the fingers' forward kinematics (fingers.kinematics, the
numpy model, not the compiled chain the monitor calls), and the monitor's one state against
a Simulator integrating the damping power of a constant joint speed."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_pinch.backends import CONTACT_FIELDS, CONTACT_SIZE
from drake_pinch.backends.lyapunov import ENERGY_FIELDS, PLANT_TERMS, LyapunovMonitor
from drake_pinch.fingers.kinematics import finger_models
from drake_pinch.scenario import load_scenario

FIELD = {n: i for i, n in enumerate(ENERGY_FIELDS)}
DX = CONTACT_FIELDS.index("dx")


def _contacts(dx1, dx2):
    c = np.zeros(2 * CONTACT_SIZE)
    c[DX], c[CONTACT_SIZE + DX] = dx1, dx2
    return c


@pytest.mark.parametrize("dx", [(1.2e-3, 0.8e-3), (1.2e-3, -0.5e-3)],
                         ids=["both touch", "tip 2 off"])
def test_V_and_W_are_eq_32_and_33_of_the_state(dx):
    """V = K + f_d |p_t1 − p_t2| + f_d r (1 − cos(φ2 − φ1 − γ_s)) + Σ k Δx_i³/3 over the tips
    that touch (Δx_i > 0), W = k_v |q̇|² + ξ Σ Δẋ_i², at a random state and set-points."""
    s = load_scenario("paper-parallel")
    rng = np.random.default_rng(7)
    q = rng.uniform(-1.2, 1.2, 6)
    qd = rng.uniform(-2.0, 2.0, 6)
    K, dxd1, dxd2, resid, E_tips = 3.1e-3, 0.02, -0.01, 1e-12, 0.04
    gamma_s, f_d, integral = math.radians(25.0), 3.3, 0.125
    e = LyapunovMonitor(s).energy(np.r_[q, qd], _contacts(*dx), [K, dxd1, dxd2, resid, E_tips],
                                  integral, gamma_s, f_d)
    f1, f2 = finger_models(s)
    (p1, phi1), (p2, phi2) = f1.tip(q[:3]), f2.tip(q[3:])
    r, k, xi, k_v = s.tips.radius, s.tips.stiffness, s.tips.damping, s.controller.k_v
    grip = f_d * np.linalg.norm(p1 - p2)
    orient = f_d * r * (1 - math.cos(phi2 - phi1 - gamma_s))
    tips = sum(k * d**3 / 3 for d in dx if d > 0)
    V = K + grip + orient + tips
    W = k_v * qd @ qd + xi * (dxd1**2 + dxd2**2)
    assert e[FIELD["grip"]] == pytest.approx(grip, rel=1e-12)
    assert e[FIELD["orientation"]] == pytest.approx(orient, rel=1e-12)
    assert e[FIELD["tips"]] == pytest.approx(tips, rel=1e-12)
    assert e[FIELD["V"]] == pytest.approx(V, rel=1e-12)
    assert e[FIELD["W"]] == pytest.approx(W, rel=1e-12)
    assert e[FIELD["W_integral"]] == integral + E_tips
    assert e[FIELD["V_plus_W_integral"]] == pytest.approx(V + integral + E_tips, rel=1e-12)


def test_the_potential_is_least_at_the_relative_orientation_gamma_s():
    """At fixed tip positions the orientation term f_d r (1 − cos(φ − γ_s)) is zero at
    φ2 − φ1 = γ_s and grows both ways (the manifold's φ2 − φ1 = β + γ_s comes from the grip
    term's pull on a tilted contact line, eq. 27)."""
    s = load_scenario("paper-parallel")
    m = LyapunovMonitor(s)
    q = np.array([0.3, -0.6, -0.2, -0.3, 0.6, 0.2])
    phi = q[3:].sum() - q[:3].sum()
    terms = [0.0] * len(PLANT_TERMS)
    for gamma_s, zero in ((phi, True), (phi + 0.1, False), (phi - 0.1, False)):
        o = m.energy(np.r_[q, np.zeros(6)], _contacts(0, 0), terms, 0.0, gamma_s, 4.0)
        assert (o[FIELD["orientation"]] == pytest.approx(0.0, abs=1e-15)) == zero


def test_the_monitor_integrates_the_damping_power():
    """Joints turning at a constant q̇ for 2 s: ∫ k_v |q̇|² dt = 2 k_v |q̇|² (the monitor's
    state, integrated by the Simulator), plus the plant's E_tips from its input."""
    s = load_scenario("paper-parallel")
    builder = DiagramBuilder()
    qd = np.array([0.5, -0.2, 0.1, 0.3, 0.0, -0.4])
    monitor = builder.AddSystem(LyapunovMonitor(s))
    inputs = {"finger_state": np.r_[np.zeros(6), qd], "contacts": _contacts(0, 0),
              "plant_terms": [0.0, 0.0, 0.0, 0.0, 0.01], "gamma_s": [0.0], "f_d": [4.0]}
    for name, value in inputs.items():
        src = builder.AddSystem(ConstantVectorSource(np.asarray(value, float)))
        builder.Connect(src.get_output_port(), monitor.GetInputPort(name))
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(2.0)
    ctx = monitor.GetMyContextFromRoot(sim.get_context())
    e = monitor.GetOutputPort("energy").Eval(ctx)
    expected = 2.0 * s.controller.k_v * qd @ qd
    assert ctx.get_continuous_state_vector()[0] == pytest.approx(expected, rel=1e-9)
    assert e[FIELD["W_integral"]] == pytest.approx(expected + 0.01, rel=1e-9)
    monitor.reset_integral(sim.get_mutable_context())
    assert ctx.get_continuous_state_vector()[0] == 0.0
