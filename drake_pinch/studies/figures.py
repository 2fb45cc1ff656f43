"""The studies' maps and summaries, drawn from a sweep's ``results.csv`` on
``matplotlib.figure.Figure`` objects (no pyplot state).

A run *reaches a static grasp* when it ends ok with the joints and the object at rest and both
contact forces at f_d (the speed and force tolerances of the equilibrium report): the table's
``rest_time_s`` is the time from which that holds. ``settling_time_s`` additionally asks every
angle relation of Section 4 to hold within its tolerance (``equilibrium_ok``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from ..fields import get_field
from ..scenario import Scenario
from ..sweep import STUDY_FIELDS, SpecError, read_table

PAPER_START = (8.0, 95.0)  # h1 - h2 [mm], phi2(0) - phi1(0) [deg] of Section 6


def _static(r) -> bool:
    return r["status"] == "ok" and r["rest_time_s"] is not None


def _fmt(v, f=".3g"):
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:{f}}"


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=130)
    return path


def _table(head: list[str], rows: list[list]) -> list[str]:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return out + ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]


# ---------------------------------------------------------------------------------------------
def _plants(rows: list[dict]) -> str:
    """The backend the runs ran on (several, comma-separated, where a SPEC varies it)."""
    return ", ".join(dict.fromkeys(str(r["simulation.backend"]) for r in rows))


def _schemes(rows: list[dict]) -> str:
    return ", ".join(dict.fromkeys(str(r["simulation.simulator.integration_scheme"])
                                   for r in rows))


def _run_lengths(rows: list[dict]) -> str:
    """The simulated length of the runs, per object where the objects differ ("parallel
    3 s, halfdisk 8 s")."""
    by = {}
    for r in rows:
        by.setdefault(r["object.shape"], set()).add(r["sim_time_s"] or 0)
    lengths = {shape: max(v) for shape, v in by.items()}
    if len(set(lengths.values())) == 1:
        return f"{_fmt(next(iter(lengths.values())), 'g')} s"
    return ", ".join(f"{shape} {_fmt(v, 'g')} s" for shape, v in lengths.items())


def roa(out: Path, rows: list[dict]) -> list[Path]:
    paths, md = [], ["# Region of attraction", "",
                     "Starts: contact height difference h1 − h2 (h1 = −h2) × initial relative "
                     "orientation φ2(0) − φ1(0) (φ1(0) = −(φ2(0) − φ1(0))/2), γ_s = 0, "
                     f"{_plants(rows)} backend, "
                     f"{_run_lengths(rows)} per run. Colour: "
                     "time to a static grasp (joints and object at rest, f_c = f_d). "
                     "The star is the paper's start (8 mm, 95°).", ""]
    summary = []
    for shape in sorted({r["object.shape"] for r in rows}, key=["parallel", "halfdisk"].index
                        if {r["object.shape"] for r in rows} <= {"parallel", "halfdisk"}
                        else str):
        sub = [r for r in rows if r["object.shape"] == shape]
        dh = sorted({round((r["initial.contact_heights[0]"] - r["initial.contact_heights[1]"])
                           * 1e3, 6) for r in sub})
        rel = sorted({r["initial.relative_orientation_deg"] for r in sub})
        T = np.full((len(rel), len(dh)), np.nan)  # time to rest
        # 0 no start, 1 grasp lost or diverged, 2 holding at the end but not yet at rest,
        # 3 static grasp
        C = np.full((len(rel), len(dh)), np.nan)
        for r in sub:
            i = rel.index(r["initial.relative_orientation_deg"])
            j = dh.index(round((r["initial.contact_heights[0]"]
                                - r["initial.contact_heights[1]"]) * 1e3, 6))
            if r["status"] == "error":
                C[i, j] = 0
            elif _static(r):
                C[i, j], T[i, j] = 3, r["rest_time_s"]
            else:
                C[i, j] = 2 if r["status"] == "ok" else 1
        fig = Figure(figsize=(7.0, 5.4), layout="constrained")
        ax = fig.add_subplot()
        x, y = np.array(dh), np.array(rel)
        cat = ListedColormap(["0.82", "tab:red", "tab:orange", "white"])
        ax.pcolormesh(x, y, C, cmap=cat, vmin=-0.5, vmax=3.5, shading="nearest")
        Tm = np.ma.masked_invalid(T)
        if Tm.count():
            mesh = ax.pcolormesh(x, y, Tm, cmap="viridis", shading="nearest")
            fig.colorbar(mesh, ax=ax, label="time to a static grasp [s]")
        starts = C > 0
        held = C >= 2  # the grasp holds to the end of the run
        if held.any() and (starts & ~held).any():
            ax.contour(x, y, held.astype(float), levels=[0.5], colors="k", linewidths=1.5)
        ax.plot(*PAPER_START, marker="*", ms=16, mfc="gold", mec="k", ls="none",
                label="paper's start")
        ax.plot([], [], "s", color="0.82", label="no start: fingers cannot reach it")
        ax.plot([], [], "s", color="tab:red", label="grasp lost or diverged")
        ax.plot([], [], "s", color="tab:orange", label="holding, not yet at rest at the end")
        if np.isnan(C).any():
            ax.plot([], [], "s", mfc="white", mec="0.5", label="not run (sweep incomplete)")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, fontsize=8)
        ax.set_xlabel("initial contact height difference h1 − h2 [mm]")
        ax.set_ylabel("initial relative orientation φ2(0) − φ1(0) [deg]")
        n_start, n_conv = int(starts.sum()), int((C == 3).sum())
        n_moving, n_lost = int((C == 2).sum()), int((C == 1).sum())
        if n_start and not n_lost:
            ax.text(0.98, 0.98, "no boundary in this range:\nno reachable start loses the "
                    "grasp", transform=ax.transAxes, ha="right", va="top", fontsize=8,
                    bbox={"fc": "white", "ec": "0.5"})
        ax.set_title(f"{shape} ({_run_lengths(sub)} runs): of {n_start} reachable starts, "
                     f"{n_conv} static, {n_moving} still moving, {n_lost} lost", fontsize=10)
        paths.append(_save(fig, out / f"roa_{shape}.png"))
        strict = [r for r in sub if r["settling_time_s"] is not None]
        times = T[np.isfinite(T)]
        summary.append([shape, len(sub), n_start, n_conv, n_moving, n_lost, len(strict),
                        _fmt(times.min() if times.size else None),
                        _fmt(times.max() if times.size else None)])
        if np.isnan(C).any():
            md.append(f"- **{shape}**: {int(np.isnan(C).sum())} starts of the grid are not in "
                      "the table yet (rerun with --resume to finish the sweep).")
        if n_start == 0:
            verdict = "no start in the range could be set up"
        elif not n_lost:
            verdict = ("no boundary found in the range: no start the fingers can reach loses "
                       "the grasp; the map's edge is the fingers' reach")
        else:
            verdict = (f"{n_lost} reachable starts lose the grasp or diverge; the black line "
                       "is the boundary of the starts that hold")
        if n_moving:
            verdict += (f". {n_moving} starts still hold the object at the end of the run but "
                        "have not come to rest (joint speeds above the report's tolerance): "
                        "a longer simulation.duration tells whether they settle")
        md.append(f"- **{shape}**: {verdict}.")
    md += ["", *_table(["object", "runs", "reachable starts", "static grasp", "still moving",
                        "lost or diverged", "settled (every relation of Section 4)",
                        "fastest [s]", "slowest [s]"], summary), "",
           "Static grasp: joints and object at rest, both f_c at f_d, from the time shown "
           "to the end (`rest_time_s`). Settled: every relation of the equilibrium report "
           "within its tolerance (`settling_time_s`; that report checks the joints' speed, "
           "not the object's).", "",
           "Maps: " + ", ".join(f"`{p.name}`" for p in paths), ""]
    (out / "summary.md").write_text("\n".join(md))
    return [*paths, out / "summary.md"]


