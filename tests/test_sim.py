"""simulate() with a run's own γ_s and f_d sources and its own systems (drake_pinch.sim).

The controller's set-points reach everything through the source ports: the report's relations
(f_c = f_d, eq. 24 and 27 read the logged f_d and γ_s), the settle rule (its look-ahead of γ_s is
the source's, Sources.gamma_ahead) and the Lyapunov monitor (V and W of eq. 32-33 with the
source's f_d and γ_s). A run whose sources differ from its scenario's shows it: every one of
them would fail against the scenario's numbers.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_pinch import metrics
from drake_pinch.backends import backend_class
from drake_pinch.scenario import load_scenario, scenario_variant
from drake_pinch.settle import SETTLED
from drake_pinch.sim import simulate

#: The user's sources: f_d = 3 N (the scenario's: 4 N); γ_s = 45° held until HOLD_END, then a
#: ramp to 0° by RAMP_END, held (the scenario's: 0° throughout).
USER_FD = 3.0
HOLD_END, RAMP_END = 3.0, 3.5
CAP = 7.0


def _scenario(**changes):
    return scenario_variant(load_scenario("paper-disk"), {
        "simulation.backend": "rolling", "simulation.duration": CAP,
        "simulation.progress": False, "simulation.simulator.integration_scheme": "auto",
        "controller.gamma.kind": "constant", "controller.gamma.gamma_deg": 0.0,
        "simulation.settle.enabled": True, **changes})


def _sources():
    g = np.radians([45.0, 45.0, 0.0, 0.0])
    gamma = TrajectorySource(PiecewisePolynomial.FirstOrderHold(
        [0.0, HOLD_END, RAMP_END, CAP + 20.0], g[None, :]))
    return gamma, ConstantVectorSource([USER_FD])


@pytest.fixture(scope="module")
def user_run():
    s = _scenario()
    assert s.controller.f_d == 4.0  # the scenario's own, which the run must not read
    gamma, fd = _sources()
    return simulate(s, gamma_source=gamma, fd_source=fd, observer=metrics.Settler.for_run(s))


@pytest.mark.slow
def test_the_report_reads_the_users_f_d(user_run):
    """f_c = f_d (Section 4) holds against the user's 3 N to the rolling model's 1e-4 N, and
    so does eq. (24) (Δx² = f_d cos φ_f / k); against the scenario's 4 N it would fail by 1 N."""
    r = user_run
    np.testing.assert_array_equal(r.f_d, USER_FD)
    sm = metrics.summarize(r)
    tol = backend_class("rolling").tolerances["force_N"]
    for name, rel in sm["equilibrium"].items():
        assert rel["ok"], (name, rel)
    fc = np.array(sm["final"]["contact_force"])
    assert np.abs(fc - USER_FD).max() <= tol
    assert np.abs(fc - r.scenario.controller.f_d).min() > 0.9
    assert np.degrees(r.gamma[-1]) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.slow
def test_the_settle_stop_waits_for_the_users_gamma(user_run):
    """The disk settles at γ_s = 45° in ~1.3 s, but the user's γ_s leaves 45° at 3 s: the
    look-ahead of the source (10 s horizon) sees it, so the run does not stop during the hold
    (by the scenario's constant schedule it would, at 2.78 s). It stops once settled at 0°,
    ≥ 1 s after the ramp ends, before the cap, and the report agrees."""
    r = user_run
    sm = metrics.summarize(r)
    assert r.status == "ok" and r.status_message.startswith(SETTLED)
    assert RAMP_END + 1.0 <= r.t[-1] < CAP - 0.5
    assert sm["verdict"] == "reached" and sm["stopped_settled"]
    assert sm["settling_time"] > RAMP_END
    assert r.gamma_ahead == 0.0  # γ_s is held at 0° for the whole horizon after the end


