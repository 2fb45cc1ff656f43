"""The quick look at one run: a four-panel PNG that ``drake-pinch run`` writes beside the result.

Drawn on a ``matplotlib.figure.Figure`` (no pyplot, no global backend), so importing this module
and drawing leave matplotlib's state alone.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..metrics import series, summarize, tolerances, verdict_reasons
from ..result import Result
from ..text import printable


def quicklook_figure(result: Result, summary: dict | None = None) -> Figure:
    """Four panels: contact forces, angles of Section 4, joint speeds, force angles; on the 3-D
    hand (a result with the prototype's contact_cone log) two more: the orientation error with
    eq. (27)'s residuals against the report's tolerance, and the friction-cone margin per tip.
    The title carries the report's verdict and its reasons (metrics.summarize, or `summary`)."""
    ser = series(result)
    s = result.scenario
    t = ser.t
    live = np.all(ser.f > 0, axis=1)
    hand3d = "contact_cone" in result.extras
    fig = Figure(figsize=(11, 10.5 if hand3d else 7.5))
    ax = fig.subplots(3 if hand3d else 2, 2, sharex=True)
    a = ax[0, 0]
    a.plot(t[live], ser.f_c[live, 0], label="$f_{c1}$")
    a.plot(t[live], ser.f_c[live, 1], "--", label="$f_{c2}$")
    a.plot(t, result.f_d, color="k", lw=0.8, ls=":", label="$f_d$")
    a.set_ylabel("contact force [N]")
    a.set_title("Grasping force (cf. Fig. 8)")
    a.legend()
    a = ax[0, 1]
    a.plot(t, np.degrees(ser.rel), label=r"$\phi_2-\phi_1$")
    a.plot(t[live], np.degrees(result.gamma[live] + ser.beta[live, 0]), "--",
           label=r"$\gamma_s+\beta_1$")
    a.plot(t[live], np.degrees(result.gamma[live] + ser.beta[live, 1]), ":",
           label=r"$\gamma_s+\beta_2$")
    a.plot(t, np.degrees(result.gamma), color="0.6", lw=0.8, label=r"$\gamma_s$")
    a.plot(t[live], np.degrees(ser.alpha[live]), label=r"$\alpha$")
    a.plot(t[live], np.degrees(ser.parallelism[live]), label=r"$\angle(t_1t_2, c_1c_2)$")
    a.set_ylabel("angle [deg]")
    a.set_title("Relative orientation, eq. (27) (cf. Figs. 9, 16)")
    a.legend(fontsize=8, ncol=2)
    a = ax[1, 0]
    for i in range(6):
        a.plot(t, ser.qdot[:, i], lw=0.9, label=f"$\\dot q_{{{i // 3 + 1}{i % 3 + 1}}}$")
    a.set_ylabel("joint velocity [rad/s]")
    a.set_xlabel("time [s]")
    a.set_title("Joint velocities (cf. Figs. 22, 26)" if hand3d else
                "Joint velocities (cf. Fig. 5a)")
    a.legend(fontsize=7, ncol=3)
    a = ax[1, 1]
    a.plot(t[live], np.degrees(ser.force_angle[live, 0]), label=r"$\tan^{-1}(\lambda_1/f_1)$")
    a.plot(t[live], np.degrees(ser.force_angle[live, 1]), "--",
           label=r"$\tan^{-1}(\lambda_2/f_2)$")
    a.plot(t[live], np.degrees(ser.phi_f[live, 0]), ":", label=r"$\phi_{f1}$")
    a.plot(t[live], np.degrees(ser.phi_f[live, 1]), ":", label=r"$\phi_{f2}$")
    a.set_ylabel("force angle [deg]")
    a.set_xlabel("time [s]")
    a.set_title("Force angles (cf. Fig. 10)")
    a.legend(fontsize=8)
    if hand3d:
        _orientation_error_panel(ax[2, 0], result, ser, live)
        _cone_panel(ax[2, 1], result)
        for a in ax[1]:
            a.set_xlabel("")
    for a in ax.flat:
        a.grid(alpha=0.3)
    status = result.status
    if result.status != "ok" and result.status_time is not None:
        status = f"{result.status} at {result.status_time:.3f} s"
    sm = summary if summary is not None else summarize(result)
    where = " - Section 7's 3-D hand (Figs. 19-20)" if hand3d else ""
    why = textwrap.fill(printable(verdict_reasons(sm)), 130)
    fig.suptitle(f"{printable(s.name)}: {s.object.shape}, {result.backend} backend ({status}); "
                 f"verdict: {sm.get('verdict')}{where}\n{why}", fontsize=10)
    fig.tight_layout()
    return fig


def _orientation_error_panel(a, result: Result, ser, live) -> None:
    """φ2 - φ1 - γ_s and eq. (27)'s residuals φ2 - φ1 - γ_s - β_i in degrees, on an axis
    scaled to the last half of the run (the error is 0.1-2° against angles of 0-100°), with the
    report's tolerance band about 0 for the residuals."""
    t = ser.t
    err = np.degrees(ser.rel - result.gamma)
    res = np.degrees(ser.residual27)
    a.plot(t, err, label=r"$\phi_2-\phi_1-\gamma_s$")
    a.plot(t[live], res[live, 0], "--", label=r"$\phi_2-\phi_1-\gamma_s-\beta_1$ (27)")
    a.plot(t[live], res[live, 1], ":", label=r"$\phi_2-\phi_1-\gamma_s-\beta_2$ (27)")
    tol = tolerances(result)["angle_deg_other"]
    a.axhspan(-tol, tol, color="0.85", zorder=0, label=f"tolerance $\\pm${tol:g}°")
    a.axhline(0.0, color="k", lw=0.6)
    late = t >= t[0] + 0.5 * (t[-1] - t[0])
    vals = np.concatenate([err[late], res[late & live].ravel(), [tol, -tol]])
    vals = vals[np.isfinite(vals)]
    lo, hi = float(vals.min()), float(vals.max())
    pad = 0.25 * max(hi - lo, 0.1)
    a.set_ylim(lo - pad, hi + pad)
    a.set_ylabel("angle [deg]")
    a.set_xlabel("time [s]")
    a.set_title("Orientation error and eq. (27) residuals (Section 7)")
    a.legend(fontsize=8, ncol=2)


def _cone_panel(a, result: Result) -> None:
    """|f_t| / (μ f_n) per tip over the run (the 3-D tangential force, the weight-carrying
    friction included), with the cone's edge at 1."""
    from ..backends import CONE_SIZE, SLIP_MARGIN

    cone = result.extras["contact_cone"]
    for i in range(2):
        a.plot(result.t, cone[:, i * CONE_SIZE + 3], lw=0.9, label=f"tip {i + 1}")
    a.axhline(1.0, color="k", ls=":", lw=0.8, label="cone edge (slip)")
    a.axhline(SLIP_MARGIN, color="r", ls=":", lw=0.6)
    a.set_yscale("log")
    a.set_ylabel(r"$|f_t| / (\mu f_n)$")
    a.set_xlabel("time [s]")
    a.set_title("Friction-cone margin per tip (3-D)")
    a.legend(fontsize=8)


def quicklook(result: Result, path: str | Path, summary: dict | None = None) -> Path:
    """Writes quicklook_figure(result, summary) to `path` (PNG); returns the path."""
    path = Path(path)
    quicklook_figure(result, summary).savefig(path, dpi=110)
    return path
