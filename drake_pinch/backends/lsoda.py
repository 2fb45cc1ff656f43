"""integration_scheme "lsoda": the rolling model's compiled kernels integrated by scipy's LSODA.

The Drake diagram of the rolling backend (drake_pinch.sim.build_diagram) is a few Python
LeafSystems whose every derivative crosses the Drake/Python boundary several times; the model
itself is three compiled kernels. This harness fuses exactly those kernels into one compiled
closed-loop right-hand side, with no copy of the equations:

    rolling_model.rolling_kernel          the plant, eq. (1)-(10) (RollingPinchPlant's kernel)
    controller.controller_torques         the controller, eq. (11)-(12) (PinchController's)
    lyapunov.damping_power, energy_kernel  the Lyapunov monitor, eq. (32)-(33) (its own)
    gamma.gamma_kernel                    γ_s(t) of the scenario's schedule, every kind

State (20): the plant's [x (9), ẋ (9), E_tips] and the monitor's ∫ k_v |q̇|² dt. The sources
are the diagram's defaults, evaluated in the kernels: γ_s(t) of the scenario's schedule
(gamma_kernel) and its constant controller.f_d; they are logged as the diagram logs its source
ports (Result.gamma, Result.f_d, and Result.gamma_ahead, γ_s's look-ahead over
simulation.settle.horizon, from the same schedule), so reports read both harnesses alike.

scipy.integrate.LSODA (ODEPACK's stiff/non-stiff switching solver) takes one step at a time;
after each step its dense output gives the states at the multiples of sim.CHECK_PERIOD and of
simulation.log_period inside the step, where the run checks the state for NaN/inf and the tips
for a lost face (sim.GAP_GRACE_S), offers the run's observer (sim.RunObserver, e.g.
metrics.Settler) the samples it asks for, and logs. The logged rows are filled by one compiled
pass at the end, through the same kernels (contacts, torque with damping, energy), so the
Result has the diagram's fields, samples and statuses.

Accuracy: rtol = simulation.simulator.accuracy, atol = accuracy × ATOL_SCALE per state
entry (rad, m, rad/s, m/s, J). max_step_size (at most MAX_STEP) is LSODA's largest step.

What the harness cannot express runs the diagram instead, with one line on stderr saying so
(``lsoda_runner``): a digital loop (digital.*), a live Meshcat, a real-time rate, and a run with
its own systems or γ_s / f_d sources (simulate's extend, gamma_source, fd_source: they exist
only on the diagram, build_diagram).
"""

from __future__ import annotations

import contextlib
import math
import sys
import time

import numpy as np
from scipy.integrate import LSODA

from ..controller import PinchController, controller_torques
from ..fingers.kinematics import finger_models
from ..gamma import gamma_kernel, gamma_params
from ..initial import solve_initial_state
from ..jit import njit
from ..result import Result
from .lyapunov import ENERGY_SIZE, LyapunovMonitor, damping_power, energy_kernel
from .rolling_model import _evaluate_kernel, model_arrays, rolling_kernel, static_normal_forces

#: The state of the closed loop: the plant's 19 and the monitor's 1.
N_STATE = 20
#: Absolute tolerance per state entry, times the accuracy: angles (rad) 1, positions (m) 0.01,
#: rates 1 (rad/s) and 0.1 (m/s), energies (J) 0.01.
ATOL_SCALE = 0.1 * np.r_[np.ones(6), 0.01, 0.01, 1.0, np.ones(6), 0.1, 0.1, 1.0, 0.01, 0.01]


#: The longest LSODA step (s), whatever simulation.simulator.max_step_size allows: a step's
#: check points are held in a buffer of MAX_STEP / sim.CHECK_PERIOD rows.
MAX_STEP = 0.1

#: Simulated time (s) of the observer's samples offered at once (e.g. metrics.Settler's
#: relations computed in one call); a run that its observer ended within them ends at that
#: sample, and what was integrated after it is dropped.
SETTLE_BATCH = 0.25

#: A run whose LSODA steps stay below STALL_STEP (s) for STALL_STEPS steps in a row has
#: stalled: the right-hand side switches back and forth there (measured: tips pulling off the
#: object, normal force -0.004 N, steps of 0.4-20 ns for 10^6 steps), and LSODA would creep on
#: without end. A healthy run takes 10^2-10^4 steps per simulated second. The run ends with
#: status "diverged" at that time.
STALL_STEP, STALL_STEPS = 1e-6, 20000

#: Layout of the parameter vector of the compiled right-hand side: the plant's P
#: (rolling_model._P_SIZE), the controller's model (8), γ_s's schedule (gamma_params, 5), f_d, k_v.
_P_END, _C_END, _G_END = 19, 27, 32


