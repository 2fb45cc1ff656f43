"""Quantities of Sections 2-4 from a Result, the equilibrium report of Section 4, and the run's
summary with its JSON form.

The summary is computed here from a Result's time series, never stored in the Result:

    summary = metrics.summarize(result)        # a dict (NaN/inf as None)
    summary = metrics.save(result, folder)     # result.npz + summary.json; returns the summary
    summary = metrics.load_summary(folder)     # summary.json (recomputed if it is missing)

Whether a run has settled is drake_pinch.settle's rule (settling_time, the summary's verdict
and the report's last line use it); Settler applies it during a run (simulation.settle,
where the caller passes it to sim.simulate as its observer).

Angle conventions (the paper's, Fig. 1): n_i is the inward object normal at contact i and
R_ci = [n_i t_i]; φ0 is half the angle between the tangent lines, from eq. (3):
φ0 = (∠n2 - ∠n1 - π)/2; the bisector frame {δ} has ∠δ = ∠n1 + φ0; α = ∠(c2 - c1) - ∠δ;
φ_f1 = α + φ0, φ_f2 = α - φ0 (eq. 2); sin β_i = ((r - Δx_i)/r) sin(φ0 + (-1)^{i+1} α) (eq. 28).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .backends import CONTACT_SIZE, backend_class
from .fingers.kinematics import finger_models
from .hold import final_extras
from .result import RESULT_FILE, Result, ResultFileError, file_sha256, write_atomic
from .settle import (
    REST_PREFIX,
    SETTLED,
    angle_limit_rad,
    drift,
    judge,
    pose_of,
    rest_name,
    rest_speed,
    rest_window,
)


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


@dataclass
class Series:
    """Per-sample quantities (arrays over time; index i = 0, 1 for the two tips)."""

    t: np.ndarray
    p_t: np.ndarray  # (N, 2, 2) tip centres
    phi: np.ndarray  # (N, 2) φ_i
    f: np.ndarray  # (N, 2) normal forces
    lam: np.ndarray  # (N, 2) tangential forces
    c: np.ndarray  # (N, 2, 2) contact points
    n: np.ndarray  # (N, 2, 2) inward normals
    dx: np.ndarray  # (N, 2) deformations
    u: np.ndarray  # (N, 2) unit t1→t2
    phi0: np.ndarray
    alpha: np.ndarray
    phi_f: np.ndarray  # (N, 2)
    beta: np.ndarray  # (N, 2)
    rel: np.ndarray  # φ2 - φ1
    phi_ctrl: np.ndarray  # φ = φ2 - φ1 - γ_s (eq. 12)
    residual27: np.ndarray  # (N, 2) φ2 - φ1 - γ_s - β_i
    parallelism: np.ndarray  # signed angle from t1t2 to c1c2
    f_c: np.ndarray  # (N, 2) resultant contact force magnitudes
    force_angle: np.ndarray  # (N, 2) atan(λ_i / f_i)
    d_f: np.ndarray  # (N, 2) Δf_i, eq. (16)
    d_lam: np.ndarray  # (N, 2) Δλ_i, eq. (17)
    d_N: np.ndarray  # (N, 2) ΔN_i, eq. (18)
    S_N: np.ndarray  # eq. (19)
    qdot: np.ndarray  # (N, 6)
    v_obj: np.ndarray  # (N, 3)


def series(result: Result) -> Series:
    s = result.scenario
    r = s.tips.radius
    fd = np.asarray(result.f_d, float)[:, None]  # the logged f_d (N, 1)
    fingers = finger_models(s)
    X = result.finger_state
    N = len(result.t)
    p_t = np.zeros((N, 2, 2))
    phi = np.zeros((N, 2))
    for i in range(2):
        p_t[:, i], phi[:, i] = fingers[i].tips(X[:, 3 * i: 3 * i + 3])
    C = result.contacts.reshape(N, 2, CONTACT_SIZE)
    f, lam = C[:, :, 0], C[:, :, 1]
    c, n, dx = C[:, :, 2:4].copy(), C[:, :, 4:6].copy(), C[:, :, 6].copy()
    # A tip without contact at a sample (f <= 0 or dx <= 0: a lost contact, or the first
    # sample of a discrete plant, whose contact results are empty: f = λ = 0, c NaN) has no
    # contact point, normal or deformation there: NaN, and so is every quantity built on them
    # (φ0, α, φ_f, β, eq. 27, parallelism, Δf, Δλ, ΔN) and its force angle: null in summary.json,
    # "n/a" in the report, a gap in the figures. Its forces stay (zero is a value).
    with np.errstate(invalid="ignore"):
        gone = ~((f > 0) & (dx > 0))
    c[gone], n[gone], dx[gone] = np.nan, np.nan, np.nan
    t_dir = np.stack([-n[..., 1], n[..., 0]], axis=-1)
    d = p_t[:, 1] - p_t[:, 0]
    u = d / np.linalg.norm(d, axis=1, keepdims=True)
    ang_n = np.arctan2(n[..., 1], n[..., 0])
    phi0 = wrap(ang_n[:, 1] - ang_n[:, 0] - np.pi) / 2
    cc = c[:, 1] - c[:, 0]
    alpha = wrap(np.arctan2(cc[:, 1], cc[:, 0]) - (ang_n[:, 0] + phi0))
    phi_f = np.stack([alpha + phi0, alpha - phi0], axis=1)
    ratio = (r - dx) / r
    beta = np.arcsin(np.clip(ratio * np.sin(np.stack([phi0 + alpha, phi0 - alpha], 1)), -1, 1))
    rel = phi[:, 1] - phi[:, 0]
    phi_ctrl = rel - result.gamma
    residual27 = wrap(rel[:, None] - result.gamma[:, None] - beta)
    parallelism = np.arctan2(_cross(u, cc), np.sum(u * cc, axis=1))
    sign = np.array([1.0, -1.0])  # (-1)^{i+1}
    un = np.sum(n * u[:, None, :], axis=-1)
    ut = np.sum(t_dir * u[:, None, :], axis=-1)
    d_f = f - sign * fd * un
    d_lam = lam - sign * fd * ut
    d_N = sign * fd * ((r - dx) * ut - r * np.sin(phi_ctrl)[:, None])
    S_N = fd[:, 0] * _cross(cc, u)
    with np.errstate(invalid="ignore", divide="ignore"):
        force_angle = np.where(gone, np.nan, np.arctan2(lam, f))
    return Series(result.t, p_t, phi, f, lam, c, n, dx, u, phi0, alpha, phi_f, beta, rel,
                  phi_ctrl, residual27, parallelism, np.hypot(f, lam), force_angle, d_f, d_lam,
                  d_N, S_N, X[:, 6:12], result.object_state[:, 3:6])


def tolerances(result: Result) -> dict:
    """The equilibrium report's tolerances: those of the result's backend (drake_pinch.backends)."""
    return _tolerances_of(result.scenario)


def _tolerances_of(scenario) -> dict:
    return backend_class(scenario.simulation.backend).tolerances


@dataclass(frozen=True)
class Relation:
    """One relation of Section 4 over the run: its residual at every sample and the tolerance
    within which it counts as holding."""

    name: str
    residual: np.ndarray  # (N,)
    tolerance: float
    unit: str

    @property
    def holds(self) -> np.ndarray:
        """(N,) bool: the residual is finite and within the tolerance."""
        with np.errstate(invalid="ignore"):
            return np.isfinite(self.residual) & (np.abs(self.residual) <= self.tolerance)


def relations(result: Result, ser: Series | None = None) -> list[Relation]:
    """Every relation of Section 4 as a residual time series with its tolerance (the one place
    they are written: the equilibrium report reads their last sample, the settling time their
    whole run)."""
    ser = ser or series(result)
    s = result.scenario
    tol = tolerances(result)
    f_d = np.asarray(result.f_d, float)  # the logged f_d, as the controller's port gave it
    flat = s.object.shape == "parallel"
    ang_tol = tol["angle_deg"] if flat else tol["angle_deg_other"]
    par_tol = tol["parallel_deg"] if flat else tol["parallel_deg_other"]
    out = [Relation("t1t2 parallel to c1c2", np.degrees(ser.parallelism), par_tol, "deg")]
    for i in range(2):
        out.append(Relation(f"f_c{i + 1} = f_d", ser.f_c[:, i] - f_d, tol["force_N"], "N"))
    for i in range(2):
        out.append(Relation(f"phi2 - phi1 = gamma_s + beta_{i + 1} (27)",
                            np.degrees(ser.residual27[:, i]), ang_tol, "deg"))
    for i in range(2):
        out.append(Relation(f"atan(lambda_{i + 1}/f_{i + 1}) = phi_f{i + 1} (23)",
                            np.degrees(wrap(ser.force_angle[:, i] - ser.phi_f[:, i])), ang_tol,
                            "deg"))
    if tol["dx2"] is not None:
        for i in range(2):
            out.append(Relation(
                f"dx_{i + 1}^2 = f_d cos(phi_f{i + 1}) / k (24)",
                ser.dx[:, i] ** 2 - f_d * np.cos(ser.phi_f[:, i]) / s.tips.stiffness,
                tol["dx2"], "m^2"))
    w = rest_window(s)  # drake_pinch.settle: the one rest statistic
    out.append(Relation(rest_name(w), rest_speed(ser.t, result.finger_state[:, :6], ser.qdot, w),
                        tol["speed"], "rad/s"))
    return out


def equilibrium_report(result: Result, ser: Series | None = None,
                       rels: list[Relation] | None = None) -> dict:
    """Each relation of Section 4 at the last sample: residual, tolerance, ok."""
    rels = rels if rels is not None else relations(result, ser)
    return {r.name: {"residual": float(r.residual[-1]), "tolerance": r.tolerance, "unit": r.unit,
                     "ok": bool(r.holds[-1])} for r in rels}


def settling_time(result: Result, ser: Series | None = None,
                  rels: list[Relation] | None = None) -> float | None:
    """First time after which every relation of the report stays within its tolerance, when
    the run has settled by drake_pinch.settle's rule (settle.judge over the last hold window:
    every relation held for the whole window, no residual creeping out of its tolerance and
    no angle drifting within the horizon); None otherwise (the report fails, the relations
    held for less than the hold window, or something creeps)."""
    return settle_verdict(result, ser, rels)[0]


def settle_verdict(result: Result, ser: Series | None = None,
                   rels: list[Relation] | None = None) -> tuple[float | None, str]:
    """(settling time or None, why not settled: "" when settled), by drake_pinch.settle."""
    ser = ser or series(result)
    rels = rels if rels is not None else relations(result, ser)
    cfg = result.scenario.simulation.settle
    t = result.t
    if len(t) == 0:
        return None, "nothing was logged"
    ok = np.all([r.holds for r in rels], axis=0)
    if not ok[-1]:
        bad = [r.name for r in rels if not r.holds[-1]]
        more = f" and {len(bad) - 2} more" if len(bad) > 2 else ""
        return None, f"the report fails at the last sample: {'; '.join(bad[:2])}{more}"
    bad = np.nonzero(~ok)[0]
    t_s = float(t[bad[-1] + 1]) if len(bad) else float(t[0])
    window = t >= t[-1] - cfg.hold * (1 + 1e-9)
    first = int(np.argmax(window))
    if t[-1] - t[first] < cfg.hold * (1 - 1e-9) and first > 0:
        window[first - 1] = True  # an irregular clock (logged at step ends): one sample before
    v = judge(t[window], np.stack([r.residual[window] for r in rels], axis=1),
              [r.tolerance for r in rels], [r.name for r in rels],
              pose_of(result.finger_state[window], result.object_state[window]),
              cfg.hold, cfg.horizon, angle_limit_rad(tolerances(result)), result.gamma_ahead)
    if t[-1] - t_s < cfg.hold * (1 - 1e-9):
        why = (f"every relation within tolerance only since t = {t_s:.3f} s, less than the "
               f"{cfg.hold:g} s hold window")
        moving = drift(t[window], pose_of(result.finger_state[window],
                                          result.object_state[window]),
                       cfg.horizon, angle_limit_rad(tolerances(result)))
        return None, f"{why}; and {moving}" if moving else why
    return (t_s, "") if v.settled else (None, v.reason)


class Settler:
    """The optional stop once settled, a run observer (sim.simulate's `observer`): at the
    times it asks for (``due``: every simulation.settle.period) the run offers it its samples
    (``offer``, a Result of those samples alone), and it answers at which one the run has
    settled (judge over the last hold window). Built by ``for_run`` (None when the scenario's
    simulation.settle is off):

        dp.simulate(s, observer=Settler.for_run(s))

    It reads what the run logs (γ_s, f_d, the look-ahead of γ_s: Result.gamma_ahead), so a run
    with its own γ_s or f_d sources settles by them."""

    def __init__(self, scenario):
        cfg = scenario.simulation.settle
        self.s = scenario
        self.hold, self.horizon, self.period = cfg.hold, cfg.horizon, cfg.period
        self.limit = angle_limit_rad(_tolerances_of(scenario))
        self.next_t = 0.0
        self.t: list[float] = []
        self.R: list[np.ndarray] = []
        self.pose: list[np.ndarray] = []
        self.names: list[str] = []
        self.tol = None
        self.settled_at = None
        self.rest_window = rest_window(scenario)
        self._rest: list[tuple[float, np.ndarray, np.ndarray]] = []  # (t, q, qdot) of the window

    @classmethod
    def for_run(cls, scenario):
        return cls(scenario) if scenario.simulation.settle.enabled else None

    def due(self, t: float) -> bool:
        """Whether a check at time t would take a sample (and then counts it as taken)."""
        if t + 1e-12 < self.next_t:
            return False
        self.next_t = t + self.period
        return True

    def offer(self, samples: Result, gamma_ahead=None) -> int:
        """The checks at the samples of a Result whose times were all `due` (one sample at a
        time from the diagram, a batch from a harness), their relations computed at once: the
        index of the sample at which the run has settled, or -1. gamma_ahead: the look-ahead
        of γ_s at each sample (N,; default samples.gamma_ahead at every one)."""
        ahead = np.broadcast_to(samples.gamma_ahead if gamma_ahead is None else gamma_ahead,
                                len(samples.t))
        rels = relations(samples)
        self._names(rels)
        R = np.stack([rel.residual for rel in rels], axis=1)
        if self.rest_window > 0:  # the rest statistic over the samples of its window
            k = next(i for i, rel in enumerate(rels) if rel.name.startswith(REST_PREFIX))
        pose = pose_of(samples.finger_state, samples.object_state)
        for i, t in enumerate(samples.t):
            t = float(t)
            if self.rest_window > 0:
                x = samples.finger_state[i]
                self._rest.append((t, x[:6], x[6:12]))
                while len(self._rest) > 2 and t - self._rest[1][0] >= self.rest_window:
                    del self._rest[0]
                tt, qq, vv = (np.array(c) for c in zip(*self._rest))
                R[i, k] = rest_speed(tt, qq, vv, self.rest_window)[-1]
            if self._add(t, R[i], pose[i], float(ahead[i])):
                return i
        return -1

    def _names(self, rels) -> None:
        if self.tol is None:
            self.tol = np.array([rel.tolerance for rel in rels])
            self.names = [rel.name for rel in rels]

    def _add(self, t: float, r: np.ndarray, pose: np.ndarray, gamma_ahead: float) -> bool:
        """The rule at one more sample: residuals r of the relations, the pose (pose_of)."""
        with np.errstate(invalid="ignore"):
            holds = bool(np.all(np.isfinite(r) & (np.abs(r) <= self.tol)))
        if not holds:  # the hold window starts again after this sample
            self.t, self.R, self.pose = [], [], []
            return False
        self.t.append(t)
        self.R.append(r)
        self.pose.append(pose)
        while len(self.t) > 2 and self.t[-1] - self.t[1] >= self.hold:
            del self.t[0], self.R[0], self.pose[0]  # keep just one hold window
        if self.t[-1] - self.t[0] < self.hold * (1 - 1e-9):
            return False
        v = judge(self.t, self.R, self.tol, self.names, self.pose, self.hold, self.horizon,
                  self.limit, gamma_ahead)
        if v.settled:
            self.settled_at = t
        return v.settled

    @property
    def message(self) -> str:
        return (f"{SETTLED} every relation held for {self.hold:g} s without creeping "
                f"(stopped at t = {self.settled_at:.3f} s)")


def summarize(result: Result) -> dict:
    """The summary.json contents (keys documented in the README)."""
    s = result.scenario
    ser = series(result)
    sim_t = float(result.t[-1]) if len(result.t) else 0.0
    # Contact results of a discrete plant are sampled: the first sample holds none.
    live = np.all(ser.f > 0, axis=1)
    after10 = live & (ser.t >= ser.t[0] + 0.01)
    fa = float(np.max(np.abs(np.degrees(ser.force_angle[live])))) if live.any() else None
    fa10 = float(np.max(np.abs(np.degrees(ser.force_angle[after10])))) if after10.any() \
        else None
    k = -1
    rels = relations(result, ser)
    report = equilibrium_report(result, rels=rels)
    t_settle, creep = settle_verdict(result, ser, rels)
    eq_ok = all(v["ok"] for v in report.values())
    # The settle stop (simulation.settle) leaves status ok and its message.
    stopped_settled = result.status == "ok" and result.status_message.startswith(SETTLED)
    verdict = ("stopped" if result.status != "ok" else "not_reached" if not eq_ok
               else "reached" if t_settle is not None else "not_settled")
    out = finite({
        "scenario": s.name,
        "backend": result.backend,
        "status": result.status,
        "status_time": result.status_time,
        "status_message": result.status_message,
        "duration": sim_t,
        "wall_time_s": result.wall_time_s,
        "real_time_factor": sim_t / result.wall_time_s if result.wall_time_s > 0 else None,
        "initial_force": result.initial_forces,
        "max_force_angle_deg": fa,
        "max_force_angle_after_10ms_deg": fa10,
        "settling_time": t_settle,
        "equilibrium": report,
        "equilibrium_ok": eq_ok,
        "verdict": verdict,  # reached, not_settled, not_reached or stopped (VERDICTS)
        "not_settled_because": creep or None,
        "stopped_settled": stopped_settled,
        "final": {
            "contact_force": ser.f_c[k].tolist(),
            "normal_force": ser.f[k].tolist(),
            "tangential_force": ser.lam[k].tolist(),
            "deformation": ser.dx[k].tolist(),
            "alpha_deg": float(np.degrees(ser.alpha[k])),
            "phi0_deg": float(np.degrees(ser.phi0[k])),
            "relative_orientation_deg": float(np.degrees(ser.rel[k])),
            "gamma_s_deg": float(np.degrees(result.gamma[k])),
            "beta_deg": np.degrees(ser.beta[k]).tolist(),
            "parallelism_deg": float(np.degrees(ser.parallelism[k])),
            "force_angle_deg": np.degrees(ser.force_angle[k]).tolist(),
            "max_joint_speed": float(np.max(np.abs(ser.qdot[k]))),
            "max_object_speed": float(np.linalg.norm(ser.v_obj[k, :2])),  # m/s
            "max_object_angular_speed": float(abs(ser.v_obj[k, 2])),  # rad/s
            # the 3-D hand: object_drop (m), tip_slip (m per tip), the friction cone per tip
            **final_extras(result),
        },
    })
    out["why"] = verdict_reasons(out)  # the verdict's reasons in one line
    return out


def finite(obj):
    """`obj` with NaN/inf as None (JSON null), so strict JSON parsers read it."""
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


SUMMARY_FILE = "summary.json"
#: The key of summary.json that pairs it with its result.npz: the sha256 of that file's bytes.
HASH_KEY = "result_sha256"


def write_summary(summary: dict, out_dir: str | Path) -> Path:
    """Writes `summary` as strict JSON to out_dir/summary.json, atomically (result.write_atomic:
    a reader sees the old file or the new one whole); returns the file."""
    path = Path(out_dir) / SUMMARY_FILE
    text = json.dumps(finite(summary), indent=2, allow_nan=False) + "\n"
    write_atomic(path, text.encode())
    return path


def save(result: Result, out_dir: str | Path, summary: dict | None = None) -> dict:
    """Writes result.npz (Result.save_npz) and then summary.json (from `summary`, or summarized
    now) into out_dir, each atomically; returns the summary. summary.json also holds HASH_KEY,
    the sha256 of the result.npz written, which pairs the two files: a kill between the two
    renames leaves the new result.npz beside the old summary.json, whose hash then does not
    match, and load_summary recomputes the summary."""
    summary = summarize(result) if summary is None else summary
    write_summary({**summary, HASH_KEY: result.save_npz(out_dir)}, out_dir)
    return summary


def load_summary(out_dir: str | Path, check: bool = True) -> dict:
    """The summary of a saved run: its summary.json, or, where that is missing or belongs to
    another result.npz (its HASH_KEY is not the sha256 of the result.npz there: a save killed
    between its two renames), recomputed from its result.npz. HASH_KEY is left out of the
    dict returned (it is summarize's, for the result.npz there).

    Args:
        check: also parse result.npz and check that summary.json has the shape summarize gives
            for it (False: trust a summary.json this process wrote; result.npz is then only
            hashed, not parsed).

    Raises:
        ResultFileError: naming the file, when result.npz or summary.json is corrupt,
            truncated or wrong-shaped.
        FileNotFoundError: when out_dir holds no result.npz.
    """
    folder = Path(out_dir)
    path = folder / SUMMARY_FILE
    npz = folder / RESULT_FILE
    digest = file_sha256(npz)  # FileNotFoundError without a result.npz

    def recomputed() -> dict:
        return summarize(Result.load(folder))

    if not path.is_file():
        return recomputed()
    try:
        got = json.loads(path.read_text())
    except (UnicodeDecodeError, ValueError) as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ResultFileError(path, f"not valid JSON ({first})") from None
    if not isinstance(got, dict):
        raise ResultFileError(path, f"holds a JSON {type(got).__name__}, not an object")
    if isinstance(got.get(HASH_KEY), str) and got[HASH_KEY] != digest:
        return recomputed()  # the summary of the result.npz that was replaced
    if check:
        bad = _misshapen({**summarize(Result.load(folder)), HASH_KEY: digest}, got, "")
        if bad:
            raise ResultFileError(path, f"{bad}; delete it to recompute it from result.npz")
    got.pop(HASH_KEY, None)
    return got


def _misshapen(expected, got, path: str) -> str | None:
    """Where `got` (a loaded summary) lacks a key of `expected` or nests differently (an
    object, a list or a value in the other's place); None when it has the expected shape."""
    def kind(v):
        return "object" if isinstance(v, dict) else "list" if isinstance(v, list) else "value"

    if expected is None or got is None:  # a value that does not exist (null) here or there
        return None
    if kind(expected) != kind(got):
        return f"'{path}' is a JSON {kind(got)}, not a JSON {kind(expected)}"
    if isinstance(expected, dict):
        missing = [k for k in expected if k not in got]
        if missing:
            more = f" and {len(missing) - 3} more" if len(missing) > 3 else ""
            where = f"'{path}' " if path else ""
            return f"{where}lacks {', '.join(repr(k) for k in missing[:3])}{more}"
        for k, v in expected.items():
            bad = _misshapen(v, got[k], f"{path}.{k}" if path else k)
            if bad:
                return bad
    elif isinstance(expected, list) and len(expected) != len(got):
        return f"'{path}' has {len(got)} entries, not {len(expected)}"
    return None



def format_report(summary: dict) -> str:
    def num(v, fmt, unit=""):
        return "n/a" if v is None else f"{v:{fmt}}{unit}"

    lines = [f"Equilibrium at t = {summary['duration']:.3f} s ({summary['backend']}), "
             f"status {summary['status']}:"]
    for name, v in summary["equilibrium"].items():
        lines.append(f"  {'ok  ' if v['ok'] else 'FAIL'} {name:44s} residual "
                     f"{num(v['residual'], '+.3e'):>10s} {v['unit']:5s} "
                     f"(tolerance {v['tolerance']:.0e})")
    f = summary["final"]
    fc, dx = f["contact_force"], f["deformation"]
    lines.append(f"  f_c = {num(fc[0], '.4f')}, {num(fc[1], '.4f')} N; "
                 f"dx = {num(dx[0] and dx[0] * 1e3, '.3f')}, {num(dx[1] and dx[1] * 1e3, '.3f')}"
                 f" mm; alpha = {num(f['alpha_deg'], '.3f')} deg; "
                 f"phi0 = {num(f['phi0_deg'], '.3f')} deg; "
                 f"phi2-phi1 = {num(f['relative_orientation_deg'], '.3f')} deg")
    lines.append(f"  max force angle {num(summary['max_force_angle_deg'], '.2f', ' deg')} "
                 f"({num(summary['max_force_angle_after_10ms_deg'], '.2f', ' deg')} after "
                 f"10 ms); settling time {num(summary['settling_time'], '.3f', ' s')}")
    lines.append(verdict_line(summary))
    return "\n".join(lines)


VERDICTS = {  # summary["verdict"] -> what it means (the last line of every report says it)
    "reached": "the equilibrium of Section 4 is reached and settled",
    "not_settled": "every relation within tolerance at the end, but not settled",
    "not_reached": "some relation of the report fails at the end",
    "stopped": "the run stopped early (status other than ok)",
}


def verdict_reasons(summary: dict) -> str:
    """Why the verdict is what it is, in one line: the failing relations with their residuals
    and tolerances (not_reached), what creeps or drifts (not_settled), the status (stopped), or
    since when it holds (reached). The report, reproduce's summary.md and the quick-look title
    all say this."""
    v = summary.get("verdict")
    if v == "stopped":
        at = summary.get("status_time")
        when = f" at t = {at:.3f} s" if at is not None else ""
        msg = summary.get("status_message") or ""
        return f"{summary['status']}{when}" + (f" ({msg})" if msg else "")
    if v == "not_reached":
        bad = [(k, e) for k, e in summary["equilibrium"].items() if not e["ok"]]
        def res(e):
            return "n/a" if e["residual"] is None else format(e["residual"], "+.3g")

        return "; ".join(f"{k} fails: residual {res(e)} {e['unit']}, tolerance "
                         f"{e['tolerance']:g}" for k, e in bad)
    if v == "not_settled":
        return summary.get("not_settled_because") or "not settled"
    if v == "reached":
        return (f"every relation within tolerance since t = {summary['settling_time']:.3f} s, "
                "nothing creeping")
    return "this summary has no verdict: recompute it from result.npz"


def verdict_line(summary: dict) -> str:
    """The report's last line: the verdict in words, so that a script (grep '^verdict:') and a
    reader can tell; `drake-pinch run --check` exits 4 unless the verdict is 'reached'."""
    v = summary.get("verdict")
    if v == "stopped":
        at = summary.get("status_time")
        when = f" at t = {at:.3f} s" if at is not None else ""
        msg = summary.get("status_message") or ""
        return f"verdict: the run stopped early: {summary['status']}{when}" + \
            (f" ({msg})" if msg else "")
    if v == "not_reached":
        return f"verdict: NOT reached: {verdict_reasons(summary)}"
    if v == "not_settled":
        return ("verdict: NOT settled: every relation within tolerance at the last sample, but "
                f"{verdict_reasons(summary)}")
    if v != "reached":  # a summary.json from before verdicts
        return "verdict: unknown (this summary has none: recompute it from result.npz)"
    stop = " (stopped once settled)" if summary.get("stopped_settled") else ""
    return (f"verdict: the equilibrium of Section 4 is reached ({verdict_reasons(summary)})"
            f"{stop}")
