"""``drake-pinch control``: the PinchController on LCM, fed by a hand's status (docs/hardware.md).

For each status the hand publishes (joint angles and velocities at its time t_k), the controller
side runs the scenario's digital loop (drake_pinch.digital): the encoders' sampling and
quantisation, noise, the velocity estimate (the same EncoderSampler, outside a diagram), the
unchanged PinchController evaluated on that sample with γ_s and f_d at t_k + compute_delay
(where the command is latched), then the torque limit; it publishes the command and logs what a
controller can know: the status, the sample it used, the torques, γ_s and f_d.

Where the scenario's plant integrates the damping term itself (Backend.implicit_damping: the
hydroelastic plant's joint PD with kp = 0, kd = k_v), the command is eq. (11) without -k_v q̇
and the hand adds the damping; otherwise it is the full eq. (11). ``damping`` overrides it for
a real hand ("controller": full eq. 11; "hand": the driver damps).

Relations checked from proprioception alone (report): φ2 − φ1 against γ_s (eq. 12; at the
paper's equilibrium they differ by β, eq. 27-28, small for soft tips), the tip line's direction
∠(p_t2 − p_t1) and its drift, the joint speeds.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..controller import PinchController
from ..digital import EncoderSampler
from ..fingers.kinematics import finger_models
from ..gamma import gamma_at
from ..result import write_atomic
from ..scenario import Scenario
from .interface import (
    COMMAND_CHANNEL,
    EXIT_RUN_FAILED,
    NUM_JOINTS,
    STATUS_CHANNEL,
    Timing,
    check_damping,
    decode_status,
    encode_command,
    percentiles,
    utime_of,
)

CONTROL_FILE, REPORT_FILE = "control.npz", "control.json"


class DigitalController:
    """One sample of the digital loop and the controller: :meth:`step` (t, true-or-measured
    state x (12)) -> the command (6)."""

    def __init__(self, s: Scenario, timing: Timing, damping: str | None = None):
        d = s.digital
        self.s, self.timing = s, timing
        self.controller = PinchController(finger_models(s), s.tips.radius, s.controller.k_v)
        self.context = self.controller.CreateDefaultContext()
        self.damping = damping = check_damping(s, damping)
        self.port = self.controller.GetOutputPort(
            "torque_without_damping" if damping == "hand" else "torque")
        self.full = self.controller.GetOutputPort("torque")
        self.encoder = EncoderSampler(timing.period, d.encoder_resolution_deg,
                                      d.velocity_estimate, d.velocity_cutoff_hz, d.noise_deg,
                                      d.seed)
        self.limit = d.torque_limit
        self.sample = None
        self._warm_up()

    def _warm_up(self) -> None:
        """Evaluates the torque once (the compiled kernel compiles on its first call, seconds
        that must not fall into the first period)."""
        c = self.context
        # Fixed once; each step writes into them (a FixValue per step cost more than the
        # rest of the step together: 0.19 -> 0.07 ms); GetMutableData() is what tells the
        # context that the value changed
        self._inputs = {name: self.controller.GetInputPort(name).FixValue(c, value)
                        for name, value in (("finger_state", np.zeros(2 * NUM_JOINTS)),
                                            ("gamma_s", [0.0]),
                                            ("f_d", [self.s.controller.f_d]))}
        self.port.Eval(c)
        self.full.Eval(c)

    def step(self, t: float, x: np.ndarray, start_q: np.ndarray | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """(command, full eq. 11, the sample used, γ_s) for the status x at t; `start_q`, the
        angles at start-up, initialises the encoders on the first call (default x's)."""
        if self.sample is None:  # the diagram's initialisation event, then the update at t = 0
            x0 = np.array(x, float)
            if start_q is not None:
                x0[:NUM_JOINTS] = start_q
            self.sample = self.encoder.first_sample(x0)
        self.sample = self.encoder.next_sample(x, self.sample)
        gamma = gamma_at(self.s.controller.gamma, t + self.timing.compute_delay)
        c = self.context
        for name, value in (("finger_state", self.sample), ("gamma_s", [gamma]),
                            ("f_d", [self.s.controller.f_d])):
            self._inputs[name].GetMutableData().get_mutable_value().SetFromVector(value)
        u = np.array(self.port.Eval(c), float)
        # the full eq. (11) for the log: the port's own where it is the full one, else
        # (torque_without_damping) less k_v q̇ of the same sample, as the "torque" port
        # computes it (one evaluation of the controller per period, not two)
        full = u.copy() if self.damping != "hand" else \
            u - self.s.controller.k_v * self.sample[NUM_JOINTS:]
        if self.limit > 0:
            u = np.clip(u, -self.limit, self.limit)
        return u, full, self.sample.copy(), gamma


@dataclass
class ControlLog:
    """What the controller side saw and sent (control.npz), one row per status answered."""

    t: list = field(default_factory=list)  # the status time t_k (s)
    status: list = field(default_factory=list)  # (12) [q, q̇] as received
    sample: list = field(default_factory=list)  # (12) what the controller used
    command: list = field(default_factory=list)  # (6) sent
    torque: list = field(default_factory=list)  # (6) the full eq. (11)
    gamma: list = field(default_factory=list)  # γ_s (rad)
    compute_s: list = field(default_factory=list)  # wall s from receipt to publication
    interval_s: list = field(default_factory=list)  # wall s between statuses received

    def arrays(self) -> dict:
        return {k: np.asarray(v, float) for k, v in self.__dict__.items()}


def run_control(s: Scenario, url: str, timing: Timing, duration: float | None = None,
                damping: str | None = None) -> tuple[ControlLog, dict, int]:
    """Serves the hand at `url` until the status of duration - T is answered; returns (the
    log, the report, the exit code: 0, or 3 for a silent hand)."""
    from .interface import open_lcm

    timing.check()
    lcm = open_lcm(url) if isinstance(url, str) else url  # or an open DrakeLcm
    inbox: list[tuple[float, bytes]] = []
    lcm.Subscribe(STATUS_CHANNEL, lambda data: inbox.append((time.perf_counter(), data)))
    ctl = DigitalController(s, timing, damping)
    duration = s.simulation.duration if duration is None else duration
    end = utime_of(duration) - utime_of(timing.period)
    log = ControlLog()
    answered: dict[int, bytes] = {}
    last = time.perf_counter()
    limit, code, message = timing.wait, 0, ""
    last_recv = None
    while True:
        lcm.HandleSubscriptions(1)
        now = time.perf_counter()
        if not inbox:
            if now - last > limit:
                code = EXIT_RUN_FAILED
                where = (f"after t = {log.t[-1]:.4f} s" if log.t else "before its first status")
                message = (f"the hand is silent: no status on {STATUS_CHANNEL} for {limit:g} s "
                           f"{where}")
                break
            continue
        got, inbox[:] = list(inbox), []
        if timing.mode == "realtime":
            got = got[-1:]  # only the newest state matters
        for w, data in got:
            # HardwareError (exit 2) before any command
            utime, x, _, start_q = decode_status(data, with_start=True)
            last, limit = w, timing.timeout
            if utime in answered:  # a re-published status: the same answer again
                lcm.Publish(COMMAND_CHANNEL, answered[utime])
                continue
            if log.t and utime < utime_of(log.t[-1]):
                continue  # older than one answered already
            t = utime * 1e-6
            u, full, sample, gamma = ctl.step(t, x, start_q)
            msg = encode_command(utime, u)
            lcm.Publish(COMMAND_CHANNEL, msg)
            sent = time.perf_counter()
            answered = {utime: msg}
            log.t.append(t)
            log.status.append(x)
            log.sample.append(sample)
            log.command.append(u)
            log.torque.append(full)
            log.gamma.append(gamma)
            log.compute_s.append(sent - w)
            if last_recv is not None:
                log.interval_s.append(w - last_recv)
            last_recv = w
        if log.t and utime_of(log.t[-1]) >= end:
            break
    report = control_report(s, log, timing, ctl.damping)
    report["status"] = "ok" if code == 0 else "silent hand"
    report["message"] = message
    return log, report, code


def control_report(s: Scenario, log: ControlLog, timing: Timing, damping: str) -> dict:
    """The relations a controller can check from the joint state alone, at the end of the
    log, and the loop's timing (percentiles, ms)."""
    rep = {"mode": timing.mode, "period_s": timing.period, "damping": damping,
           "updates": len(log.t)}
    if not log.t:
        return rep
    a = log.arrays()
    q = a["status"][:, :NUM_JOINTS]
    rel = q[:, 3:].sum(1) - q[:, :3].sum(1)
    f1, f2 = finger_models(s)
    line = np.array([math.atan2(*(lambda d: (d[1], d[0]))(f2.tip(qi[3:])[0] - f1.tip(qi[:3])[0]))
                     for qi in q])
    tail = a["t"] >= a["t"][-1] - max(0.1 * (a["t"][-1] - a["t"][0]), timing.period)
    drift = float(np.ptp(np.unwrap(line[tail]))) if tail.sum() > 1 else 0.0
    rep.update({
        "t_end": float(a["t"][-1]),
        "phi2_minus_phi1_deg": float(np.degrees(rel[-1])),
        "gamma_s_deg": float(np.degrees(a["gamma"][-1])),
        "phi_error_deg": float(np.degrees(rel[-1] - a["gamma"][-1])),
        "tip_line_deg": float(np.degrees(line[-1])),
        "tip_line_drift_deg": float(np.degrees(drift)),
        "tip_distance_m": float(np.linalg.norm(f2.tip(q[-1, 3:])[0] - f1.tip(q[-1, :3])[0])),
        "max_joint_speed_end": float(np.abs(a["status"][-1, NUM_JOINTS:]).max()),
        "max_torque_Nm": float(np.abs(a["command"]).max()),
        "compute_ms": percentiles(a["compute_s"], 1e3),
        "status_interval_ms": percentiles(a["interval_s"], 1e3)})
    return rep


def save_control(log: ControlLog, report: dict, out: str | Path) -> tuple[Path, Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    import io

    buf = io.BytesIO()
    np.savez_compressed(buf, **log.arrays())
    write_atomic(out / CONTROL_FILE, buf.getvalue())
    write_atomic(out / REPORT_FILE, (json.dumps(report, indent=2) + "\n").encode())
    return out / CONTROL_FILE, out / REPORT_FILE


def format_control_report(rep: dict) -> str:
    if not rep.get("updates"):
        return "control: no status answered"
    lines = [f"control ({rep['mode']}, T = {rep['period_s'] * 1e3:g} ms, damping by "
             f"{rep['damping']}): {rep['updates']} updates to t = {rep['t_end']:.3f} s",
             f"  phi2 - phi1 = {rep['phi2_minus_phi1_deg']:.3f} deg, gamma_s = "
             f"{rep['gamma_s_deg']:.3f} deg (difference {rep['phi_error_deg']:+.3f} deg)",
             f"  tip line at {rep['tip_line_deg']:.3f} deg (drift {rep['tip_line_drift_deg']:.4f}"
             f" deg over the last 10 %), tips {rep['tip_distance_m'] * 1e3:.2f} mm apart, "
             f"joint speeds <= {rep['max_joint_speed_end']:.2e} rad/s",
             f"  compute p50/p99 {_ms(rep['compute_ms'])}, status interval p50/p99 "
             f"{_ms(rep['status_interval_ms'])}"]
    return "\n".join(lines)


def _ms(p: dict) -> str:
    if not p.get("n"):
        return "-"
    return f"{p['p50']:.3f}/{p['p99']:.3f} ms"
