"""``drake-pinch reproduce``: every simulation case of Section 6, run in parallel, and the
paper's Figs. 2-16 with a summary table.

Cases: {parallel, trapezoid, halfdisk (the paper's curved object), disk (the other reading)} ×
γ_s ∈ {0°, 45°, 90°}, and the 90° → 0° transition on the half-disk (and, as an extra, on the
parallel object). Each case runs in its own process (spawn), its Result saved under
``OUT/cases/<case>-<backend>/``; figures go to ``OUT/`` as PNG (and PDF).

Fig. 3's internal-force manipulability ellipses follow Chiacchio, Chiaverini, Sciavicco and
Siciliano, "Global task space manipulability ellipsoids for multiple-arm systems", IEEE T-RA
7(5), 1991 (the paper's refs. 43-45): with the relative Jacobian of the two tip positions,
J_R = [J_v1, -J_v2] (2×6), the internal (squeezing) forces h that unit-norm joint torques can
produce are the ellipse {h : hᵀ J_R J_Rᵀ h ≤ 1}, drawn at the midpoint of the tips.
"""

from __future__ import annotations

import csv
import sys
from dataclasses import dataclass
from pathlib import Path

from ..backends import SECTION6_BACKENDS, backend_class

OBJECTS = ("parallel", "trapezoid", "halfdisk", "disk")
GAMMAS = (0.0, 45.0, 90.0)
# Every case runs until it has settled (drake_pinch.settle: simulation.settle on, the relations
# held for 1 s with nothing creeping within 10 s), or up to its plant's cap (simulated seconds):
# the plant's Backend.section6 says the cap, the integration scheme and the figures' line style.
#: The planar plants of Section 6 ("both"), the paper's own model last.
BACKENDS = SECTION6_BACKENDS


@dataclass(frozen=True)
class Case:
    shape: str
    gamma_deg: float | None  # None: the transition
    backend: str

    @property
    def name(self) -> str:
        g = "transition" if self.gamma_deg is None else f"gamma{self.gamma_deg:g}"
        return f"{self.shape}-{g}-{self.backend}"


def cases(backends) -> list[Case]:
    out = [Case(o, g, b) for b in backends for o in OBJECTS for g in GAMMAS]
    out += [Case(o, None, b) for b in backends for o in ("halfdisk", "parallel")]
    return out


def scenario_for(case: Case):
    from ..gamma import PAPER_TRANSITION
    from ..scenario import load_scenario, scenario_variant, validate

    s = load_scenario(f"paper-{case.shape}")
    g = s.controller.gamma
    if case.gamma_deg is None:
        s = scenario_variant(s, controller__gamma=PAPER_TRANSITION)
    else:
        g.kind, g.gamma_deg = "constant", case.gamma_deg
    s.name = case.name
    s.simulation.backend = case.backend
    plan = backend_class(case.backend).section6
    s.simulation.duration = plan["duration"]  # the cap
    if plan["scheme"] is not None:
        s.simulation.simulator.integration_scheme = plan["scheme"]
    s.simulation.settle.enabled = True
    s.simulation.progress = False
    return validate(s)


def _task(case: Case, out: Path, html: bool):
    """The runner's task for a case: its scenario, its Result kept in OUT/cases/<case>/ (with
    a Meshcat recording when `html`)."""
    from ..sweep import Task

    return Task.of(scenario_for(case), case.name, keep=str(case_folder(out, case)), html=html)


def run_cases(todo: list[Case], out: Path, jobs: int, html: bool = False) -> dict[str, str]:
    """Runs the cases on the runner's local pool (spawn-safe, `jobs` processes) with its
    progress bar; returns {case name: status} ("error: ..." for a case that raised)."""
    from ..progress import Progress
    from ..sweep import run_tasks

    progress = Progress(len(todo), "  ", "cases")
    try:
        rows = run_tasks([_task(c, out, html) for c in todo], "local", max(1, jobs),
                         progress=progress)
    finally:
        progress.close()
    return {r["index"]: r["status"] if r["status"] != "error" else f"error: {r['message']}"
            for r in rows}


