"""``drake-pinch hil``: the hand and the controller as two processes over LCM, compared with
the same scenario simulated in one diagram (docs/hardware.md).

Transport: ``udpm://239.255.76.67:PORT?ttl=0``, multicast that stays on this host (ttl 0),
with a UDP port free at the start so that two runs side by side do not hear each other.
It needs no relay process (``tcpq://`` needs an LCM TCP relay: LCM's Java TCPService, not a
dependency here, docs/hardware.md); where multicast has no route, the URL check says so and how
to add one.

The reference is the scenario with the digital loop sampled at the control period
(``digital.sample_period`` = T, ``compute_delay`` as in the scenario): the read-compute-write
cycle that lockstep reproduces, so in lockstep the two agree to the integrator's accuracy.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed

from ..result import Result, write_atomic
from ..scenario import Scenario, scenario_variant
from .interface import DEFAULT_GROUP, EXIT_RUN_FAILED, HardwareError, Timing, check_damping

HIL_FILE = "hil.json"


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("", 0))
        return sock.getsockname()[1]


def loopback_url(port: int | None = None) -> str:
    return f"udpm://{DEFAULT_GROUP}:{port or free_udp_port()}?ttl=0"


def control_period(s: Scenario, period: float | None) -> float:
    """The control period: `period`, else the scenario's digital.sample_period, else 1 ms;
    HardwareError when `period` contradicts the scenario's."""
    sp = s.digital.sample_period
    if period is None:
        return sp if sp > 0 else 1e-3
    if sp > 0 and abs(period - sp) > 1e-12:
        raise HardwareError(f"--period {period:g} s differs from the scenario's "
                            f"digital.sample_period {sp:g} s")
    return period


def reference_scenario(s: Scenario, timing: Timing) -> Scenario:
    """`s` with its digital loop sampled at the control period: the one-diagram twin."""
    return scenario_variant(s, {"digital.sample_period": timing.period,
                                "digital.compute_delay": timing.compute_delay,
                                "simulation.settle.enabled": False}, force=True)


def _command(*args: str) -> list[str]:
    return [sys.executable, "-m", "drake_pinch.cli", *args]


def run_hil(s: Scenario, timing: Timing, out: Path, url: str | None = None,
            damping: str | None = None, reference: bool = True, echo=print) -> dict:
    """Runs hand and controller as two processes at `url` (default: a loopback multicast
    URL of a free port), then the one-diagram reference; writes OUT/hand, OUT/control,
    OUT/reference and OUT/hil.json; returns the comparison."""
    from .interface import check_lcm_url

    if url is not None and url.startswith("memq:"):
        raise HardwareError(f"--lcm {url!r}: memq:// lives in one process; hil runs two "
                            "(give a udpm:// or tcpq:// URL, or leave --lcm out)")
    url = check_lcm_url(url or loopback_url())
    damping = check_damping(s, damping)
    out.mkdir(parents=True, exist_ok=True)
    scen = out / "scenario.yaml"
    write_atomic(scen, yaml_dump_typed(s).encode())
    common = ["--lcm", url, "--mode", timing.mode, "--period", repr(timing.period),
              "--timeout", repr(timing.timeout), "--wait", repr(timing.wait), "--damping", damping]
    env = dict(os.environ)
    env.setdefault("MPLBACKEND", "Agg")
    logs = {}
    procs = {}
    t0 = time.perf_counter()
    try:
        for name, args in (("hand", ["hardware", str(scen), *common, "--no-progress",
                                     "--out", str(out / "hand")]),
                           ("control", ["control", str(scen), *common,
                                        "--out", str(out / "control")])):
            logs[name] = open(out / f"{name}.log", "wb")
            procs[name] = subprocess.Popen(_command(*args), stdout=logs[name],
                                           stderr=subprocess.STDOUT, env=env)
        codes = {name: p.wait() for name, p in procs.items()}
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.terminate()
                p.wait()
        for fh in logs.values():
            fh.close()
    wall = time.perf_counter() - t0
    comparison = {"url": url, "mode": timing.mode, "period_s": timing.period,
                  "compute_delay_s": timing.compute_delay, "damping": damping, "exit_codes": codes,
                  "wall_s": wall}
    for name, code in codes.items():
        if code != 0:
            tail = (out / f"{name}.log").read_text(errors="replace").strip().splitlines()
            raise HardwareError(f"the {name} process ended with exit code {code}: "
                                f"{tail[-1] if tail else '(no output)'}", EXIT_RUN_FAILED)
    hand = Result.load(out / "hand")
    comparison["hand"] = json.loads((out / "hand" / "hardware.json").read_text())
    comparison["control"] = json.loads((out / "control" / "control.json").read_text())
    if reference:
        from .. import metrics
        from ..sim import simulate

        echo("drake-pinch hil: the same scenario in one diagram (the reference)")
        ref = simulate(reference_scenario(s, timing), progress=False,
                       hand_damping=damping == "hand")
        metrics.save(ref, out / "reference")
        comparison.update(compare(hand, ref))
    write_atomic(out / HIL_FILE, (json.dumps(comparison, indent=2) + "\n").encode())
    return comparison


