"""drake_pinch.backends.hydroelastic: the SAP plant with hydroelastic tips and its contact
reporter, checked on a Simulator run of the parallel object to rest at γ_s = 0 (the fingers and
the object still to 1e-6 m/s, rad/s within 2 s)."""

import numpy as np
import pytest

from drake_pinch.scenario import load_scenario
from drake_pinch.sim import build_diagram, make_simulator


@pytest.fixture(scope="module")
def at_rest():
    s = load_scenario("paper-parallel")
    s.controller.gamma.gamma_deg = 0.0
    pd = build_diagram(s, log=False)
    sim, ctx, _ = make_simulator(pd, s)
    sim.AdvanceTo(2.0)

    def ev(port):
        return port.Eval(port.get_system().GetMyContextFromRoot(ctx)).copy()

    return s, pd, ctx, ev


def test_at_rest_the_reported_force_is_the_contact_surfaces_pressure_and_f_d(at_rest):
    """The reporter's f_i (Drake's ContactResults of the last SAP step) equal the pressure
    integral over the contact surfaces of the same poses (tip_normal_forces) once nothing
    moves, and both equal f_d (eq. 11's force term balances the contact at rest); the two
    tips' shear λ_i are equal (the object's tangential balance: t_2 = −t_1 on parallel
    faces)."""
    s, pd, ctx, ev = at_rest
    x, o, c = ev(pd.ports.finger_state), ev(pd.ports.object_state), ev(pd.ports.contacts)
    assert np.abs(x[6:]).max() < 1e-6 and np.abs(o[3:]).max() < 1e-6
    f, lam = c[[0, 7]], c[[1, 8]]
    static = pd.backend.static_normal_forces(ctx, x[:6], o[:3])
    np.testing.assert_allclose(f, static, rtol=1e-6)
    np.testing.assert_allclose(f, s.controller.f_d, atol=1e-5)
    assert lam[0] == pytest.approx(lam[1], abs=1e-6) and np.abs(lam).max() < 0.01 * f.min()


def test_at_rest_the_tip_deformation_follows_the_hydroelastic_law(at_rest):
    """Δx_i (the tip centre's depth past the exact face) against F = πE d² (1 − 2d/3R) at
    F = f_d, solved by fixed point: within 3 % (the tip mesh's resolution, as for the 3-D
    hand); the gaps port is the contacts' Δx; each contact centroid lies on its face."""
    s, pd, ctx, ev = at_rest
    c, o = ev(pd.ports.contacts), ev(pd.ports.object_state)
    E, R, F = s.tips.hydroelastic_modulus, s.tips.radius, s.controller.f_d
    d = np.sqrt(F / (np.pi * E))
    for _ in range(50):
        d = np.sqrt(F / (np.pi * E * (1 - 2 * d / (3 * R))))
    np.testing.assert_allclose(c[[6, 13]], d, rtol=0.03)
    np.testing.assert_array_equal(ev(pd.ports.gaps), c[[6, 13]])
    ct, st = np.cos(o[2]), np.sin(o[2])
    for i, side in enumerate((-1, 1)):
        rel = c[7 * i + 2: 7 * i + 4] - o[:2]
        x_local = ct * rel[0] + st * rel[1]  # across the object, in its own frame
        assert x_local == pytest.approx(side * s.object.width / 2, abs=1e-4)


def test_a_tip_out_of_contact_reports_no_force_and_its_gap(at_rest):
    """The object moved 100 mm along its faces, past both tips: f = λ = 0 (after one plant
    step), no centroid, and Δx = r − (distance from the tip centre to the object) < 0."""
    s, pd, ctx, ev = at_rest
    x, o = ev(pd.ports.finger_state), ev(pd.ports.object_state)
    away = o[:3] + [0.0, 0.1, 0.0]
    sim, ctx2, _ = make_simulator(pd, s)
    pd.backend.set_state(ctx2, x[:6], np.zeros(6), away, np.zeros(3))
    sim.AdvanceTo(sim.get_context().get_time() + 2 * s.simulation.plant.time_step)
    port = pd.ports.contacts
    c = port.Eval(port.get_system().GetMyContextFromRoot(ctx2))
    assert np.all(c[[0, 1, 7, 8]] == 0.0) and np.all(np.isnan(c[[2, 3, 9, 10]]))
    assert np.all(c[[6, 13]] < -0.05)  # the tips are ~60-70 mm from the moved object
