"""When a run counts as settled, and the optional stop of a run once it has settled.

The rule (``judge``), used by the report (metrics.settling_time, the verdict) and by the stop
alike, over a hold window of H = ``simulation.settle.hold`` seconds (default 1 s) at the end:

1. every relation of the equilibrium report (metrics.relations) holds at every sample of the
   window (so the run must have held for at least H);
2. no relation creeps out of its tolerance: each relation's residual r(t) is fitted linearly
   over the window, r ≈ a + b t, and the fitted end value r_end + b·T must still lie within the
   relation's tolerance, T = ``simulation.settle.horizon`` (default 10 s);
3. nothing drifts: the joint angles and the object's angle are fitted linearly over the window
   too, and each slope ω must give |ω|·T ≤ the tightest angle tolerance of the backend's report
   (min of its parallel_deg and angle_deg entries: 0.1° on the hydroelastic tips, 1e-3° on the
   rolling model). This catches a grasp that rolls along an equilibrium manifold: on the disk at
   γ_s = 30° (hydroelastic) every relation holds and none of their residuals moves, but the
   disk still turns at ~4.6e-4 rad/s (0.27° in 10 s) and the joints with it;
4. the command does not move: γ_s(t + T) of the run's γ_s source differs from γ_s(t) by at
   most that same angle (a transition's start, 90° held until t0 = 2 s, is not settled).

Why these numbers: H = 1 s is longer than the hydroelastic grasp takes to reach its relations
(0.7-1.4 s on the presets), and long enough for a linear fit to average out the discrete
plant's step noise (the fit's residual scatter is ~1e-6-1e-5° over 1 s, against tolerances of
0.1-0.3°). T = 10 s is ten hold windows: a reported equilibrium must stand, at its measured
rate, for ten times as long as it was watched, and about as long as the paper's model takes to
reach its relations from its start (11-20 s, drake_pinch.reproduce.section6). Measured
(hydroelastic, 5 s, default settings): the parallel object at γ_s = 45° turns by 1.3e-4° in T
(passes, ~750× margin); the disk at γ_s = 30° by 0.27° (fails, 2.7× over the 0.1° limit). On
the rolling model the limit is 1e-3° in 10 s (1.7e-6 rad/s): the half-disk at γ_s = 0° reaches
its relations at 18.5 s and then rolls on (τ ≈ 3 s) until 35.7 s.

Joints at rest (the report's relation "joints at rest", ``rest_speed``): on a continuous plant
with ideal sensing, the largest |q̇| of the six joints at each sample. Where the joint speeds
are sampled, quantised or noisy (``rest_window`` > 0: the prototype's discrete 3-D plant, whose
SAP step under gravity jitters the true speeds by ~0.006 rad/s RMS even with ideal sensing, and
any plant behind the digital loop, whose encoder counts jitter the applied damping and so the
true speeds by 0.003-0.02 rad/s RMS), the largest |mean| of the TRUE joint speeds (the plant's
q̇, never the estimate) over the trailing ``REST_WINDOW`` = 0.1 s: (q(t) - q(t - 0.1 s)) / 0.1 s,
which is exactly the mean of the plant's velocities over its steps. 0.1 s is 100 samples of the
1 kHz loop, ~30 periods of the encoder toggling (docs/section7.md), and short against the 1 s
hold window; a sub-count oscillation adds at most ~0.003 rad/s to it. Rules 2-3 then judge its
trend and the drift of the angles over the hold window, so a grasp that slides along its
equilibrium manifold at a steady mean speed under the tolerance is still not settled.

The stop: with ``simulation.settle.enabled``, the caller passes ``metrics.Settler.for_run(s)``
to sim.simulate as the run's observer (the CLI's run, reproduce and sweep do); every
``simulation.settle.period`` (default 10 ms) of simulated time the run offers it the current
sample (read from the diagram's ports, or the harness's own), it computes the relations with
metrics.relations and applies ``judge`` over the samples of the last hold window. Rule 4 reads
the look-ahead of the run's own γ_s source (backends.Sources.gamma_ahead; Result.gamma_ahead
after the run), never the scenario's schedule. ``simulation.duration`` is the cap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SETTLED = "settled:"  # how the status message of a run stopped by Settler begins
REST_WINDOW = 0.1  # s: the mean of the true joint speeds over this window (module docstring)
REST_PREFIX = "joints at rest"  # how the name of the report's rest relation begins


@dataclass(frozen=True)
class Verdict:
    """What judge found: settled (True/False) and, when not, why (one readable line)."""

    settled: bool
    reason: str = ""


def angle_limit_rad(tolerances: dict) -> float:
    """The drift allowed over the horizon (rule 3): the tightest angle tolerance, in rad."""
    return float(np.radians(min(tolerances["parallel_deg"], tolerances["parallel_deg_other"],
                                tolerances["angle_deg"], tolerances["angle_deg_other"])))


def rest_window(scenario) -> float:
    """The window (s) of the rest statistic (module docstring): 0 (the instantaneous speed) on
    a continuous plant with ideal sensing; REST_WINDOW on a backend whose ``rest_window`` says
    so (the prototype) or behind any part of the digital loop (sampling, quantisation, noise)."""
    from .backends import backend_class

    w = float(backend_class(scenario.simulation.backend).rest_window)
    d = scenario.digital
    if d.sample_period > 0 or d.encoder_resolution_deg > 0 or d.noise_deg > 0:
        w = max(w, REST_WINDOW)
    return w


def rest_name(window: float) -> str:
    """The report's name of the rest relation for `window` (rest_window)."""
    return (f"{REST_PREFIX}: max |mean qdot| over {window:g} s" if window > 0
            else f"{REST_PREFIX}: max |qdot|")