# ---------------------------------------------------------------------------------------------
def robustness(out: Path, rows: list[dict]) -> list[Path]:
    ran = [r for r in rows if r["status"] != "error"]
    ok = [r for r in ran if _static(r)]
    paths = []

    fig = Figure(figsize=(6.6, 5.0), layout="constrained")
    ax = fig.add_subplot()
    cone = np.array([r["friction_cone_deg"] for r in ran])
    peak = np.array([r["max_force_angle_after_10ms_deg"] if r["max_force_angle_after_10ms_deg"]
                     is not None else np.nan for r in ran])
    mass = np.array([r["object.mass"] for r in ran])
    good = np.array([_static(r) for r in ran], dtype=bool)
    lim = [0, max(50.0, np.nanmax(np.r_[cone, peak, 0]) * 1.05)]
    sc = None
    for mask, marker, label in ((good, "o", "static grasp"), (~good, "X", "no static grasp")):
        if mask.any():
            sc = ax.scatter(cone[mask], peak[mask], c=mass[mask], marker=marker, s=46,
                            cmap="plasma", vmin=mass.min(), vmax=mass.max(), edgecolors="k",
                            linewidths=0.5, label=label)
    if sc is not None:
        fig.colorbar(sc, ax=ax, label="object mass [kg]")
    ax.plot(lim, lim, "k--", lw=1, label="edge of the friction cone")
    ax.set_xlim(lim)
    ax.set_ylim(lim)
    ax.set_xlabel("friction cone half-angle atan(μ) [deg]")
    ax.set_ylabel("peak force angle after 10 ms [deg]")
    ax.legend(fontsize=8)
    ax.set_title("peak force angle against the friction cone")
    paths.append(_save(fig, out / "robustness_force_angle.png"))

    fig = Figure(figsize=(6.6, 5.0), layout="constrained")
    ax = fig.add_subplot()
    pred = np.array([0.5 * (r["beta1_deg"] + r["beta2_deg"]) for r in ok])
    got = np.array([r["rel_orientation_deg"] - r["gamma_s_deg"] for r in ok])
    E = np.array([r["tips.hydroelastic_modulus"] for r in ok])
    if len(ok):
        sc = ax.scatter(pred, got, c=E, cmap="viridis", s=46, edgecolors="k", linewidths=0.5)
        fig.colorbar(sc, ax=ax, label="tip modulus E [Pa]")
        lo, hi = min(pred.min(), got.min()), max(pred.max(), got.max())
        pad = 0.05 * (hi - lo + 1e-9)
        ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], "k--", lw=1, label="eq. (27)")
        ax.legend(fontsize=8)
    ax.set_xlabel("eq. (27) prediction (β1 + β2)/2 [deg]")
    ax.set_ylabel("final φ2 − φ1 − γ_s [deg]")
    ax.set_title("final relative orientation against eq. (27)")
    paths.append(_save(fig, out / "robustness_eq27.png"))

    err = np.array([abs(r["eq27_error_deg"]) for r in ok if r["eq27_error_deg"] is not None])
    inside = [r for r in ran if r["max_force_angle_after_10ms_deg"] is not None
              and r["max_force_angle_after_10ms_deg"] <= r["friction_cone_deg"]]
    by_mu = []
    for lo, hi in ((0.0, 0.5), (0.5, 1.0), (1.0, 10.0)):
        b = [r for r in rows if lo <= r["tips.friction"] < hi]
        if b:
            by_mu.append([f"{lo:g}–{hi:g}" if hi < 10 else f"≥ {lo:g}", len(b),
                          sum(_static(r) for r in b),
                          f"{100 * sum(_static(r) for r in b) / len(b):.0f} %"])
    statuses = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    md = ["# Robustness: what the controller does not know", "",
          f"{len(rows)} runs: random convex polygons × (mass, friction, tip modulus) from a "
          f"Latin hypercube; γ_s = 0, the paper's start, {_plants(rows)} backend.", "",
          f"- Success (a static grasp at f_d): **{len(ok)} of {len(rows)} "
          f"({100 * len(ok) / max(len(rows), 1):.0f} %)**; statuses: "
          + ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())) + ".",
          f"- Final orientation error against eq. (27), |φ2 − φ1 − γ_s − β_i| (largest i), "
          f"over the successful runs: median {_fmt(np.median(err) if err.size else None)}°, "
          f"max {_fmt(err.max() if err.size else None)}°.",
          f"- Peak force angle (after 10 ms) inside the friction cone atan(μ): "
          f"{len(inside)} of {len(ran)} runs that started.", "",
          *_table(["friction μ", "runs", "static grasp", "success"], by_mu), "",
          "Maps: " + ", ".join(f"`{p.name}`" for p in paths), ""]
    (out / "summary.md").write_text("\n".join(md))
    return [*paths, out / "summary.md"]


