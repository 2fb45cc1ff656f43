"""drake_pinch.visualize: the Meshcat scene, its recording, a Result replayed as HTML."""

from drake_pinch.scenario import load_scenario
from drake_pinch.sim import build_diagram, make_simulator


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
