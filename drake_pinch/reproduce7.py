"""Section 7 in simulation: the prototype hand's hold metrics (and, later, its figures).

:func:`object_drop` and :func:`tip_slip` give ``final.object_drop`` and ``final.tip_slip`` of a
prototype run's summary; :func:`hold_report` gathers what the issue's acceptance asks per case.
The Section 4 quantities are those of drake_pinch.metrics, computed in the grasp plane {P}
(the prototype's planar ports are projections onto it).
"""

from __future__ import annotations

import numpy as np

from .initial import finger_models
from .result import Result

SETTLED_SPEED = 0.05  # rad/s: the joints count as settled once they stay below this


def settled_index(result: Result, speed: float = SETTLED_SPEED) -> int:
    """First sample after which every joint speed stays below `speed` (the last fifth of the
    run if they never do)."""
    qd = np.max(np.abs(result.finger_state[:, 6:12]), axis=1)
    bad = np.nonzero(qd >= speed)[0]
    k = 0 if len(bad) == 0 else bad[-1] + 1
    if k >= len(result.t):
        k = int(0.8 * len(result.t))
    return int(k)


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