@njit
def _finger_state(y, fs):
    for j in range(6):
        fs[j] = y[j]
        fs[6 + j] = y[9 + j]


@njit
def state_row(y, fs, xo):
    """The finger_state (12) and object_state (6) rows of the plant's state y."""
    _finger_state(y, fs)
    for j in range(3):
        xo[j] = y[6 + j]
        xo[3 + j] = y[15 + j]


@njit
def closed_loop_rhs(t, y, A, lines, arcs, dy):
    """dy = f(t, y) of the closed loop (module docstring) at the state y (N_STATE), for the
    parameters A (_Kernels.A) and the profile's FastProfile arrays."""
    fs, u, out = np.empty(12), np.empty(6), np.empty(19)
    _finger_state(y, fs)
    k_v = A[_G_END + 1]
    controller_torques(fs, gamma_kernel(t, A[_C_END:_G_END]), A[_G_END], A[_P_END:_C_END],
                       k_v, u)
    rolling_kernel(y[:19], u, A[:_P_END], lines, arcs, dy[:19], out)
    dy[19] = damping_power(fs, k_v)


@njit
def sample_rows(T, Y, A, lines, arcs, Q, fs, xo, u, gamma, contacts, energy):
    """The Result's rows at times T (n) and states Y (n, N_STATE), through the kernels."""
    xdot = np.empty(19)
    out = np.empty(19)
    f_d, k_v = A[_G_END], A[_G_END + 1]
    for i in range(len(T)):
        y = Y[i]
        state_row(y, fs[i], xo[i])
        g = gamma_kernel(T[i], A[_C_END:_G_END])
        gamma[i] = g
        controller_torques(fs[i], g, f_d, A[_P_END:_C_END], k_v, u[i])
        rolling_kernel(y[:19], u[i], A[:_P_END], lines, arcs, xdot, out)
        for j in range(14):
            contacts[i, j] = out[j]
        energy_kernel(fs[i], out[6], out[13], out[14:19], y[19], g, f_d, Q, energy[i])


@njit
def _interpolate(rwork, iwork, n, t_step, t, out):
    """The state at t within the last step (ending at t_step) from LSODA's Nordsieck history
    in its work arrays, as scipy's LsodaDenseOutput computes it (order iwork[13], step
    rwork[11]; the last column rescaled where the order is about to decrease)."""
    order = iwork[13]
    h = rwork[11]
    last = (h / rwork[10]) ** order if iwork[14] < order else 1.0
    x = (t - t_step) / h
    for i in range(n):
        acc, p = 0.0, 1.0
        for j in range(order + 1):
            c = rwork[20 + j * n + i]
            if j == order:
                c *= last
            acc += c * p
            p *= x
        out[i] = acc


@njit
def after_step(t_step, rwork, iwork, A, lines, arcs, grid, counters, check_T, check_Y,
               log_T, log_Y, gap):
    """The run's work after one LSODA step ending at t_step: the states at the check times
    k·grid[0] (sim.CHECK_PERIOD) in the step into check_T/check_Y, checked in order for
    NaN/inf and for a tip off its face (Δx < 0) for grid[2] s (gap[0]: since when, -1: none;
    gap[1], gap[2]: which tips); the states at the log times k·grid[1] up to the first failed
    check (or t_step) appended to log_T/log_Y. counters = [next check k, next log k, logged
    rows]. Returns (check points, index of the failed one or -1, kind: 1 NaN/inf, 2 lost)."""
    n = check_Y.shape[1]
    m, fail, kind = 0, -1, 0
    tol = 1e-12 * max(1.0, t_step)
    while counters[0] * grid[0] <= t_step + tol and m < len(check_T):
        t = min(counters[0] * grid[0], t_step)
        check_T[m] = t
        y = check_Y[m]
        _interpolate(rwork, iwork, n, t_step, t, y)
        counters[0] += 1
        m += 1
        finite = True
        for j in range(18):
            if not math.isfinite(y[j]):
                finite = False
        if not finite:
            fail, kind = m - 1, 1
            break
        _, _, c1, _, _, c2, _, _ = _evaluate_kernel(y, A[:_P_END], lines, arcs)
        if not (c1.dx < 0 or c2.dx < 0):
            gap[0] = -1.0
            continue
        if gap[0] < 0:
            gap[0] = t
        if t - gap[0] >= grid[2]:
            fail, kind = m - 1, 2
            gap[1] = 1.0 if c1.dx < 0 else 0.0
            gap[2] = 1.0 if c2.dx < 0 else 0.0
            break
    t_log = check_T[fail] if fail >= 0 else t_step
    while counters[1] * grid[1] <= t_log + tol and counters[2] < len(log_T):
        t = min(counters[1] * grid[1], t_log)
        log_T[counters[2]] = t
        _interpolate(rwork, iwork, n, t_step, t, log_Y[counters[2]])
        counters[1] += 1
        counters[2] += 1
    return m, fail, kind


