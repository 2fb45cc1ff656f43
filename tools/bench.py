"""Benchmark: every preset case on a backend, one line each with the real-time factor and the
equilibrium residuals of Section 4 at the end of the run.

Usage: python tools/bench.py [--backend hydroelastic|rolling|prototype] [--duration 5]
                             [--time-step DT] [--resolution-hint H] [--schemes lsoda,auto,fast]
                             [--cli] [--reproduce] [--yardstick SCRIPT --yardstick-python PY]

On the prototype the cases are Section 7's cube and sphere at γ_s = 0°, 45°, 90°, at the
1 kHz loop with the plant's 1 ms step (--time-step is not applied there).

For the rolling backend it first prints the cost of one derivative evaluation: for the diagram's
schemes its split (plant / controller / Lyapunov monitor / framework), for lsoda the compiled
right-hand side alone and everything else per evaluation, measured on the first case, for each
integration scheme of --schemes (default "lsoda,auto,fast": the default harness, the diagram,
the diagram's former sweep setting; docs/scenarios.md), then runs every case in each scheme,
interleaved, and prints the real-time factors, the derivatives and, for the schemes after the
first, how far the final equilibrium report's residuals are from the first's; per harness, the
real-time factor, derivatives per simulated second and CPU per derivative.

--cli times the command `drake-pinch run paper-parallel --backend rolling --duration 20`
(logging, checks, the report and the saved files included) in a fresh process per scheme,
interleaved: the run's own real-time factor (summary.json) and the whole process's.
--reproduce times `drake-pinch reproduce --backend rolling` (every case to settlement).
--yardstick runs the MuJoCo peer script (its `bench` mode, OMP_NUM_THREADS=1) with
--yardstick-python, after the cases, and prints our real-time factor over its
b_naive_rtf (the straightforward Python-controller loop at 1 kHz).

Every backend ends with the runs per core-hour of one
case (20 s rolling, 5 s hydroelastic: each run is one process on one core; the process's CPU
time of simulate() for the cases, set-up included, scaled to that duration: exact with
--duration equal to it).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

from drake_pinch.backends import backend_names
from drake_pinch.gamma import PAPER_TRANSITION
from drake_pinch.metrics import Settler, summarize
from drake_pinch.scenario import load_scenario, scenario_variant
from drake_pinch.sim import advance_to, run_counts, simulate

CASES = [
    ("paper-parallel", 0.0, False), ("paper-parallel", 45.0, False),
    ("paper-parallel", 90.0, False), ("paper-parallel", None, True),
    ("paper-trapezoid", 45.0, False), ("paper-halfdisk", 45.0, False),
    ("paper-halfdisk", 0.0, False), ("paper-halfdisk", None, True),
    ("paper-disk", 45.0, False),
]
#: The case length of the runs-per-core-hour line, per backend (s simulated).
CORE_HOUR_CASE = {"rolling": 20.0, "hydroelastic": 5.0, "prototype": 10.0}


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


def lsoda_cost(s, duration: float = 1.0) -> None:
    """Prints CPU time per derivative of integration_scheme lsoda over the first `duration` s:
    all included (LSODA, checks, logging, settle), and the compiled right-hand side alone
    (called from Python on the run's states, 20k times)."""
    import numpy as np

    from drake_pinch.backends.lsoda import _Kernels

    s = scenario_variant(s, {"simulation.duration": duration,
                             "simulation.simulator.integration_scheme": "lsoda"})
    simulate(s, observer=Settler.for_run(s))  # compiled kernels loaded
    stats = {}
    c0 = time.process_time()
    r = simulate(s, stats=stats, observer=Settler.for_run(s))
    cpu = time.process_time() - c0
    K = _Kernels(s)
    y = np.zeros(20)
    y[:6], y[6:9], y[9:15], y[15:18] = (r.finger_state[-1, :6], r.object_state[-1, :3],
                                        r.finger_state[-1, 6:], r.object_state[-1, 3:])
    n = 20000
    c1 = time.process_time()
    for _ in range(n):
        K.rhs(0.5, y)
    rhs = (time.process_time() - c1) / n
    d = stats["derivatives"]
    print(f"derivative cost (lsoda, first {duration:g} s of {s.name}, {d} derivatives, "
          f"{stats['steps']} steps, {d / duration:.0f} derivatives/s): {cpu / d * 1e6:.1f} us "
          f"CPU each, all included; the compiled right-hand side called from Python "
          f"{rhs * 1e6:.1f} us, the rest (LSODA, checks, logging) "
          f"{(cpu / d - rhs) * 1e6:.1f} us", flush=True)


def derivative_cost(s, duration: float = 1.0, scheme: str = "auto") -> None:
    """Prints CPU time per derivative evaluation of the rolling diagram and its split. The
    plant's, controller's and monitor's shares are their Python callbacks timed in place (the
    compiled kernels they call included, nested callbacks excluded); "framework" is the rest
    (Drake's integrator, ports, cache, loggers, the run monitor) per derivative."""
    from drake_pinch.backends.lyapunov import LyapunovMonitor
    from drake_pinch.backends.rolling import RollingPinchPlant
    from drake_pinch.controller import PinchController
    from drake_pinch.jit import JIT
    from drake_pinch.sim import build_diagram, make_simulator

    s = scenario_variant(s, {"simulation.duration": duration,
                             "simulation.simulator.integration_scheme": scheme})

    def run():
        pd = build_diagram(s)
        simulator, _, _ = make_simulator(pd, s)
        simulator.Initialize()
        c0 = time.process_time()
        advance_to(simulator, pd, duration)
        return (time.process_time() - c0, *run_counts(simulator, pd))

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
    print(f"derivative cost ({scheme}, first {duration:g} s of {s.name}, {n} derivatives, "
          f"{steps} steps, "
          f"{n / duration:.0f} derivatives/s): {cpu / n * 1e6:.1f} us CPU each, all included; "
          f"split (timed run, {cpu_timed * us:.1f} us): plant {parts[0] * us:.1f}, controller "
          f"{parts[1] * us:.1f}, monitor {parts[2] * us:.1f}, framework "
          f"{(cpu_timed - sum(parts)) * us:.1f} us; kernels: "
          f"{'compiled (numba)' if JIT else 'pure Python (numba missing)'}", flush=True)


def _cases(a):
    """[(case name, scheme -> Scenario)]: the Section 6 presets on a planar backend; on the
    prototype, Section 7's cube and sphere at γ_s = 0°, 45°, 90° (the cases of
    drake_pinch.reproduce.section7: the 1 kHz loop on quantised encoders, gravity on)."""
    if a.backend == "prototype":
        from drake_pinch.reproduce.section7 import GAMMAS, OBJECTS, case_scenario

        def proto(obj, g):
            def make(scheme):
                s = case_scenario(obj, g, duration=a.duration)
                return scenario_variant(s, {"tips.resolution_hint": a.resolution_hint}) \
                    if a.resolution_hint else s
            return make

        return [(f"proto-{o} gamma={g:g}", proto(o, g)) for o in OBJECTS for g in GAMMAS]
    return [(f"{preset} " + ("90->0 transition" if transition else f"gamma={gamma:g}"),
             lambda scheme, p=preset, g=gamma, tr=transition: _case_scenario(a, p, g, tr, scheme))
            for preset, gamma, transition in CASES]


def _case_scenario(a, preset, gamma, transition, scheme):
    changes = {"controller.gamma": PAPER_TRANSITION} if transition else {
        "controller.gamma.kind": "constant", "controller.gamma.gamma_deg": gamma}
    changes.update({"simulation.backend": a.backend, "simulation.duration": a.duration,
                    "simulation.progress": False})
    if scheme is not None:
        changes["simulation.simulator.integration_scheme"] = scheme
    if a.time_step:
        changes["simulation.plant.time_step"] = a.time_step
    if a.resolution_hint:
        changes["tips.resolution_hint"] = a.resolution_hint
    return scenario_variant(load_scenario(preset), changes)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--backend", default=backend_names()[0], choices=backend_names())
    p.add_argument("--duration", type=float, default=5.0, help="simulated seconds per case")
    p.add_argument("--time-step", type=float, help="discrete plant step (hydroelastic), s")
    p.add_argument("--resolution-hint", type=float, help="tip mesh resolution hint, m")
    p.add_argument("--schemes", default="lsoda,auto,fast",
                   help="rolling: simulation.simulator.integration_scheme values to compare")
    p.add_argument("--cli", action="store_true",
                   help="rolling: time `drake-pinch run paper-parallel --duration 20` per scheme")
    p.add_argument("--reproduce", action="store_true",
                   help="rolling: time `drake-pinch reproduce --backend rolling`")
    p.add_argument("--yardstick", type=Path, help="the MuJoCo peer script (its bench mode)")
    p.add_argument("--yardstick-python", default=sys.executable,
                   help="the Python that has mujoco for --yardstick")
    p.add_argument("--skip-cases", action="store_true", help="only --cli/--reproduce/--yardstick")
    a = p.parse_args()
    schemes = a.schemes.split(",") if a.backend == "rolling" else [None]
    if a.backend == "rolling":
        base = scenario_variant(load_scenario(CASES[0][0]), {
            "simulation.backend": "rolling", "simulation.progress": False,
            "controller.gamma.kind": "constant", "controller.gamma.gamma_deg": CASES[0][1]})
        for scheme in schemes:
            if a.skip_cases:
                break
            if scheme == "lsoda":
                lsoda_cost(base)
            else:
                derivative_cost(base, scheme=scheme)
    ours = {}
    if a.cli and a.backend == "rolling":
        ours = cli_runs(schemes)
    if a.reproduce and a.backend == "rolling":
        reproduce_run()
    if not a.skip_cases:
        run_cases(a, schemes)
    if a.yardstick:
        yardstick(a.yardstick, a.yardstick_python, ours)


def cli_runs(schemes, reps: int = 3) -> dict:
    """`drake-pinch run paper-parallel --backend rolling --duration 20` per scheme (lsoda
    `reps` times, the diagram's once: ~minutes), interleaved; returns {scheme: best run RTF}."""
    best = {}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(reps):
            for scheme in schemes:
                if scheme != "lsoda" and rep > 0:
                    continue
                # lsoda: the preset as it is (the default); the diagram's: its YAML
                spec = "paper-parallel"
                if scheme != "lsoda":
                    from drake_pinch.sweep import scenario_yaml

                    spec = str(Path(tmp) / f"{scheme}.yaml")
                    Path(spec).write_text(scenario_yaml(scenario_variant(
                        load_scenario("paper-parallel"),
                        {"simulation.simulator.integration_scheme": scheme})))
                out = Path(tmp) / f"{scheme}-{rep}"
                cmd = [sys.executable, "-m", "drake_pinch.cli", "run", spec, "--backend",
                       "rolling", "--duration", "20", "--out", str(out), "--no-progress"]
                t0 = time.perf_counter()
                p = subprocess.run(cmd, capture_output=True, text=True,
                                   env={**os.environ, "MPLBACKEND": "Agg"})
                wall = time.perf_counter() - t0
                if p.returncode not in (0, 4):
                    print(f"cli {scheme}: exit {p.returncode}: {p.stderr.strip()[-300:]}")
                    continue
                sm = json.loads((out / "summary.json").read_text())
                rtf = sm["real_time_factor"]
                best[scheme] = max(best.get(scheme, 0.0), rtf)
                print(f"cli run paper-parallel --backend rolling --duration 20, {scheme}: "
                      f"the run {rtf:.1f}x real time ({sm['wall_time_s']:.3f} s), the process "
                      f"{wall:.2f} s (import, the report, quicklook.png, result.npz and "
                      f"summary.json included)", flush=True)
    return best


def reproduce_run() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "drake_pinch.cli", "reproduce", "--backend", "rolling",
               "--out", tmp]
        t0 = time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, text=True,
                           env={**os.environ, "MPLBACKEND": "Agg"})
        wall = time.perf_counter() - t0
        last = p.stderr.strip().splitlines()[-3:]
        print(f"reproduce --backend rolling: exit {p.returncode}, {wall:.1f} s wall (every case "
              f"to settlement, the figures included): {' / '.join(last)}", flush=True)