def compare(hand: Result, ref: Result) -> dict:
    """Final joint angles, φ2 − φ1, normal forces; and the largest joint-angle difference on
    the samples both logged (rad)."""
    qh, qr = hand.finger_state[-1, :6], ref.finger_state[-1, :6]
    rel = lambda q: q[3:].sum() - q[:3].sum()  # noqa: E731
    n = min(len(hand.t), len(ref.t))
    same_t = np.allclose(hand.t[:n], ref.t[:n], atol=1e-9)
    diff = np.abs(hand.finger_state[:n, :6] - ref.finger_state[:n, :6]) if same_t else None
    fh, fr = hand.contacts[-1, [0, 7]], ref.contacts[-1, [0, 7]]
    return {
        "t_end": {"hand": float(hand.t[-1]), "reference": float(ref.t[-1])},
        "status": {"hand": hand.status, "reference": ref.status},
        "final_q_max_diff_rad": float(np.abs(qh - qr).max()),
        "trajectory_q_max_diff_rad": None if diff is None else float(diff.max()),
        "phi2_minus_phi1_rad": {"hand": float(rel(qh)), "reference": float(rel(qr)),
                                "diff": float(rel(qh) - rel(qr))},
        "normal_force_N": {"hand": [float(v) for v in fh], "reference": [float(v) for v in fr],
                           "max_diff": float(np.abs(fh - fr).max())},
    }


def format_hil(c: dict) -> str:
    lines = [f"hil ({c['mode']}, {c['url']}, T = {c['period_s'] * 1e3:g} ms): two processes "
             f"in {c['wall_s']:.1f} s wall"]
    if "final_q_max_diff_rad" in c:
        p = c["phi2_minus_phi1_rad"]
        f = c["normal_force_N"]
        traj = c["trajectory_q_max_diff_rad"]
        lines += [
            f"  vs one diagram: final joint angles differ by <= {c['final_q_max_diff_rad']:.2e} "
            f"rad (whole run {traj:.2e} rad)" if traj is not None else
            f"  vs one diagram: final joint angles differ by <= {c['final_q_max_diff_rad']:.2e} "
            "rad",
            f"  phi2 - phi1 = {np.degrees(p['hand']):.4f} deg (reference "
            f"{np.degrees(p['reference']):.4f} deg)",
            f"  normal forces {f['hand'][0]:.4f}, {f['hand'][1]:.4f} N (reference "
            f"{f['reference'][0]:.4f}, {f['reference'][1]:.4f} N)"]
    h = c["hand"]
    if h.get("round_trip_ms"):
        r = h["round_trip_ms"]
        lines.append(f"  round trip p50/p99/max {r['p50']:.3f}/{r['p99']:.3f}/{r['max']:.3f} ms "
                     f"over {r['n']} periods")
    if h.get("latency_ms"):
        lines.append(format_realtime(h))
    return "\n".join(lines)


def format_realtime(h: dict) -> str:
    """The realtime statistics of a hand's hardware.json, in one line."""
    r, j = h["latency_ms"], h["jitter_ms"]
    pct = (lambda p: "-" if not p["n"] else f"{p['p50']:.3f}/{p['p99']:.3f}")  # noqa: E731
    return (f"  deadline met in {100 * h['deadline_met_fraction']:.2f} % of {h['periods']} "
            f"periods ({h['deadline_misses']} missed); plant step within T in "
            f"{100 * h['realtime_fraction']:.2f} % ({h['plant_overruns']} overruns, "
            f"{h['periods_behind']} periods behind schedule); latency "
            f"p50/p99 {pct(r)} ms; jitter p50/p99 {pct(j)} ms")
