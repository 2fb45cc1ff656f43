"""The paper's simulation figures (Figs. 2-16 of Section 6) from saved Results."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Ellipse, Polygon  # noqa: E402

from .initial import finger_models  # noqa: E402
from .metrics import series  # noqa: E402
from .profiles import profile_for  # noqa: E402

STYLE = {"hydroelastic": "-", "rolling": "--"}


def _save(fig, out: Path, stem: str) -> None:
    fig.tight_layout()
    fig.savefig(out / f"{stem}.png", dpi=110)
    fig.savefig(out / f"{stem}.pdf")
    plt.close(fig)


def draw_configuration(ax, result, k: int, color: str, lines: bool = False) -> None:
    """Fingers (links, tips) and the object at sample k; optionally t1t2 and c1c2."""
    s = result.scenario
    fingers = finger_models(s)
    x = result.finger_state[k]
    for i, f in enumerate(fingers):
        P = f.joint_positions(x[3 * i: 3 * i + 3])
        ax.plot(P[:, 0] * 1e3, P[:, 1] * 1e3, "-o", color=color, lw=2, ms=3)
        ax.add_patch(Circle(P[-1] * 1e3, s.tips.radius * 1e3, fill=False, color=color, lw=1))
    xo = result.object_state[k]
    c, sn = np.cos(xo[2]), np.sin(xo[2])
    poly = profile_for(s.object).polygon(64) @ np.array([[c, sn], [-sn, c]]) + xo[:2]
    ax.add_patch(Polygon(poly * 1e3, closed=True, fill=False, color=color, lw=1.2))
    if lines:
        ser = series(result)
        pt, cc = ser.p_t[k] * 1e3, ser.c[k] * 1e3
        ax.plot(pt[:, 0], pt[:, 1], "r-", lw=1, label="$t_1t_2$")
        ax.plot(cc[:, 0], cc[:, 1], "b--", lw=1, label="$c_1c_2$")
    ax.set_aspect("equal")


def internal_force_ellipse(result, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Semi-axes (N per N m of joint torque) and their directions (columns) of
    {h : hᵀ J_R J_Rᵀ h ≤ 1}, J_R = [J_v1, -J_v2] (Chiacchio et al. 1991)."""
    fingers = finger_models(result.scenario)
    x = result.finger_state[k]
    J1, _ = fingers[0].jacobian(x[:3])
    J2, _ = fingers[1].jacobian(x[3:6])
    JR = np.hstack([J1, -J2])
    w, V = np.linalg.eigh(JR @ JR.T)
    return 1.0 / np.sqrt(w), V


def _grid(out, results, backend, stem, title, ellipses=False):
    shapes = [s for s in ("parallel", "trapezoid", "halfdisk", "disk")
              if any(key[0] == s for key in results)]
    gammas = (90.0, 45.0, 0.0)
    fig, axes = plt.subplots(len(shapes), 3, figsize=(10, 3.2 * len(shapes)), squeeze=False)
    for row, shape in enumerate(shapes):
        for col, g in enumerate(gammas):
            ax = axes[row, col]
            r = results.get((shape, g, backend))
            if r is None:
                ax.set_axis_off()
                continue
            if not ellipses:
                draw_configuration(ax, r, 0, "0.65")
            draw_configuration(ax, r, -1, "k")
            if ellipses:
                axes_len, V = internal_force_ellipse(r, -1)
                mid = series(r).p_t[-1].mean(axis=0) * 1e3
                scale = 0.5  # mm per (N / N m): semi-axes are 8-32 N/(N m) here
                ang = np.degrees(np.arctan2(V[1, 0], V[0, 0]))
                ax.add_patch(Ellipse(mid, 2 * scale * axes_len[0], 2 * scale * axes_len[1],
                                     angle=ang, color="tab:red", alpha=0.4))
            ax.set_title(f"{shape}, $\\gamma_s$ = {g:g}°", fontsize=9)
            ax.set_xlabel("x [mm]")
            ax.set_ylabel("y [mm]")
            ax.set_xlim(-60, 80)
            ax.set_ylim(-10, 110)
    fig.suptitle(f"{title} ({backend} backend)")
    _save(fig, out, f"{stem}_{backend}")


def _tplot(ax, by_backend, fn, labels, ylabel, title):
    for backend, r in by_backend.items():
        ser = series(r)
        live = np.all(ser.f > 0, axis=1)
        t = ser.t[live]
        ys = fn(ser, r)
        ys = ys if isinstance(ys, (list, tuple)) else [ys]
        for y, lab in zip(ys, labels):
            suffix = f" ({backend})" if len(by_backend) > 1 else ""
            ax.plot(t, np.asarray(y)[live], STYLE[backend], lw=1, label=lab + suffix)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)


