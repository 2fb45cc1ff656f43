"""backends.drawing: the SceneGraph a backend that is not a MultibodyPlant draws through."""

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from drake_pinch.backends.rolling import RollingPinchPlant
from drake_pinch.fingers.kinematics import finger_models
from drake_pinch.initial import pose_for_depths
from drake_pinch.scenario import load_scenario, scenario_variant
from drake_pinch.sim import build_diagram


def test_drawing_adds_no_state_and_poses_the_sdformat_bodies():
    s = scenario_variant(load_scenario("paper-trapezoid"), simulation__backend="rolling",
                         simulation__progress=False)
    alone = DiagramBuilder()
    alone.AddSystem(RollingPinchPlant(s))
    n_plant = alone.Build().CreateDefaultContext().num_continuous_states()
    pd = build_diagram(s)
    context = pd.diagram.CreateDefaultContext()
    # The geometry-only plant is not a system of the diagram: the state is the rolling plant's
    # and the Lyapunov monitor's (its one integral, ∫k_v|q̇|² dt).
    assert context.num_continuous_states() == n_plant + 1 == 20
    assert not any(isinstance(sys, MultibodyPlant) for sys in pd.diagram.GetSystems())
    assert context.num_discrete_state_groups() == 0
    sg = pd.ports.scene_graph
    assert sg is not None and pd.ports.plant is None
    q, xo = pose_for_depths(s, [0.003, 0.002])
    pd.backend.set_state(context, q, np.zeros(6), xo, np.zeros(3))
    query = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(context))
    inspector = query.inspector()
    tips = {}
    for gid in inspector.GetAllGeometryIds():
        name = inspector.GetName(gid)
        if name.endswith("::tip"):  # the tips' collision spheres (models/fingers/finger.sdf)
            tips[name.split("::")[0]] = query.GetPoseInWorld(gid).translation()
    assert sorted(tips) == ["finger1", "finger2"], sorted(tips)
    for i, finger in enumerate(finger_models(s)):
        tip = finger.tip(q[3 * i: 3 * i + 3])[0]
        # Poses are computed in floating point from the same joint angles: 1e-12 m.
        np.testing.assert_allclose(tips[f"finger{i + 1}"], [tip[0], tip[1], 0.0], atol=1e-12)
    obj = [g for g in inspector.GetAllGeometryIds()
           if inspector.GetName(g).startswith("object::")][0]
    X = query.GetPoseInWorld(obj)
    np.testing.assert_allclose(X.translation(), [xo[0], xo[1], 0.0], atol=1e-12)
    np.testing.assert_allclose(X.rotation().ToRollPitchYaw().yaw_angle(), xo[2], atol=1e-12)
