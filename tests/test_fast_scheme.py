"""integration_scheme "fast" on the rolling backend (backends.rolling.SchemeSwitch): explicit
through the transient, radau3 with long steps once the grasp is slow, logged at step ends.

The disk at γ_s = 45° settles in ~1.1 s (simulation.settle stops it ~1 s later), so both runs
are short. The default run (integration_scheme auto, accuracy 1e-8) is the reference: the
rolling model's report tolerances are 1e-3°, and the fast mode must keep the settled
equilibrium within 1e-4° of it (measured on the disk: < 1e-6°; docs/results.md)."""

from __future__ import annotations

import numpy as np
import pytest

from drake_pinch.metrics import Settler, summarize
from drake_pinch.scenario import ScenarioError, load_scenario, scenario_variant
from drake_pinch.sim import simulate

CAP = 4.0  # s; both runs settle (and stop) well before


def _run(scheme):
    s = scenario_variant(load_scenario("paper-disk"), {
        "simulation.backend": "rolling", "simulation.duration": CAP, "simulation.progress": False,
        "controller.gamma.kind": "constant", "controller.gamma.gamma_deg": 45.0,
        "simulation.settle.enabled": True, "simulation.simulator.integration_scheme": scheme})
    stats = {}
    r = simulate(s, stats=stats, observer=Settler.for_run(s))
    return r, summarize(r), stats


@pytest.fixture(scope="module")
def runs():
    return {scheme: _run(scheme) for scheme in ("auto", "fast")}


def test_fast_settles_on_the_default_equilibrium(runs):
    (r0, s0, st0), (r1, s1, st1) = runs["auto"], runs["fast"]
    for sm in (s0, s1):
        assert sm["verdict"] == "reached", sm["not_settled_because"]
        assert sm["stopped_settled"]
    # The switch happened, and early: the implicit scheme did most of the run.
    assert st0["switches"] == []
    assert st1["switches"] and st1["switches"][0][1] == "radau3"
    assert st1["switches"][0][0] < 0.5
    assert st1["derivatives"] < st0["derivatives"]  # (a 2 s run: mostly the transient)
    # Every relation of the equilibrium report within 1e-4 of the default's (° for the angle
    # relations, N for the forces, rad/s for the speeds; eq. 24 in m², ~1e-13 here).
    for name, rel in s0["equilibrium"].items():
        assert s1["equilibrium"][name]["ok"], name
        assert abs(s1["equilibrium"][name]["residual"] - rel["residual"]) <= 1e-4, name
    # The settled pose: joints and object angle within 1e-4° (the runs stop at different
    # times, but a settled grasp turns by less than 1e-3° in 10 s).
    dq = np.degrees(np.abs(r1.finger_state[-1, :6] - r0.finger_state[-1, :6]))
    assert dq.max() <= 1e-4
    assert np.degrees(abs(r1.object_state[-1, 2] - r0.object_state[-1, 2])) <= 1e-4


def test_fast_energy_balance(runs):
    """V + ∫W dt = V(0) (eq. 32-33) to the bound of the default scheme's test (test_rolling):
    radau3 runs at the scenario's accuracy (1e-8) too (measured 2-5e-10 J over 20 s on the
    parallel object, against 4e-11 J with the explicit scheme throughout)."""
    r = runs["fast"][0]
    balance = r.energy[:, 4] - r.energy[0, 4]
    assert np.abs(balance).max() <= 1e-9
    assert r.energy[-1, 2] > 1e-3  # it did dissipate


def test_fast_logs_at_step_ends(runs):
    """No periodic log event caps the implicit step: one sample at the first step end at or
    after each multiple of the log period (1 ms), so ~1 ms apart in the explicit phase and one
    per implicit step (up to 50 ms) after; the last sample is the run's end."""
    (r0, _, _), (r1, _, st1) = runs["auto"], runs["fast"]
    dt = np.diff(r1.t)
    period = r1.scenario.simulation.log_period
    bins = np.floor(r1.t[:-1] / period + 1e-9)
    assert np.all(np.diff(bins) >= 1) and dt.min() > 0
    t_switch = st1["switches"][0][0]
    assert np.median(dt[r1.t[1:] < t_switch]) < 1.5 * period
    assert dt[r1.t[:-1] > t_switch].max() > 10 * period  # IMPLICIT_MAX_STEP, not 1 ms
    assert r1.status_message.startswith("settled:")
    assert len(r1.t) < 0.5 * len(r0.t)
    assert r1.t[0] == 0.0


def test_fast_is_a_known_scheme():
    s = scenario_variant(load_scenario("paper-disk"),
                         {"simulation.simulator.integration_scheme": "fast"})
    assert s.simulation.simulator.integration_scheme == "fast"
    with pytest.raises(ScenarioError, match="integration_scheme 'fats' is unknown.*fast"):
        scenario_variant(load_scenario("paper-disk"),
                         {"simulation.simulator.integration_scheme": "fats"})
