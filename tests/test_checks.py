"""The grasp-loss, NaN and divergence checks do not depend on log_period (they
run at every plant step, at least every sim.CHECK_PERIOD), and a loss is reported at its true
time. The example: a trapezoid at tips.friction 0.05 slips out of the grasp at ~0.044 s."""

import pytest

from drake_pinch import sim
from drake_pinch.cli import main
from drake_pinch.scenario import parse_scenario
from drake_pinch.sim import GAP_GRACE_S, simulate

_CACHE = {}
#: The example: the default scenario with a trapezoid and tips.friction 0.05.
SLIP = "name: slip\nobject: {shape: trapezoid}\ntips: {friction: 0.05}\n"


def _slipping(log_period: float):
    """The trapezoid at friction 0.05 (a hydroelastic run, 0.3 s at most), logged every
    `log_period`."""
    if log_period not in _CACHE:
        _CACHE[log_period] = simulate(parse_scenario(
            SLIP + f"simulation: {{log_period: {log_period}, duration: 0.3, progress: false}}\n",
            "slip.yaml"))
    return _CACHE[log_period]


def test_the_loss_time_does_not_depend_on_the_log_period():
    fine = _slipping(0.001)
    # the reference: logged (and checked) at every 4 ms plant step
    assert fine.status == "grasp_lost"
    assert 0.03 < fine.status_time < 0.06
    step = fine.scenario.simulation.plant.time_step
    check = max(sim.CHECK_PERIOD, step)  # one check per plant step at most
    for log_period in (0.5, 10.0):
        coarse = _slipping(log_period)
        assert coarse.status == "grasp_lost", log_period
        # the true time, not the next log time (0.5 s, or the end of the run)
        assert coarse.status_time == pytest.approx(fine.status_time, abs=check)
        assert "lost contact with the object at t = 0.04" in coarse.status_message
    # the run stops one grace period after the loss, not at a log time
    assert fine.t[-1] <= fine.status_time + GAP_GRACE_S + 2 * step


def test_a_loss_between_two_log_times_still_fails_the_run(tmp_path, capsys):
    """log_period 10 s is longer than the run: before, no check ran after t = 0 and the run
    reported ok (exit 0)."""
    (tmp_path / "slip.yaml").write_text(
        SLIP + "simulation: {log_period: 10, duration: 0.3}\n")
    code = main(["run", str(tmp_path / "slip.yaml"), "--out", str(tmp_path / "o"),
                 "--no-progress"])
    err = capsys.readouterr().err
    assert code == 3, err
    assert "lost contact with the object at t = 0.04" in err