def lsoda_runner(scenario, meshcat=None, html=None, realtime_rate: float = 0.0,
                 extended: bool = False):
    """run_lsoda where the harness can run `scenario` as asked, else None after one line on
    stderr naming what the diagram runs instead (RollingBackend.runner)."""
    d = scenario.digital
    why = None
    if extended:
        why = "systems or γ_s / f_d sources of a run's own (extend, gamma_source, fd_source)"
    elif d.sample_period > 0 or d.encoder_resolution_deg > 0 or d.torque_limit > 0:
        why = "the digital loop (digital.*)"
    elif meshcat is not None and html is None:
        why = "a live Meshcat"
    elif realtime_rate > 0:
        why = "a real-time rate"
    if why is None:
        return run_lsoda
    with contextlib.suppress(OSError):
        print(f"note: integration_scheme lsoda does not run {why}: running the Drake diagram "
              "(integration_scheme auto)", file=sys.stderr)
    return None


class _Kernels:
    """The kernels' parameters for one scenario, taken from the systems the diagram builds."""

    def __init__(self, s):
        P, self.lines, self.arcs, _ = model_arrays(s)
        controller = PinchController(finger_models(s), s.tips.radius, s.controller.k_v)
        # The sources: the diagram's defaults (sim.build_diagram), γ_s's schedule and f_d.
        self.A = np.concatenate([P, controller._params, gamma_params(s.controller.gamma),
                                 [float(s.controller.f_d), float(s.controller.k_v)]])
        self.Q = LyapunovMonitor(s).params
        self.horizon = float(s.simulation.settle.horizon)

    def gamma_ahead(self, T) -> np.ndarray:
        """|γ_s(t + horizon) - γ_s(t)| (rad) at the times T of the harness's γ_s source (the
        diagram's Sources.gamma_ahead)."""
        G = self.A[_C_END:_G_END]
        return np.array([abs(gamma_kernel(float(t) + self.horizon, G) - gamma_kernel(float(t), G))
                         for t in np.atleast_1d(T)])

    def rhs(self, t, y):
        dy = np.empty(N_STATE)
        closed_loop_rhs(t, y, self.A, self.lines, self.arcs, dy)
        return dy

    def rows(self, T, Y) -> dict:
        n = len(T)
        out = {"finger_state": np.zeros((n, 12)), "object_state": np.zeros((n, 6)),
               "torque": np.zeros((n, 6)), "gamma": np.zeros(n), "contacts": np.zeros((n, 14)),
               "energy": np.zeros((n, ENERGY_SIZE))}
        if n:
            sample_rows(np.ascontiguousarray(T), np.ascontiguousarray(Y), self.A, self.lines,
                        self.arcs, self.Q, *out.values())
        out["f_d"] = np.full(n, self.A[_G_END])  # the constant f_d source, as logged
        out["gamma_ahead"] = float(self.gamma_ahead(T[-1])[0]) if n else 0.0
        return out


