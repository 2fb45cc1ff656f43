"""The quick look at one run: a four-panel PNG that ``drake-pinch run`` writes beside the result.

Drawn on a ``matplotlib.figure.Figure`` (no pyplot, no global backend), so importing this module
and drawing leave matplotlib's state alone.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .metrics import series
from .result import Result
from .text import printable


def quicklook_figure(result: Result) -> Figure:
    """Four panels: contact forces, angles of Section 4, joint speeds, force angles."""
    ser = series(result)
    s = result.scenario
    t = ser.t
    live = np.all(ser.f > 0, axis=1)
    fig = Figure(figsize=(11, 7.5))
    ax = fig.subplots(2, 2, sharex=True)
    a = ax[0, 0]
    a.plot(t[live], ser.f_c[live, 0], label="$f_{c1}$")
    a.plot(t[live], ser.f_c[live, 1], "--", label="$f_{c2}$")
    a.axhline(s.controller.f_d, color="k", lw=0.8, ls=":", label="$f_d$")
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
    a.set_title("Joint velocities (cf. Fig. 5a)")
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
    for a in ax.flat:
        a.grid(alpha=0.3)
    status = result.status
    if result.status != "ok" and result.status_time is not None:
        status = f"{result.status} at {result.status_time:.3f} s"
    fig.suptitle(f"{printable(s.name)}: {s.object.shape}, {result.backend} backend ({status})")
    fig.tight_layout()
    return fig


def quicklook(result: Result, path: str | Path) -> Path:
    """Writes quicklook_figure(result) to `path` (PNG); returns the path."""
    path = Path(path)
    quicklook_figure(result).savefig(path, dpi=110)
    return path
