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
