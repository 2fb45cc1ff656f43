"""The 3-D hand's hold metrics: how far the object dropped and how far each tip slipped once
the grasp settled (``final.object_drop`` and ``final.tip_slip`` of summary.json, from the
prototype's 3-D logs in Result.extras, which result.npz keeps; None on the planar plants, which
have no such logs), and how fast the object still drifts at the end (object_drift_speed).
hold_report gathers them per case with the report's final angles."""

from __future__ import annotations

import numpy as np

from .fingers.kinematics import finger_models
from .result import Result


def rest_series(result: Result) -> np.ndarray:
    """(N,) the equilibrium report's rest statistic at each sample (drake_pinch.settle.rest_speed
    over the scenario's rest_window: on the prototype the largest |mean| of the true joint
    speeds over the trailing 0.1 s)."""
    from .settle import rest_speed, rest_window

    x = result.finger_state
    return rest_speed(result.t, x[:, :6], x[:, 6:12], rest_window(result.scenario))


def settled_index(result: Result) -> int:
    """First sample after which the joints stay at rest by the report's rule (rest_series within
    the backend's speed tolerance for good); the start of the last fifth of the run if they
    never do. The drop and slip are measured from here."""
    from .backends import backend_class

    tol = backend_class(result.backend).tolerances["speed"]
    bad = np.nonzero(~(rest_series(result) <= tol))[0]
    k = 0 if len(bad) == 0 else bad[-1] + 1
    if k >= len(result.t):
        k = int(0.8 * len(result.t))
    return int(k)


CONE_KEYS = ("normal_force_3d", "tangential_force_3d", "tangential_force_out_of_plane",
             "cone_margin", "slipping", "max_cone_margin_after_0.1s")


def cone_extras(result: Result) -> dict:
    """The 3-D friction cone per tip at the end, for summary.json's final (from the prototype's
    contact_cone log, drake_pinch.backends.CONE_FIELDS): ``normal_force_3d`` f_n (N),
    ``tangential_force_3d`` |f_t| (N: the whole tangential force, the friction that carries the
    object's weight included; ``tangential_force`` is its in-plane part),
    ``tangential_force_out_of_plane`` f_t along {P}'s normal (N), ``cone_margin``
    |f_t| / (mu f_n), ``slipping`` (margin >= prototype.SLIP_MARGIN) and the largest margin
    after 0.1 s. None without the log (a planar backend)."""
    cone = result.extras.get("contact_cone")
    if cone is None or len(result.t) < 2:
        return dict.fromkeys(CONE_KEYS)
    last = cone[-1].reshape(2, -1)
    late = cone[result.t >= result.t[0] + 0.1].reshape(-1, 2, last.shape[1])
    with np.errstate(invalid="ignore"):
        peak = [float(np.nanmax(late[:, i, 3])) if np.any(np.isfinite(late[:, i, 3]))
                else None for i in range(2)]
    return {"normal_force_3d": last[:, 0].tolist(), "tangential_force_3d": last[:, 1].tolist(),
            "tangential_force_out_of_plane": last[:, 2].tolist(),
            "cone_margin": last[:, 3].tolist(),
            "slipping": [None if not np.isfinite(v) else bool(v) for v in last[:, 4]],
            "max_cone_margin_after_0.1s": peak}


def final_extras(result: Result) -> dict:
    """``final.object_drop`` (m), ``final.tip_slip`` (m, per tip) and the friction cone
    (cone_extras) for summary.json; None for a run without the 3-D logs (a planar backend)."""
    cone = cone_extras(result)
    if "object_pose_3d" not in result.extras or len(result.t) < 2:
        return {"object_drop": None, "tip_slip": None, **cone}
    return {"object_drop": object_drop(result), "tip_slip": tip_slip(result), **cone}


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


def object_drift_speed(result: Result, window: float = 1.0) -> float | None:
    """Mean speed (m/s) of the object's COM in 3-D over the last `window` s: the slide of the
    grasp along its equilibrium manifold (None without the 3-D logs)."""
    if "object_pose_3d" not in result.extras or len(result.t) < 2:
        return None
    t, p = result.t, result.extras["object_pose_3d"][:, :3]
    k = int(np.searchsorted(t, t[-1] - window))
    return float(np.linalg.norm(p[-1] - p[k]) / (t[-1] - t[k])) if t[-1] > t[k] else None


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


def hold_report(result: Result, summary: dict) -> dict:
    """What a held grasp of the 3-D hand is judged on, per case (SI units, degrees in *_deg):
    the drop, slip and drift from the settled sample on beside the report's final angles, read
    from `summary` (metrics.summarize(result))."""
    from .settle import REST_WINDOW, rest_window

    k0 = settled_index(result)
    qd = result.finger_state[:, 6:12]
    f = summary.get("final", {})
    rel, g = f.get("relative_orientation_deg"), f.get("gamma_s_deg")
    beta = f.get("beta_deg") or [None, None]
    live = result.contacts[:, [0, 7]]
    return {
        "status": result.status,
        "settled_time": float(result.t[k0]),
        "object_drop": object_drop(result, k0),
        "tip_slip": tip_slip(result, k0),
        "min_normal_force_after_0.1s": float(np.min(live[result.t >= 0.1])),
        # the report's rest statistic at the end (drake_pinch.settle.rest_speed)
        "end_mean_joint_speed": float(rest_series(result)[-1]),
        "end_joint_speed_rms": float(np.sqrt(np.mean(
            qd[result.t >= result.t[-1] - (rest_window(result.scenario) or REST_WINDOW)] ** 2))),
        "object_drift_speed": object_drift_speed(result),
        "orientation_error_deg": None if rel is None else rel - g,
        "residual_27_deg": [None if rel is None or b is None else rel - g - b for b in beta],
        "held_joints_deg": np.degrees(result.extras["held_joints"][-1, :2]).tolist()
        if "held_joints" in result.extras else None,
        "max_torque": float(np.max(np.abs(result.torque))),
    }