def run_lsoda(scenario, meshcat=None, progress: bool | None = None, realtime_rate: float = 0.0,
              html=None, stats: dict | None = None, observer=None) -> Result:
    """Runs the scenario on the lsoda harness (module docstring); the same contract as
    sim.simulate. `html`: the Result replayed into a Meshcat recording (visualize)."""
    from ..sim import (
        CHECK_PERIOD,
        GAP_GRACE_S,
        StopRequest,
        Terminated,
        _interrupted_by,
        _signals_interrupt,
    )

    s = scenario
    m = s.simulation
    progress = m.progress if progress is None else progress
    K = _Kernels(s)
    init = solve_initial_state(
        s, lambda q, xo: static_normal_forces(K.A[:_P_END], K.lines, K.arcs, q, xo),
        float(np.sqrt(s.initial.force / s.tips.stiffness)))
    y0 = np.zeros(N_STATE)
    y0[0:6], y0[6:9] = init.q, init.object_pose
    acc, max_step = m.simulator.accuracy, min(m.simulator.max_step_size, MAX_STEP)
    duration, period = m.duration, m.log_period
    solver = LSODA(K.rhs, 0.0, y0, duration, rtol=acc, atol=acc * ATOL_SCALE,
                   max_step=max_step)
    # scipy's LSODA calls its wrapped fun (two Python frames, an nfev count); the integrator
    # takes the compiled right-hand side directly (LSODA's own count is iwork[11]).
    ode = solver._lsoda_solver
    ode.f = K.rhs
    work = ode._integrator
    stop = StopRequest()
    status, status_time, message = "ok", None, ""
    grid = np.array([CHECK_PERIOD, period, GAP_GRACE_S])
    n_log = int(math.floor(duration / period * (1 + 1e-12) + 1e-9)) + 1
    log_T, log_Y = np.zeros(n_log), np.zeros((n_log, N_STATE))
    log_Y[0] = y0
    check_T = np.zeros(int(max_step / CHECK_PERIOD) + 3)
    check_Y = np.zeros((len(check_T), N_STATE))
    counters = np.array([1, 1, 1], dtype=np.int64)
    gap = np.array([-1.0, 0.0, 0.0])
    steps, bar, last_print, t_end, tiny = 0, None, -1.0, 0.0, 0
    pending_T, pending_Y = [], []  # the observer's samples not yet offered
    t0 = time.perf_counter()
    try:
        with _signals_interrupt(stop):
            while solver.status == "running":
                if stop.signum is not None:
                    raise KeyboardInterrupt
                solver.step()
                steps += 1
                if solver.status == "failed":
                    status, status_time = "diverged", solver.t
                    message = f"the simulation failed at t = {solver.t:.4f} s: LSODA failed"
                    break
                tiny = tiny + 1 if solver.step_size < STALL_STEP else 0
                if tiny >= STALL_STEPS or solver.step_size <= 0.0:
                    status, status_time = "diverged", solver.t
                    message = (f"the simulation stalled at t = {solver.t:.4f} s: {STALL_STEPS} "
                               f"LSODA steps in a row below {STALL_STEP:g} s")
                    t_end = solver.t
                    break
                t_end = solver.t
                mc, fail, kind = after_step(t_end, work.rwork, work.iwork, K.A, K.lines,
                                            K.arcs, grid, counters, check_T, check_Y, log_T,
                                            log_Y, gap)
                if fail >= 0:
                    mc = fail
                if observer is not None:
                    for j in range(mc):
                        if observer.due(check_T[j]):
                            pending_T.append(float(check_T[j]))
                            pending_Y.append(check_Y[j].copy())
                    if pending_T and (fail >= 0 or solver.status != "running"
                                      or pending_T[-1] - pending_T[0] >= SETTLE_BATCH):
                        TT = np.array(pending_T)
                        j = observer.offer(Result(s, t=TT, **K.rows(TT, np.array(pending_Y))),
                                          K.gamma_ahead(TT))
                        pending_T, pending_Y = [], []
                        if j >= 0:  # the observer ends the run there (what follows is dropped)
                            message, t_end = observer.message, float(TT[j])
                            counters[2] = int(np.searchsorted(log_T[:counters[2]],
                                                              t_end + 1e-12))
                            break
                if fail >= 0:
                    t_end = float(check_T[fail])
                    if kind == 1:
                        status, status_time = "diverged", t_end
                        message = f"the state became NaN/inf at t = {t_end:.4f} s"
                    else:
                        which = " and ".join(f"tip {i + 1}" for i in range(2) if gap[1 + i])
                        status, status_time = "grasp_lost", float(gap[0])
                        message = f"{which} lost contact with the object at t = {gap[0]:.4f} s"
                    break
                if progress:
                    wall = time.perf_counter() - t0
                    if wall - last_print >= 0.5:
                        last_print = wall
                        bar = _progress(bar, s, t_end, wall)
    except KeyboardInterrupt as e:
        signum = e.signum if isinstance(e, Terminated) else stop.signum
        status, status_time = "interrupted", t_end
        message = f"interrupted {_interrupted_by(signum)} at t = {t_end:.4f} s"
    wall = time.perf_counter() - t0
    T, Y = log_T[:counters[2]], log_Y[:counters[2]]
    if stats is not None:
        stats["derivatives"], stats["steps"], stats["switches"] = int(work.iwork[11]), steps, []
    if progress:
        with contextlib.suppress(OSError):
            _progress(bar, s, t_end, wall, close=True)
    result = Result(scenario=s, t=T, **K.rows(T, Y), status=status, status_time=status_time,
                    status_message=message, wall_time_s=wall,
                    initial_forces=[float(f) for f in init.forces])
    if html is not None:
        from ..visualize import write_replay

        write_replay(result, html, meshcat)
    return result


def _progress(bar, s, t, wall, close: bool = False):
    from ..progress import Progress

    with contextlib.suppress(OSError):
        if bar is None:
            bar = Progress(s.simulation.duration, "  ", "s simulated")
        bar.update_to(t, f"{t / wall if wall > 0 else 0.0:.2f}x real time")
        if close:
            bar.close()
    return bar
