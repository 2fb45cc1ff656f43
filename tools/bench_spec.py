"""Expanding a sweep SPEC (drake_pinch.sweep.load_spec: every run's scenario set, validated and
written as YAML text), with the scenario text from Drake's `yaml_dump_typed` and from
drake_pinch.sweep.task.scenario_yaml (the same bytes through libyaml), interleaved in one
process so that both meet the same load; prints ms per run of each and the ratio, and checks
that both expansions give the same runs (texts and hashes). Only the expansion is timed, no run.

    python tools/bench_spec.py                        # the rolling study, axes cut to 4 points
    python tools/bench_spec.py --num 12 --repeats 1   # the whole study (10,368 runs, minutes)
    python tools/bench_spec.py --spec my-sweep.yaml
"""

import argparse
import statistics
import time
from importlib import resources
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed

from drake_pinch.sweep import load_spec
from drake_pinch.sweep import task as task_module


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--spec", type=Path, help="a SPEC file (default: the roa_rolling study)")
    p.add_argument("--num", type=int, default=4,
                   help="points per axis of the roa_rolling study (12: the study itself)")
    p.add_argument("--repeats", type=int, default=3, help="expansions of each, interleaved")
    a = p.parse_args()
    if a.spec:
        source, text = a.spec, a.spec.read_text()
    else:
        source = Path("roa_rolling.yaml")
        text = resources.files("drake_pinch.studies").joinpath(source.name).read_text()
        text = text.replace("num: 12", f"num: {a.num}")
    dumpers = {"yaml_dump_typed": yaml_dump_typed, "scenario_yaml": task_module.scenario_yaml}
    per_run = {k: [] for k in dumpers}
    runs = {}
    try:
        for k in range(a.repeats):
            order = list(dumpers) if k % 2 == 0 else list(dumpers)[::-1]
            for name in order:
                task_module.scenario_yaml = dumpers[name]  # what Task.of writes with
                task_module._SECTIONS.clear()  # each expansion starts as a sweep's does
                t0 = time.perf_counter()
                spec = load_spec(source, text)
                per_run[name].append((time.perf_counter() - t0) / len(spec.runs))
                runs[name] = [(r.hash, r.scenario_yaml) for r in spec.runs]
    finally:
        task_module.scenario_yaml = dumpers["scenario_yaml"]
    same = runs["yaml_dump_typed"] == runs["scenario_yaml"]
    print(f"{len(spec.runs)} runs per expansion, {a.repeats} expansions of each, interleaved; "
          f"the same texts and hashes: {same}")
    med = {}
    for name, v in per_run.items():
        med[name] = statistics.median(v)
        print(f"  {name:>15}: {med[name] * 1e3:6.2f} ms/run (median; each: "
              f"{', '.join(f'{x * 1e3:.2f}' for x in v)})")
    print(f"  ratio yaml_dump_typed / scenario_yaml: "
          f"{med['yaml_dump_typed'] / med['scenario_yaml']:.2f}")
    if not same:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
