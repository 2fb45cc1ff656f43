"""Section 7 in simulation: the prototype hand's hold metrics, cases, ablation and figures.

:func:`hold_report` gathers what the issue's
acceptance asks per case; :func:`reproduce_section7` (``drake-pinch reproduce --section 7``)
runs cube and sphere × γ_s ∈ {0°, 45°, 90°}, the transitions cube 90° → 0° and sphere
45° → 90°, and the ablation (gravity off / ideal loop / both), and writes Figs. 19-26 and
summary.md/csv.
The Section 4 quantities are those of drake_pinch.metrics, computed in the grasp plane {P}
(the prototype's planar ports are projections onto it).
"""

from __future__ import annotations

import numpy as np

from . import metrics
from .hold import (
    SPEED_WINDOW,
    mean_joint_speeds,
    object_drop,
    settled_index,
    tip_slip,
)
from .result import Result


def hold_report(result: Result) -> dict:
    """What the issue's acceptance asks of a held grasp, per case (SI units, degrees in *_deg)."""
    k0 = settled_index(result)
    qd = result.finger_state[:, 6:12]
    f = metrics.summarize(result).get("final", {})
    rel, g = f.get("relative_orientation_deg"), f.get("gamma_s_deg")
    beta = f.get("beta_deg") or [None, None]
    live = result.contacts[:, [0, 7]]
    return {
        "status": result.status,
        "settled_time": float(result.t[k0]),
        "object_drop": object_drop(result, k0),
        "tip_slip": tip_slip(result, k0),
        "min_normal_force_after_0.1s": float(np.min(live[result.t >= 0.1])),
        "end_mean_joint_speed": float(np.max(np.abs(mean_joint_speeds(result)[-1]))),
        "end_joint_speed_rms": float(np.sqrt(np.mean(qd[result.t >= result.t[-1] - SPEED_WINDOW]
                                                     ** 2))),
        "orientation_error_deg": None if rel is None else rel - g,
        "residual_27_deg": [None if rel is None or b is None else rel - g - b for b in beta],
        "held_joints_deg": np.degrees(result.extras["held_joints"][-1, :2]).tolist()
        if "held_joints" in result.extras else None,
        "max_torque": float(np.max(np.abs(result.torque))),
    }



# ---------------------------------------------------------------------------------------------
# reproduce --section 7: the cases, the ablation, the figures (Figs. 19-26) and the summary.

