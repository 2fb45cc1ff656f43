"""integration_scheme lsoda (drake_pinch.backends.lsoda): the rolling model's compiled kernels
under scipy's LSODA, held to the Drake diagram, the reference.

- Against the diagram's reference runs in tests/data/lsoda_reference.json
  (tools/lsoda_reference.py: every rolling case of `reproduce` and three random polygons, to
  settlement, at accuracy 1e-10): the same status, the same settle stop, the joint and object
  angles within 1e-4° and the normal forces within 1e-6 N at every whole second and at the end,
  every relation of the equilibrium report the same verdict. The rolling model's report
  tolerances are 1e-3° and 1e-4 N (RollingBackend.tolerances), so the two harnesses agree ten
  to a hundred times tighter than the report reads them.
- Against the live diagram on two short runs (so the file cannot silently go stale): the disk
  at γ_s = 45° to settlement, and the half-disk through the paper's γ_s transition, every logged
  field at every sample.
- The Lyapunov balance V + ∫W dt = V(0) (eq. 32-33, constant γ_s) within 1e-9 J, a signal
  ending a run with its data, the fallback to the diagram for the digital loop, and the HTML
  replay.
"""

from __future__ import annotations

import json
import os
import signal
import threading
from pathlib import Path

import numpy as np
import pytest

from drake_pinch.metrics import Settler, relations, series, summarize
from drake_pinch.scenario import load_scenario, parse_scenario, scenario_variant
from drake_pinch.sim import simulate

REFERENCE = Path(__file__).parent / "data" / "lsoda_reference.json"
ANGLE_DEG = 1e-4
FORCE_N = 1e-6
#: The settle stop is checked every simulation.settle.period (10 ms): the two harnesses may
#: stop one or two checks apart (a residual crossing its tolerance between checks).
SETTLE_SLACK = 0.03


def _reference() -> dict:
    return json.loads(REFERENCE.read_text())["cases"]


def _lsoda(s, **changes):
    return scenario_variant(s, {"simulation.simulator.integration_scheme": "lsoda",
                                "simulation.progress": False, **changes})


def _compare_at(result, ref: dict) -> None:
    """The reference's samples (t, q, θ_o, f) against the Result's at the same times."""
    ser = series(result)
    for k, t in enumerate(ref["t"]):
        i = int(np.argmin(np.abs(result.t - t)))
        if abs(result.t[i] - t) > 1e-9:  # the end of the run, on a different check
            i = len(result.t) - 1
        dq = np.degrees(np.abs(result.finger_state[i, :6] - ref["q"][k])).max()
        do = np.degrees(abs(result.object_state[i, 2] - ref["theta_o"][k]))
        df = np.abs(ser.f[i] - ref["f"][k]).max()
        assert dq <= ANGLE_DEG, (t, dq)
        assert do <= ANGLE_DEG, (t, do)
        assert df <= FORCE_N, (t, df)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(_reference()))
def test_lsoda_matches_the_diagram_reference(name):
    ref = _reference()[name]
    s = _lsoda(parse_scenario(ref["scenario"], name))
    r = simulate(s, observer=Settler.for_run(s))
    assert r.status == ref["status"]
    assert r.status_message.startswith("settled:") == ref["settled"]
    assert abs(r.t[-1] - ref["end"]) <= SETTLE_SLACK
    # The settled pose is compared at the end of each run (they may stop a check apart: a
    # settled grasp turns by less than 1e-3° in 10 s).
    _compare_at(r, ref)
    holds = {rel.name: bool(rel.holds[-1]) for rel in relations(r)}
    assert holds == ref["holds"]
    if s.controller.gamma.kind == "constant":
        e = r.energy
        assert np.max(np.abs(e[:, 4] - e[0, 4])) <= 1e-9


def _both(s):
    out = {}
    for scheme in ("auto", "lsoda"):
        stats = {}
        run = scenario_variant(s, {"simulation.simulator.integration_scheme": scheme,
                                   "simulation.progress": False})
        out[scheme] = (simulate(run, stats=stats, observer=Settler.for_run(run)), stats)
    return out


def _same_samples(a, b, angle_deg=ANGLE_DEG, force=FORCE_N):
    """Every logged field at every common sample (the log clock is the same)."""
    n = min(len(a.t), len(b.t))
    assert abs(len(a.t) - len(b.t)) <= SETTLE_SLACK / a.scenario.simulation.log_period
    assert np.array_equal(a.t[:n], b.t[:n])
    a, b = _head(a, n), _head(b, n)
    assert np.degrees(np.abs(a.finger_state[:, :6] - b.finger_state[:, :6])).max() <= angle_deg
    assert np.degrees(np.abs(a.object_state[:, 2] - b.object_state[:, 2])).max() <= angle_deg
    for i in (0, 7):  # the normal forces f_1, f_2
        assert np.abs(a.contacts[:, i] - b.contacts[:, i]).max() <= force
    assert np.abs(a.gamma - b.gamma).max() <= 1e-9  # the diagram's spline of γ_s: ~1e-10 rad
    assert a.energy.shape == b.energy.shape and a.extras.keys() == b.extras.keys()


def _head(r, n):
    from dataclasses import replace

    return replace(r, t=r.t[:n], finger_state=r.finger_state[:n],
                   object_state=r.object_state[:n], torque=r.torque[:n], gamma=r.gamma[:n],
                   contacts=r.contacts[:n], energy=r.energy[:n])


