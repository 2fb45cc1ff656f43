"""Section 7's figures (drake_pinch.figures.section7) draw the runs' own series on readable
grids, and the Meshcat view reads out each tip's friction-cone margin."""

import numpy as np
import pytest


@pytest.mark.slow  # one 1.5 s prototype run
def test_fig22_of_six_cases_is_a_grid_of_the_true_joint_speeds(case):
    from drake_pinch.figures.section7 import figure_joint_speeds

    r = case("proto-cube", backend="prototype", duration=1.5)
    # Fig. 22 of six cases is a 2 x 3 grid with one legend, not a strip.
    fig = figure_joint_speeds([r] * 6, "Fig. 22")
    w, h = fig.get_size_inches()
    assert len(fig.axes) == 6 and w / h < 2.0 and len(fig.legends) == 1
    # each panel: the six true joint speeds of the run (joints 2-4 of both fingers)
    for ax in fig.axes:
        lines = ax.get_lines()
        for k in range(6):
            np.testing.assert_array_equal(lines[k].get_ydata(), r.finger_state[:, 6 + k])


@pytest.mark.slow  # 0.3 s of the prototype with Meshcat
def test_meshcat_reads_out_each_tips_cone_margin():
    from drake_pinch.scenario import load_scenario, scenario_variant
    from drake_pinch.sim import build_diagram, make_simulator
    from drake_pinch.visualize import CONE_READOUTS, start_meshcat

    s = scenario_variant(load_scenario("proto-cube"), {"simulation.progress": False})
    meshcat = start_meshcat()
    pd = build_diagram(s, meshcat=meshcat, log=False)
    sim, ctx, _ = make_simulator(pd, s)
    sim.AdvanceTo(0.3)
    pd.diagram.ForcedPublish(ctx)
    port = pd.ports.contact_cone
    cone = port.Eval(port.get_system().GetMyContextFromRoot(ctx))
    for i in (1, 2):
        assert meshcat.HasPath(f"/drake/pinch/cone/tip{i}/bar/unit")
        margin = cone[5 * (i - 1) + 3]
        assert 0 < margin < 1  # held, inside the cone
        assert meshcat.GetSliderValue(CONE_READOUTS[i - 1]) == pytest.approx(margin, abs=1e-3)
