"""The 3-D hand's hold metrics: how far the object dropped and how far each tip slipped once
the grasp settled (``final.object_drop`` and ``final.tip_slip`` of summary.json, from the
prototype's 3-D logs in Result.extras; None on the planar plants, which have no such logs)."""

from __future__ import annotations

import numpy as np

from .kinematics import finger_models
from .result import Result

SETTLED_SPEED = 0.02  # rad/s: the joints count as settled once their mean speed stays below
SPEED_WINDOW = 0.1  # s: the speeds are averaged over this window (module docstring)


def mean_joint_speeds(result: Result, window: float = SPEED_WINDOW) -> np.ndarray:
    """(N, 6) true joint velocities (the logged finger_state, not the estimate) averaged over
    the trailing `window` (s). With 0.0167° encoders and velocities differenced from them, the
    applied damping jitters by one count per sample and the true speeds by 0.003-0.02 rad/s RMS
    about their mean; the mean is the joints' net motion, the quantity "the joints are at rest"
    is about (on the prototype under gravity: a slow drift along the equilibrium manifold,
    docs/section7.md)."""
    qd = result.finger_state[:, 6:12]
    dt = float(np.median(np.diff(result.t))) if len(result.t) > 1 else 1.0
    n = max(1, int(round(window / dt)))
    c = np.cumsum(np.vstack([np.zeros((1, 6)), qd]), axis=0)
    out = np.empty_like(qd)
    for k in range(len(qd)):
        a = max(0, k + 1 - n)
        out[k] = (c[k + 1] - c[a]) / (k + 1 - a)
    return out


def settled_index(result: Result, speed: float = SETTLED_SPEED) -> int:
    """First sample after which every mean joint speed stays below `speed` (the start of the
    last fifth of the run if they never do)."""
    qd = np.max(np.abs(mean_joint_speeds(result)), axis=1)
    bad = np.nonzero(qd >= speed)[0]
    k = 0 if len(bad) == 0 else bad[-1] + 1
    if k >= len(result.t):
        k = int(0.8 * len(result.t))
    return int(k)


def final_extras(result: Result) -> dict:
    """``final.object_drop`` (m) and ``final.tip_slip`` (m, per tip) for summary.json; None for
    a run without the 3-D logs (a planar backend, or a Result loaded from disk: extras are not
    saved)."""
    if "object_pose_3d" not in result.extras or len(result.t) < 2:
        return {"object_drop": None, "tip_slip": None}
    return {"object_drop": object_drop(result), "tip_slip": tip_slip(result)}


def gravity_direction(result: Result) -> np.ndarray:
    """Unit vector of gravity in the world ({W} z is up), or zeros with gravity off."""
    return np.array([0.0, 0.0, -1.0]) if result.scenario.hand.gravity else np.zeros(3)


def object_drop(result: Result, k0: int | None = None) -> float:
    """How far the object's COM moved along gravity from sample k0 (default: settled) to the
    end, m (positive: it fell). Gravity off: the COM's displacement magnitude."""
    p = result.extras["object_pose_3d"][:, :3]
    k0 = settled_index(result) if k0 is None else k0
    g = gravity_direction(result)
    d = p[-1] - p[k0]
    return float(d @ g) if np.any(g) else float(np.linalg.norm(d))


def tip_slip(result: Result, k0: int | None = None) -> list[float]:
    """Each tip's slip from sample k0 (default: settled) to the end, m: the integral of the
    tangential relative speed between the tip's and the object's material points at the contact,
    in the grasp plane (rolling without slip gives 0)."""
    s = result.scenario
    k0 = settled_index(result) if k0 is None else k0
    fingers = finger_models(s)
    X, O, C = result.finger_state, result.object_state, result.contacts
    t = result.t
    out = []
    for i, f in enumerate(fingers):
        speeds = []
        for k in range(k0, len(t)):
            q, qd = X[k, 3 * i: 3 * i + 3], X[k, 6 + 3 * i: 9 + 3 * i]
            p_t, _ = f.tip(q)
            Jv, _ = f.jacobian(q)
            w_t = float(np.sum(qd))
            c = C[k, 7 * i + 2: 7 * i + 4]
            n = C[k, 7 * i + 4: 7 * i + 6]
            if not np.all(np.isfinite(c)):
                speeds.append(0.0)
                continue
            r_t = c - p_t
            v_tip = Jv @ qd + w_t * np.array([-r_t[1], r_t[0]])
            r_o = c - O[k, :2]
            v_obj = O[k, 3:5] + O[k, 5] * np.array([-r_o[1], r_o[0]])
            tdir = np.array([-n[1], n[0]])
            speeds.append(abs((v_tip - v_obj) @ tdir))
        sp = np.asarray(speeds)
        out.append(float(np.sum(0.5 * (sp[1:] + sp[:-1]) * np.diff(t[k0:]))) if len(sp) > 1
                   else 0.0)
    return out