def _edges(centres, log: bool = False) -> np.ndarray:
    """Cell edges around sorted centres: midpoints (geometric ones on a log axis)."""
    c = np.log(centres) if log else np.asarray(centres, dtype=float)
    if len(c) == 1:
        e = np.array([c[0] - 0.5, c[0] + 0.5]) if not log else np.array([c[0] - 0.2,
                                                                          c[0] + 0.2])
    else:
        mid = (c[1:] + c[:-1]) / 2
        e = np.r_[2 * c[0] - mid[0], mid, 2 * c[-1] - mid[-1]]
    return np.exp(e) if log else e


# ---------------------------------------------------------------------------------------------
def _map(xs, ys, M, xlabel: str, ylabel: str, label: str, cmap: str, log_x: bool = False,
         star=None, title: str | None = None, ylabels=None) -> Figure:
    """A heat map of M (len(ys) × len(xs)) over the axis values, each cell labelled with its
    value; red where M is NaN (nothing to show in that run); `star` marks a point; `ylabels`
    draws the rows as equal cells labelled with them (ys then are their indices)."""
    fig = Figure(figsize=(6.6, 5.0), layout="constrained")
    ax = fig.add_subplot()
    ax.set_facecolor("tab:red")
    mesh = ax.pcolormesh(_edges(xs, log=log_x), _edges(ys), np.ma.masked_invalid(M), cmap=cmap)
    fig.colorbar(mesh, ax=ax, label=label)
    for i in range(len(ys)):
        for j in range(len(xs)):
            if np.isfinite(M[i, j]):
                light = mesh.norm(M[i, j]) > 0.6  # the colour maps end light
                ax.text(xs[j], ys[i], f"{M[i, j]:.2g}", ha="center", va="center",
                        fontsize=7, color="k" if light else "w")
    if log_x:
        ax.set_xscale("log")
    if star is not None:
        ax.plot(*star[:2], marker="*", ms=14, mfc="gold", mec="k", ls="none", label=star[2])
        ax.legend(loc="upper right", fontsize=8)
    if ylabels is not None:
        ax.set_yticks(list(ys), [str(v) for v in ylabels])
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title or label.split(" [")[0])
    return fig


