"""The live Meshcat view: sliders drive the controller, Ctrl-C exits 0, localhost only."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import default_signals

from drake_pinch.scenario import load_scenario
from drake_pinch.view import FD_SLIDER, GAMMA_SLIDER, relative_orientation, run_view
from drake_pinch.visualize import start_meshcat

# (sim time to move the γ_s slider, new value in degrees); paper-parallel starts at γ_s = 0.
MOVES = [(0.8, 45.0), (1.8, -30.0)]
END = 2.8  # s simulated; φ2 - φ1 settles to γ_s in ~0.5 s on this object


@pytest.fixture(scope="module")
def meshcat():
    return start_meshcat()


def _controller_inputs(pd, context):
    c = pd.controller
    cc = c.GetMyContextFromRoot(context)
    return c.GetInputPort("gamma_s").Eval(cc)[0], c.GetInputPort("f_d").Eval(cc)[0]


@pytest.mark.slow  # 2.8 s simulated at real time
def test_gamma_slider_steers_relative_orientation(meshcat):
    s = load_scenario("paper-parallel")
    assert s.simulation.backend == "hydroelastic"
    samples = []  # (t, slider γ_s deg, controller γ_s rad, controller f_d, φ2 - φ1 rad)
    pending = list(MOVES)

    def on_step(pd, context):
        t = context.get_time()
        if pending and t >= pending[0][0] - 1e-9:
            meshcat.SetSliderValue(GAMMA_SLIDER, pending.pop(0)[1])
        g, fd = _controller_inputs(pd, context)
        x = pd.ports.finger_state.Eval(
            pd.ports.finger_state.get_system().GetMyContextFromRoot(context))
        samples.append((t, meshcat.GetSliderValue(GAMMA_SLIDER), g, fd, relative_orientation(x)))

    out = run_view(s, meshcat, max_time=END, on_step=on_step)
    assert out.reason == "max_time", out
    assert out.sim_time == pytest.approx(END)
    assert not pending, "the view loop stopped before every slider move"
    t, slider, gamma, fd, phi = (np.array(c) for c in zip(*samples))
    # The controller's γ_s input is the slider's value, converted to radians, at every step.
    np.testing.assert_allclose(gamma, np.radians(slider), atol=1e-12)
    np.testing.assert_allclose(fd, s.controller.f_d, atol=1e-12)  # f_d slider untouched
    schedule = np.where(t < MOVES[0][0] - 1e-9, 0.0,
                        np.where(t < MOVES[1][0] - 1e-9, MOVES[0][1], MOVES[1][1]))
    np.testing.assert_allclose(slider, schedule)
    # φ2 - φ1 follows: settled near each target before the next move, error shrinking.
    for (t_move, target), t_end in zip(MOVES, [MOVES[1][0], END]):
        at_move = phi[np.argmin(np.abs(t - t_move))]
        before_next = phi[(t < t_end - 1e-9)][-1]
        err0 = abs(np.degrees(at_move) - target)
        err1 = abs(np.degrees(before_next) - target)
        assert err0 > 20.0, f"the move to {target} deg was not a real step ({err0:.1f} deg)"
        assert err1 < 2.0, (f"phi2 - phi1 = {np.degrees(before_next):.2f} deg, "
                            f"{t_end - t_move:.1f} s after gamma_s -> {target} deg")
    # The controls are removed when the view ends (keep_controls=False).
    assert GAMMA_SLIDER not in meshcat.GetSliderNames()
    assert FD_SLIDER not in meshcat.GetSliderNames()


def _listening_addresses(port: int) -> list[str]:
    """Local addresses of the listening TCP sockets on `port`, from /proc/net/tcp{,6}."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(table):
            continue
        with open(table) as f:
            next(f)
            for line in f:
                local, state = line.split()[1], line.split()[3]
                addr, p = local.split(":")
                if state == "0A" and int(p, 16) == port:  # 0A: LISTEN
                    found.append(addr)
    return found


def test_meshcat_listens_on_localhost_only(meshcat):
    addrs = _listening_addresses(meshcat.port())
    assert addrs, f"nothing listens on port {meshcat.port()}"
    # 127.0.0.1 as /proc writes it (little-endian hex); :: or 0.0.0.0 would mean every interface.
    assert set(addrs) == {"0100007F"}, addrs
    assert meshcat.web_url().startswith("http://localhost:")


def test_view_cli_exits_0_on_ctrl_c():
    p = subprocess.Popen([sys.executable, "-m", "drake_pinch.cli", "view", "paper-parallel"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=default_signals)
    try:
        line = p.stdout.readline()  # printed once the Meshcat server is up
        assert "http://localhost:" in line, line
        while "running at" not in line:  # the loop has started
            line = p.stderr.readline()
            assert line, "drake-pinch view ended before its loop started"
        time.sleep(1.0)
        assert p.poll() is None
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err
    assert "Traceback" not in err, err