OBJECTS = {"cube": "proto-cube", "sphere": "proto-sphere"}
GAMMAS = (0.0, 45.0, 90.0)
TRANSITIONS = {"cube-90to0": ("cube", 90.0, 0.0), "sphere-45to90": ("sphere", 45.0, 90.0)}
# The ablation: what is switched off. "full" is the presets as they are.
VARIANTS = ("full", "no_gravity", "ideal_loop", "no_gravity_ideal_loop")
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
    Figs. 24-26); the start 10° from γ_s(0)."""
    from .scenario import load_scenario, set_field, validate

    s = load_scenario(OBJECTS[obj])
    g = s.controller.gamma
    if gamma_to is None:
        g.kind, g.gamma_deg = "constant", gamma_from
    else:
        g.kind, g.from_deg, g.to_deg, g.t0, g.rate = "transition", gamma_from, gamma_to, 2.0, 10.0
    s.initial.relative_orientation_deg = gamma_from + 10.0
    s.initial.phi1_deg = -(gamma_from + 10.0) / 2
    if variant in ("no_gravity", "no_gravity_ideal_loop"):
        s.hand.gravity = False
    if variant in ("ideal_loop", "no_gravity_ideal_loop"):
        d = s.digital
        d.sample_period, d.encoder_resolution_deg, d.velocity_estimate = 0.0, 0.0, False
        d.torque_limit, d.noise_deg = 0.0, 0.0
    for path, value in VARIANT_CHANGES.get(variant, {}).items():
        set_field(s, path, value)
    s.simulation.duration, s.simulation.progress = duration, False
    suffix = "" if variant == "full" else f"-{variant}"
    name = f"{obj}-{gamma_from:g}" if gamma_to is None else f"{obj}-{gamma_from:g}to{gamma_to:g}"
    s.name = name + suffix
    return validate(s)


def run_cases(scenarios, jobs: int = 1, out=None) -> list:
    """Simulates each scenario on the sweep runner's local pool (spawn-safe, `jobs` processes,
    each building its own diagram), keeps each Result under OUT/cases/<name>/ and returns the
    Results loaded from there (a temporary folder when `out` is None)."""
    import tempfile
    from pathlib import Path

    from .sweep import Progress, input_hash, run_tasks, scenario_yaml

    with tempfile.TemporaryDirectory(prefix="drake_pinch_s7_") as tmp:
        root = Path(out if out is not None else tmp) / "cases"
        tasks = []
        for s in scenarios:
            text = scenario_yaml(s)
            tasks.append({"index": s.name, "hash": input_hash(text), "seed": "", "yaml": text,
                          "keep": str(root / s.name), "html": False})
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
    """One summary row: the issue's per-case fields."""
    h = hold_report(r)
    sm = metrics.summarize(r)
    f = sm["final"]
    lim = r.scenario.digital.torque_limit
    beta = f["beta_deg"]
    return {
        "case": r.scenario.name, "status": r.status,
        "gamma_s_deg": f["gamma_s_deg"],
        "final_rel_minus_gamma_deg": h["orientation_error_deg"],
        "beta1_deg": beta[0], "beta2_deg": beta[1],
        "residual27_1_deg": h["residual_27_deg"][0], "residual27_2_deg": h["residual_27_deg"][1],
        "parallelism_deg": f["parallelism_deg"],
        "f_c1": f["contact_force"][0], "f_c2": f["contact_force"][1],
        "object_drop_mm": 1e3 * h["object_drop"],
        "tip_slip1_mm": 1e3 * h["tip_slip"][0], "tip_slip2_mm": 1e3 * h["tip_slip"][1],
        "settling_time": h["settled_time"],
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
    return str(v)


def write_summary(rows: list[dict], out) -> None:
    import csv
    from pathlib import Path

    out = Path(out)
    keys = list(rows[0])
    with open(out / "summary.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    lines = ["# Section 7 in simulation (backend prototype)", "",
             "Angles in degrees, forces in N, drop and slip in mm (after settling), speeds in "
             "rad/s (mean over the last 0.1 s, and RMS). Grasp-plane quantities "
             "(docs/section7.md).",
             "", "| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(_fmt(r[k]) for k in keys) + " |" for r in rows]
    (out / "summary.md").write_text("\n".join(lines) + "\n")


def _save(fig, out, stem: str) -> None:
    fig.tight_layout()
    fig.savefig(out / f"{stem}.png", dpi=110)
    fig.savefig(out / f"{stem}.pdf")


def _rel_deg(r) -> np.ndarray:
    x = r.finger_state
    return np.degrees(x[:, 3:6].sum(1) - x[:, 0:3].sum(1))


def figure_orientation(results: list, title: str):
    """Figs. 19-20 (and 24/25 b): φ2 - φ1 (solid) against γ_s (dashed) over time, one panel per
    case, with the initial (grey) and final (colour) configuration in the grasp plane."""
    from matplotlib.figure import Figure

    from .paper_figures import draw_configuration

    fig = Figure(figsize=(4.2 * len(results), 6.4))
    for j, r in enumerate(results):
        ax = fig.add_subplot(2, len(results), j + 1)
        ax.plot(r.t, _rel_deg(r), "-", label=r"$\phi_2-\phi_1$")
        ax.plot(r.t, np.degrees(r.gamma), "--", label=r"$\gamma_s$")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("deg")
        ax.set_title(r.scenario.name)
        ax.legend(fontsize=8)
        ax2 = fig.add_subplot(2, len(results), len(results) + j + 1)
        draw_configuration(ax2, r, 0, "0.6")
        draw_configuration(ax2, r, len(r.t) - 1, "C0", lines=True)
        ax2.set_xlabel("x (mm), grasp plane")
        ax2.set_ylabel("y (mm)")
    fig.suptitle(title)
    return fig


def figure_lines(r):
    """Fig. 21: t1t2 and c1c2 at equilibrium."""
    from matplotlib.figure import Figure

    from .paper_figures import draw_configuration

    fig = Figure(figsize=(5, 5))
    ax = fig.add_subplot(1, 1, 1)
    draw_configuration(ax, r, len(r.t) - 1, "C0", lines=True)
    ax.legend()
    ax.set_title(f"{r.scenario.name}: fingertip and interaction lines at t = {r.t[-1]:.1f} s")
    ax.set_xlabel("x (mm), grasp plane")
    ax.set_ylabel("y (mm)")
    return fig


def figure_joint_speeds(results: list, title: str):
    """Figs. 22 and 26: the joint velocities (joints 2-4 of both fingers)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.2 * len(results), 3.4))
    for j, r in enumerate(results):
        ax = fig.add_subplot(1, len(results), j + 1)
        for k in range(6):
            ax.plot(r.t, r.finger_state[:, 6 + k], lw=0.7,
                    label=f"finger {k // 3 + 1} joint {k % 3 + 2}")
        ax.set_title(r.scenario.name)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("rad/s")
        ax.set_ylim(-1, 1)
    if results:
        fig.axes[0].legend(fontsize=6)
    fig.suptitle(title)
    return fig


def figure_torques(results: list):
    """Fig. 23: the controller's joint torques against the motor limit."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.2 * len(results), 3.4))
    for j, r in enumerate(results):
        ax = fig.add_subplot(1, len(results), j + 1)
        for k in range(6):
            ax.plot(r.t, r.torque[:, k], lw=0.7)
        lim = r.scenario.digital.torque_limit
        if lim > 0:
            ax.axhline(lim, color="k", ls=":", label="limit")
            ax.axhline(-lim, color="k", ls=":")
        ax.set_yscale("symlog", linthresh=0.01)
        ax.set_title(r.scenario.name)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("N m")
    fig.suptitle("Control input: joint torques (the motor is not modelled electrically)")
    return fig


def reproduce_section7(out, jobs: int = 1, duration: float = 10.0, ablation: bool = True,
                       ablation_cases=(("cube", 0.0), ("cube", 90.0), ("sphere", 90.0)),
                       ablation_duration: float | None = None) -> dict:
    """Runs the cases of Section 7 (and the ablation), writes Figs. 19-26 (PNG, PDF),
    summary.md and summary.csv into `out`; returns {case: status}."""
    from pathlib import Path

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    main = [case_scenario(o, g, duration=duration) for o in OBJECTS for g in GAMMAS]
    trans = [case_scenario(o, a, b, duration=duration) for o, a, b in TRANSITIONS.values()]
    abl = []
    if ablation:
        for v in VARIANTS[1:]:
            abl += [case_scenario(o, g, variant=v, duration=ablation_duration or duration)
                    for o, g in ablation_cases]
    results = run_cases(main + trans + abl, jobs, out)
    by = {r.scenario.name: r for r in results}
    cube = [by[f"cube-{g:g}"] for g in GAMMAS]
    sphere = [by[f"sphere-{g:g}"] for g in GAMMAS]
    tr = [by["cube-90to0"], by["sphere-45to90"]]
    _save(figure_orientation(cube, "Fig. 19: cube"), out, "fig19_cube")
    _save(figure_orientation(sphere, "Fig. 20: sphere"), out, "fig20_sphere")
    _save(figure_lines(by["sphere-90"]), out, "fig21_lines_sphere90")
    _save(figure_joint_speeds(cube + sphere, "Fig. 22: joint velocities"), out,
          "fig22_joint_speeds")
    _save(figure_torques(cube + sphere), out, "fig23_torques")
    _save(figure_orientation(tr[:1], "Fig. 24: cube 90° → 0°"), out, "fig24_cube_transition")
    _save(figure_orientation(tr[1:], "Fig. 25: sphere 45° → 90°"), out,
          "fig25_sphere_transition")
    _save(figure_joint_speeds(tr, "Fig. 26: joint velocities in the transitions"), out,
          "fig26_transition_speeds")
    write_summary([case_row(r) for r in results], out)
    return {r.scenario.name: r.status for r in results}
