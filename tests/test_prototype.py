"""Section 7's prototype hand (drake_pinch.backends.prototype): its field checks, held grasps of
the cube and the sphere under gravity, the Section 4 limit and a user mesh (Simulator outcomes).
The generated models are tested in test_proto_models.py, the digital loop in test_digital.py."""

import numpy as np
import pytest

from drake_pinch.metrics import summarize
from drake_pinch.scenario import ScenarioError, load_scenario, parse_scenario
from drake_pinch.sim import build_diagram, make_simulator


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


def _proto_run(preset, gamma_deg, duration, **sections):
    from drake_pinch.sim import simulate

    s = load_scenario(preset)
    s.controller.gamma.gamma_deg = gamma_deg
    s.initial.relative_orientation_deg = gamma_deg + 10.0
    s.initial.phi1_deg = -(gamma_deg + 10.0) / 2
    s.simulation.duration, s.simulation.progress = duration, False
    for section, values in sections.items():
        for k, v in values.items():
            setattr(getattr(s, section), k, v)
    return simulate(s)


@pytest.mark.parametrize("preset,gamma_deg", [("proto-cube", 0.0), ("proto-sphere", 90.0)])
def test_prototype_holds_the_object_under_gravity(preset, gamma_deg):
    """The presets as they are (gravity, 1 kHz loop, 0.0167° encoders, differenced velocities,
    saturating motors), 5 s from the non-stable start: no contact lost, the object does not
    fall, the joints come to rest, joint 1 stays where its PD holds it."""
    from drake_pinch.hold import hold_report

    r = _proto_run(preset, gamma_deg, 5.0)
    h = hold_report(r, summarize(r))
    assert r.status == "ok", r.status_message
    assert h["min_normal_force_after_0.1s"] > 0.5  # f_d = 1 N; never near losing contact
    # The grasp slides slowly along its equilibrium manifold under gravity (docs/section7.md:
    # 0.4 mm/s, the mean joint speeds at 0.008-0.0097 rad/s, by the report's rest statistic
    # at or just under its 1e-2 bound), it does not fall or run away.
    assert h["object_drift_speed"] < 1e-3  # m/s
    assert abs(h["object_drop"]) < 1e-3  # m, after settling (5 mm is the acceptance bound)
    assert max(h["tip_slip"]) < 1e-3  # m
    # rad/s, the mean over 0.1 s (the encoder jitter aside); 1e-2 is the bound at 10 s
    assert h["end_mean_joint_speed"] < 2e-2
    assert max(abs(q) for q in h["held_joints_deg"]) < 0.5  # joint 1 "stationary"
    # The ring tip mesh is exact only near its equator (z = 0 of link 3, the grasp plane; its
    # bands are 36° = 9 mm wide): the contact centroids stay within 2 mm of the plane.
    from drake_pinch.backends.prototype import plane_pose

    X_PW = plane_pose(r.scenario).inverse()
    c = r.extras["contacts_3d"][r.t >= 0.1]
    for i in (0, 1):
        z = (X_PW.rotation().matrix() @ c[:, 9 * i: 9 * i + 3].T)[2] + X_PW.translation()[2]
        assert np.max(np.abs(z)) < 2e-3, np.max(np.abs(z))
    assert abs(h["orientation_error_deg"]) < 3.0  # "roughly achieved"
    assert h["max_torque"] < r.scenario.digital.torque_limit


def test_prototype_without_gravity_and_digital_loop_is_section_4():
    """Gravity off, continuous control, ideal sensing: the 3-D plant reduces to Section 4's
    world; on the cube t1t2 ∥ c1c2, f_c = f_d and eq. (27) hold within 0.3° (0.02 N)."""
    off = {"sample_period": 0.0, "encoder_resolution_deg": 0.0, "velocity_estimate": False,
           "torque_limit": 0.0}
    r = _proto_run("proto-cube", 0.0, 3.5, hand={"gravity": False}, digital=off)
    assert r.status == "ok", r.status_message
    rep = summarize(r)["equilibrium"]
    bad = {k: v["residual"] for k, v in rep.items() if not v["ok"]}
    assert not bad, bad
    assert rep["t1t2 parallel to c1c2"]["tolerance"] == 0.3
    from drake_pinch.backends.prototype import plane_pose

    z_P = plane_pose(r.scenario).rotation().matrix()[:, 2]
    p = r.extras["object_pose_3d"][:, :3]
    assert np.max(np.abs((p - p[0]) @ z_P)) < 1e-6  # nothing leaves the grasp plane (m)


def test_case_scenarios_of_the_ablation_switch_what_they_name():
    from drake_pinch.reproduce.section7 import case_scenario

    full = case_scenario("sphere", 45.0, 90.0)
    assert full.controller.gamma.kind == "transition" and full.hand.gravity
    assert full.digital.sample_period == 1e-3 and full.digital.torque_limit > 0
    both = case_scenario("cube", 90.0, variant="no_gravity_ideal_loop")
    assert not both.hand.gravity and both.digital.sample_period == 0
    assert not both.digital.velocity_estimate and both.digital.encoder_resolution_deg == 0
    assert both.initial.relative_orientation_deg == 100.0 and both.name.startswith("cube-90")


def test_a_user_obj_mesh_is_grasped():
    """object.shape 'mesh': a convex .obj (here the repo's trapezoid prism) as the free body,
    its section in the grasp plane for the start; both tips press it after 50 ms."""
    from pathlib import Path

    from drake_pinch.models import MODELS_DIR
    from drake_pinch.scenario import validate

    s = load_scenario("proto-cube")
    s.object.shape, s.object.mass = "mesh", 0.004
    s.object.mesh = str(Path(MODELS_DIR) / "objects" / "trapezoid.obj")
    validate(s)
    pd = build_diagram(s, log=False)
    sim, ctx, init = make_simulator(pd, s)
    np.testing.assert_allclose(init.forces, s.initial.force, rtol=0.01)
    sim.AdvanceTo(0.05)
    port = pd.ports.contacts
    c = port.Eval(port.get_system().GetMyContextFromRoot(ctx))
    assert c[0] > 0.3 and c[7] > 0.3 and np.all(np.isfinite(c[[2, 3, 9, 10]]))
    # The observer's 3-D pose (read from the state, in floats) is the plant's: the COM,
    # orientation and COM velocity of the object body.
    plant = pd.ports.plant
    pc = plant.GetMyContextFromRoot(ctx)
    body = pd.backend._obj_body
    X = plant.EvalBodyPoseInWorld(pc, body)
    V = plant.EvalBodySpatialVelocityInWorld(pc, body)
    p_WC = X.multiply(body.default_com())
    v_WC = V.Shift(X.rotation().multiply(body.default_com())).translational()
    pose = pd.ports.object_pose_3d.Eval(port.get_system().GetMyContextFromRoot(ctx))
    np.testing.assert_allclose(pose[:3], p_WC, atol=1e-12)
    q = X.rotation().ToQuaternion().wxyz()
    np.testing.assert_allclose(pose[3:7] * np.sign(pose[3] * q[0]), q, atol=1e-12)
    np.testing.assert_allclose(pose[7:10], V.rotational(), atol=1e-12)
    np.testing.assert_allclose(pose[10:13], v_WC, atol=1e-12)
