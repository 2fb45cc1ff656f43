"""The paper's simulation figures (Figs. 2-16 of Section 6) from loaded Results.

``figures(results)`` builds each figure as a ``matplotlib.figure.Figure`` (no pyplot, no global
backend: importing this module leaves matplotlib's state alone); ``write_all(out, results)``
saves them as PNG and PDF. `results` maps (shape, γ_s in degrees or None for the 90° → 0°
transition, backend) to a Result: the caller loads each case once (drake_pinch.reproduce.section6).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Ellipse, Polygon

from ..backends import backend_class
from ..fingers.kinematics import finger_models
from ..metrics import Series, series
from ..profiles import profile_for
from ..result import Result

SHAPES = ("parallel", "trapezoid", "halfdisk", "disk")
GAMMAS_DEG = (90.0, 45.0, 0.0)  # the grid's columns
ELLIPSE_SCALE = 0.5  # Fig. 3: mm drawn per N/(N m) of semi-axis (semi-axes are 7-48 N/(N m))

Key = tuple  # (shape, gamma_deg or None, backend)


def _style(backend: str) -> str:
    """The line style of a Section 6 plant in the figures (its Backend.section6)."""
    return backend_class(backend).section6["style"]


def save(fig: Figure, out: Path, stem: str) -> None:
    """Writes `fig` as OUT/STEM.png (110 dpi) and OUT/STEM.pdf."""
    fig.savefig(out / f"{stem}.png", dpi=110)
    fig.savefig(out / f"{stem}.pdf")


def draw_configuration(ax, result: Result, k: int, color: str, lines: bool = False,
                       ser: Series | None = None) -> None:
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
        ser = ser or series(result)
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


def _shapes(results: Mapping) -> list[str]:
    return [s for s in SHAPES if any(key[0] == s for key in results)]


def configurations_figure(results: Mapping[Key, Result], backend: str,
                          ellipses: bool = False) -> Figure:
    """Fig. 2 (initial and equilibrium configurations) or, with `ellipses`, Fig. 3 (the
    equilibrium and its internal-force manipulability ellipse, ELLIPSE_SCALE mm per N/(N m),
    centred between the tips): a row per object, a column per γ_s."""
    shapes = _shapes(results)
    fig = Figure(figsize=(10, 3.2 * len(shapes)))
    axes = fig.subplots(len(shapes), 3, squeeze=False)
    for row, shape in enumerate(shapes):
        for col, g in enumerate(GAMMAS_DEG):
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
                mid = ellipse_centre(r, -1) * 1e3
                ang = np.degrees(np.arctan2(V[1, 0], V[0, 0]))
                ax.add_patch(Ellipse(mid, 2 * ELLIPSE_SCALE * axes_len[0],
                                     2 * ELLIPSE_SCALE * axes_len[1], angle=ang,
                                     color="tab:red", alpha=0.4))
            ax.set_title(f"{shape}, $\\gamma_s$ = {g:g}°", fontsize=9)
            ax.set_xlabel("x [mm]")
            ax.set_ylabel("y [mm]")
            ax.set_xlim(-60, 80)
            ax.set_ylim(-10, 110)
    if ellipses:
        title = ("Fig. 3: internal force manipulability ellipses at equilibrium "
                 f"({ELLIPSE_SCALE:g} mm per N/(N m))")
    else:
        title = "Fig. 2: initial (grey) and equilibrium (black) configurations"
    fig.suptitle(f"{title} ({backend} backend)")
    fig.tight_layout()
    return fig


def ellipse_centre(result: Result, k: int) -> np.ndarray:
    """Fig. 3's ellipse centre: the midpoint of the tip centres at sample k (m)."""
    fingers = finger_models(result.scenario)
    x = result.finger_state[k]
    return (fingers[0].tip(x[:3])[0] + fingers[1].tip(x[3:6])[0]) / 2


def _tplot(ax, by_backend, fn, labels, ylabel, title):
    """Time plots over the backends; by_backend maps backend -> (Result, Series)."""
    for backend, (r, ser) in by_backend.items():
        live = np.all(ser.f > 0, axis=1)
        t = ser.t[live]
        ys = fn(ser, r)
        ys = ys if isinstance(ys, (list, tuple)) else [ys]
        for y, lab in zip(ys, labels):
            suffix = f" ({backend})" if len(by_backend) > 1 else ""
            ax.plot(t, np.asarray(y)[live], _style(backend), lw=1, label=lab + suffix)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)


def _figure(figsize, rows=1, cols=1, squeeze=True):
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(rows, cols, squeeze=squeeze)


