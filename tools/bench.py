"""Benchmark: every preset case on a backend, one line each with the real-time factor and the
equilibrium residuals of Section 4 at the end of the run.

Usage: python tools/bench.py [--backend hydroelastic|rolling] [--duration 5] [--time-step DT]
                             [--resolution-hint H]
"""

import argparse
import time

from drake_pinch.backends import backend_names
from drake_pinch.gamma import PAPER_TRANSITION
from drake_pinch.metrics import summarize
from drake_pinch.scenario import load_scenario, scenario_variant
from drake_pinch.sim import simulate

CASES = [
    ("paper-parallel", 0.0, False), ("paper-parallel", 45.0, False),
    ("paper-parallel", 90.0, False), ("paper-parallel", None, True),
    ("paper-trapezoid", 45.0, False), ("paper-halfdisk", 45.0, False),
    ("paper-halfdisk", 0.0, False), ("paper-halfdisk", None, True),
    ("paper-disk", 45.0, False),
]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--backend", default=backend_names()[0], choices=backend_names())
    p.add_argument("--duration", type=float, default=5.0, help="simulated seconds per case")
    p.add_argument("--time-step", type=float, help="discrete plant step (hydroelastic), s")
    p.add_argument("--resolution-hint", type=float, help="tip mesh resolution hint, m")
    a = p.parse_args()
    print(f"backend {a.backend}, {a.duration:g} s simulated per case")
    print(f"{'case':34s} {'RTF':>6s} {'wall s':>7s}  {'par°':>8s} {'|fc-fd| N':>9s} "
          f"{'(27)_1°':>8s} {'(27)_2°':>8s} {'max|qd|':>8s} {'settle s':>8s}  status")
    total_sim = total_wall = 0.0
    for preset, gamma, transition in CASES:
        changes = {"controller.gamma": PAPER_TRANSITION} if transition else {
            "controller.gamma.kind": "constant", "controller.gamma.gamma_deg": gamma}
        changes.update({"simulation.backend": a.backend, "simulation.duration": a.duration,
                        "simulation.progress": False})
        if a.time_step:
            changes["simulation.plant.time_step"] = a.time_step
        if a.resolution_hint:
            changes["tips.resolution_hint"] = a.resolution_hint
        s = scenario_variant(load_scenario(preset), changes)
        t0 = time.perf_counter()
        r = simulate(s)
        wall = time.perf_counter() - t0
        sm = summarize(r)
        eq = {k: v for k, v in sm["equilibrium"].items()}
        res = [v["residual"] for v in eq.values()]
        name = f"{preset} " + ("90->0 transition" if transition else f"gamma={gamma:g}")
        fc = max(abs(res[1]), abs(res[2]))
        settle = sm["settling_time"]
        print(f"{name:34s} {sm['real_time_factor']:6.2f} {wall:7.1f}  {res[0]:+8.3f} "
              f"{fc:9.2e} {res[3]:+8.3f} {res[4]:+8.3f} {res[-1]:8.1e} "
              f"{settle if settle is not None else float('nan'):8.2f}  "
              f"{sm['status']}{'' if sm['equilibrium_ok'] else ' (report: FAIL)'}", flush=True)
        total_sim += sm["duration"]
        total_wall += sm["wall_time_s"]
    print(f"overall: {total_sim:.1f} s simulated in {total_wall:.1f} s of simulation wall time "
          f"= {total_sim / total_wall:.2f}x real time")


if __name__ == "__main__":
    main()