def gains(out: Path, rows: list[dict]) -> list[Path]:
    kv = sorted({r["controller.k_v"] for r in rows})
    fd = sorted({r["controller.f_d"] for r in rows})
    T = np.full((len(fd), len(kv)), np.nan)
    A = np.full((len(fd), len(kv)), np.nan)
    for r in rows:
        i, j = fd.index(r["controller.f_d"]), kv.index(r["controller.k_v"])
        if _static(r):
            T[i, j] = r["rest_time_s"]
        if r["max_force_angle_after_10ms_deg"] is not None:
            A[i, j] = r["max_force_angle_after_10ms_deg"]
    paths = []
    for M, name, label, cmap in ((T, "gains_settling.png", "time to a static grasp [s]",
                                  "viridis"),
                                 (A, "gains_force_angle.png",
                                  "peak force angle after 10 ms [deg]", "magma")):
        title = label.split(" [")[0] + (" (red: none in the run)" if M is T else "")
        fig = _map(kv, fd, M, "joint damping k_v [N m s/rad]", "desired grasp force f_d [N]",
                   label, cmap, log_x=True, star=(0.005, 4.0, "the paper's gains"),
                   title=title)
        paths.append(_save(fig, out / name))
    head = ["f_d [N] \\ k_v [N m s/rad]", *[f"{k:.3g}" for k in kv]]
    md = ["# Gains: k_v × f_d", "",
          f"{len(rows)} {_plants(rows)} runs from the paper's start, γ_s = 0. Time to a static "
          "grasp [s] (— : none within the run):", "",
          *_table(head, [[f"{f:g}", *[_fmt(T[i, j]) for j in range(len(kv))]]
                         for i, f in enumerate(fd)]), "",
          "Peak force angle after 10 ms [deg]:", "",
          *_table(head, [[f"{f:g}", *[_fmt(A[i, j]) for j in range(len(kv))]]
                         for i, f in enumerate(fd)]), "",
          "Maps: " + ", ".join(f"`{p.name}`" for p in paths), ""]
    (out / "summary.md").write_text("\n".join(md))
    return [*paths, out / "summary.md"]


