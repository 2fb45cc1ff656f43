"""``drake-pinch reproduce --section 7``: Section 7 in simulation, the prototype hand's cases,
ablation and summary.

:func:`reproduce_section7` (``drake-pinch reproduce --section 7 [--only CASE ...]``) runs cube
and sphere × γ_s ∈ {0°, 45°, 90°}, the transitions cube 90° → 0° and sphere 45° → 90°, and the
ablation (gravity off / ideal loop / both / joint 1's gains read at the joint), and writes
Figs. 19-26 (drake_pinch.figures.section7) and summary.md/csv with each case's verdict by the
report's rule (each row from metrics.summarize and hold.hold_report).
The Section 4 quantities are those of drake_pinch.metrics, computed in the grasp plane {P}
(the prototype's planar ports are projections onto it).
"""

from __future__ import annotations

from .. import metrics
from ..hold import hold_report
from ..result import Result

# The cases: the presets (each names its plant, simulation.backend) and the γ_s of Section 7.
OBJECTS = {"cube": "proto-cube", "sphere": "proto-sphere"}
GAMMAS = (0.0, 45.0, 90.0)
TRANSITIONS = {"cube-90to0": ("cube", 90.0, 0.0), "sphere-45to90": ("sphere", 45.0, 90.0)}
# The ablation: what is switched off or read otherwise. "full" is the presets as they are
# (joint 1's printed PD gains read at the motor shaft, x 5.4^2 at the joint); "joint1_at_joint"
# reads the same printed gains at the joint (docs/section7.md, joint 1's gains).
VARIANTS = ("full", "no_gravity", "ideal_loop", "no_gravity_ideal_loop", "joint1_at_joint")
# Ablation rows that switch one physical setting on: {variant: {dotted scenario path: value}}
# (the values and their sources: docs/scenarios.md, "The prototype's drive train and tips").
VARIANT_CHANGES = {
    "rotor_inertia": {"hand.drive.rotor_inertia": 1.0e-6},
    "joint_friction": {"hand.drive.joint_coulomb": 2.0e-4, "hand.drive.joint_viscous": 1.0e-3},
    "motor": {"hand.drive.motor.enabled": True},
    "motor_no_emf_compensation": {"hand.drive.motor.enabled": True,
                                  "hand.drive.motor.back_emf_compensation": False},
    "drive_train": {"hand.drive.rotor_inertia": 1.0e-6, "hand.drive.joint_coulomb": 2.0e-4,
                    "hand.drive.joint_viscous": 1.0e-3, "hand.drive.motor.enabled": True},
    "deformable_tips": {"tips.model": "deformable"},
}
VARIANTS = VARIANTS + tuple(VARIANT_CHANGES)


def case_scenario(obj: str, gamma_from: float, gamma_to: float | None = None,
                  variant: str = "full", duration: float = 10.0):
    """The Scenario of one case: a constant γ_s (gamma_to None) or the transition
    gamma_from → gamma_to at t0 = 2 s with rate 10/s (the paper's Section 6 shape, used for
    Figs. 24-26); the start is the preset's plant's Backend.start_for_gamma for γ_s(0) (10°
    from it). Variants: VARIANTS."""
    from ..backends import backend_class
    from ..scenario import load_scenario, scenario_variant, set_field, validate

    if variant not in VARIANTS:
        raise ValueError(f"unknown Section 7 variant '{variant}'; variants: {', '.join(VARIANTS)}")
    s = load_scenario(OBJECTS[obj])
    start = backend_class(s.simulation.backend).start_for_gamma(s, gamma_from)
    s = scenario_variant(s, start, force=True)
    g = s.controller.gamma
    if gamma_to is None:
        g.kind, g.gamma_deg = "constant", gamma_from
    else:
        g.kind, g.from_deg, g.to_deg, g.t0, g.rate = "transition", gamma_from, gamma_to, 2.0, 10.0
    if variant in ("no_gravity", "no_gravity_ideal_loop"):
        s.hand.gravity = False
    if variant in ("ideal_loop", "no_gravity_ideal_loop"):
        d = s.digital
        d.sample_period, d.encoder_resolution_deg, d.velocity_estimate = 0.0, 0.0, False
        d.torque_limit, d.noise_deg = 0.0, 0.0
    if variant == "joint1_at_joint":
        s.hand.joint1_gains_at_motor = False
    for path, value in VARIANT_CHANGES.get(variant, {}).items():
        set_field(s, path, value)
    s.simulation.duration, s.simulation.progress = duration, False
    suffix = "" if variant == "full" else f"-{variant}"
    name = f"{obj}-{gamma_from:g}" if gamma_to is None else f"{obj}-{gamma_from:g}to{gamma_to:g}"
    s.name = name + suffix
    return validate(s)