def rest_speed(t, q, qdot, window: float) -> np.ndarray:
    """(N,) the rest statistic at each sample (module docstring): max_j |q̇_j| when `window` is
    0; otherwise max_j |q_j(t) - q_j(t')| / (t - t'), t' the earliest sample within `window`
    before t (the mean true speed over the window; over what has been logged when less than a
    window has, and the instantaneous |q̇| at the first sample). t (N,), q and qdot (N, n)."""
    t = np.asarray(t, float)
    q = np.atleast_2d(np.asarray(q, float))
    qdot = np.atleast_2d(np.asarray(qdot, float))
    inst = np.max(np.abs(qdot), axis=1) if qdot.shape[1] else np.zeros(len(t))
    if window <= 0 or len(t) < 2:
        return inst
    j = np.searchsorted(t, t - window * (1 + 1e-9), side="left")
    span = t - t[j]
    out = inst.copy()
    moved = span > 0
    out[moved] = np.max(np.abs(q[moved] - q[j[moved]]), axis=1) / span[moved]
    return out


def _slopes(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares line of each column of y (N, k) over t (N,): (slope, value at t[-1])."""
    n = t.shape[0]
    tm = t.sum() / n  # (sums, not .mean(): this runs at every settle check of a holding run)
    tc = t - tm
    den = float(tc @ tc)
    if den <= 0:
        return np.zeros(y.shape[1]), y[-1]
    ym = y.sum(axis=0) / n
    b = tc @ (y - ym) / den
    return b, ym + b * (t[-1] - tm)


def judge(t, residuals, tolerances, names, pose, hold: float, horizon: float,
          angle_limit: float, gamma_ahead: float = 0.0) -> Verdict:
    """The settling rule (module docstring) over samples t (N,) of the relations' residuals
    (N, k) with their tolerances (k,) and names, and pose (N, m): the joint and object angles
    (rad). The samples must already be those of the window to judge (t[-1] - t[0] ≈ hold).
    gamma_ahead: how much γ_s will still change within the horizon (rad; the run's source's
    look-ahead, backends.Sources.gamma_ahead, Result.gamma_ahead)."""
    if gamma_ahead > angle_limit:
        return Verdict(False, f"gamma_s will still change by {np.degrees(gamma_ahead):.2g} deg "
                              f"within the {horizon:g} s horizon")
    t = np.asarray(t, float)
    R = np.asarray(residuals, float)
    tol = np.asarray(tolerances, float)
    if len(t) < 2 or t[-1] - t[0] < hold * (1 - 1e-9):
        return Verdict(False, f"held less than the {hold:g} s hold window")
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(R) & (np.abs(R) <= tol)
    if not ok.all():
        k = int(np.nonzero(~ok.all(axis=0))[0][0])
        return Verdict(False, f"{names[k]} leaves its tolerance within the last {hold:g} s")
    b, end = _slopes(t, R)
    ahead = end + b * horizon
    out = np.abs(ahead) > tol
    if out.any():
        k = int(np.argmax(np.abs(ahead) / tol))
        gone = (np.sign(b[k]) * tol[k] - end[k]) / b[k] if b[k] != 0 else np.inf
        return Verdict(False, f"{names[k]} creeps at {b[k]:+.2e}/s (residual {end[k]:+.3e} of "
                              f"{tol[k]:.0e}): out of tolerance in {max(gone, 0):.2g} s, within "
                              f"the {horizon:g} s horizon")
    why = drift(t, pose, horizon, angle_limit)
    return Verdict(not why, why)


def drift(t, pose, horizon: float, angle_limit: float) -> str:
    """Rule 3 alone: "" when no angle of `pose` (N, m; the joints, then the object) turns by
    more than angle_limit within the horizon at its fitted rate over t; else why."""
    w, _ = _slopes(np.asarray(t, float), np.asarray(pose, float))
    k = int(np.argmax(np.abs(w)))
    if abs(w[k]) * horizon > angle_limit:
        what = f"joint {k + 1}" if k < np.shape(pose)[1] - 1 else "the object"
        return (f"{what} still turns at {w[k]:+.2e} rad/s: "
                f"{np.degrees(abs(w[k]) * horizon):.2g} deg in the {horizon:g} s "
                f"horizon, more than {np.degrees(angle_limit):.0e} deg")
    return ""


def pose_of(finger_state: np.ndarray, object_state: np.ndarray) -> np.ndarray:
    """(N, 7): the six joint angles and the object's angle, the pose rule 3 watches."""
    return np.concatenate([np.atleast_2d(finger_state)[:, :6],
                           np.atleast_2d(object_state)[:, 2:3]], axis=1)