def sensing(out: Path, rows: list[dict]) -> list[Path]:
    """Control period × encoder resolution → the final orientation error |φ2 − φ1 − γ_s| on
    the parallel object (eq. 27 with φ0 = 0: γ_s itself) and the chatter, the largest joint
    speed at the end of the run."""
    per = sorted({r["digital.sample_period"] for r in rows})
    res = sorted({r["digital.encoder_resolution_deg"] for r in rows})
    E = np.full((len(res), len(per)), np.nan)
    Q = np.full((len(res), len(per)), np.nan)
    for r in rows:
        i, j = res.index(r["digital.encoder_resolution_deg"]), per.index(r["digital.sample_period"])
        if r["status"] == "ok" and r["rel_orientation_deg"] is not None:
            E[i, j] = abs(r["rel_orientation_deg"] - r["gamma_s_deg"])
            Q[i, j] = r["res_qdot_rad_s"]
    ms = [p * 1e3 for p in per]
    paths = []
    for M, name, label, cmap in ((E, "sensing_orientation_error.png",
                                  "final |φ2 − φ1 − γ_s| [deg]", "viridis"),
                                 (Q, "sensing_chatter.png",
                                  "largest joint speed at the end [rad/s]", "magma")):
        rows_at = list(range(len(res)))
        star = (1.0, res.index(0.0167), "the hand's loop (Table IV)") \
            if 0.0167 in res and 0.001 in per else None
        fig = _map(ms, rows_at, M, "control period [ms] (zero-order hold)",
                   "encoder resolution [deg] (0: exact)", label, cmap, log_x=True,
                   star=star, ylabels=[f"{v:g}" for v in res])
        paths.append(_save(fig, out / name))
    head = ["resolution [deg] \\ period [ms]", *[f"{m:g}" for m in ms]]
    md = ["# Sensing: control period × encoder resolution", "",
          f"{len(rows)} {_plants(rows)} runs of the parallel object (1 ms plant step, velocities "
          "differenced from the sampled angles and filtered). Final |φ2 − φ1 − γ_s| [deg]:",
          "", *_table(head, [[f"{v:g}", *[_fmt(E[i, j]) for j in range(len(per))]]
                             for i, v in enumerate(res)]), "",
          "Largest joint speed at the end [rad/s] (chatter):", "",
          *_table(head, [[f"{v:g}", *[_fmt(Q[i, j]) for j in range(len(per))]]
                         for i, v in enumerate(res)]), "",
          "Maps: " + ", ".join(f"`{p.name}`" for p in paths), ""]
    (out / "summary.md").write_text("\n".join(md))
    return [*paths, out / "summary.md"]


ROUGHLY_DEG = 2.0  # |φ2 − φ1 − γ_s| within which "roughly achieved" is counted (section7)


