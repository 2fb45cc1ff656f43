"""drake_pinch.digital: the digital loop (sampling, encoders, velocity estimate, saturation)."""

import numpy as np

from drake_pinch.metrics import summarize
from drake_pinch.scenario import load_scenario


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
