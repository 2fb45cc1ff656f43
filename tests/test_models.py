"""The shipped SDFormat files are what the generator makes, with the profiles' inertia; a changed
scenario gets its own generated models."""

import numpy as np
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


@pytest.mark.parametrize("axis, planar", [(None, True), ((0.0, 1.0, 0.0), False)])
def test_tip_mesh_follows_the_force_law(axis, planar, tmp_path):
    """The generated tip meshes (the fingers' planar-ring sphere, and the octahedral hemisphere
    facing the face) pressed by d into a rigid face give F = πE d²(1 - 2d/3R) within 6 %, mean
    within 3 %, over depths 1-3 mm, rolling angles about z and contact heights that put the
    contact on facet vertices, edges and centres (measured: -1.5..+3 % for the rings). Drake's
    own sphere mesh, which the tips used before, is 5-15 % under the law at a 2.5 mm hint."""
    from pydrake.geometry import HydroelasticContactRepresentation
    from pydrake.math import RigidTransform, RotationMatrix
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.systems.framework import DiagramBuilder

    from drake_pinch.models import write_tip_mesh

    R, E, hint = 0.01, 2.5e5, Scenario().tips.resolution_hint
    mesh = write_tip_mesh(tmp_path / "tip.vtk", R, hint, axis, planar=planar)
    sdf = f"""<?xml version="1.0"?><sdf version="1.9"><model name="m">
      <link name="tip"><collision name="c"><geometry><mesh><uri>{mesh.as_uri()}</uri></mesh>
      </geometry><drake:proximity_properties><drake:compliant_hydroelastic/>
      <drake:hydroelastic_modulus>{E}</drake:hydroelastic_modulus>
      </drake:proximity_properties></collision></link>
      <link name="face"><collision name="c"><geometry><box><size>0.02 0.04 0.02</size></box>
      </geometry><drake:proximity_properties><drake:rigid_hydroelastic/>
      </drake:proximity_properties></collision></link>
      <joint name="w" type="fixed"><parent>world</parent><child>face</child></joint>
    </model></sdf>"""
    builder = DiagramBuilder()
    plant, sg = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3,
                                                       contact_model="hydroelastic"), builder)
    Parser(plant).AddModelsFromString(sdf, "sdf")
    plant.Finalize()
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    plant_ctx = plant.GetMyMutableContextFromRoot(ctx)
    errors = []
    for tilt in (-0.6, -0.3, -0.05, 0.0, 0.1, 0.2, 0.5):
        for d in (0.001, 0.002, 0.003):
            for y in (0.0, 0.0007, 0.0013):
                # The face is x = +0.01; the tip's +y (the hemisphere's axis) points at it.
                X = RigidTransform(RotationMatrix.MakeZRotation(np.pi / 2 + tilt),
                                   [0.01 + R - d, y, 0.0])
                plant.SetFreeBodyPose(plant_ctx, plant.GetBodyByName("tip"), X)
                query = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(ctx))
                F = np.zeros(3)
                for s in query.ComputeContactSurfaces(HydroelasticContactRepresentation.kPolygon):
                    e = s.poly_e_MN()
                    for f in range(s.num_faces()):
                        F += s.area(f) * e.EvaluateCartesian(f, s.centroid(f)) * s.face_normal(f)
                law = np.pi * E * d**2 * (1 - 2 * d / (3 * R))
                errors.append(np.linalg.norm(F) / law - 1)
    assert np.max(np.abs(errors)) < 0.06
    assert abs(np.mean(errors)) < 0.03