def section7(out: Path, rows: list[dict]) -> list[Path]:
    """The 3-D hand over the start (contact-height difference h1 − h2 × initial offset
    φ2(0) − φ1(0) − γ_s), per object: maps of the final orientation error φ2 − φ1 − γ_s and of
    eq. (27)'s residual (the signed larger of φ2 − φ1 − γ_s − β_i), and their distributions."""
    shapes = sorted({r["object.shape"] for r in rows})
    paths, md = [], ["# Section 7: the 3-D hand over the start", ""]

    def start(r):
        return (round(1e3 * (r["initial.contact_heights[0]"] - r["initial.contact_heights[1]"]),
                      6), round(r["initial.relative_orientation_deg"] - r["gamma_s_deg"], 6))

    for shape in shapes:
        mine = [r for r in rows if r["object.shape"] == shape and r["status"] == "ok"
                and r["rel_orientation_deg"] is not None]
        lost = sum(r["object.shape"] == shape for r in rows) - len(mine)
        if not mine:
            continue
        hs = sorted({start(r)[0] for r in mine})
        ds = sorted({start(r)[1] for r in mine})
        E = np.full((len(hs), len(ds)), np.nan)
        R = np.full((len(hs), len(ds)), np.nan)
        for r in mine:
            h, d = start(r)
            E[hs.index(h), ds.index(d)] = r["rel_orientation_deg"] - r["gamma_s_deg"]
            if r["eq27_error_deg"] is not None:
                R[hs.index(h), ds.index(d)] = r["eq27_error_deg"]
        gam = mine[0]["gamma_s_deg"]
        dur = max(r["sim_time_s"] for r in mine)
        for M, name, label, cmap in (
                (E, f"section7_{shape}_orientation_error.png",
                 f"final φ2 − φ1 − γ_s [deg], γ_s = {gam:g}°", "coolwarm"),
                (R, f"section7_{shape}_eq27_residual.png",
                 "final eq. (27) residual φ2 − φ1 − γ_s − β_i [deg]", "coolwarm")):
            fig = _map(ds, hs, M, "initial φ2 − φ1 − γ_s [deg]", "h1 − h2 [mm]", label, cmap,
                       star=(10.0, 10.0, "the presets' start"),
                       title=f"{shape}, {dur:g} s: " + label.split(" [")[0])
            lim = float(np.nanmax(np.abs(M))) if np.isfinite(M).any() else 1.0
            fig.axes[0].collections[0].set_clim(-lim, lim)  # 0 white on the diverging map
            fig.axes[0].set_facecolor("0.35")  # a start without a result (not red: a value)
            fig.axes[0].set_title(fig.axes[0].get_title() + " (grey: no result)", fontsize=10)
            paths.append(_save(fig, out / name))
        e, rr = E[np.isfinite(E)], np.abs(R[np.isfinite(R)])
        with np.errstate(invalid="ignore"):
            rough = np.abs(E) <= ROUGHLY_DEG
        held = rough | ~np.isfinite(E)  # a start without a result does not count against
        rows_ok = [f"{h:g}" for h, ok in zip(hs, held.all(axis=1)) if ok]
        cols_ok = [f"{d:+g}" for d, ok in zip(ds, held.all(axis=0)) if ok]
        md += [f"## {shape} ({len(mine)} runs of {dur:g} s ended ok, {lost} did not; "
               f"γ_s = {gam:g}°)", "",
               f"- final φ2 − φ1 − γ_s: median {np.median(e):+.3g}°, 5-95 % "
               f"[{np.percentile(e, 5):+.3g}°, {np.percentile(e, 95):+.3g}°], range "
               f"[{e.min():+.3g}°, {e.max():+.3g}°]; |error| ≤ {ROUGHLY_DEG:g}° in "
               f"{int(rough.sum())} of {len(e)} starts, ≤ 0.5° in "
               f"{int((np.abs(e) <= 0.5).sum())}",
               f"- |eq. (27) residual|: median {np.median(rr):.3g}°, 95 % "
               f"{np.percentile(rr, 95):.3g}°, max {rr.max():.3g}°; ≤ 0.3° (the report's "
               f"tolerance) in {int((rr <= 0.3).sum())} of {len(rr)}",
               f"- |error| ≤ {ROUGHLY_DEG:g}° at every start swept of the heights h1 − h2 [mm]: "
               f"{', '.join(rows_ok) or 'none'}; of the initial offsets [deg]: "
               f"{', '.join(cols_ok) or 'none'}", "",
               "Final φ2 − φ1 − γ_s [deg] (rows h1 − h2 [mm], columns initial "
               "φ2 − φ1 − γ_s [deg]):", "",
               *_table(["h1 − h2 \\ offset", *[f"{d:+g}" for d in ds]],
                       [[f"{h:g}", *[_fmt(E[i, j]) for j in range(len(ds))]]
                        for i, h in enumerate(hs)]), "",
               "Eq. (27) residual [deg]:", "",
               *_table(["h1 − h2 \\ offset", *[f"{d:+g}" for d in ds]],
                       [[f"{h:g}", *[_fmt(R[i, j]) for j in range(len(ds))]]
                        for i, h in enumerate(hs)]), ""]
    md += ["Maps: " + ", ".join(f"`{p.name}`" for p in paths), ""]
    (out / "summary.md").write_text("\n".join(md))
    return [*paths, out / "summary.md"]


