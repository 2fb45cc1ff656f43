"""The shipped SDFormat files are what the generator makes, with the profiles' inertia; a changed
scenario gets its own generated models."""

import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_pinch import profiles
from drake_pinch.models import MODELS_DIR, PACKAGE, model_sources
from drake_pinch.scenario import ObjectSpec, Scenario


@pytest.mark.parametrize("shape", ["parallel", "trapezoid", "halfdisk", "disk"])
def test_presets_load_the_shipped_models(shape):
    s = Scenario()
    s.object = ObjectSpec(shape=shape)
    src = model_sources(s)
    assert src["finger"] == f"package://{PACKAGE}/fingers/finger.sdf"
    assert src["object"] == f"package://{PACKAGE}/objects/{shape}.sdf"
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    parser.package_map().Add(PACKAGE, str(MODELS_DIR))
    parser.AddModels(url=src["object"])
    plant.Finalize()
    body = plant.GetBodyByName("object")
    profile = profiles.profile_for(s.object)
    assert body.default_mass() == pytest.approx(0.04)
    Izz = body.default_rotational_inertia().get_moments()[2]
    assert Izz == pytest.approx(profiles.moment_of_inertia(profile, 0.04), rel=1e-5)


def test_changed_scenario_generates_its_own_models():
    s = Scenario()
    s.tips.hydroelastic_modulus = 1e6
    s.object.mass = 0.1
    src = model_sources(s)
    assert not src["finger"].startswith("package://")
    assert "1e+06" in open(src["finger"]).read()