def reproduce(out: Path, backends, jobs: int, html: bool = False, only=None) -> dict:
    """Runs every case (or those named in `only`, whole names), then writes the figures
    and summary tables. Returns {case name: status}."""
    out.mkdir(parents=True, exist_ok=True)
    names = [c.name for c in cases(backends)]
    unknown = [o for o in only or () if o not in names]
    if unknown:  # whole names only: a substring would silently pick more or fewer cases
        raise ValueError(f"--only: no case named {', '.join(repr(o) for o in unknown)}; "
                         f"the cases are {', '.join(names)}")
    todo = [c for c in cases(backends) if not only or c.name in only]
    statuses = run_cases(todo, out, jobs, html)
    from ..figures.section6 import write_all

    write_all(out, load_results(out, todo))
    rows = write_tables(out, todo)
    settled = [r for r in rows if r["verdict"] == "reached"]
    print(f"{len(settled)} of {len(rows)} cases settled (simulation.settle); the others, at "
          "their cap:", file=sys.stderr)
    for r in rows:
        if r["verdict"] != "reached":
            print(f"  {r['case']}-{r['backend']}: {r['verdict']} at {r['ended at [s]']:.1f} s"
                  f" ({r['why not settled'] or r['status']})", file=sys.stderr)
    return statuses


def case_folder(out: Path, case: Case) -> Path:
    return out / "cases" / case.name


def saved_cases(out: Path, todo: list[Case]) -> list[Case]:
    """The cases of `todo` whose result.npz exists under out/cases/."""
    return [c for c in todo if (case_folder(out, c) / "result.npz").is_file()]


def load_results(out: Path, todo: list[Case]) -> dict:
    """{(shape, gamma_deg or None, backend): Result} of the saved cases, each loaded once (the
    form drake_pinch.figures.section6 takes)."""
    from ..result import Result

    return {(c.shape, c.gamma_deg, c.backend): Result.load(case_folder(out, c))
            for c in saved_cases(out, todo)}


def write_tables(out: Path, todo: list[Case]) -> list[dict]:
    """summary.csv and summary.md from the saved cases' summaries (summary.json); returns
    the rows."""
    from ..metrics import load_summary

    rows = []
    for c in saved_cases(out, todo):
        sm = load_summary(case_folder(out, c), check=False)  # written by this run
        f = sm["final"]
        eq = sm["equilibrium"]
        res27 = [v["residual"] for k, v in eq.items() if "(27)" in k]
        rows.append({
            "case": c.name.rsplit("-", 1)[0], "backend": c.backend, "status": sm["status"],
            "f_c1 [N]": f["contact_force"][0], "f_c2 [N]": f["contact_force"][1],
            "dx1 [mm]": f["deformation"][0] * 1e3, "dx2 [mm]": f["deformation"][1] * 1e3,
            "alpha [deg]": f["alpha_deg"], "phi0 [deg]": f["phi0_deg"],
            "phi2-phi1 [deg]": f["relative_orientation_deg"],
            "beta1 [deg]": f["beta_deg"][0], "beta2 [deg]": f["beta_deg"][1],
            "(27) residual [deg]": max(res27, key=abs),
            "parallelism [deg]": f["parallelism_deg"],
            "max force angle [deg]": sm["max_force_angle_deg"],
            "max force angle after 10 ms [deg]": sm["max_force_angle_after_10ms_deg"],
            "settling time [s]": sm["settling_time"],
            "equilibrium ok": sm["equilibrium_ok"],
            "verdict": sm.get("verdict"),  # reached: settled (drake_pinch.settle)
            "ended at [s]": sm["duration"],
            "why not settled": sm.get("not_settled_because") or "",
            "RTF": sm["real_time_factor"],
        })
    if not rows:
        return rows
    keys = list(rows[0])
    with open(out / "summary.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)

    def fmt(v):
        if isinstance(v, float):
            return f"{v:.4g}"
        return "—" if v is None else str(v)

    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(fmt(r[k]) for k in keys) + " |" for r in rows]
    (out / "summary.md").write_text(
        "# Section 6 cases, final values\n\n" + "\n".join(lines) + "\n")
    return rows