# ---------------------------------------------------------------------------------------------
#: roa_rolling's classes: no start; grasp lost or diverged; holding at the cap, still moving;
#: holding, near rest (NEAR_FORCE_N, NEAR_SPEED); a static grasp (the report's tolerances).
#: Last, holding a full turn away: the tips rolled through φ2 − φ1 = 180° (the top of eq. (32)'s
#: z = 1 − cos φ) to the next equilibrium of the model, 360° (|eq. (27) error| > WOUND_DEG).
START_CLASSES = ("no start", "lost or diverged", "holding, still moving",
                 "holding, near rest", "static grasp", "holding a turn away")
START_COLOURS = ["0.82", "tab:red", "tab:orange", "khaki", "tab:green", "tab:purple"]
WOUND_DEG = 90.0
NEAR_FORCE_N = 0.05  # |f_c - f_d| at the cap
NEAR_SPEED = 0.05  # rad/s: the joints' largest speed at the cap
FRICTION = (0.3, 0.5, 1.0)  # the tip friction coefficients the slip counts are given for


def start_class(r) -> int:
    """The index in START_CLASSES of one roa_rolling row."""
    if r["status"] == "error":
        return 0
    if r["status"] != "ok":
        return 1
    e = r.get("eq27_error_deg")
    if e is not None and abs(e) > WOUND_DEG:
        return 5
    if _static(r):
        return 4
    fc, qd = r.get("res_fc_N"), r.get("res_qdot_rad_s")
    if fc is not None and qd is not None and abs(fc) <= NEAR_FORCE_N and abs(qd) <= NEAR_SPEED:
        return 3
    return 2


def _object_key(r) -> tuple[str, str]:
    """One object of a roa_rolling table: its shape and its vertices."""
    return r["object.shape"], str(r["object.vertices"])