def yardstick(script: Path, python: str, ours: dict) -> None:
    """The MuJoCo peer's bench (b_naive_rtf: its Python controller at 1 kHz) and our ratio."""
    cmd = [python, str(script), "bench", "--dt", "1e-3", "--T", "5", "--reps", "3"]
    p = subprocess.run(cmd, capture_output=True, text=True,
                       env={**os.environ, "OMP_NUM_THREADS": "1"})
    rows = [json.loads(line) for line in p.stdout.splitlines() if line.startswith("{")]
    rtf = [r["b_naive_rtf"] for r in rows if "b_naive_rtf" in r]
    if not rtf:
        print(f"yardstick: no b_naive_rtf (exit {p.returncode}): {p.stderr.strip()[-300:]}")
        return
    its = max(rtf)
    print(f"yardstick (MuJoCo, Python controller at 1 kHz): {its:.1f}x real time", flush=True)
    for scheme, rtf_ours in ours.items():
        print(f"  ours ({scheme}, cli run 20 s) / yardstick: {rtf_ours / its:.2f}")


def run_cases(a, schemes) -> None:
    print(f"backend {a.backend}, {a.duration:g} s simulated per case"
          + (f", schemes {', '.join(schemes)} interleaved" if schemes[0] else ""))
    print(f"{'case':34s} {'scheme':>6s} {'RTF':>6s} {'wall s':>7s} {'cpu s':>6s} "
          f"{'derivs':>7s}  {'par°':>8s} {'|fc-fd| N':>9s} {'(27)_1°':>8s} {'(27)_2°':>8s} "
          f"{'max|qd|':>8s} {'settle s':>8s} {'Δres':>8s}  status")
    totals = {sc: {"sim": 0.0, "wall": 0.0, "cpu": 0.0, "derivs": 0} for sc in schemes}
    for name, make in _cases(a):
        first = None
        for scheme in schemes:
            s = make(scheme)
            stats = {}
            c0 = time.process_time()
            r = simulate(s, stats=stats, observer=Settler.for_run(s))
            cpu = time.process_time() - c0
            sm = summarize(r)
            res = [v["residual"] for v in sm["equilibrium"].values()]
            first = res if first is None else first
            # largest change of the report's residuals against the first scheme's (° / N)
            dres = max(abs(x - y) for x, y in zip(res, first, strict=True))
            fc = max(abs(res[1]), abs(res[2]))
            settle = sm["settling_time"]
            # a discrete plant takes no derivatives; one scheme has nothing to compare with
            derivs = f"{stats['derivatives']:7d}" if stats["derivatives"] else f"{'-':>7s}"
            dres_s = f"{dres:8.1e}" if scheme not in (None, schemes[0]) else f"{'-':>8s}"
            print(f"{name:34s} {scheme or '-':>6s} {sm['real_time_factor']:6.2f} "
                  f"{sm['wall_time_s']:7.1f} {cpu:6.1f} {derivs}  "
                  f"{res[0]:+8.3f} {fc:9.2e} {res[3]:+8.3f} {res[4]:+8.3f} {res[-1]:8.1e} "
                  f"{settle if settle is not None else float('nan'):8.2f} {dres_s}  "
                  f"{sm['status']}{'' if sm['equilibrium_ok'] else ' (report: FAIL)'}",
                  flush=True)
            tot = totals[scheme]
            tot["sim"] += sm["duration"]
            tot["wall"] += sm["wall_time_s"]
            tot["cpu"] += cpu
            tot["derivs"] += stats["derivatives"]
    case_s = CORE_HOUR_CASE.get(a.backend, a.duration)
    for scheme, tot in totals.items():
        label = f" ({scheme})" if scheme else ""
        derivs = (f"; {tot['derivs'] / tot['sim']:.0f} derivatives per simulated s, "
                  f"{tot['derivs'] / tot['cpu']:.0f} per CPU s, "
                  f"{tot['cpu'] / tot['derivs'] * 1e6:.1f} us CPU per derivative, all included") \
            if tot["derivs"] else ""
        print(f"overall{label}: {tot['sim']:.1f} s simulated in {tot['wall']:.1f} s of simulation "
              f"wall time = {tot['sim'] / tot['wall']:.2f}x real time{derivs}")
        print(f"runs per core-hour{label}, one {case_s:g} s {a.backend} case: "
              f"{3600 * tot['sim'] / (tot['cpu'] * case_s):.0f} "
              f"(process CPU {tot['cpu'] * case_s / tot['sim']:.2f} s per case)")


if __name__ == "__main__":
    main()
