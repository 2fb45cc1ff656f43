"""The controller on a hand over LCM (drake_pinch.hardware): the stand-in hand and the
controller side run on the planar plants in one process (memq://) and as separate processes
(udpm on this host), and must reproduce the one-diagram run of the same scenario sampled at the
control period; the link's faults (bad URL, wrong joint count, a dead controller, a silent
hand) end as docs/hardware.md says."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from drake_pinch.hardware.control import DigitalController, run_control
from drake_pinch.hardware.hil import loopback_url, reference_scenario
from drake_pinch.hardware.interface import (
    COMMAND_CHANNEL,
    STATUS_CHANNEL,
    HardwareError,
    Timing,
    check_lcm_url,
    decode_status,
    encode_status,
)
from drake_pinch.hardware.standin import KernelStandIn, StandIn
from drake_pinch.scenario import load_scenario, scenario_variant
from drake_pinch.sim import simulate

#: Lockstep reproduces the one-diagram run's read-compute-write cycle exactly: the same plant,
#: the same sample times and inputs, so the same integrator steps. 1e-6 rad is far below
#: anything of the paper's (its tolerances are 0.1 deg and up) and above round-off.
AGREE_RAD = 1e-6


def _scenario(backend: str, duration: float, gamma_deg: float = 90.0):
    # 90 deg against the start's 95 deg: a short, gentle move from the paper's start, so that
    # 0.1 s shows the controller acting (the joints move by ~1e-3 rad and more) at low cost.
    return scenario_variant(load_scenario("paper-parallel"), {
        "simulation.backend": backend, "simulation.duration": duration,
        "simulation.progress": False, "controller.gamma.gamma_deg": gamma_deg})


def _in_process(s, timing, damping, hand_class=StandIn):
    """Hand (this thread) and controller (another thread) on one memq:// DrakeLcm."""
    from pydrake.lcm import DrakeLcm

    lcm = DrakeLcm("memq://")
    hand = hand_class(s, timing, damping=damping)
    control = {}

    def serve():
        control["out"] = run_control(s, lcm, timing, damping=damping)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    run = hand.run(lcm)
    thread.join(30)
    return run, control["out"]


@pytest.mark.parametrize("backend, damping, hand_class", [
    ("rolling", "hand", StandIn), ("hydroelastic", "hand", StandIn),
    # the rolling model's kernels stepped by fixed-step RK4 at <= 0.25 ms (hardware.kernel_plant)
    # against the diagram's error-controlled integrator at accuracy 1e-8: measured 2e-8 rad
    ("rolling", "hand", KernelStandIn)])
def test_memq_controller_and_hand_reproduce_one_diagram(backend, damping, hand_class):
    s = _scenario(backend, 0.1)
    timing = Timing("lockstep", 1e-3, s.digital.compute_delay).check()
    run, (log, report, code) = _in_process(s, timing, damping, hand_class)
    assert run.stats["plant"] == hand_class.plant_kind
    assert run.code == 0 and code == 0, (run.result.status_message, report)
    ref = simulate(reference_scenario(s, timing), progress=False,
                   hand_damping=damping == "hand")
    hand = run.result
    assert hand.status == ref.status == "ok"
    n = len(ref.t)
    assert len(hand.t) == n and np.allclose(hand.t, ref.t)
    q_h, q_r = hand.finger_state[:, :6], ref.finger_state[:, :6]
    # The controller moved the fingers (this is not a comparison of two resting hands) ...
    assert np.abs(q_r[-1] - q_r[0]).max() > 1e-3
    # ... and the two-party loop follows the one-diagram run along the whole trajectory.
    assert np.abs(q_h - q_r).max() < AGREE_RAD
    assert np.abs(hand.contacts[-1, [0, 7]] - ref.contacts[-1, [0, 7]]).max() < 1e-4
    # The controller's own log: one update per period, and what it saw was the hand's state.
    assert report["updates"] == round(s.simulation.duration / timing.period)
    i = np.searchsorted(hand.t, log.t[-1] - 1e-9)
    assert np.allclose(np.asarray(log.status[-1])[:6], q_h[i], atol=1e-12)
    # φ2 − φ1 from proprioception alone is what the plant's joints say.
    assert report["phi2_minus_phi1_deg"] == pytest.approx(
        np.degrees(q_h[i, 3:].sum() - q_h[i, :3].sum()), abs=1e-9)


