"""drake_pinch.backends.proto_models: the SDFormat of Section 7's prototype hand and its objects."""

import numpy as np
import pytest

from drake_pinch.backends.proto_models import (
    finger_sdf,
    object_sdf,
    prototype_sources,
    shipped_files,
    tip_vtk,
)
from drake_pinch.scenario import load_scenario
from drake_pinch.sim import build_diagram, make_simulator


@pytest.mark.parametrize("preset,shape", [("proto-cube", "cube"), ("proto-sphere", "sphere")])
def test_shipped_prototype_models_are_the_generated_ones(preset, shape):
    s = load_scenario(preset)
    files = shipped_files()
    assert files["finger"].read_text() == finger_sdf(s)
    assert files["tip"].read_text() == tip_vtk(s)
    assert files[shape].read_text() == object_sdf(s)
    src = prototype_sources(s)
    assert src["finger"] == "package://drake_pinch/prototype/finger.sdf"
    assert src["object"] == f"package://drake_pinch/prototype/{shape}.sdf"


def test_prototype_plant_follows_table_iii_and_the_tip_law():
    """Masses and COMs of Table III in the built plant; 1 N on the cube's face needs the tip
    deformation of the hydroelastic law F = πE d² (1 - 2d/3R) (the ring mesh has the sphere's
    volume: within 3 %; Drake's own R/4 sphere needed 9 % more)."""
    s = load_scenario("proto-cube")
    s.initial.force, s.initial.contact_heights = 1.0, [0.0, 0.0]
    pd = build_diagram(s, log=False)
    plant = pd.ports.plant
    for j, (m, c) in enumerate(zip(s.fingers.masses, s.hand.com), start=1):
        body = plant.GetBodyByName(f"link{j}", plant.GetModelInstanceByName("finger1::finger"))
        assert body.default_mass() == pytest.approx(m)
        np.testing.assert_allclose(body.default_com(), [0.0, c, 0.0])
    assert plant.num_actuated_dofs() == 8 and plant.num_velocities() == 8 + 6
    sim, ctx, init = make_simulator(pd, s)
    E, R = s.tips.hydroelastic_modulus, s.tips.radius
    d = np.sqrt(1.0 / (np.pi * E))  # 1.13 mm; then the (1 - 2d/3R) term by fixed point
    for _ in range(20):
        d = np.sqrt(1.0 / (np.pi * E * (1 - 2 * d / (3 * R))))  # 1.16 mm
    np.testing.assert_allclose(init.forces, 1.0, rtol=0.01)
    np.testing.assert_allclose(init.depths, d, rtol=0.03)
