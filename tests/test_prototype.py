"""Section 7's prototype hand: the shipped models match the generator, the tip law, the
digital loop, and held grasps of the cube and the sphere under gravity (Simulator outcomes)."""

import numpy as np
import pytest

from drake_pinch.backends.proto_models import (
    finger_sdf,
    object_sdf,
    prototype_sources,
    shipped_files,
    tip_vtk,
)
from drake_pinch.metrics import summarize
from drake_pinch.scenario import ScenarioError, load_scenario, parse_scenario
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


def test_digital_parts_quantise_difference_and_saturate():
    """The sampler's numbers: whole counts of 0.0167°, the filtered backward difference of a
    ramp converges to its slope, the saturation clips at the limit."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import LogVectorOutput, TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    from drake_pinch.digital import EncoderSampler, quantise

    res = np.radians(0.0167)
    q = quantise(np.array([0.0, 1.4 * res, -2.6 * res]), res)
    np.testing.assert_allclose(q / res, [0, 1, -3])
    builder = DiagramBuilder()
    slope = 0.3  # rad/s
    x0 = np.r_[np.zeros(6), np.full(6, slope)]
    x1 = np.r_[np.full(6, slope), np.full(6, slope)]
    src = builder.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(
        [0.0, 1.0], np.stack([x0, x1], axis=1))))
    enc = builder.AddSystem(EncoderSampler(1e-3, 0.0167, True, 50.0))
    builder.Connect(src.get_output_port(), enc.get_input_port())
    log = LogVectorOutput(enc.get_output_port(), builder, 1e-3)
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(0.5)
    data = log.FindLog(sim.get_context()).data()
    assert np.allclose(data[:6, -1] / res, np.round(data[:6, -1] / res))  # whole counts
    v = data[6:, -50:]
    # One count is 0.29 rad/s of raw difference; the 50 Hz filter's mean is the slope.
    assert abs(v.mean() - slope) < 0.01 and np.max(np.abs(v - slope)) < 0.15

    from pydrake.systems.primitives import ConstantVectorSource

    from drake_pinch.digital import add_digital_loop

    s = load_scenario("proto-cube")
    builder = DiagramBuilder()
    state = builder.AddSystem(ConstantVectorSource(np.zeros(12)))
    torque = builder.AddSystem(ConstantVectorSource([5.0, -5.0, 0.1, -0.1, 2.0, 0.0]))
    _, applied = add_digital_loop(builder, s, state.get_output_port(), torque.get_output_port())
    log = LogVectorOutput(applied, builder, 1e-3)
    sim = Simulator(builder.Build())
    sim.AdvanceTo(0.01)
    u = log.FindLog(sim.get_context()).data()[:, -1]
    np.testing.assert_allclose(u, [1.388, -1.388, 0.1, -0.1, 1.388, 0.0])  # 0.257 N m x 5.4


def test_sampled_controller_on_the_planar_plant_reaches_section_4():
    """1 kHz zero-order hold (and 0.0167° encoders) on the planar hydroelastic backend: the
    Section 4 equilibrium is still reached, within the backend's own tolerances."""
    from drake_pinch.sim import simulate

    s = load_scenario("paper-parallel")
    s.simulation.plant.time_step, s.simulation.duration, s.simulation.progress = 1e-3, 3.0, False
    s.digital.sample_period = 1e-3
    r = simulate(s)
    assert r.status == "ok"
    rep = summarize(r)["equilibrium"]
    bad = {k: v["residual"] for k, v in rep.items() if not v["ok"]}
    assert not bad, bad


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
    from drake_pinch.metrics import hold_report

    r = _proto_run(preset, gamma_deg, 5.0)
    h = hold_report(r)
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


def test_meshcat_draws_the_3d_hand_and_puts_the_overlays_in_the_grasp_plane():
    from drake_pinch.visualize import start_meshcat

    s = load_scenario("proto-sphere")
    meshcat = start_meshcat()
    pd = build_diagram(s, meshcat=meshcat, log=False)
    sim, ctx, _ = make_simulator(pd, s)
    pd.diagram.ForcedPublish(ctx)
    for path in ("/drake/visualizer/finger1/finger/link3", "/drake/visualizer/finger2/finger/base",
                 "/drake/visualizer/object/object", "/drake/pinch/lines/t1t2"):
        assert meshcat.HasPath(path), path
    assert pd.ports.plane_pose is not None


def test_case_scenarios_of_the_ablation_switch_what_they_name():
    from drake_pinch.reproduce.section7 import case_scenario

    full = case_scenario("sphere", 45.0, 90.0)
    assert full.controller.gamma.kind == "transition" and full.hand.gravity
    assert full.digital.sample_period == 1e-3 and full.digital.torque_limit > 0
    both = case_scenario("cube", 90.0, variant="no_gravity_ideal_loop")
    assert not both.hand.gravity and both.digital.sample_period == 0
    assert not both.digital.velocity_estimate and both.digital.encoder_resolution_deg == 0
    assert both.initial.relative_orientation_deg == 100.0 and both.name.startswith("cube-90")


def test_tip_slip_is_the_tangential_sliding_distance():
    """Fingers at rest and the object sliding 2 mm/s along the contact tangent for 1 s: 2 mm
    of slip at each tip; the object at rest: none."""
    from drake_pinch.hold import tip_slip
    from drake_pinch.result import Result

    s = load_scenario("proto-cube")
    t = np.linspace(0.0, 1.0, 101)
    N = len(t)
    X = np.zeros((N, 12))
    O = np.zeros((N, 6))
    O[:, 4] = 0.002  # ẏ_o: along both faces' tangents (normals ±x)
    C = np.zeros((N, 14))
    for i, nx in enumerate((1.0, -1.0)):
        C[:, 7 * i: 7 * i + 7] = [1.0, 0.0, 0.02 * (i * 2 - 1), 0.1, nx, 0.0, 1e-3]
    r = Result(scenario=s, t=t, finger_state=X, object_state=O, torque=np.zeros((N, 6)),
               gamma=np.zeros(N), contacts=C, f_d=np.full(N, s.controller.f_d))
    np.testing.assert_allclose(tip_slip(r, 0), [0.002, 0.002], rtol=1e-9)
    O[:, 4] = 0.0
    np.testing.assert_allclose(tip_slip(r, 0), [0.0, 0.0], atol=1e-15)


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