def test_memq_realtime_holds_the_grasp():
    """Realtime mode in one process (the plant here is slower than real time, so the schedule
    slips: what is checked is the protocol and the physics, not the wall clock). Each command
    applies one period after its status, a period later than in lockstep: the grasp must still
    follow the one-diagram run closely (0.05 s of a gentle move)."""
    s = _scenario("rolling", 0.05)
    timing = Timing("realtime", 1e-3, s.digital.compute_delay, timeout=30.0).check()
    run, (log, report, code) = _in_process(s, timing, "hand")
    assert run.code == 0 and code == 0, (run.result.status_message, report)
    st = run.stats
    assert st["periods"] == 50 and st["latency_ms"]["n"] >= 40
    ref = simulate(reference_scenario(s, timing), progress=False, hand_damping=True)
    q_h, q_r = run.result.finger_state[-1, :6], ref.finger_state[-1, :6]
    moved = np.abs(q_r - ref.finger_state[0, :6]).max()
    # one extra period of delay on a 50-period move: measured 8 % of the motion
    assert np.abs(q_h - q_r).max() < 0.1 * moved
    assert run.result.contacts[-1, [0, 7]].min() > 1.0


def test_digital_controller_is_the_diagram_sampler():
    """The controller side's encoder + velocity estimate + saturation give the numbers the
    diagram's EncoderSampler gives (proto-cube's digital loop, every part on)."""
    from drake_pinch.digital import EncoderSampler

    s = load_scenario("proto-cube")
    d = s.digital
    ctl = DigitalController(s, Timing("lockstep", 1e-3, d.compute_delay).check())
    ref = EncoderSampler(1e-3, d.encoder_resolution_deg, d.velocity_estimate,
                         d.velocity_cutoff_hz, d.noise_deg, d.seed)
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.normal(0, 0.5, 6), np.zeros(6)])
    sample = ref.next_sample(x, ref.first_sample(x))
    for k in range(20):
        u, full, used, _ = ctl.step(k * 1e-3, x)
        assert np.array_equal(used, sample)
        assert np.all(np.abs(u) <= d.torque_limit)
        x = x + np.concatenate([x[6:] * 1e-3, rng.normal(0, 0.3, 6)])
        sample = ref.next_sample(x, sample)
    # quantised to whole counts of 0.0167 deg
    counts = used[:6] / np.radians(d.encoder_resolution_deg)
    assert np.allclose(counts, np.round(counts))


# -- bad input ---------------------------------------------------------------------------------

@pytest.mark.parametrize("url, words", [
    ("garbage", "not an LCM URL"),
    ("foo://x", "unknown provider"),
    ("udpm://999.1.1.1:7667?ttl=0", "not an IPv4 multicast"),
    ("udpm://10.0.0.1:7667?ttl=0", "not a multicast"),
    ("udpm://239.255.76.67:99999?ttl=0", "bad port"),
    ("udpm://239.255.76.67:7667?ttl=x", "ttl"),
    ("tcpq://127.0.0.1:1", "no LCM TCP relay"),
])
def test_bad_url_is_one_line_exit_2(url, words, tmp_path):
    with pytest.raises(HardwareError) as e:
        check_lcm_url(url)
    assert words in str(e.value) and e.value.code == 2
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "drake_pinch.cli", "control", "paper-parallel",
                        "--lcm", url, "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("drake-pinch: error:")
    assert time.perf_counter() - t0 < 30  # fails fast: no wait for a hand


@pytest.mark.parametrize("command, url", [("hardware", "garbage"), ("hil", "memq://"),
                                          ("hil", "udpm://239.255.76.67:7667?bad=1")])
