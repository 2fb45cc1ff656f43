"""Spot-checks the rolling model's region-of-attraction boundary on the hydroelastic plant.

Reads the results.csv of `drake-pinch sweep --study roa_rolling`, picks starts on both sides
of the boundary (grid neighbours, same object and orientation, one h step apart, whose classes
differ: lost vs holding first, then static vs still moving), writes a sweep SPEC that runs the
same starts on the hydroelastic backend (zip axes over the picked points) and, with --run, runs
it and prints where the two plants agree and disagree.

Usage: python tools/roa_spotcheck.py ROLLING_SWEEP_DIR OUT_DIR [--num 60] [--run] [--jobs 2]
"""

import argparse
import subprocess
import sys
from pathlib import Path

import yaml

from drake_pinch.studies.figures import START_CLASSES, start_class
from drake_pinch.sweep import read_table

FIELDS = ("initial.contact_heights[0]", "initial.contact_heights[1]",
          "initial.relative_orientation_deg", "initial.phi1_deg", "object.shape",
          "object.vertices")


def _key(r):
    return (r["object.shape"], str(r["object.vertices"]), r["initial.relative_orientation_deg"])


def boundary_points(rows: list[dict], num: int) -> list[dict]:
    """Rows on either side of a class change between h-grid neighbours (lost/holding pairs
    first), at most `num`, spread over the objects and orientations."""
    by = {}
    for r in rows:
        by.setdefault(_key(r), {})[(r["initial.contact_heights[0]"],
                                    r["initial.contact_heights[1]"])] = r
    pairs_lost, pairs_rest = [], []
    for cells in by.values():
        h1s = sorted({h for h, _ in cells})
        h2s = sorted({h for _, h in cells})
        for (a, b), r in cells.items():
            i, j = h1s.index(a), h2s.index(b)
            for di, dj in ((1, 0), (0, 1)):
                if i + di >= len(h1s) or j + dj >= len(h2s):
                    continue
                q = cells.get((h1s[i + di], h2s[j + dj]))
                if q is None:
                    continue
                ca, cb = start_class(r), start_class(q)
                if ca == cb or 0 in (ca, cb):
                    continue
                (pairs_lost if 1 in (ca, cb) else pairs_rest).append((r, q))
    picked, seen = [], set()
    for pairs in (pairs_lost, pairs_rest):
        step = max(1, len(pairs) // max(1, (num - len(picked)) // 2))
        for r, q in pairs[::step]:
            for x in (r, q):
                ident = (_key(x), x["initial.contact_heights[0]"],
                         x["initial.contact_heights[1]"])
                if ident not in seen and len(picked) < num:
                    seen.add(ident)
                    picked.append(x)
    return picked


def spec_for(points: list[dict], duration: float) -> dict:
    return {
        "name": "roa_spotcheck", "description": "roa_rolling boundary starts, hydroelastic",
        "base": "paper-parallel",
        "set": {"simulation.backend": "hydroelastic", "simulation.duration": duration,
                "controller.gamma.gamma_deg": 0.0},
        "axes": [{"zip": [{"path": f, "values": [p[f] for p in points]} for f in FIELDS]}],
    }


def compare(rolling: list[dict], hydro: list[dict]) -> None:
    def ident(r):
        return (r["object.shape"], str(r["object.vertices"]),
                r["initial.relative_orientation_deg"], r["initial.contact_heights[0]"],
                r["initial.contact_heights[1]"])

    roll = {ident(r): r for r in rolling}
    agree = {"both lose": 0, "both hold": 0, "rolling holds, hydroelastic loses": 0,
             "rolling loses, hydroelastic holds": 0, "no start on one": 0}
    for h in hydro:
        r = roll.get(ident(h))
        if r is None:
            continue
        cr, ch = start_class(r), start_class(h)
        if 0 in (cr, ch):
            agree["no start on one"] += 1
        elif (cr == 1) and (ch == 1):
            agree["both lose"] += 1
        elif cr != 1 and ch != 1:
            agree["both hold"] += 1
        elif cr != 1:
            agree["rolling holds, hydroelastic loses"] += 1
            print(f"  disagree: {ident(h)[0]} φ={ident(h)[2]:.0f}° h1={ident(h)[3] * 1e3:.1f} "
                  f"h2={ident(h)[4] * 1e3:.1f} mm: rolling {START_CLASSES[cr]}, hydroelastic "
                  f"{START_CLASSES[ch]} ({h['message'][:70]})")
        else:
            agree["rolling loses, hydroelastic holds"] += 1
            print(f"  disagree: {ident(h)[0]} φ={ident(h)[2]:.0f}° h1={ident(h)[3] * 1e3:.1f} "
                  f"h2={ident(h)[4] * 1e3:.1f} mm: rolling {START_CLASSES[cr]} "
                  f"({r['message'][:70]}), hydroelastic {START_CLASSES[ch]}")
    print("spot-check:", ", ".join(f"{k} {v}" for k, v in agree.items()))
    pairs = {}
    for h in hydro:
        r = roll.get(ident(h))
        if r is not None:
            key = (START_CLASSES[start_class(r)], START_CLASSES[start_class(h)])
            pairs[key] = pairs.get(key, 0) + 1
    print("| rolling | hydroelastic | starts |\n|---|---|---|")
    for (cr, ch), n in sorted(pairs.items(), key=lambda kv: -kv[1]):
        print(f"| {cr} | {ch} | {n} |")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("rolling", type=Path)
    p.add_argument("out", type=Path)
    p.add_argument("--num", type=int, default=60)
    p.add_argument("--duration", type=float, default=4.0)
    p.add_argument("--run", action="store_true")
    p.add_argument("--jobs", type=int, default=2)
    a = p.parse_args()
    table = a.rolling / "results.csv"
    if not table.is_file():
        sys.exit(f"roa_spotcheck: {table} does not exist (give the --out folder of a "
                 "`drake-pinch sweep --study roa_rolling` run)")
    rows = read_table(table)
    missing = [f for f in FIELDS if rows and f not in rows[0]]
    if missing:
        sys.exit(f"roa_spotcheck: {table} has no column {', '.join(map(repr, missing))}: the "
                 "starts are read per row, so the SPEC must vary each of "
                 f"{', '.join(FIELDS)} as an axis (the shipped roa_rolling study does)")
    points = boundary_points(rows, a.num)
    a.out.mkdir(parents=True, exist_ok=True)
    spec = a.out / "roa_spotcheck.yaml"
    spec.write_text(yaml.safe_dump(spec_for(points, a.duration), sort_keys=False))
    print(f"{len(points)} boundary starts -> {spec}")
    if a.run:
        subprocess.run([sys.executable, "-m", "drake_pinch.cli", "sweep", str(spec), "--out",
                        str(a.out / "sweep"), "--jobs", str(a.jobs)], check=False)
    table = a.out / "sweep" / "results.csv"
    if table.is_file():
        compare(rows, read_table(table))


if __name__ == "__main__":
    main()
