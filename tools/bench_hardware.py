"""Benchmark: the controller and a stand-in hand as two processes over LCM in realtime mode.

Usage: python tools/bench_hardware.py [--scenario paper-parallel] [--backend rolling]
                                      [--gamma-deg 90] [--duration 3] [--period 0.001]
                                      [--damping hand] [--accuracy 1e-3] [--scheme S]
                                      [--fixed-step] [--fifo PRIORITY] [--out DIR]

Runs `drake-pinch hil --mode realtime` without the one-diagram reference and prints what the
hand measured: the share of periods whose command arrived by the period's boundary (the 1 kHz
deadline), the share of periods the plant itself kept real time, the round-trip latency and
the jitter of the status period (percentiles, ms), and the load average before and after (the
machine may be shared: compare figures taken at similar load only). The rolling plant's hand
steps the compiled kernels (docs/hardware.md, "The hand's plant") under the default
integration_scheme lsoda; --scheme auto (or another Drake scheme) makes it the diagram, whose
integrator --accuracy sets (default 1e-3 here: 9 derivative evaluations per 1 ms period), and
--fixed-step steps that scheme at the period without error control. --fifo runs both processes
under the real-time scheduler (docs/hardware.md, "Timing"): what a real hand's control loop
does on Linux.
"""

import argparse
import json
import os
import tempfile
from pathlib import Path

from drake_pinch.hardware.hil import control_period, format_realtime, run_hil
from drake_pinch.hardware.interface import Timing
from drake_pinch.scenario import load_scenario, scenario_variant


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="paper-parallel")
    ap.add_argument("--backend", default="rolling")
    ap.add_argument("--gamma-deg", type=float, default=90.0)
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--period", type=float)
    ap.add_argument("--damping", default="hand", choices=("hand", "controller"))
    ap.add_argument("--accuracy", type=float, default=1e-3)
    ap.add_argument("--scheme", help="simulation.simulator.integration_scheme of the hand's "
                    "plant (default the scenario's; e.g. runge_kutta2)")
    ap.add_argument("--fixed-step", action="store_true",
                    help="no error control: the scheme steps at max_step_size = the period")
    ap.add_argument("--fifo", type=int, metavar="PRIORITY",
                    help="run hand and controller under SCHED_FIFO at PRIORITY (1-99), as "
                         "`chrt -f PRIORITY` does (root or CAP_SYS_NICE)")
    ap.add_argument("--out", help="keep the run here (default a temporary folder)")
    a = ap.parse_args()
    if a.fifo is not None:
        try:  # inherited by the two processes hil starts
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(a.fifo))
        except (OSError, ValueError) as e:
            why = f"it needs root or CAP_SYS_NICE and a priority in 1-99 ({e})"
            raise SystemExit(f"bench_hardware: --fifo {a.fifo}: no SCHED_FIFO here: {why}") \
                from None
    s = scenario_variant(load_scenario(a.scenario), {
        "simulation.backend": a.backend, "simulation.duration": a.duration,
        "simulation.progress": False, "controller.gamma.kind": "constant",
        "controller.gamma.gamma_deg": a.gamma_deg, "simulation.simulator.accuracy": a.accuracy})
    if a.scheme:
        s = scenario_variant(s, {"simulation.simulator.integration_scheme": a.scheme})
    if a.fixed_step:
        s = scenario_variant(s, {"simulation.simulator.use_error_control": False,
                                 "simulation.simulator.max_step_size":
                                     control_period(s, a.period)})
    timing = Timing("realtime", control_period(s, a.period), s.digital.compute_delay).check()
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(a.out or tmp)
        c = run_hil(s, timing, out, damping=a.damping, reference=False)
    load1 = os.getloadavg()
    h = c["hand"]
    print(f"{a.scenario} on {a.backend}, gamma_s = {a.gamma_deg:g} deg, {a.duration:g} s, "
          f"T = {timing.period * 1e3:g} ms, damping by {a.damping}, hand's plant: "
          f"{c['hand'].get('plant', '?')} (scheme {s.simulation.simulator.integration_scheme}"
          f", accuracy {a.accuracy:g}), "
          f"{f'SCHED_FIFO {a.fifo}' if a.fifo is not None else 'default scheduling'}, "
          f"{c['url']}")
    print(format_realtime(h).strip())
    print(f"hand: {h['periods']} periods in {h['wall_s']:.2f} s wall "
          f"({h['sim_time_s'] / h['wall_s']:.3f}x real time); controller: "
          f"{c['control']['updates']} updates, compute p50/p99 "
          f"{c['control']['compute_ms']['p50']:.3f}/{c['control']['compute_ms']['p99']:.3f} ms")
    print(f"load average (1 min) {load0[0]:.2f} before, {load1[0]:.2f} after, on "
          f"{os.cpu_count()} cores")
    if h.get("watchdog"):
        print(h["watchdog"])
    print(json.dumps({k: h[k] for k in ("deadline_met_fraction", "realtime_fraction")}))


if __name__ == "__main__":
    main()