@pytest.mark.slow
def test_the_energy_balance_holds_with_the_users_sources(user_run):
    """V + ∫W dt = const (eq. 32-33) wherever γ_s and f_d are constant: before the ramp and
    after it, to the 1e-9 J of the default scheme's test (tests/test_rolling.py); the ramp
    itself changes V (∂V/∂γ_s γ̇_s ≠ 0). A monitor reading the scenario's f_d (4 N) or γ_s (0°)
    would break the balance by orders of magnitude more."""
    r = user_run
    e = r.energy
    before, after = r.t <= HOLD_END, r.t >= RAMP_END
    assert np.abs(e[before, 4] - e[0, 4]).max() <= 1e-9
    i = int(np.argmax(after))
    assert np.abs(e[after, 4] - e[i, 4]).max() <= 1e-9
    assert abs(e[i, 4] - e[0, 4]) > 1e-4  # the ramp did change V (the check is not empty)
    assert e[-1, 2] > 1e-3  # it dissipated


def _pusher(plant, force, start: float):
    """A LeafSystem pushing the object's body with `force` (N, world frame) from `start` on:
    outputs "spatial_forces" (the plant's applied-force input) and "force" (3, for a log)."""
    from pydrake.common.value import Value
    from pydrake.multibody.math import SpatialForce
    from pydrake.multibody.plant import ExternallyAppliedSpatialForce
    from pydrake.systems.framework import LeafSystem

    body = plant.GetBodyByName("object")

    class Push(LeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareAbstractOutputPort(
                "spatial_forces", lambda: Value([ExternallyAppliedSpatialForce()]), self._spatial)
            self.DeclareVectorOutputPort("force", 3, self._force)

        def _now(self, context):
            return np.asarray(force, float) * (context.get_time() >= start)

        def _spatial(self, context, output):
            push = ExternallyAppliedSpatialForce()
            push.body_index = body.index()
            push.p_BoBq_B = np.zeros(3)
            push.F_Bq_W = SpatialForce(np.zeros(3), self._now(context))
            output.set_value([push])

        def _force(self, context, output):
            output.SetFromVector(self._now(context))

    return Push()


def test_an_extended_run_keeps_its_checks_and_logs():
    """An `extend` hook's own system and logger: a 20 N push along the parallel faces from
    0.2 s (five times the 4 N grip, friction μ = 1 holds at most 2 × 4 N) pulls the object out
    of the grasp; the run's own check ends it with status grasp_lost once a tip has been off
    its face for GAP_GRACE_S, its data up to then kept, and the push logger comes back in
    Result.extras."""
    from drake_pinch.sim import GAP_GRACE_S

    s = scenario_variant(load_scenario("paper-parallel"), {
        "simulation.backend": "hydroelastic", "simulation.duration": 1.5,
        "simulation.progress": False})

    def extend(builder, pd):
        push = builder.AddSystem(_pusher(pd.ports.plant, [0.0, 20.0, 0.0], 0.2))
        builder.Connect(push.GetOutputPort("spatial_forces"),
                        pd.ports.plant.get_applied_spatial_force_input_port())
        period = pd.backend.log_period(s.simulation.log_period)
        pd.loggers["push"] = LogVectorOutput(push.GetOutputPort("force"), builder, period)

    r = simulate(s, extend=extend)
    assert r.status == "grasp_lost", r.status_message
    assert 0.2 < r.status_time < 1.0 and r.t[-1] >= r.status_time + GAP_GRACE_S - 1e-9
    push = r.extras["push"]
    assert push.shape == (len(r.t), 3)
    np.testing.assert_array_equal(push[r.t < 0.2 - 1e-9], 0.0)
    np.testing.assert_array_equal(push[r.t > 0.2 + 0.005, 1], 20.0)
    assert r.object_state[-1, 1] - r.object_state[0, 1] > 1e-3  # it was pushed out (> 1 mm)
    np.testing.assert_array_equal(r.f_d, s.controller.f_d)  # the default source, logged


def test_lsoda_hosts_no_extension(capsys):
    """integration_scheme lsoda cannot host a run's own sources: one line on stderr, and the
    diagram runs it (its f_d logged as the user's)."""
    s = _scenario(**{"simulation.duration": 0.05, "simulation.settle.enabled": False,
                     "simulation.simulator.integration_scheme": "lsoda"})
    gamma, fd = _sources()
    r = simulate(s, gamma_source=gamma, fd_source=fd)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "lsoda does not run" in err[0] and "gamma_source" in err[0]
    assert r.status == "ok" and r.energy.shape[1] > 0
    np.testing.assert_array_equal(r.f_d, USER_FD)
    np.testing.assert_allclose(np.degrees(r.gamma), 45.0, atol=1e-12)
