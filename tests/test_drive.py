"""The prototype hand's drive train (drake_pinch.drive): rotor inertia reflected through the
gear, Coulomb joint friction that holds against the controller, and the DC motors of Table IV
(stall torque and no-load speed recovered from the derived constants, the voltage logged)."""

import math

import numpy as np
import pytest

from drake_pinch.scenario import ScenarioError, load_scenario, parse_scenario, validate
from drake_pinch.sim import build_diagram, simulate


def _short(s, duration):
    s.simulation.duration, s.simulation.progress = duration, False
    return s


def test_rotor_inertia_is_reflected_by_the_gear_squared():
    """Each of the eight joints' mass-matrix diagonal grows by N² J (5.4² x 1e-6 kg m²) and
    nothing else changes."""
    base = load_scenario("proto-cube")
    geared = load_scenario("proto-cube")
    geared.hand.drive.rotor_inertia = 1.0e-6
    M = []
    for s in (base, geared):
        pd = build_diagram(s, log=False)
        plant = pd.ports.plant
        M.append(plant.CalcMassMatrix(plant.CreateDefaultContext()))
    n = M[0].shape[0]
    fingers = [plant.GetModelInstanceByName(f"finger{i}::finger") for i in (1, 2)]
    joints = [plant.GetJointByName(f"joint{j}", m).velocity_start()
              for m in fingers for j in (1, 2, 3, 4)]
    expected = np.zeros((n, n))
    expected[joints, joints] = 5.4**2 * 1.0e-6
    np.testing.assert_allclose(M[1] - M[0], expected, atol=1e-15)


def test_dc_motor_gives_table_iv_stall_torque_and_no_load_speed():
    """k = 10 V / 9550 rpm and R = 0.389 Ω: at the 10 V limit and rest the joint gets the stall
    torque 0.257 N m x 5.4 = 1.388 N m (Table IV read in mN m); the delivered torque
    N k V/R - N² k² q̇/R vanishes at the no-load speed 9550 rpm / 5.4; a small command is
    delivered as asked (with back-EMF compensation at the measured speed)."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from drake_pinch.drive import DcMotors, back_emf_damping, motor_constants

    s = load_scenario("proto-cube")
    m = s.hand.drive.motor
    m.enabled = True
    k, R = motor_constants(m)
    assert k == pytest.approx(10 / (9550 * 2 * math.pi / 60))
    N = s.hand.gear_ratio
    d_emf = back_emf_damping(s)
    assert d_emf == pytest.approx(N**2 * k**2 / R)

    def run(tau, qd):
        b = DiagramBuilder()
        motors = b.AddSystem(DcMotors(m, N))
        t = b.AddSystem(ConstantVectorSource(np.full(6, tau)))
        x = b.AddSystem(ConstantVectorSource(np.concatenate([np.zeros(6), np.full(6, qd)])))
        b.Connect(t.get_output_port(), motors.GetInputPort("torque"))
        b.Connect(x.get_output_port(), motors.GetInputPort("measured"))
        d = b.Build()
        ctx = d.CreateDefaultContext()
        mc = motors.GetMyContextFromRoot(ctx)
        V = motors.GetOutputPort("voltage").Eval(mc)
        ff = motors.GetOutputPort("torque").Eval(mc)
        return V, ff - d_emf * qd  # the delivered torque at true speed qd

    V, tau = run(100.0, 0.0)  # far above the limit: saturates at 10 V
    np.testing.assert_allclose(V, 10.0)
    np.testing.assert_allclose(tau, 0.257 * 5.4, rtol=2e-3)
    omega0 = 9550 * 2 * math.pi / 60 / N
    m.back_emf_compensation = False
    V, tau = run(100.0, omega0)
    np.testing.assert_allclose(tau, 0.0, atol=1e-9)
    m.back_emf_compensation = True
    V, tau = run(0.1, 2.0)  # 0.1 N m at 2 rad/s: below the limit, delivered as commanded
    np.testing.assert_allclose(tau, 0.1, rtol=1e-12)
    assert np.all(np.abs(V) < 10.0)


def test_coulomb_friction_above_the_shaping_torque_holds_the_start():
    """With 2.7 mN m of Coulomb friction per joint (the no-load friction of a motor of this
    class behind the gear, docs/scenarios.md) the controller's shaping torque cannot move the
    fingers: φ2 - φ1 stays at its start 10° from γ_s while the object stays held (without
    friction the fingers close 5.5° of the 10° in the first 0.5 s)."""
    s = _short(load_scenario("proto-cube"), 0.3)
    s.hand.drive.joint_coulomb = 2.7e-3
    r = simulate(validate(s))
    rel = np.degrees(r.finger_state[:, 3:6].sum(1) - r.finger_state[:, 0:3].sum(1))
    assert r.status == "ok"
    assert abs(rel[-1] - rel[0]) < 0.5
    assert np.all(r.contacts[r.t >= 0.1][:, [0, 7]] > 0.8)


def test_motor_voltage_is_logged_and_stays_well_below_the_limit():
    """Fig. 23: the control input voltage per driven joint, in Result.extras, well below 10 V
    while the cube is held."""
    s = _short(load_scenario("proto-cube"), 0.3)
    s.hand.drive.motor.enabled = True
    r = simulate(validate(s))
    V = r.extras["motor_voltage"]
    assert V.shape == (len(r.t), 6)
    assert r.status == "ok"
    assert 0.1 < np.max(np.abs(V)) < 2.0


@pytest.mark.parametrize("text,words", [
    ("hand: {drive: {joint_coulomb: -1}}", "hand.drive.joint_coulomb must be a number >= 0"),
    ("hand: {drive: {coulomb_speed: 0}}", "hand.drive.coulomb_speed must be a positive"),
    ("hand: {drive: {motor: {armature_resistance: 0}}}",
     "hand.drive.motor.armature_resistance must be a positive"),
    ("tips: {model: fem}", "tips.model 'fem' is not one of hydroelastic, deformable"),
    ("tips: {model: deformable}", "needs simulation.backend 'prototype'"),
])
def test_bad_drive_and_tip_fields_are_named(text, words):
    with pytest.raises(ScenarioError) as e:
        parse_scenario(text)
    assert words in str(e.value)
