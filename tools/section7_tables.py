"""Puts the tables of a `drake-pinch reproduce --section 7` run into docs/section7.md.

Usage: python tools/section7_tables.py RUN_FOLDER [DOC]

Reads RUN_FOLDER/summary.csv (the columns of drake_pinch.reproduce.section7.write_summary) and
replaces, in DOC (default docs/section7.md), the text between the markers

    <!-- section7:NAME -->  ...  <!-- /section7:NAME -->

with a Markdown table: NAME "summary" is every row and column of the run; NAME "verdicts" the
case, verdict and reasons; NAME "gains" joint 1's two readings (the full cases and their
"-joint1_at_joint" rows: sag, object drift, orientation error). A marker pair whose rows the run
does not have is left as it is (so a run of some cases, `--only`, updates only theirs).
"""

from __future__ import annotations

import csv
import re
import sys
from pathlib import Path

GAIN_COLUMNS = ("case", "verdict", "joint1_sag_deg", "object_drift_mm_s",
                "final_rel_minus_gamma_deg", "residual27_1_deg", "residual27_2_deg",
                "end_mean_joint_speed", "object_drop_mm")


def _cell(v: str) -> str:
    try:
        x = float(v)
    except ValueError:
        return v.replace("|", "\\|") if v else "n/a"
    return f"{x:.4g}"


def _table(rows: list[dict], keys) -> str:
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(_cell(r.get(k, "")) for k in keys) + " |" for r in rows]
    return "\n".join(lines)


def tables(rows: list[dict]) -> dict[str, str]:
    out = {"summary": _table(rows, list(rows[0])),
           "verdicts": _table(rows, ("case", "verdict", "why"))}
    names = {r["case"] for r in rows}
    gains = [r for r in rows if r["case"].endswith("-joint1_at_joint")
             or f"{r['case']}-joint1_at_joint" in names]
    if any(r["case"].endswith("-joint1_at_joint") for r in gains):
        out["gains"] = _table(gains, GAIN_COLUMNS)
    return out


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    run = Path(args.pop(0))
    doc = Path(args.pop(0)) if args and not args[0].startswith("--") else Path("docs/section7.md")
    with open(run / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        print(f"{run / 'summary.csv'} has no rows", file=sys.stderr)
        return 2
    text = doc.read_text()
    for name, table in tables(rows).items():
        pat = re.compile(rf"(<!-- section7:{name} -->\n).*?(\n<!-- /section7:{name} -->)",
                         re.S)
        text, n = pat.subn(lambda m, t=table: m.group(1) + t + m.group(2), text)
        print(f"{name}: {'replaced' if n else 'no markers'}")
    doc.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