def run_cases(scenarios, jobs: int = 1, out=None) -> list:
    """Simulates each scenario on the runner's local pool (spawn-safe, `jobs` processes, each
    building its own diagram), keeps each Result under OUT/cases/<name>/ and returns the
    Results loaded from there (a temporary folder when `out` is None)."""
    import tempfile
    from pathlib import Path

    from ..progress import Progress
    from ..sweep import Task, run_tasks

    with tempfile.TemporaryDirectory(prefix="drake_pinch_s7_") as tmp:
        root = Path(out if out is not None else tmp) / "cases"
        tasks = [Task.of(s, s.name, keep=str(root / s.name)) for s in scenarios]
        progress = Progress(len(tasks), unit="case")
        try:
            rows = run_tasks(tasks, "local", max(1, jobs), progress=progress)
        finally:
            progress.close()
        failed = {r["index"]: r["message"] for r in rows if r["status"] == "error"}
        if failed:
            raise RuntimeError("cases that raised: " + "; ".join(
                f"{k}: {v}" for k, v in failed.items()))
        return [Result.load(root / s.name) for s in scenarios]


def case_row(r) -> dict:
    """One summary row: the case's numbers and its verdict by the report's rule
    (metrics.summarize: the same verdict, reasons and tolerances as `drake-pinch run`)."""
    sm = metrics.summarize(r)
    h = hold_report(r, sm)
    f = sm["final"]
    lim = r.scenario.digital.torque_limit
    beta = f["beta_deg"]
    held = h["held_joints_deg"]
    drift = h["object_drift_speed"]
    margin = f.get("cone_margin") or [None, None]
    return {
        "case": r.scenario.name, "status": r.status,
        "verdict": sm["verdict"], "why": metrics.verdict_reasons(sm),
        "gamma_s_deg": f["gamma_s_deg"],
        "final_rel_minus_gamma_deg": h["orientation_error_deg"],
        "beta1_deg": beta[0], "beta2_deg": beta[1],
        "residual27_1_deg": h["residual_27_deg"][0], "residual27_2_deg": h["residual_27_deg"][1],
        "parallelism_deg": f["parallelism_deg"],
        "f_c1": f["contact_force"][0], "f_c2": f["contact_force"][1],
        "cone_margin1": margin[0], "cone_margin2": margin[1],
        "object_drop_mm": 1e3 * h["object_drop"],
        "tip_slip1_mm": 1e3 * h["tip_slip"][0], "tip_slip2_mm": 1e3 * h["tip_slip"][1],
        "joint1_sag_deg": None if held is None else max(held, key=abs),
        "object_drift_mm_s": None if drift is None else 1e3 * drift,
        "at_rest_since": h["settled_time"],
        "settling_time": sm["settling_time"],
        "end_mean_joint_speed": h["end_mean_joint_speed"],
        "end_joint_speed_rms": h["end_joint_speed_rms"],
        "max_torque_over_limit": h["max_torque"] / lim if lim > 0 else None,
        "real_time_factor": sm["real_time_factor"],
    }


def _fmt(v) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v).replace("|", "\\|")  # a Markdown table cell


SUMMARY_HEADER = (
    "Angles in degrees, forces in N, drop and slip in mm (after the joints are at rest, "
    "`at_rest_since`), joint 1's sag in degrees (the larger of the two fingers), the object's "
    "drift in mm/s (its COM over the last 1 s), speeds in rad/s (`end_mean_joint_speed`: the "
    "report's rest statistic at the end, the largest |mean| of the true joint speeds over the "
    "last 0.1 s; RMS over the same window), `cone_margin`: |f_t| / (mu f_n) per tip at the end "
    "(1: sliding). `verdict` and `why` are the report's (`drake-pinch run`, summary.json: "
    "reached, not_settled, not_reached, stopped), `settling_time` its settling time. "
    "Grasp-plane quantities (docs/section7.md).")


