"""tips.model "deformable": the prototype's silicone tips as Drake FEM bodies fixed to link 3
(DeformableModel, SAP), their contact forces through the observer, and a held cube."""

import numpy as np
import pytest
from pydrake.multibody.tree import default_model_instance

from drake_pinch.hold import hold_report
from drake_pinch.metrics import summarize
from drake_pinch.reproduce.section7 import case_scenario
from drake_pinch.scenario import validate
from drake_pinch.sim import build_diagram, simulate


def _deformable(obj, gamma, duration):
    s = case_scenario(obj, gamma, variant="deformable_tips", duration=duration)
    assert s.tips.model == "deformable"
    return validate(s)


def test_deformable_tips_are_fem_bodies_fixed_to_link_3():
    """Two FEM spheres of r = 15 mm at the 10 mm hint (129 vertices each), no rigid tip
    geometry left on link 3, one fixed constraint per tip."""
    s = _deformable("cube", 0.0, 0.1)
    pd = build_diagram(s, log=False)
    plant = pd.ports.plant
    dm = plant.deformable_model()
    assert dm.num_bodies() == 2
    for inst in ("finger1::finger", "finger2::finger"):
        link3 = plant.GetBodyByName("link3", plant.GetModelInstanceByName(inst))
        assert plant.GetCollisionGeometriesForBody(link3) == []
    ids = dm.GetBodyIds(default_model_instance())
    for body_id in ids:
        p = dm.GetReferencePositions(body_id).reshape(-1, 3)
        assert len(p) == 129
        np.testing.assert_allclose(np.max(np.linalg.norm(p, axis=1)), 0.015, rtol=1e-9)
        assert dm.HasConstraint(body_id)


def test_deformable_contact_forces_reach_the_observer():
    """0.3 s of the cube at γ_s = 0: both tips press with ~f_d (the controller's target, 1 N)
    through ContactResults' deformable contact info, along the inward normal, and the tips'
    forces on the object carry its weight out of the grasp plane (contacts_3d; measured within
    0.01 %)."""
    s = _deformable("cube", 0.0, 0.3)
    r = simulate(s)
    assert r.status == "ok"
    late = r.t >= 0.2
    f = r.contacts[late][:, [0, 7]]
    assert np.all(f > 0.9) and np.all(f < 1.1)  # from 0.5 N at the start towards f_d
    F = r.extras["contacts_3d"][-1]
    Fz = F[8] + F[17]  # both tips' force on the object along world z (the plane horizontal)
    m = s.object.mass
    assert Fz == pytest.approx(m * 9.81, rel=0.02)  # the object at rest: its weight


@pytest.mark.slow
def test_deformable_tips_hold_the_cube_for_4_s():
    """The acceptance: FEM tips hold the cube for 4 s under gravity with the full digital
    loop, each contact force within 5 % of f_d at the end, the object not dropping."""
    s = _deformable("cube", 0.0, 4.0)
    r = simulate(s)
    h = hold_report(r, summarize(r))
    assert r.status == "ok" and r.t[-1] == pytest.approx(4.0, abs=2e-3)
    f_end = r.contacts[r.t >= 3.9][:, [0, 7]].mean(axis=0)
    np.testing.assert_allclose(f_end, s.controller.f_d, rtol=0.05)
    assert h["min_normal_force_after_0.1s"] > 0.5
    assert abs(h["object_drop"]) < 5e-3