def _time_figures(out, by_backend, first, tag):
    """Figs. 5-6 (13-14 for the transition): velocities and errors, over the backends."""
    n = first
    # Velocities.
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    _tplot(ax[0], by_backend, lambda s, r: [s.qdot[:, i] for i in range(6)],
           [f"$\\dot q_{{{i // 3 + 1}{i % 3 + 1}}}$" for i in range(6)], "[rad/s]",
           f"Fig. {n}a: joint angular velocities{tag}")
    _tplot(ax[1], by_backend, lambda s, r: [s.v_obj[:, 0], s.v_obj[:, 1], s.v_obj[:, 2]],
           ["$\\dot x_o$ [m/s]", "$\\dot y_o$ [m/s]", "$\\dot\\theta_o$ [rad/s]"],
           "[m/s], [rad/s]", f"Fig. {n}b: object velocities{tag}")
    _save(fig, out, f"fig{n:02d}_velocities")
    # Errors.
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    _tplot(ax[0, 0], by_backend, lambda s, r: [s.d_f[:, 0], s.d_f[:, 1]],
           ["$\\Delta f_1$", "$\\Delta f_2$"], "[N]", f"Fig. {n + 1}a: normal force error (16)")
    _tplot(ax[0, 1], by_backend, lambda s, r: [s.d_lam[:, 0], s.d_lam[:, 1]],
           ["$\\Delta\\lambda_1$", "$\\Delta\\lambda_2$"], "[N]",
           f"Fig. {n + 1}b: tangential force error (17)")
    _tplot(ax[1, 0], by_backend, lambda s, r: [s.d_N[:, 0], s.d_N[:, 1]],
           ["$\\Delta N_1$", "$\\Delta N_2$"], "[N m]", f"Fig. {n + 1}c: finger torque error (18)")
    _tplot(ax[1, 1], by_backend, lambda s, r: s.S_N, ["$S_N$"], "[N m]",
           f"Fig. {n + 1}d: object torque error (19)")
    _save(fig, out, f"fig{n + 1:02d}_errors")
    return n + 2


def write_all(out: Path, todo) -> None:
    """Writes every figure for which the case results exist under out/cases/."""
    from .reproduce import _load

    results = {}
    for c in todo:
        r = _load(out, c)
        if r is not None:
            results[(c.shape, c.gamma_deg, c.backend)] = r
    backends = sorted({k[2] for k in results})
    deg = np.degrees
    for b in backends:
        _grid(out, results, b, "fig02_configurations",
              "Fig. 2: initial (grey) and equilibrium (black) configurations")
        _grid(out, results, b, "fig03_ellipses",
              "Fig. 3: internal force manipulability ellipses at equilibrium "
              "(0.5 mm per N/(N m))", ellipses=True)
    # Fig. 4: α for every case.
    shapes = [s for s in ("parallel", "trapezoid", "halfdisk", "disk")
              if any(k[0] == s for k in results)]
    if shapes:
        fig, ax = plt.subplots(1, len(shapes), figsize=(4 * len(shapes), 3.6), squeeze=False)
        for j, shape in enumerate(shapes):
            a = ax[0, j]
            for (sh, g, b), r in results.items():
                if sh != shape or g is None:
                    continue
                ser = series(r)
                live = np.all(ser.f > 0, axis=1)
                a.plot(ser.t[live], deg(ser.alpha[live]), STYLE[b], lw=1,
                       label=f"$\\gamma_s$={g:g}° ({b})")
            lo, hi = a.get_ylim()
            if hi - lo < 0.1:  # α ≡ 0 (two contacts on one circle): show round-off as zero
                a.set_ylim(-1, 1)
            a.set_title(f"Fig. 4: $\\alpha$, {shape}", fontsize=10)
            a.set_xlabel("time [s]")
            a.set_ylabel(r"$\alpha$ [deg]")
            a.grid(alpha=0.3)
            a.legend(fontsize=7)
        _save(fig, out, "fig04_alpha")

    for key_gamma, first, tag in ((0.0, 5, ""), (None, 13, " (transition)")):
        by_backend = {b: results[("halfdisk", key_gamma, b)] for b in backends
                      if ("halfdisk", key_gamma, b) in results}
        if not by_backend:
            continue
        _time_figures(out, by_backend, first, tag)
        if key_gamma == 0.0:
            _steady_figures(out, by_backend)
        else:
            _transition_figures(out, by_backend)