def _done(fig: Figure) -> Figure:
    fig.tight_layout()
    return fig


def _time_figures(by_backend, n, tag) -> Iterator[tuple[str, Figure]]:
    """Figs. 5-6 (13-14 for the transition): velocities and errors, over the backends."""
    fig, ax = _figure((11, 4), 1, 2)
    _tplot(ax[0], by_backend, lambda s, r: [s.qdot[:, i] for i in range(6)],
           [f"$\\dot q_{{{i // 3 + 1}{i % 3 + 1}}}$" for i in range(6)], "[rad/s]",
           f"Fig. {n}a: joint angular velocities{tag}")
    _tplot(ax[1], by_backend, lambda s, r: [s.v_obj[:, 0], s.v_obj[:, 1], s.v_obj[:, 2]],
           ["$\\dot x_o$ [m/s]", "$\\dot y_o$ [m/s]", "$\\dot\\theta_o$ [rad/s]"],
           "[m/s], [rad/s]", f"Fig. {n}b: object velocities{tag}")
    yield f"fig{n:02d}_velocities", _done(fig)
    fig, ax = _figure((11, 7), 2, 2)
    _tplot(ax[0, 0], by_backend, lambda s, r: [s.d_f[:, 0], s.d_f[:, 1]],
           ["$\\Delta f_1$", "$\\Delta f_2$"], "[N]", f"Fig. {n + 1}a: normal force error (16)")
    _tplot(ax[0, 1], by_backend, lambda s, r: [s.d_lam[:, 0], s.d_lam[:, 1]],
           ["$\\Delta\\lambda_1$", "$\\Delta\\lambda_2$"], "[N]",
           f"Fig. {n + 1}b: tangential force error (17)")
    _tplot(ax[1, 0], by_backend, lambda s, r: [s.d_N[:, 0], s.d_N[:, 1]],
           ["$\\Delta N_1$", "$\\Delta N_2$"], "[N m]", f"Fig. {n + 1}c: finger torque error (18)")
    _tplot(ax[1, 1], by_backend, lambda s, r: s.S_N, ["$S_N$"], "[N m]",
           f"Fig. {n + 1}d: object torque error (19)")
    yield f"fig{n + 1:02d}_errors", _done(fig)


def alpha_figure(runs) -> Figure:
    """Fig. 4: α over time for every case, a panel per object; runs maps key -> (Result,
    Series)."""
    shapes = _shapes(runs)
    fig, ax = _figure((4 * len(shapes), 3.6), 1, len(shapes), squeeze=False)
    for j, shape in enumerate(shapes):
        a = ax[0, j]
        for (sh, g, b), (_, ser) in runs.items():
            if sh != shape or g is None:
                continue
            live = np.all(ser.f > 0, axis=1)
            a.plot(ser.t[live], np.degrees(ser.alpha[live]), _style(b), lw=1,
                   label=f"$\\gamma_s$={g:g}° ({b})")
        lo, hi = a.get_ylim()
        if hi - lo < 0.1:  # α ≡ 0 (two contacts on one circle): show round-off as zero
            a.set_ylim(-1, 1)
        a.set_title(f"Fig. 4: $\\alpha$, {shape}", fontsize=10)
        a.set_xlabel("time [s]")
        a.set_ylabel(r"$\alpha$ [deg]")
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    return _done(fig)


def figures(results: Mapping[Key, Result]) -> Iterator[tuple[str, Figure]]:
    """(file stem, Figure) for every figure whose cases are in `results` (each case's Series
    computed once)."""
    runs = {key: (r, series(r)) for key, r in results.items()}
    backends = sorted({k[2] for k in runs})
    for b in backends:
        yield f"fig02_configurations_{b}", configurations_figure(results, b)
        yield f"fig03_ellipses_{b}", configurations_figure(results, b, ellipses=True)
    if _shapes(runs):
        yield "fig04_alpha", alpha_figure(runs)
    for key_gamma, first, tag in ((0.0, 5, ""), (None, 13, " (transition)")):
        by_backend = {b: runs[("halfdisk", key_gamma, b)] for b in backends
                      if ("halfdisk", key_gamma, b) in runs}
        if not by_backend:
            continue
        yield from _time_figures(by_backend, first, tag)
        if key_gamma == 0.0:
            yield from _steady_figures(by_backend)
        else:
            yield from _transition_figures(by_backend)


def write_all(out: Path, results: Mapping[Key, Result]) -> list[str]:
    """Writes every figure of figures(results) into out/ as PNG and PDF; returns the stems."""
    stems = []
    for stem, fig in figures(results):
        save(fig, Path(out), stem)
        stems.append(stem)
    return stems