def test_lsoda_and_the_live_diagram_settle_alike():
    """The disk at γ_s = 45° settles in ~1.3 s; the settle stop ends both at 2.28 s (the
    diagram checks at its first step after each 10 ms, lsoda on it: ~1 ms apart)."""
    s = scenario_variant(load_scenario("paper-disk"), {
        "simulation.backend": "rolling", "simulation.duration": 4.0,
        "simulation.simulator.accuracy": 1e-10, "simulation.settle.enabled": True,
        "controller.gamma.kind": "constant", "controller.gamma.gamma_deg": 45.0})
    runs = _both(s)
    (d, _), (r, st) = runs["auto"], runs["lsoda"]
    assert d.status == r.status == "ok"
    assert d.status_message.startswith("settled:") and r.status_message.startswith("settled:")
    assert abs(d.t[-1] - r.t[-1]) <= SETTLE_SLACK
    _same_samples(d, r)
    assert st["switches"] == [] and 0 < st["derivatives"]
    sd, sr = summarize(d), summarize(r)
    assert sd["verdict"] == sr["verdict"] == "reached"
    for name, rel in sd["equilibrium"].items():
        assert sr["equilibrium"][name]["ok"] == rel["ok"], name
    e = r.energy
    assert np.max(np.abs(e[:, 4] - e[0, 4])) <= 1e-9
    n = min(len(e), len(d.energy))
    assert np.abs(e[:n] - d.energy[:n]).max() <= 1e-8  # J and W: V's terms and W


def test_lsoda_follows_the_transition_of_gamma():
    """The half-disk through the paper's transition (γ_s from 90° at 2 s, rate 10/s), to 2.6 s:
    γ_s is evaluated inside the compiled right-hand side, the diagram reads its spline."""
    from drake_pinch.gamma import PAPER_TRANSITION

    s = scenario_variant(load_scenario("paper-halfdisk"), {
        "simulation.backend": "rolling", "simulation.duration": 2.6,
        "simulation.simulator.accuracy": 1e-9, "controller.gamma": PAPER_TRANSITION})
    runs = _both(s)
    (d, _), (r, _) = runs["auto"], runs["lsoda"]
    assert d.status == r.status == "ok"
    assert np.degrees(r.gamma[-1]) < 60  # the transition is under way
    _same_samples(d, r)
    assert np.abs(r.torque - d.torque).max() <= 1e-6  # N m


def test_a_signal_ends_an_lsoda_run_with_its_data():
    s = _lsoda(load_scenario("paper-parallel"), **{
        "simulation.backend": "rolling", "simulation.duration": 2000.0,
        "simulation.log_period": 0.01})
    timer = threading.Timer(3.0, os.kill, (os.getpid(), signal.SIGTERM))  # the run: > 10 s
    timer.start()
    try:
        r = simulate(s)
    finally:
        timer.cancel()
    assert r.status == "interrupted" and "interrupted by SIGTERM" in r.status_message
    assert 0 < r.status_time < 2000.0
    assert len(r.t) > 10 and r.t[-1] == pytest.approx(r.status_time, abs=1.1e-2)
    assert np.all(np.isfinite(r.finger_state)) and np.all(r.contacts[:, 0] > 0)


def test_the_digital_loop_runs_the_diagram(capsys):
    s = _lsoda(load_scenario("paper-parallel"), **{
        "simulation.backend": "rolling", "simulation.duration": 0.05,
        "digital.sample_period": 1e-3})
    stats = {}
    r = simulate(s, stats=stats)
    err = capsys.readouterr().err
    assert "integration_scheme lsoda does not run the digital loop" in err
    assert r.status == "ok" and np.all(r.contacts[:, 0] > 0)
    # the diagram's sample-and-hold: the torque changes at most once per 1 ms sample
    assert len(np.unique(np.round(r.torque[:, 0], 12))) <= 52


def test_html_is_replayed_from_the_result(tmp_path):
    s = _lsoda(load_scenario("paper-parallel"), **{
        "simulation.backend": "rolling", "simulation.duration": 0.2})
    path = tmp_path / "run.html"
    r = simulate(s, html=path)
    assert r.status == "ok"
    text = path.read_text()
    assert "animation" in text and len(text) > 100_000


def test_a_start_whose_tips_pull_off_ends_diverged_not_hung():
    """A six-sided polygon held 16 mm below its COM at φ2(0) − φ1(0) = 146°: the tips pull off
    the object and LSODA's steps shrink to nanoseconds (it crept on for minutes before the
    stall rule). The run ends diverged at the stall, well inside its 4 s, and what it logged up
    to there is finite."""
    s = _lsoda(load_scenario("paper-parallel"), **{
        "simulation.backend": "rolling", "simulation.duration": 4.0,
        "simulation.log_period": 0.01, "controller.gamma.gamma_deg": 0.0,
        "initial.contact_heights": [-0.016, -0.016],
        "initial.relative_orientation_deg": 145.9090909090909,
        "initial.phi1_deg": -72.95454545454545, "object.shape": "polygon",
        "object.vertices": [[0.00818239, 0.00937446], [-0.00174329, 0.0167489],
                            [-0.00847676, 0.00803203], [-0.00880605, -0.00811916],
                            [0.00184397, -0.0180126], [0.00899975, -0.00802363]]})
    r = simulate(s)
    assert r.status == "diverged" and "stalled" in r.status_message
    assert 0.1 < r.status_time < 4.0
    assert np.all(np.isfinite(r.finger_state))
