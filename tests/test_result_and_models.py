"""Results survive save/load; the shipped SDFormat files are what the generator makes; the
object profiles give the right geometry and inertia."""

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_pinch import profiles
from drake_pinch.models import MODELS_DIR, PACKAGE, model_sources
from drake_pinch.result import Result
from drake_pinch.scenario import ObjectSpec, Scenario


def test_result_save_load_round_trip(case, tmp_path):
    r = case("paper-parallel", gamma_deg=45.0)
    r.save(tmp_path)
    back = Result.load(tmp_path)
    for name in ("t", "finger_state", "object_state", "torque", "gamma", "contacts"):
        np.testing.assert_array_equal(getattr(back, name), getattr(r, name))
    assert back.scenario == r.scenario
    assert back.summary == r.summary
    assert back.status == "ok" and back.initial_forces == r.initial_forces
    for key in ("scenario", "backend", "status", "status_time", "duration", "wall_time_s",
                "real_time_factor", "max_force_angle_deg", "equilibrium", "final"):
        assert key in back.summary
    for key in ("contact_force", "normal_force", "tangential_force", "deformation", "alpha_deg",
                "phi0_deg", "relative_orientation_deg", "gamma_s_deg", "beta_deg",
                "parallelism_deg", "max_joint_speed", "max_object_speed"):
        assert key in back.summary["final"]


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


def test_profile_geometry():
    hd = profiles.half_disk(0.02)
    # Centroid of a half-disk sits 4R/3π from the flat side; I = m(R²/2 - (4R/3π)²).
    lo, hi = hd.extent
    assert -lo[0] == pytest.approx(4 * 0.02 / (3 * np.pi), rel=1e-5)
    assert profiles.moment_of_inertia(hd, 0.04) == pytest.approx(
        0.04 * (0.02**2 / 2 - (4 * 0.02 / (3 * np.pi)) ** 2), rel=1e-5)
    rect = profiles.rectangle(0.02, 0.04)
    assert profiles.moment_of_inertia(rect, 0.04) == pytest.approx(0.04 * 0.002 / 12)
    q = rect.query([0.02, 0.0])
    assert q.distance == pytest.approx(0.01) and np.allclose(q.normal, [1, 0])
    q = hd.query([0.0, 0.0])
    assert q.distance < 0
    trap = profiles.trapezoid(0.02, 0.05, 15, 10)
    P = trap.polygon()
    bottom = P[P[:, 1] < P[:, 1].min() + 1e-9]
    assert np.ptp(bottom[:, 0]) == pytest.approx(0.02)  # the small base is at the bottom
    with pytest.raises(ValueError, match="non-convex or clockwise"):
        profiles.polygon([[0, 0], [0, 1], [1, 0]])


def test_profile_signed_distance_against_brute_force():
    """Sign, distance and normal of Profile.query on random points, vertices included."""
    from matplotlib.path import Path as MplPath

    rng = np.random.default_rng(3)
    for pr in (profiles.trapezoid(0.02, 0.05, 15, 10), profiles.half_disk(0.02),
               profiles.rectangle(0.02, 0.04), profiles.polygon([[0, 0], [0.03, 0.01],
                                                                  [0.01, 0.03]])):
        region = MplPath(pr.polygon(4096))
        for p in rng.uniform(-0.04, 0.04, (1500, 2)):
            q = pr.query(p)
            if abs(q.distance) > 1e-6:
                assert (q.distance < 0) == region.contains_point(p)
            assert np.linalg.norm(p - q.point) == pytest.approx(abs(q.distance), abs=1e-12)
            if q.distance > 0:  # outside: p lies along the outward normal from its nearest point
                np.testing.assert_allclose(q.point + q.distance * q.normal, p, atol=1e-12)


def test_scalar_profile_query_matches_profile_query():
    """The contact reporter's float-arithmetic query gives Profile.query's distance and normal."""
    from drake_pinch.backends.hydroelastic import ScalarProfileQuery

    rng = np.random.default_rng(5)
    for pr in (profiles.trapezoid(0.02, 0.05, 15, 10), profiles.half_disk(0.02),
               profiles.rectangle(0.02, 0.04), profiles.disk(0.02)):
        fast = ScalarProfileQuery(pr)
        for p in rng.uniform(-0.04, 0.04, (1000, 2)):
            q = pr.query(p)
            d, nx, ny = fast(p[0], p[1])
            assert d == pytest.approx(q.distance, abs=1e-14)
            np.testing.assert_allclose([nx, ny], q.normal, atol=1e-14)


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
