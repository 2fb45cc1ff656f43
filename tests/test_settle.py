"""When a run counts as settled (drake_pinch.settle: the relations held for the hold window,
no residual creeping out of its tolerance and nothing turning within the horizon), the verdict
line of the report, `run --check`'s exit 4, the optional stop once settled, and the rest
statistic on quantised joint speeds."""

import numpy as np
import pytest

from drake_pinch import metrics
from drake_pinch.cli import main
from drake_pinch.gamma import PAPER_TRANSITION
from drake_pinch.scenario import load_scenario, scenario_variant
from drake_pinch.settle import REST_WINDOW, SETTLED, judge, rest_speed
from drake_pinch.sim import simulate

pytestmark = pytest.mark.slow  # 2-5 s hydroelastic runs


def test_a_disk_rolling_on_its_equilibrium_manifold_is_not_settled(case):
    """The disk at γ_s = 30° (hydroelastic): every relation of the report holds at t = 5 s and
    none of their residuals moves, but the disk still rolls between the tips (the joints and
    the object turn at ~4.6e-4 rad/s, 0.27° in the 10 s horizon): not settled, no settling
    time, and the verdict says why."""
    r = case("paper-disk", gamma_deg=30.0)
    sm = metrics.summarize(r)
    assert sm["status"] == "ok" and sm["equilibrium_ok"], sm["equilibrium"]
    assert sm["settling_time"] is None and metrics.settling_time(r) is None
    assert sm["verdict"] == "not_settled"
    assert "still turns" in sm["not_settled_because"]
    # The drift is real: the object's angle moves by more than the 0.1° limit in 10 s at the
    # rate of the last second.
    t, th = r.t, r.object_state[:, 2]
    last = t >= t[-1] - 1.0
    rate = np.polyfit(t[last], th[last], 1)[0]
    assert 0.1 < np.degrees(abs(rate)) * 10 < 1.0
    line = metrics.format_report(sm).splitlines()[-1]
    assert line.startswith("verdict: NOT settled: every relation within tolerance")


def test_a_genuinely_settled_run(case):
    """The parallel object at γ_s = 45°: in tolerance from ~0.9 s, nothing moves (it turns
    by ~1e-4° in 10 s at the end): settled, verdict 'reached'."""
    r = case("paper-parallel", gamma_deg=45.0)
    sm = metrics.summarize(r)
    assert sm["verdict"] == "reached" and sm["not_settled_because"] is None
    assert 0.1 < sm["settling_time"] < 2.0
    assert not sm["stopped_settled"]  # the stop is off by default: it ran its 5 s
    assert metrics.format_report(sm).splitlines()[-1].startswith(
        "verdict: the equilibrium of Section 4 is reached")


def test_judge_reads_the_trend_of_each_residual():
    """Rule 2 on its own: a residual at 0.295 of 0.3 that rises by 1e-3 per second leaves its
    tolerance within the horizon; the same residual standing still does not."""
    t = np.linspace(0.0, 1.0, 101)
    still = np.full((101, 1), 0.295)
    pose = np.zeros((101, 7))
    assert judge(t, still, [0.3], ["r"], pose, 1.0, 10.0, 1e-3).settled
    creeping = still - 1e-3 * (1.0 - t[:, None])
    v = judge(t, creeping, [0.3], ["r"], pose, 1.0, 10.0, 1e-3)
    assert not v.settled and "creeps at +1.00e-03/s" in v.reason and "in 5 s" in v.reason


def _run(preset, **changes):
    base = {"simulation.progress": False, "simulation.settle.enabled": True}
    s = scenario_variant(load_scenario(preset), {**base, **changes})
    return simulate(s, observer=metrics.Settler.for_run(s))


def test_the_settle_stop_ends_a_settled_run_early_with_the_same_numbers(case):
    """With simulation.settle on, the parallel object at γ_s = 45° stops once settled (the
    relations held from 0.88 s, so at ≥ 1.88 s), status ok, and what it logged is the prefix
    of the full 5 s run: the same settling time."""
    full = case("paper-parallel", gamma_deg=45.0)
    r = _run("paper-parallel", **{"controller.gamma.kind": "constant",
                                  "controller.gamma.gamma_deg": 45.0})
    sm = metrics.summarize(r)
    assert r.status == "ok" and r.status_message.startswith(SETTLED)
    assert sm["stopped_settled"] and sm["verdict"] == "reached"
    t_s = metrics.settling_time(full)
    assert sm["settling_time"] == pytest.approx(t_s, abs=1e-9)
    assert t_s + 1.0 <= r.t[-1] < 3.0
    n = len(r.t)
    np.testing.assert_allclose(r.finger_state, full.finger_state[:n], rtol=0, atol=1e-9)
    assert "(stopped once settled)" in metrics.format_report(sm)


def test_the_settle_stop_waits_for_the_transition_and_ignores_a_creeping_run():
    """It does not stop during γ_s = 90° before the transition's t0 = 2 s (γ_s will still
    change), nor on the creeping disk (it runs to the cap)."""
    r = _run("paper-parallel", **{"controller.gamma": PAPER_TRANSITION,
                                  "simulation.duration": 5.0})
    assert r.status == "ok" and r.t[-1] > 3.0
    disk = _run("paper-disk", **{"controller.gamma.kind": "constant",
                                 "controller.gamma.gamma_deg": 30.0,
                                 "simulation.duration": 3.0})
    sm = metrics.summarize(disk)
    assert disk.t[-1] == pytest.approx(3.0) and not sm["stopped_settled"]
    assert sm["verdict"] == "not_settled"


def test_run_check_exits_4_unless_reached(tmp_path, capsys):
    code = main(["run", "paper-disk", "--gamma-deg", "30", "--duration", "3", "--check",
                 "--no-progress", "--out", str(tmp_path / "disk")])
    out, err = capsys.readouterr()
    assert code == 4, err
    assert out.splitlines()[-2].startswith("verdict: NOT settled")  # then the 'wrote' line
    assert "--check" in err and "not_settled" in err
    code = main(["run", "paper-parallel", "--gamma-deg", "45", "--duration", "2.5", "--check",
                 "--no-progress", "--out", str(tmp_path / "parallel")])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert out.splitlines()[-2].startswith("verdict: the equilibrium of Section 4 is reached")


def test_the_rest_statistic_sees_the_net_motion_not_the_encoder_jitter():
    """A joint whose true speed toggles by one encoder count per 1 ms sample (0.29 rad/s at
    0.0167°, the prototype's jitter) on top of a 0.004 rad/s drift: the instantaneous |q̇| is
    ~0.3 rad/s, the report's statistic (the mean over 0.1 s) is the drift within the 0.003 rad/s
    a sub-count oscillation can add (docs/section7.md)."""
    h, count = 1e-3, np.radians(0.0167)
    t = np.arange(0.0, 1.0, h)
    v = 0.004 + (count / h) * np.where(np.arange(len(t)) % 2 == 0, 1.0, -1.0)
    q = np.cumsum(v) * h  # the discrete plant: q_{n+1} = q_n + h v_{n+1}
    inst = rest_speed(t, q[:, None], v[:, None], 0.0)
    mean = rest_speed(t, q[:, None], v[:, None], REST_WINDOW)
    assert inst[-1] > 0.28
    assert mean[-1] == pytest.approx(0.004, abs=3e-3)
    # exactly the mean of the plant's velocities over the window's steps
    n = int(round(REST_WINDOW / h))
    assert mean[-1] == pytest.approx(abs(np.mean(v[-n:])), rel=1e-9)
