"""The controller is eq. (11)-(12): checked against the potential of V (eq. 32) by finite
differences, and shown to read nothing but the fingers' joint state."""

import numpy as np

from drake_pinch.controller import PinchController
from drake_pinch.fingers.kinematics import finger_models
from drake_pinch.scenario import Scenario, load_scenario
from drake_pinch.sim import build_diagram, initial_state

RNG = np.random.default_rng(7)


def _potential(ctrl, x, gamma, f_d):
    """f_d |p_t1 - p_t2| + f_d r (1 - cos φ): the potential part of V in eq. (32)."""
    p1, phi1 = ctrl.fingers[0].tip(x[:3])
    p2, phi2 = ctrl.fingers[1].tip(x[3:6])
    return f_d * np.linalg.norm(p2 - p1) + f_d * ctrl.r * (1 - np.cos(phi2 - phi1 - gamma))


def test_controller_is_minus_gradient_of_the_lyapunov_potential():
    s = Scenario()
    ctrl = PinchController(finger_models(s), s.tips.radius, s.controller.k_v)
    context = ctrl.CreateDefaultContext()
    for _ in range(5):
        ctrl.GetInputPort("f_d").FixValue(context, [s.controller.f_d])
        x = np.concatenate([RNG.uniform(-1, 1, 6), RNG.uniform(-2, 2, 6)])
        gamma = RNG.uniform(-1.5, 1.5)
        ctrl.GetInputPort("finger_state").FixValue(context, x)
        ctrl.GetInputPort("gamma_s").FixValue(context, [gamma])
        u = ctrl.GetOutputPort("torque").Eval(context)
        u_spring = ctrl.GetOutputPort("torque_without_damping").Eval(context)
        grad = np.zeros(6)
        h = 1e-7
        for k in range(6):
            dx = np.zeros(12)
            dx[k] = h
            grad[k] = (_potential(ctrl, x + dx, gamma, s.controller.f_d)
                       - _potential(ctrl, x - dx, gamma, s.controller.f_d)) / (2 * h)
        np.testing.assert_allclose(u_spring, -grad, atol=1e-7)
        np.testing.assert_allclose(u - u_spring, -s.controller.k_v * x[6:], atol=1e-15)
        # The torques scale with the f_d input.
        ctrl.GetInputPort("f_d").FixValue(context, [s.controller.f_d / 2])
        np.testing.assert_allclose(
            ctrl.GetOutputPort("torque_without_damping").Eval(context), u_spring / 2, atol=1e-12)
        context = ctrl.CreateDefaultContext()


def test_controller_reads_no_object_or_contact_data():
    """Moving the object (and so every contact) leaves the controller's torque unchanged."""
    s = load_scenario("paper-parallel")
    pd = build_diagram(s, log=False)
    context = pd.diagram.CreateDefaultContext()
    init = initial_state(pd, context, s)
    ctrl_ctx = pd.controller.GetMyContextFromRoot(context)
    u0 = pd.controller.GetOutputPort("torque").Eval(ctrl_ctx).copy()
    contacts0 = pd.ports.contacts.Eval(
        pd.ports.contacts.get_system().GetMyContextFromRoot(context)).copy()
    pd.backend.set_state(context, init.q, np.zeros(6), init.object_pose + [0.003, 0.01, 0.4],
                         np.array([0.1, -0.2, 3.0]))
    contacts1 = pd.ports.contacts.Eval(
        pd.ports.contacts.get_system().GetMyContextFromRoot(context))
    u1 = pd.controller.GetOutputPort("torque").Eval(ctrl_ctx)
    assert np.abs(contacts1[6] - contacts0[6]) > 1e-4  # the contact did change
    np.testing.assert_array_equal(u0, u1)
    ports = [pd.controller.get_input_port(i).get_name()
             for i in range(pd.controller.num_input_ports())]
    assert ports == ["finger_state", "gamma_s", "f_d"]
