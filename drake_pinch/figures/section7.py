"""Section 7's figures (Figs. 19-26 of the prototype hand in simulation) from loaded Results.

Each figure is a ``matplotlib.figure.Figure`` (no pyplot, no global backend: importing this
module leaves matplotlib's state alone); :func:`save` writes one as PNG and PDF. The cases are
run by drake_pinch.reproduce.section7 (``drake-pinch reproduce --section 7``), which picks the
figures whose cases ran. Configurations are drawn in the grasp plane {P} by Section 6's
:func:`drake_pinch.figures.section6.draw_configuration`.
"""

from __future__ import annotations

import numpy as np

from .. import metrics
from ..hold import rest_series
from . import section6
from .section6 import draw_configuration


def save(fig, out, stem: str) -> None:
    """Writes `fig` as OUT/STEM.png and OUT/STEM.pdf (section6.save), laid out tight where it
    has no layout engine of its own."""
    if fig.get_layout_engine() is None:
        fig.tight_layout()
    section6.save(fig, out, stem)


def _rel_deg(r) -> np.ndarray:
    x = r.finger_state
    return np.degrees(x[:, 3:6].sum(1) - x[:, 0:3].sum(1))


def figure_orientation(results: list, title: str, mark_beta: bool = False):
    """Figs. 19-20 (and 24/25 b): φ2 - φ1 (solid) against γ_s (dashed) over time, one panel per
    case, with the initial (grey) and final (colour) configuration in the grasp plane. With
    mark_beta (Fig. 25) also γ_s + β_i of eq. (27), where φ2 - φ1 settles, and the final β_i."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.2 * max(len(results), 1.5), 6.4))
    for j, r in enumerate(results):
        ax = fig.add_subplot(2, len(results), j + 1)
        ax.plot(r.t, _rel_deg(r), "-", label=r"$\phi_2-\phi_1$")
        ax.plot(r.t, np.degrees(r.gamma), "--", label=r"$\gamma_s$")
        if mark_beta:
            ser = metrics.series(r)
            live = np.all(ser.f > 0, axis=1)
            for i, style in ((0, ":"), (1, "-.")):
                ax.plot(r.t[live], np.degrees(r.gamma[live] + ser.beta[live, i]), style,
                        lw=0.9, label=rf"$\gamma_s+\beta_{i + 1}$ (27)")
            b = np.degrees(ser.beta[-1])
            ax.annotate(f"end: β1 = {b[0]:+.2f}°, β2 = {b[1]:+.2f}°\n"
                        f"φ2 − φ1 − γs = {_rel_deg(r)[-1] - np.degrees(r.gamma[-1]):+.2f}°",
                        xy=(0.97, 0.5), xycoords="axes fraction", ha="right", fontsize=8)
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

    fig = Figure(figsize=(5, 5))
    ax = fig.add_subplot(1, 1, 1)
    draw_configuration(ax, r, len(r.t) - 1, "C0", lines=True)
    ax.legend()
    ax.set_title(f"{r.scenario.name}: fingertip and interaction lines at t = {r.t[-1]:.1f} s")
    ax.set_xlabel("x (mm), grasp plane")
    ax.set_ylabel("y (mm)")
    return fig


JOINT_LABELS = [f"finger {k // 3 + 1}, joint {k % 3 + 2}" for k in range(6)]
VOLTAGE_LIMIT = 10.0  # V: the motor drivers' limit drawn in the paper's Fig. 23


def _grid(fig, n: int, rows_per_case: int = 1):
    """n cases on a grid of at most 3 columns (rows_per_case stacked panels per case): the
    axes, [case][panel]."""
    cols = min(3, max(n, 1))
    rows = -(-n // cols)
    return [[fig.add_subplot(rows * rows_per_case, cols,
                             (j // cols * rows_per_case + p) * cols + j % cols + 1)
             for p in range(rows_per_case)] for j in range(n)]


def _legend(fig, ax, ncol: int = 6) -> None:
    """One legend for the figure, below the panels, at a readable size."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=ncol, fontsize=9,
               frameon=False)


def figure_joint_speeds(results: list, title: str):
    """Figs. 22 and 26: the true joint velocities (joints 2-4 of both fingers), one panel per
    case on a grid of at most 3 columns (cube row, sphere row for Fig. 22), one legend."""
    from matplotlib.figure import Figure

    cols = min(3, max(len(results), 1))
    rows = -(-len(results) // cols)
    fig = Figure(figsize=(4.4 * cols, 3.0 * rows + 1.5), layout="constrained")
    axes = _grid(fig, len(results))
    for (ax,), r in zip(axes, results):
        for k in range(6):
            ax.plot(r.t, r.finger_state[:, 6 + k], lw=0.7, label=JOINT_LABELS[k])
        ax.plot(r.t, rest_series(r), "k", lw=1.4,
                label="report's rest statistic: max |mean| over 0.1 s")
        ax.axhline(metrics.tolerances(r)["speed"], color="k", ls=":", lw=0.8,
                   label="its tolerance")
        ax.set_title(r.scenario.name)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("rad/s")
        ax.set_ylim(-0.5, 0.5)
        ax.grid(alpha=0.3)
    if results:
        _legend(fig, axes[0][0], ncol=4)
    fig.suptitle(title + " (true speeds; the start's transient is clipped at ±0.5 rad/s)")
    return fig


def figure_torques(results: list):
    """Fig. 23: the controller's joint torques against the motor limit and, where the result
    has the motor model's voltages (Result.extras["motor_voltage"], V, one column per driven
    joint), a panel of them against the 10 V limit below each case's torques."""
    from matplotlib.figure import Figure

    volts = any("motor_voltage" in r.extras for r in results)
    per = 2 if volts else 1
    cols = min(3, max(len(results), 1))
    rows = -(-len(results) // cols)
    fig = Figure(figsize=(4.4 * cols, 3.0 * rows * per + 1.5), layout="constrained")
    axes = _grid(fig, len(results), per)
    for panels, r in zip(axes, results):
        ax = panels[0]
        for k in range(6):
            ax.plot(r.t, r.torque[:, k], lw=0.7, label=JOINT_LABELS[k])
        lim = r.scenario.digital.torque_limit
        if lim > 0:
            ax.axhline(lim, color="k", ls=":", label="torque limit")
            ax.axhline(-lim, color="k", ls=":")
        ax.set_yscale("symlog", linthresh=0.01)
        ax.set_title(r.scenario.name)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("torque (N m)")
        ax.grid(alpha=0.3)
        if volts:
            av = panels[1]
            v = r.extras.get("motor_voltage")
            if v is None:
                av.set_axis_off()
                av.text(0.5, 0.5, "no motor model in this run", ha="center",
                        transform=av.transAxes)
                continue
            v = np.atleast_2d(np.asarray(v, float).T).T
            for k in range(v.shape[1]):
                av.plot(r.t[: len(v)], v[:, k], lw=0.7,
                        label=JOINT_LABELS[k] if v.shape[1] == 6 else f"motor {k + 1}")
            av.axhline(VOLTAGE_LIMIT, color="r", ls=":", label=f"{VOLTAGE_LIMIT:g} V limit")
            av.axhline(-VOLTAGE_LIMIT, color="r", ls=":")
            av.set_xlabel("t (s)")
            av.set_ylabel("motor voltage (V)")
            av.grid(alpha=0.3)
    if results:
        _legend(fig, axes[0][0], ncol=4)
    fig.suptitle("Fig. 23: control input, joint torques" +
                 (" and motor voltages" if volts else
                  " (no motor voltage: the motor is not modelled electrically in these runs)"))
    return fig