def roa_model(out: Path, rows: list[dict]) -> list[Path]:
    """Per object, maps of the class over the two contact heights (h1, h2) at each initial
    relative orientation; summary.md with the counts per object and class, and how many of
    the holding runs would slip at each tip friction of FRICTION (their largest force angle
    after 10 ms beyond atan(mu))."""
    rows = sorted(rows, key=lambda r: r["index"])  # the objects in the SPEC's order
    keys = list(dict.fromkeys(_object_key(r) for r in rows))
    paths, summary = [], []
    cmap = ListedColormap(START_COLOURS)
    polygons = [k for k in keys if k[0] == "polygon"]
    for key in keys:
        sub = [r for r in rows if _object_key(r) == key]
        # polygon1, polygon2, ...: the polygons numbered in the SPEC's order
        label = key[0] if key[0] != "polygon" else f"polygon{polygons.index(key) + 1}"
        h1 = sorted({r["initial.contact_heights[0]"] for r in sub})
        h2 = sorted({r["initial.contact_heights[1]"] for r in sub})
        rel = sorted({r["initial.relative_orientation_deg"] for r in sub})
        cols = 4
        fig = Figure(figsize=(12, 3.0 * math.ceil(len(rel) / cols) + 0.8), layout="constrained")
        axes = fig.subplots(math.ceil(len(rel) / cols), cols, squeeze=False)
        counts = np.zeros(len(START_CLASSES), int)
        for k, phi in enumerate(rel):
            C = np.full((len(h2), len(h1)), np.nan)
            for r in sub:
                if r["initial.relative_orientation_deg"] == phi:
                    c = start_class(r)
                    C[h2.index(r["initial.contact_heights[1]"]),
                      h1.index(r["initial.contact_heights[0]"])] = c
                    counts[c] += 1
            ax = axes[k // cols][k % cols]
            ax.pcolormesh(np.array(h1) * 1e3, np.array(h2) * 1e3, C, cmap=cmap, vmin=-0.5,
                          vmax=len(START_CLASSES) - 0.5, shading="nearest")
            ax.set_title(f"φ2(0) − φ1(0) = {phi:.0f}°", fontsize=9)
            ax.set_aspect("equal")
            if k % cols == 0:
                ax.set_ylabel("h2 [mm]")
            if k // cols == len(axes) - 1:
                ax.set_xlabel("h1 [mm]")
        for k in range(len(rel), len(axes) * cols):
            axes[k // cols][k % cols].set_axis_off()
        for name, colour in zip(START_CLASSES, START_COLOURS, strict=True):
            axes[0][0].plot([], [], "s", color=colour, label=name)
        fig.legend(*axes[0][0].get_legend_handles_labels(), loc="outside lower center",
                   ncol=len(START_CLASSES), fontsize=8)
        fig.suptitle(f"{label}: {_plants(sub)} model, γ_s = 0, {_run_lengths(sub)} per run, "
                     f"{len(sub)} starts (h1, h2: contact heights above the COM)", fontsize=10)
        paths.append(_save(fig, out / f"roa_rolling_{label}.png"))
        holding = [r for r in sub if r["status"] == "ok"]
        slips = [sum(1 for r in holding if r["max_force_angle_after_10ms_deg"] is not None
                     and r["max_force_angle_after_10ms_deg"] > math.degrees(math.atan(mu)))
                 for mu in FRICTION]
        summary.append([label, len(sub), *counts.tolist(), *slips])
    md = [f"# Region of attraction on the {_plants(rows)} model", "",
          "Starts: the two contact heights h1, h2 above the object's COM (their difference "
          "and offset), the initial relative orientation φ2(0) − φ1(0), the object; γ_s = 0, "
          f"the {_plants(rows)} backend (integration_scheme {_schemes(rows)}), "
          f"{_run_lengths(rows)} per run. "
          f"Near rest: holding at the end with |f_c − f_d| ≤ {NEAR_FORCE_N} N and every joint "
          f"slower than {NEAR_SPEED} rad/s; static: within the report's tolerances (1e-4 N, "
          "1e-3 rad/s) to the end; a turn away: holding with φ2 − φ1 more than "
          f"{WOUND_DEG:g}° from eq. (27) (the tips rolled through 180° to the model's next "
          "equilibrium, 360°). The last columns count the holding runs whose largest "
          "force angle after 10 ms lies outside the friction cone atan(μ): on tips that "
          "cannot slide (the paper's model), the runs that would slip on tips of that "
          "friction.", "",
          *_table(["object", "runs", *START_CLASSES,
                   *[f"would slip at μ = {mu:g}" for mu in FRICTION]], summary), "",
          "Maps: " + ", ".join(f"`{p.name}`" for p in paths), ""]
    (out / "summary.md").write_text("\n".join(md))
    return [*paths, out / "summary.md"]


STUDIES = {"roa": roa, "robustness": robustness, "gains": gains, "sensing": sensing,
           "section7": section7, "roa_rolling": roa_model}


def draw_study(name: str, out: str | Path, base: Scenario | None = None) -> list[Path]:
    """Draws study `name`'s maps and summary.md into `out` from `out`/results.csv. A field of
    STUDY_FIELDS[name] that is no column of the table (the SPEC does not vary it) is read from
    `base`, the SPEC's scenario; without `base`, such a field is a SpecError."""
    out = Path(out)
    rows = read_table(out / "results.csv")
    if not rows:
        return []
    for path in STUDY_FIELDS[name]:
        if path in rows[0]:
            continue
        if base is None:
            raise SpecError(f"{out / 'results.csv'} has no column '{path}', which the "
                            f"'{name}' figures read per run")
        value = get_field(base, path)
        for r in rows:
            r[path] = value
    return STUDIES[name](out, rows)