def test_bad_url_other_commands(command, url, tmp_path):
    p = subprocess.run([sys.executable, "-m", "drake_pinch.cli", command, "paper-parallel",
                        "--lcm", url, "--out", str(tmp_path)], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert url in p.stderr


def test_joint_count_mismatch_exit_2_before_any_command():
    """A hand reporting 7 joints: the controller refuses (exit 2) and never commands."""
    from drake import lcmt_iiwa_status
    from pydrake.lcm import DrakeLcm

    lcm = DrakeLcm("memq://")
    m = lcmt_iiwa_status()
    m.utime, m.num_joints = 0, 7
    for name in ("joint_position_measured", "joint_velocity_estimated",
                 "joint_position_commanded", "joint_position_ipo", "joint_torque_measured",
                 "joint_torque_commanded", "joint_torque_external"):
        setattr(m, name, [0.0] * 7)
    commands = []
    lcm.Subscribe(COMMAND_CHANNEL, commands.append)
    s = _scenario("rolling", 0.1)

    def publish():
        for _ in range(10):
            time.sleep(0.2)
            lcm.Publish(STATUS_CHANNEL, m.encode())

    threading.Thread(target=publish, daemon=True).start()
    with pytest.raises(HardwareError) as e:
        run_control(s, lcm, Timing("lockstep", wait=5.0).check())
    assert e.value.code == 2 and "7 joints" in str(e.value)
    lcm.HandleSubscriptions(0)
    assert commands == []
    # and a command of the wrong size does not move the hand: exit 2 at t = 0
    hand = StandIn(s, Timing("lockstep", wait=5.0).check(), damping="hand")
    x0 = hand.state()

    def bad_command():
        from drake import lcmt_iiwa_command

        time.sleep(0.2)
        c = lcmt_iiwa_command()
        c.utime, c.num_joints, c.num_torques, c.joint_torque = 0, 0, 5, [0.01] * 5
        lcm.Publish(COMMAND_CHANNEL, c.encode())

    threading.Thread(target=bad_command, daemon=True).start()
    run = hand.run(lcm)
    assert run.code == 2 and "5 torques" in run.result.status_message
    # no torque was ever applied: the hand only waited, its first sample taken (t = δ)
    assert not np.any(run.result.torque) and not np.any(hand.u)
    assert hand.context.get_time() <= s.digital.compute_delay + 1e-12
    # (in those 0.1 ms the pressed tips push the free fingers back by ~1e-5 rad)
    assert np.abs(hand.state()[:6] - x0[:6]).max() < 1e-4


def test_silent_hand_exits_3():
    """A hand that answers once and then stops publishing: the controller reports it, exit 3."""
    from pydrake.lcm import DrakeLcm

    lcm = DrakeLcm("memq://")
    s = _scenario("rolling", 0.1)

    def one_status():
        time.sleep(0.1)
        lcm.Publish(STATUS_CHANNEL, encode_status(0.0, np.zeros(12), np.zeros(6), np.zeros(6)))

    threading.Thread(target=one_status, daemon=True).start()
    t0 = time.perf_counter()
    log, report, code = run_control(s, lcm, Timing("lockstep", timeout=0.3, wait=5.0).check())
    assert code == 3 and "silent" in report["message"] and report["updates"] == 1
    assert time.perf_counter() - t0 < 5


def test_status_roundtrip_and_malformed():
    x = np.arange(12) * 0.1
    utime, y, tau = decode_status(encode_status(0.25, x, np.ones(6), 2 * np.ones(6)))
    assert utime == 250000 and np.array_equal(x, y) and np.array_equal(tau, 2 * np.ones(6))
    for data in (encode_status(0.25, x, np.ones(6), np.ones(6))[:-8], b"nonsense"):
        with pytest.raises(HardwareError) as e:
            decode_status(data)
        assert e.value.code == 2


# -- two processes -----------------------------------------------------------------------------

def _cli(*args, **kw):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.Popen([sys.executable, "-m", "drake_pinch.cli", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def test_killed_controller_trips_the_watchdog(tmp_path):
    """Kill the controller process mid-run: the hand zeroes its torque within the watchdog's
    timeout, says so, saves its Result and exits 3; the zero torque is in the log."""
    url = loopback_url()
    common = ["paper-parallel", "--backend", "rolling", "--damping", "hand", "--duration", "5",
              "--lcm", url, "--timeout", "0.5"]
    hand = _cli("hardware", *common, "--no-progress", "--out", str(tmp_path / "hand"))
    control = _cli("control", *common, "--out", str(tmp_path / "control"))
    try:
        # Listen on the same URL until the hand's time has moved (commands are answered).
        from pydrake.lcm import DrakeLcm

        lcm, seen = DrakeLcm(url), []
        lcm.Subscribe(STATUS_CHANNEL, lambda data: seen.append(decode_status(data)))
        deadline = time.time() + 120
        while time.time() < deadline and not (seen and seen[-1][0] > 50_000):
            lcm.HandleSubscriptions(10)
            assert hand.poll() is None and control.poll() is None
        control.send_signal(signal.SIGKILL)
        control.wait(30)
        killed = time.time()
        while hand.poll() is None and time.time() < killed + 60:
            lcm.HandleSubscriptions(10)
        out, err = hand.communicate(timeout=60)
    finally:
        for p in (hand, control):
            if p.poll() is None:
                p.kill()
    assert hand.returncode == 3, err
    assert "watchdog" in err and "torque set to zero" in err
    from drake_pinch.result import Result

    r = Result.load(tmp_path / "hand")
    stats = json.loads((tmp_path / "hand" / "hardware.json").read_text())
    t_trip = stats["watchdog_t"]
    assert r.status == "interrupted" and 0 < t_trip < 5
    assert stats["periods"] > 10  # it ran before the kill
    # Its last status says the torque is off: what it applies is its own damping alone.
    lcm.HandleSubscriptions(0)
    utime, x, applied = seen[-1]
    assert utime == round(t_trip * 1e6)
    assert np.allclose(applied, -r.scenario.controller.k_v * x[6:], rtol=0, atol=1e-15)
    assert np.abs(seen[-2][2]).max() > 1e-3  # (it did apply torque before)


def test_sigterm_stops_the_hand_and_the_controller_sees_it(tmp_path):
    """SIGTERM to the hand mid-run: it saves its Result (status interrupted, exit 3); the
    controller then finds the hand silent and exits 3."""
    url = loopback_url()
    common = ["paper-parallel", "--backend", "rolling", "--damping", "hand", "--duration", "5",
              "--lcm", url, "--timeout", "1"]
    hand = _cli("hardware", *common, "--no-progress", "--out", str(tmp_path / "hand"))
    control = _cli("control", *common, "--out", str(tmp_path / "control"))
    try:
        from pydrake.lcm import DrakeLcm

        lcm, seen = DrakeLcm(url), []
        lcm.Subscribe(STATUS_CHANNEL, lambda data: seen.append(decode_status(data)[0]))
        deadline = time.time() + 120
        while time.time() < deadline and not (seen and seen[-1] > 30_000):
            lcm.HandleSubscriptions(10)
            assert hand.poll() is None and control.poll() is None
        hand.send_signal(signal.SIGTERM)
        _, hand_err = hand.communicate(timeout=60)
        _, control_err = control.communicate(timeout=60)
    finally:
        for p in (hand, control):
            if p.poll() is None:
                p.kill()
    assert hand.returncode == 3 and "interrupted" in hand_err, hand_err
    from drake_pinch.result import Result

    r = Result.load(tmp_path / "hand")
    assert r.status == "interrupted" and 0.03 <= r.t[-1] < 5
    assert control.returncode == 3 and "the hand is silent" in control_err, control_err
    report = json.loads((tmp_path / "control" / "control.json").read_text())
    assert report["updates"] >= 30


@pytest.mark.slow
def test_hil_proto_cube_lockstep(tmp_path):
    """The 3-D prototype (slower than real time) as the hand, in lockstep, 0.3 s: the two
    processes reproduce the one-diagram run of the same scenario."""
    p = subprocess.run([sys.executable, "-m", "drake_pinch.cli", "hil", "proto-cube",
                        "--duration", "0.3", "--out", str(tmp_path)], capture_output=True,
                       text=True, timeout=600, env=dict(os.environ, MPLBACKEND="Agg"))
    assert p.returncode == 0, p.stderr
    c = json.loads((tmp_path / "hil.json").read_text())
    assert c["final_q_max_diff_rad"] < AGREE_RAD
    assert c["trajectory_q_max_diff_rad"] < AGREE_RAD
    assert c["status"] == {"hand": "ok", "reference": "ok"}


def test_hil_paper_parallel_lockstep(tmp_path):
    """`drake-pinch hil paper-parallel` (the hydroelastic hand, two processes over udpm on this
    host) against the one-diagram run of the scenario sampled at 1 kHz: the same joint angles
    along the run, the same φ2 − φ1 and normal forces at the end."""
    p = subprocess.run([sys.executable, "-m", "drake_pinch.cli", "hil", "paper-parallel",
                        "--mode", "lockstep", "--duration", "0.2", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=600,
                       env=dict(os.environ, MPLBACKEND="Agg"))
    assert p.returncode == 0, p.stderr
    c = json.loads((tmp_path / "hil.json").read_text())
    assert c["url"].startswith("udpm://") and c["damping"] == "hand"
    assert c["status"] == {"hand": "ok", "reference": "ok"}
    assert c["t_end"]["hand"] == pytest.approx(0.2) == c["t_end"]["reference"]
    assert c["trajectory_q_max_diff_rad"] < AGREE_RAD
    assert abs(c["phi2_minus_phi1_rad"]["diff"]) < AGREE_RAD
    assert c["normal_force_N"]["max_diff"] < 1e-4
    # the grasp holds: both tips press (f_d = 4 N; the start is 2 N per tip)
    assert min(c["normal_force_N"]["hand"]) > 1.0
    assert c["hand"]["round_trip_ms"]["n"] == 199
