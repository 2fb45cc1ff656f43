"""The rolling backend (the paper's model, eq. 1-10) against Sections 4-5 of the paper.

Three simulations are run once each (Python LeafSystems are not garbage-collected in pydrake
1.51, so diagrams are built sparingly) and shared by the tests:
    parallel_eq:  parallel object, contacts 1 mm above / below the COM, 6.5 s (settles ~4.9 s);
    halfdisk_eq:  half-disk, same contact heights, 8 s (settles ~6.4 s);
    halfdisk_asym: half-disk, the scenario's default ±4 mm heights, 1 s (large rolling motion).
All use γ_s = 90° constant, the paper's k, ξ, f_d, k_v and the integrator of configure_simulator.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from drake_pinch.backends import Sources
from drake_pinch.backends.lyapunov import ENERGY_FIELDS
from drake_pinch.backends.rolling import RollingBackend, RollingPinchPlant
from drake_pinch.controller import PinchController
from drake_pinch.fingers.kinematics import finger_models
from drake_pinch.initial import solve_initial_state
from drake_pinch.scenario import Scenario

V, W_INTEGRAL, RESIDUAL, BALANCE = (ENERGY_FIELDS.index(n) for n in
                                    ("V", "W_integral", "residual", "V_plus_W_integral"))

CASES = {
    # name: (shape, contact heights (m), duration (s))
    "parallel_eq": ("parallel", [0.001, -0.001], 6.5),
    "halfdisk_eq": ("halfdisk", [0.001, -0.001], 8.0),
    "halfdisk_asym": ("halfdisk", [0.004, -0.004], 1.0),
}


def _scenario(shape: str, heights) -> Scenario:
    s = Scenario()
    s.simulation.backend = "rolling"
    s.object.shape = shape
    s.initial.contact_heights = list(heights)
    return s


def _initial_pose(s: Scenario):
    """Fingers at rest, each tip pressing its side with initial.force (k Δx² on a face)."""
    init = solve_initial_state(s, RollingPinchPlant(s).static_normal_forces,
                               math.sqrt(s.initial.force / s.tips.stiffness))
    return init.q, init.object_pose


def _build(s: Scenario, log_period: float):
    builder = DiagramBuilder()
    backend = RollingBackend(s)
    ports = backend.add_to(builder)
    ctrl = builder.AddSystem(PinchController(finger_models(s), s.tips.radius, s.controller.k_v))
    gamma = builder.AddSystem(ConstantVectorSource([math.radians(s.controller.gamma.gamma_deg)]))
    f_d = builder.AddSystem(ConstantVectorSource([s.controller.f_d]))
    builder.Connect(ports.finger_state, ctrl.GetInputPort("finger_state"))
    builder.Connect(gamma.get_output_port(), ctrl.GetInputPort("gamma_s"))
    builder.Connect(f_d.get_output_port(), ctrl.GetInputPort("f_d"))
    builder.Connect(ctrl.GetOutputPort("torque"), ports.torque_input)
    observed = backend.add_observers(builder, Sources(gamma.get_output_port(),
                                                      f_d.get_output_port()))
    logs = {}
    for name, port in (("finger", ports.finger_state), ("object", ports.object_state),
                       ("contacts", ports.contacts), ("energy", observed["energy"])):
        logs[name] = builder.AddSystem(VectorLogSink(port.size(), log_period))
        builder.Connect(port, logs[name].get_input_port())
    return builder.Build(), backend, logs


@functools.cache
def _run(case: str) -> dict:
    shape, heights, duration = CASES[case]
    s = _scenario(shape, heights)
    diagram, backend, logs = _build(s, log_period=0.01)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    q, x_o = _initial_pose(s)
    backend.set_state(context, q, np.zeros(6), x_o, np.zeros(3))
    assert backend.static_normal_forces(context, q, x_o) == pytest.approx((s.initial.force,) * 2)
    backend.configure_simulator(simulator)
    simulator.AdvanceTo(duration)
    out = {name: log.FindLog(context).data().T for name, log in logs.items()}
    out["t"] = logs["energy"].FindLog(context).sample_times()
    out["scenario"] = s
    return out


# ----------------------------------------------------------------------------------------------
def test_constraint_rates_match_finite_differences():
    """Ȧ_iẋ and Δẋ_i (used in the dynamics) are the derivatives of A_i and Δx_i along ẋ."""
    rng = np.random.default_rng(1)
    for shape in ("parallel", "halfdisk", "disk", "trapezoid"):
        s = _scenario(shape, [0.004, -0.004])
        plant = RollingPinchPlant(s)
        q, x_o = _initial_pose(s)
        x = np.concatenate([q, x_o])
        xd = rng.uniform(-1, 1, 9) * np.r_[[3.0] * 6, 0.05, 0.05, 3.0]

        def evaluate(y, plant=plant, xd=xd):
            return plant._evaluate(list(np.concatenate([y, xd])))

        contacts = evaluate(x).contacts
        h = 1e-6
        rows = [plant.constraint_rows(np.concatenate([x + sgn * h * xd, xd])) for sgn in (1, -1)]
        Adot_fd = (rows[0] - rows[1]) / (2 * h) @ xd
        dx = [np.array([c.dx for c in evaluate(x + sgn * h * xd).contacts]) for sgn in (1, -1)]
        Dxd_fd = (dx[0] - dx[1]) / (2 * h)
        for i, c in enumerate(contacts):
            assert c.adot == pytest.approx(Adot_fd[i], rel=1e-6, abs=1e-9), (shape, i)
            assert c.dxd == pytest.approx(Dxd_fd[i], rel=1e-6, abs=1e-9), (shape, i)


@pytest.mark.parametrize("case", sorted(CASES))
def test_energy_balance(case):
    """V(t) + ∫₀ᵗ W dt = V(0) (eq. 32-33, constant γ_s) and V is non-increasing."""
    en = _run(case)["energy"]
    balance = en[:, BALANCE] - en[0, BALANCE]
    assert np.abs(balance).max() <= 1e-9
    assert np.diff(en[:, V]).max() <= 1e-12
    assert en[-1, W_INTEGRAL] > 1e-3  # the run did dissipate: the balance is not trivial


@pytest.mark.parametrize("case", sorted(CASES))
def test_constraint_residual(case):
    """The rolling constraint Aᵀẋ = 0 holds along the run (Baumgarte-stabilised)."""
    out = _run(case)
    assert out["energy"][:, RESIDUAL].max() <= 1e-8
    assert (out["contacts"][:, [0, 7]] > 0).all()  # both tips press throughout


def _equilibrium_errors(out: dict) -> dict:
    """Section 4 quantities at the last sample."""
    s = out["scenario"]
    r, k, f_d = s.tips.radius, s.tips.stiffness, s.controller.f_d
    gamma_s = math.radians(s.controller.gamma.gamma_deg)
    x, c = out["finger"][-1], out["contacts"][-1]
    f1, f2 = finger_models(s)
    p1, phi1 = f1.tip(x[0:3])
    p2, phi2 = f2.tip(x[3:6])
    f, lam = c[[0, 7]], c[[1, 8]]
    c1, c2 = c[2:4], c[9:11]
    n1, n2 = c[4:6], c[11:13]
    dx = c[[6, 13]]

    def wrap(a):
        return (a + math.pi) % (2 * math.pi) - math.pi

    tt, cc = p2 - p1, c2 - c1
    a1, a2 = math.atan2(n1[1], n1[0]), math.atan2(n2[1], n2[0])
    phi0 = wrap(a2 - a1 - math.pi) / 2
    delta = a1 + phi0
    alpha = wrap(math.atan2(cc[1], cc[0]) - delta)
    phi_f = (alpha + phi0, alpha - phi0)
    beta = [math.asin((r - dx[i]) / r * math.sin(phi0 + (-1) ** i * alpha)) for i in range(2)]
    return {
        "angle_t1t2_c1c2": abs(math.atan2(tt[0] * cc[1] - tt[1] * cc[0], tt @ cc)),
        "force": np.abs(np.hypot(f, lam) - f_d),
        "orientation": np.abs([wrap(phi2 - phi1 - (gamma_s + b)) for b in beta]),
        "deformation": np.abs(dx**2 - f_d * np.cos(phi_f) / k),
        "speed": np.abs(np.concatenate([x[6:], out["object"][-1][3:]])).max(),
    }


@pytest.mark.parametrize("case", ["parallel_eq", "halfdisk_eq"])
def test_equilibrium(case):
    """Section 4: t1t2 ∥ c1c2, f_ci = f_d, φ2 - φ1 = γ_s + β_i (eq. 27-28), eq. (24)."""
    e = _equilibrium_errors(_run(case))
    assert e["speed"] <= 1e-3
    assert math.degrees(e["angle_t1t2_c1c2"]) <= 1e-3
    assert e["force"].max() <= 1e-4
    assert np.degrees(e["orientation"]).max() <= 1e-3
    assert e["deformation"].max() <= 1e-9


def test_plant_terms_and_monitor():
    """The plant's energy_terms hold K = ½ ẋᵀ M_s ẋ and Δẋ_i; the plant reads no controller
    parameter (its only input is the torque); the monitor's W is k_v |q̇|² + ξ Σ Δẋ_i²."""
    from drake_pinch.backends.lyapunov import LyapunovMonitor

    s = _scenario("halfdisk", [0.004, -0.004])
    plant = RollingPinchPlant(s)
    assert [plant.get_input_port(i).get_name() for i in range(plant.num_input_ports())] == [
        "torque"]
    q, x_o = _initial_pose(s)
    rng = np.random.default_rng(5)
    v = rng.uniform(-1, 1, 9) * np.r_[[3.0] * 6, 0.05, 0.05, 3.0]
    x = np.concatenate([q, x_o, v])
    kin, dxd1, dxd2, resid, tips = plant.energy_terms(x)
    assert tips == 0.0  # E_tips of a state without it
    assert kin == pytest.approx(0.5 * v @ plant.mass_matrix(x) @ v, rel=1e-12)
    G = plant.constraint_rows(x)
    assert resid == pytest.approx(np.abs(G @ v).max(), rel=1e-12)
    ev = plant._evaluate(list(x))
    assert (dxd1, dxd2) == (ev.contacts[0].dxd, ev.contacts[1].dxd)
    finger_state = x[np.r_[0:6, 9:15]]
    e = LyapunovMonitor(s).energy(finger_state, np.zeros(14), [kin, dxd1, dxd2, resid, 0.25],
                                  0.5, 0.0, s.controller.f_d)
    assert e[ENERGY_FIELDS.index("W_integral")] == 0.75  # ∫ k_v |q̇|² dt + E_tips
    W = s.controller.k_v * (v[:6] @ v[:6]) + s.tips.damping * (dxd1**2 + dxd2**2)
    assert e[ENERGY_FIELDS.index("W")] == pytest.approx(W, rel=1e-12)
