"""The Drake diagram's reference runs for integration_scheme lsoda (tests/test_lsoda.py).

Runs every rolling case of `drake-pinch reproduce` (to settlement, its 150 s cap) and three
seeded random convex polygons (the robustness study's generator, γ_s = 0°, to settlement) on
the rolling backend's Drake diagram (integration_scheme auto) at accuracy ACCURACY, and writes
what the test compares lsoda against to tests/data/lsoda_reference.json: per case its scenario
(YAML, the diagram's), status, end time, the joint angles, object angle and normal forces at
every whole second and at the end, and which relations of the equilibrium report hold at the
end. Minutes of CPU per case: run it again after a change of the model, the controller or the
settle rule (the test's live diagram case says when the file no longer matches the diagram).

Usage: python tools/lsoda_reference.py [--jobs 2] [--only NAME ...] [--all] [--out FILE]
"""

import argparse
import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

ACCURACY = 1e-10
POLYGON_SEEDS = (11, 12, 13)
#: Roughly where each object's runs settle (s simulated), to run the short ones first.
EXPECTED_END = {"disk": 3.0, "polygon11": 9.0, "polygon12": 14.0, "polygon13": 14.0,
                "halfdisk": 40.0, "parallel": 35.0, "trapezoid": 90.0}
OUT = Path(__file__).resolve().parents[1] / "tests" / "data" / "lsoda_reference.json"


def reference_scenarios() -> dict:
    """{case name: Scenario}: the reproduce cases on the rolling backend and the polygons, with
    integration_scheme auto at ACCURACY."""
    from drake_pinch.reproduce.section6 import cases, scenario_for
    from drake_pinch.scenario import load_scenario, scenario_variant
    from drake_pinch.sweep import random_convex_polygon

    out = {c.name: scenario_for(c) for c in cases(["rolling"])}
    polygon = out["parallel-gamma0-rolling"]
    for seed in POLYGON_SEEDS:
        vertices = random_convex_polygon(np.random.default_rng(seed), (5, 8), (0.008, 0.011),
                                         (0.012, 0.02))
        s = scenario_variant(load_scenario("paper-parallel"), {
            "object.shape": "polygon", "object.vertices": vertices})
        s.simulation = polygon.simulation
        s.name = f"polygon{seed}-gamma0-rolling"
        out[s.name] = scenario_variant(s, {"controller.gamma.kind": "constant",
                                           "controller.gamma.gamma_deg": 0.0})
    for s in out.values():
        s.simulation.simulator.integration_scheme = "auto"
        s.simulation.simulator.accuracy = ACCURACY
    return out


def digest(result) -> dict:
    """What the test compares: status, end, samples at whole seconds and the end, verdicts."""
    from drake_pinch.metrics import relations, series

    t = result.t
    picks = sorted({int(i) for i in np.searchsorted(t, np.arange(0.0, t[-1], 1.0))}
                   | {len(t) - 1})
    ser = series(result)
    return {
        "status": result.status, "end": float(t[-1]),
        "settled": result.status_message.startswith("settled:"),
        "t": [float(t[i]) for i in picks],
        "q": [result.finger_state[i, :6].tolist() for i in picks],
        "theta_o": [float(result.object_state[i, 2]) for i in picks],
        "f": [ser.f[i].tolist() for i in picks],
        "holds": {r.name: bool(r.holds[-1]) for r in relations(result, ser)},
    }


def run_case(item):
    from drake_pinch.metrics import Settler
    from drake_pinch.scenario import parse_scenario
    from drake_pinch.sim import simulate

    name, text = item
    s = parse_scenario(text, name)
    result = simulate(s, progress=False, observer=Settler.for_run(s))
    return name, {"scenario": text, **digest(result)}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--only", nargs="*", help="these cases (default: those not in the file)")
    p.add_argument("--all", action="store_true", help="every case, also those in the file")
    p.add_argument("--out", type=Path, default=OUT)
    a = p.parse_args()
    from drake_pinch.sweep import scenario_yaml

    old = json.loads(a.out.read_text()) if a.out.is_file() else {}
    cases = old.get("cases", {})
    scenarios = reference_scenarios()
    names = a.only if a.only else [k for k in scenarios if k not in cases or a.all]
    # The shortest runs first (the cap is the same; the settled ones end early).
    names = sorted(names, key=lambda k: EXPECTED_END.get(k.split("-")[0], 60.0))
    todo = [(k, scenario_yaml(scenarios[k])) for k in names]
    with ProcessPoolExecutor(a.jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        for future in as_completed([pool.submit(run_case, item) for item in todo]):
            name, entry = future.result()
            if entry["status"] == "interrupted":  # not a reference: run it again
                print(f"{name}: interrupted, not recorded", flush=True)
                continue
            cases[name] = entry
            print(f"{name}: {entry['status']} at {entry['end']:.2f} s, settled "
                  f"{entry['settled']}", flush=True)
            a.out.parent.mkdir(parents=True, exist_ok=True)
            a.out.write_text(json.dumps({"accuracy": ACCURACY, "cases": cases}, indent=1)
                             + "\n")


if __name__ == "__main__":
    main()
