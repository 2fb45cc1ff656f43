"""Benchmark: every preset case on a backend, one line each with the real-time factor and the
equilibrium residuals of Section 4 at the end of the run.

Usage: python tools/bench.py [--backend hydroelastic|rolling] [--duration 5] [--time-step DT]
                             [--resolution-hint H]

For the rolling backend it first prints the cost of one derivative evaluation and its split
(plant / controller / Lyapunov monitor / framework), measured on the first case.
"""

import argparse
import time
from contextlib import contextmanager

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


@contextmanager
def _timed(methods, totals):
    """Times every call of the (class, method name) pairs while the block runs; totals[class
    name] gets the exclusive time (minus that of timed calls nested inside, e.g. the controller
    evaluated from within the plant's kernel calc)."""
    stack = []
    originals = [(cls, name, getattr(cls, name)) for cls, name in methods]

    def wrap(cls, original):
        def wrapper(*args, **kwargs):
            stack.append(0.0)
            t0 = time.process_time()
            try:
                return original(*args, **kwargs)
            finally:
                elapsed = time.process_time() - t0
                nested = stack.pop()
                totals[cls.__name__] = totals.get(cls.__name__, 0.0) + elapsed - nested
                if stack:
                    stack[-1] += elapsed
        return wrapper

    for cls, name, original in originals:
        setattr(cls, name, wrap(cls, original))
    try:
        yield
    finally:
        for cls, name, original in originals:
            setattr(cls, name, original)


def derivative_cost(s, duration: float = 1.0) -> None:
    """Prints CPU time per derivative evaluation of the rolling diagram and its split. The
    plant's, controller's and monitor's shares are their Python callbacks timed in place (the
    compiled kernels they call included, nested callbacks excluded); "framework" is the rest
    (Drake's integrator, ports, cache, loggers, the run monitor) per derivative."""
    from drake_pinch.backends.rolling import RollingPinchPlant
    from drake_pinch.chain import JIT
    from drake_pinch.controller import PinchController
    from drake_pinch.lyapunov import LyapunovMonitor
    from drake_pinch.sim import build_diagram, make_simulator

    s.simulation.duration = duration

    def run():
        pd = build_diagram(s)
        simulator, _, _ = make_simulator(pd, s)
        simulator.Initialize()
        integrator = simulator.get_integrator()
        c0 = time.process_time()
        simulator.AdvanceTo(duration)
        return time.process_time() - c0, integrator.get_num_derivative_evaluations(), \
            integrator.get_num_steps_taken()

    cpu, n, steps = run()
    totals = {}
    methods = [(RollingPinchPlant, m) for m in (
        "_calc_kernel", "DoCalcTimeDerivatives", "_calc_finger_state", "_calc_object_state",
        "_calc_contacts", "_calc_energy_terms")]
    methods += [(PinchController, "_calc"), (LyapunovMonitor, "DoCalcTimeDerivatives"),
                (LyapunovMonitor, "_calc_energy")]
    with _timed(methods, totals):
        cpu_timed, n_timed, _ = run()
    parts = [totals.get(c.__name__, 0.0) for c in (RollingPinchPlant, PinchController,
                                                    LyapunovMonitor)]
    us = 1e6 / n_timed
    print(f"derivative cost (first {duration:g} s of {s.name}, {n} derivatives, {steps} steps, "
          f"{n / duration:.0f} derivatives/s): {cpu / n * 1e6:.1f} us CPU each, all included; "
          f"split (timed run, {cpu_timed * us:.1f} us): plant {parts[0] * us:.1f}, controller "
          f"{parts[1] * us:.1f}, monitor {parts[2] * us:.1f}, framework "
          f"{(cpu_timed - sum(parts)) * us:.1f} us; kernels: "
          f"{'compiled (numba)' if JIT else 'pure Python (numba missing)'}", flush=True)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--backend", default=backend_names()[0], choices=backend_names())
    p.add_argument("--duration", type=float, default=5.0, help="simulated seconds per case")
    p.add_argument("--time-step", type=float, help="discrete plant step (hydroelastic), s")
    p.add_argument("--resolution-hint", type=float, help="tip mesh resolution hint, m")
    a = p.parse_args()
    if a.backend == "rolling":
        derivative_cost(scenario_variant(load_scenario(CASES[0][0]), {
            "simulation.backend": "rolling", "simulation.progress": False,
            "controller.gamma.kind": "constant", "controller.gamma.gamma_deg": CASES[0][1]}))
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