def _force_angle_figure(out, by_backend, title, stem):
    fig, ax = plt.subplots(figsize=(6, 4))
    _tplot(ax, by_backend,
           lambda s, r: [np.degrees(s.force_angle[:, 0]), np.degrees(s.force_angle[:, 1])],
           [r"$\tan^{-1}(\lambda_1/f_1)$", r"$\tan^{-1}(\lambda_2/f_2)$"], "[deg]", title)
    _save(fig, out, stem)


def _steady_figures(out, by_backend):
    deg = np.degrees
    r0 = next(iter(by_backend.values()))
    fig, ax = plt.subplots(1, len(by_backend), figsize=(5 * len(by_backend), 4.5), squeeze=False)
    for j, (b, r) in enumerate(by_backend.items()):
        draw_configuration(ax[0, j], r, -1, "k", lines=True)
        ax[0, j].set_title(f"Fig. 7: fingertip and interaction lines at equilibrium ({b})",
                           fontsize=9)
        ax[0, j].legend(fontsize=8)
        ax[0, j].set_xlabel("x [mm]")
        ax[0, j].set_ylabel("y [mm]")
    _save(fig, out, "fig07_lines")
    fig, ax = plt.subplots(figsize=(6, 4))
    _tplot(ax, by_backend, lambda s, r: [s.f_c[:, 0], s.f_c[:, 1]],
           ["$f_{c1}$", "$f_{c2}$"], "[N]", "Fig. 8: grasping force response")
    ax.axhline(r0.scenario.controller.f_d, color="k", ls=":", lw=0.8)
    _save(fig, out, "fig08_grasping_force")
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    _tplot(ax[0], by_backend, lambda s, r: [deg(s.alpha), deg(s.phi0)],
           [r"$\alpha$", r"$\phi_0$"], "[deg]", r"Fig. 9a: angles $\alpha$ and $\phi_0$")
    _tplot(ax[1], by_backend, lambda s, r: [deg(s.phi_ctrl), deg(s.beta[:, 0]),
                                            deg(s.beta[:, 1])],
           [r"$\phi$", r"$\beta_1$", r"$\beta_2$"], "[deg]",
           r"Fig. 9b: angles $\phi$ and $\beta_i$")
    _save(fig, out, "fig09_angles")
    _force_angle_figure(out, by_backend, "Fig. 10: force angles", "fig10_force_angles")
    fig, ax = plt.subplots(figsize=(6, 4))
    _tplot(ax, by_backend, lambda s, r: [s.dx[:, 0] * 1e3, s.dx[:, 1] * 1e3],
           [r"$\Delta x_1$", r"$\Delta x_2$"], "[mm]", "Fig. 11: fingertip deformation")
    _save(fig, out, "fig11_deformation")


def _transition_figures(out, by_backend):
    deg = np.degrees
    fig, ax = plt.subplots(1, len(by_backend), figsize=(5 * len(by_backend), 4.5), squeeze=False)
    for j, (b, r) in enumerate(by_backend.items()):
        k2 = int(np.searchsorted(r.t, r.scenario.controller.gamma.t0)) - 1
        draw_configuration(ax[0, j], r, max(k2, 0), "0.6")
        draw_configuration(ax[0, j], r, -1, "k")
        ax[0, j].set_title(f"Fig. 12: stable at $\\gamma_s$=90° (grey, t = 2 s) and 0° (black) "
                           f"({b})", fontsize=8)
        ax[0, j].set_xlabel("x [mm]")
        ax[0, j].set_ylabel("y [mm]")
    _save(fig, out, "fig12_transition_configurations")
    _force_angle_figure(out, by_backend, "Fig. 15: force angles during the transition",
                        "fig15_force_angles")
    fig, ax = plt.subplots(figsize=(7, 4.5))
    _tplot(ax, by_backend, lambda s, r: [deg(s.alpha), deg(s.phi0), deg(s.phi_ctrl),
                                         deg(s.beta[:, 0]), deg(s.beta[:, 1]),
                                         deg(r.gamma)],
           [r"$\alpha$", r"$\phi_0$", r"$\phi$", r"$\beta_1$", r"$\beta_2$", r"$\gamma_s$"],
           "[deg]", r"Fig. 16: $\alpha$, $\phi_0$, $\phi$, $\beta_i$ during the transition")
    _save(fig, out, "fig16_angles")