def _force_angle_figure(by_backend, title) -> Figure:
    fig, ax = _figure((6, 4))
    _tplot(ax, by_backend,
           lambda s, r: [np.degrees(s.force_angle[:, 0]), np.degrees(s.force_angle[:, 1])],
           [r"$\tan^{-1}(\lambda_1/f_1)$", r"$\tan^{-1}(\lambda_2/f_2)$"], "[deg]", title)
    return _done(fig)


def _steady_figures(by_backend) -> Iterator[tuple[str, Figure]]:
    deg = np.degrees
    r0 = next(iter(by_backend.values()))[0]
    fig, ax = _figure((5 * len(by_backend), 4.5), 1, len(by_backend), squeeze=False)
    for j, (b, (r, ser)) in enumerate(by_backend.items()):
        draw_configuration(ax[0, j], r, -1, "k", lines=True, ser=ser)
        ax[0, j].set_title(f"Fig. 7: fingertip and interaction lines at equilibrium ({b})",
                           fontsize=9)
        ax[0, j].legend(fontsize=8)
        ax[0, j].set_xlabel("x [mm]")
        ax[0, j].set_ylabel("y [mm]")
    yield "fig07_lines", _done(fig)
    fig, ax = _figure((6, 4))
    _tplot(ax, by_backend, lambda s, r: [s.f_c[:, 0], s.f_c[:, 1]],
           ["$f_{c1}$", "$f_{c2}$"], "[N]", "Fig. 8: grasping force response")
    ax.plot(r0.t, r0.f_d, color="k", ls=":", lw=0.8)  # the logged f_d
    yield "fig08_grasping_force", _done(fig)
    fig, ax = _figure((11, 4), 1, 2)
    _tplot(ax[0], by_backend, lambda s, r: [deg(s.alpha), deg(s.phi0)],
           [r"$\alpha$", r"$\phi_0$"], "[deg]", r"Fig. 9a: angles $\alpha$ and $\phi_0$")
    _tplot(ax[1], by_backend, lambda s, r: [deg(s.phi_ctrl), deg(s.beta[:, 0]),
                                            deg(s.beta[:, 1])],
           [r"$\phi$", r"$\beta_1$", r"$\beta_2$"], "[deg]",
           r"Fig. 9b: angles $\phi$ and $\beta_i$")
    yield "fig09_angles", _done(fig)
    yield "fig10_force_angles", _force_angle_figure(by_backend, "Fig. 10: force angles")
    fig, ax = _figure((6, 4))
    _tplot(ax, by_backend, lambda s, r: [s.dx[:, 0] * 1e3, s.dx[:, 1] * 1e3],
           [r"$\Delta x_1$", r"$\Delta x_2$"], "[mm]", "Fig. 11: fingertip deformation")
    yield "fig11_deformation", _done(fig)


def _transition_figures(by_backend) -> Iterator[tuple[str, Figure]]:
    deg = np.degrees
    fig, ax = _figure((5 * len(by_backend), 4.5), 1, len(by_backend), squeeze=False)
    for j, (b, (r, _)) in enumerate(by_backend.items()):
        # the last sample before the logged γ_s leaves its start (the transition's t0)
        k2 = int(np.argmax(np.abs(r.gamma - r.gamma[0]) > 1e-9)) - 2
        draw_configuration(ax[0, j], r, max(k2, 0), "0.6")
        draw_configuration(ax[0, j], r, -1, "k")
        ax[0, j].set_title(f"Fig. 12: stable at $\\gamma_s$=90° (grey, t = 2 s) and 0° (black) "
                           f"({b})", fontsize=8)
        ax[0, j].set_xlabel("x [mm]")
        ax[0, j].set_ylabel("y [mm]")
    yield "fig12_transition_configurations", _done(fig)
    yield "fig15_force_angles", _force_angle_figure(
        by_backend, "Fig. 15: force angles during the transition")
    fig, ax = _figure((7, 4.5))
    _tplot(ax, by_backend, lambda s, r: [deg(s.alpha), deg(s.phi0), deg(s.phi_ctrl),
                                         deg(s.beta[:, 0]), deg(s.beta[:, 1]),
                                         deg(r.gamma)],
           [r"$\alpha$", r"$\phi_0$", r"$\phi$", r"$\beta_1$", r"$\beta_2$", r"$\gamma_s$"],
           "[deg]", r"Fig. 16: $\alpha$, $\phi_0$, $\phi$, $\beta_i$ during the transition")
    yield "fig16_angles", _done(fig)