def write_summary(rows: list[dict], out, backends) -> None:
    """summary.csv and summary.md of the case rows (case_row) in `out`; `backends`: the plants
    the cases ran on (their Results' backend), named in summary.md's title."""
    import csv
    from pathlib import Path

    out = Path(out)
    keys = list(rows[0])
    with open(out / "summary.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    title = f"# Section 7 in simulation (backend {', '.join(backends)})"
    lines = [title, "", SUMMARY_HEADER,
             "", "| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(_fmt(r[k]) for k in keys) + " |" for r in rows]
    (out / "summary.md").write_text("\n".join(lines) + "\n")


def case_scenarios(duration: float = 10.0, ablation: bool = True,
                   ablation_cases=(("cube", 0.0), ("cube", 90.0), ("sphere", 90.0)),
                   ablation_duration: float | None = None) -> list:
    """Every case of reproduce --section 7, in its order: the holds, the transitions, the
    ablation (each of VARIANTS[1:] on each of ablation_cases)."""
    main = [case_scenario(o, g, duration=duration) for o in OBJECTS for g in GAMMAS]
    trans = [case_scenario(o, a, b, duration=duration) for o, a, b in TRANSITIONS.values()]
    abl = []
    if ablation:
        for v in VARIANTS[1:]:
            abl += [case_scenario(o, g, variant=v, duration=ablation_duration or duration)
                    for o, g in ablation_cases]
    return main + trans + abl


def select_cases(scenarios: list, only=None) -> list:
    """The scenarios named in `only` (whole case names, in the given order of the cases), or
    all when `only` is empty; ValueError naming the unknown ones and the cases there are."""
    if not only:
        return scenarios
    names = [s.name for s in scenarios]
    unknown = [n for n in only if n not in names]
    if unknown:
        raise ValueError(f"--only: no Section 7 case {', '.join(repr(n) for n in unknown)}; "
                         f"the cases: {', '.join(names)}")
    return [s for s in scenarios if s.name in set(only)]


def reproduce_section7(out, jobs: int = 1, duration: float = 10.0, ablation: bool = True,
                       ablation_cases=(("cube", 0.0), ("cube", 90.0), ("sphere", 90.0)),
                       ablation_duration: float | None = None, only=None) -> dict:
    """Runs the cases of Section 7 (and the ablation), or those named in `only`, writes the
    Figs. 19-26 whose cases ran (PNG, PDF), summary.md and summary.csv into `out`; returns
    {case: status}."""
    from pathlib import Path

    from ..figures import section7 as fig7

    out = Path(out)
    scenarios = select_cases(case_scenarios(duration, ablation, ablation_cases,
                                            ablation_duration), only)
    out.mkdir(parents=True, exist_ok=True)
    results = run_cases(scenarios, jobs, out)
    by = {r.scenario.name: r for r in results}

    def have(*names):
        return all(n in by for n in names)

    cube = [by[f"cube-{g:g}"] for g in GAMMAS if f"cube-{g:g}" in by]
    sphere = [by[f"sphere-{g:g}"] for g in GAMMAS if f"sphere-{g:g}" in by]
    if cube:
        fig7.save(fig7.figure_orientation(cube, "Fig. 19: cube"), out, "fig19_cube")
    if sphere:
        fig7.save(fig7.figure_orientation(sphere, "Fig. 20: sphere"), out, "fig20_sphere")
    if have("sphere-90"):
        fig7.save(fig7.figure_lines(by["sphere-90"]), out, "fig21_lines_sphere90")
    if cube + sphere:
        fig7.save(fig7.figure_joint_speeds(cube + sphere, "Fig. 22: joint velocities"), out,
                  "fig22_joint_speeds")
        fig7.save(fig7.figure_torques(cube + sphere), out, "fig23_torques")
    if have("cube-90to0"):
        fig7.save(fig7.figure_orientation([by["cube-90to0"]], "Fig. 24: cube 90° → 0°"), out,
                  "fig24_cube_transition")
    if have("sphere-45to90"):
        fig7.save(fig7.figure_orientation([by["sphere-45to90"]], "Fig. 25: sphere 45° → 90°",
                                          mark_beta=True), out, "fig25_sphere_transition")
    tr = [by[n] for n in TRANSITIONS if n in by]
    if tr:
        fig7.save(fig7.figure_joint_speeds(tr, "Fig. 26: joint velocities in the transitions"),
                  out, "fig26_transition_speeds")
    write_summary([case_row(r) for r in results], out,
                  sorted({r.backend for r in results}))
    return {r.scenario.name: r.status for r in results}
