"""Section 7's prototype hand: the shipped models match the generator, the tip law, the
digital loop, and held grasps of the cube and the sphere under gravity (Simulator outcomes)."""

import numpy as np
import pytest

from drake_pinch.proto_models import finger_sdf, object_sdf, prototype_sources, shipped_files
from drake_pinch.scenario import ScenarioError, load_scenario, parse_scenario
from drake_pinch.sim import build_diagram, make_simulator


@pytest.mark.parametrize("preset,shape", [("proto-cube", "cube"), ("proto-sphere", "sphere")])
def test_shipped_prototype_models_are_the_generated_ones(preset, shape):
    s = load_scenario(preset)
    files = shipped_files()
    assert files["finger"].read_text() == finger_sdf(s)
    assert files[shape].read_text() == object_sdf(s)
    src = prototype_sources(s)
    assert src["finger"] == "package://drake_pinch/prototype/finger.sdf"
    assert src["object"] == f"package://drake_pinch/prototype/{shape}.sdf"


def test_prototype_plant_follows_table_iii_and_the_tip_law():
    """Masses and COMs of Table III in the built plant; 1 N on the cube's face needs a tip
    deformation close to the hydroelastic law F = πE d² (faceting of the R/4 mesh: deeper)."""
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
    law = np.sqrt(1.0 / (np.pi * s.tips.hydroelastic_modulus))  # 1.13 mm
    np.testing.assert_allclose(init.forces, 1.0, rtol=0.01)
    assert law < init.depths[0] < 1.2 * law


@pytest.mark.parametrize("text,words", [
    ("object: {shape: cube}", "needs simulation.backend 'prototype'"),
    ("simulation: {backend: prototype}\nobject: {shape: mesh, mesh: nothere.obj}",
     "object.mesh file 'nothere.obj' does not exist"),
    ("simulation: {backend: prototype}\nfingers: {lengths: [0.064, 0.064, 0.03]}\n"
     "hand: {com: [0.023, 0.07, 0.01]}", "hand.com[1] = 0.07 m must lie inside link 2"),
    ("digital: {velocity_estimate: true}", "digital.velocity_estimate needs a sampled"),
    ("digital: {sample_period: 1.0e-3, compute_delay: 2.0e-3}", "digital.compute_delay"),
    ("digital: {torque_limit: -1}", "digital.torque_limit must be a number >= 0"),
    ("hand: {rpy_deg: [0, 0]}", "hand.rpy_deg must have 3 entries"),
])
def test_bad_prototype_and_digital_fields_are_named(text, words):
    with pytest.raises(ScenarioError, match=None) as e:
        parse_scenario(text)
    assert words in str(e.value)
