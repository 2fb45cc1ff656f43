"""The γ_s sources: Drake TrajectorySources that follow the scenario's γ_s(t)."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource

from drake_pinch.gamma import gamma_at, gamma_trajectory
from drake_pinch.scenario import Gamma


def _simulate_source(g, duration):
    b = DiagramBuilder()
    src = b.AddSystem(TrajectorySource(gamma_trajectory(g, duration)))
    log = LogVectorOutput(src.get_output_port(), b, 1e-3)
    d = b.Build()
    sim = Simulator(d)
    sim.AdvanceTo(duration)
    data = log.FindLog(sim.get_context())
    return data.sample_times(), data.data()[0]


def test_paper_transition_source():
    """γ_s = 90° until t = 2 s, then (π/2) e^{-10 (t - 2)} (the paper's 90° → 0°)."""
    t, g = _simulate_source(Gamma(kind="transition"), 5.0)
    expected = np.where(t < 2.0, np.pi / 2, np.pi / 2 * np.exp(-10 * (t - 2.0)))
    np.testing.assert_allclose(g, expected, atol=1e-9)
    assert g[np.searchsorted(t, 2.5)] == pytest.approx(np.pi / 2 * np.exp(-5), rel=1e-6)
    assert abs(g[-1]) < np.radians(0.01)


def test_general_transition_and_constant_sources():
    g = Gamma(kind="transition", from_deg=45.0, to_deg=90.0, t0=0.5, rate=4.0)
    t, v = _simulate_source(g, 3.0)
    np.testing.assert_allclose(v, [gamma_at(g, x) for x in t], atol=1e-9)
    t, v = _simulate_source(Gamma(kind="constant", gamma_deg=-30.0), 1.0)
    np.testing.assert_allclose(v, np.radians(-30.0))
