"""The rolling model as a stand-in hand's plant without the Drake diagram: its compiled kernels,
stepped by a fixed-step integrator, one control period at a time (``drake-pinch hardware`` on
the rolling backend with integration_scheme ``lsoda``, the default; docs/hardware.md).

In realtime mode the hand must advance its plant by one period T in well under T of wall time,
every period. The rolling diagram's derivative crosses the Drake/Python boundary several times
(~0.1 ms each) and its error-controlled integrator takes ~9 of them per 1 ms period at accuracy
1e-3: the period's budget. Here the same kernel as the diagram's RollingPinchPlant
(backends.rolling_model.rolling_kernel, eq. 1-10) is integrated by the classical fourth-order
Runge-Kutta method at a fixed step of at most ``MAX_STEP``, inside one compiled call per
period: the cost of a period is fixed and known in advance, as a real
hand's is. The torque is the latest command, held over the period (zero-order hold); with the
drivers' damping ("hand") the plant applies command − k_v q̇ continuously, as
digital.add_driver_damping does in the diagram.

The run's checks are the simulation's (sim.py), once per period: NaN/inf in the state, a tip
off its face for GAP_GRACE_S. The Result holds a row per period boundary (the control period is
the log period), with the contacts and the Lyapunov terms through the same kernels as the
diagram's loggers (eq. 32-33: the monitor's ∫ k_v |q̇|² dt is integrated beside the plant).
"""

from __future__ import annotations

import math

import numpy as np

from ..backends.lsoda import (
    _C_END,
    _G_END,
    _P_END,
    N_STATE,
    _finger_state,
    _Kernels,
    state_row,
)
from ..backends.lyapunov import ENERGY_SIZE, damping_power, energy_kernel
from ..backends.rolling_model import _evaluate_kernel, rolling_kernel, static_normal_forces
from ..gamma import gamma_kernel
from ..initial import solve_initial_state
from ..jit import njit
from ..sim import GAP_GRACE_S

#: The longest Runge-Kutta step (s): 4 steps (16 derivatives, ~0.1 ms of wall time) per 1 ms
#: period. Against the diagram at accuracy 1e-8 (lockstep, paper-parallel, 0.3 s of its
#: transient) the joint angles differ by 2e-8 rad at 0.25 ms, 5e-7 rad at 0.5 ms.
MAX_STEP = 2.5e-4


@njit
def _rhs(y, u, kvh, A, lines, arcs, dy, fs, ua, out):
    """dy = f(y) of the hand's plant: the rolling kernel at the torque u − kvh q̇, and the
    monitor's k_v |q̇|²."""
    _finger_state(y, fs)
    for j in range(6):
        ua[j] = u[j] - kvh * fs[6 + j]
    rolling_kernel(y[:19], ua, A[:_P_END], lines, arcs, dy[:19], out)
    dy[19] = damping_power(fs, A[_G_END + 1])


@njit
def advance_rk4(y, u, kvh, h, n, A, lines, arcs):
    """n classical Runge-Kutta steps of h (s) from y (N_STATE, updated in place) at the held
    torque u (6); returns the tips' Δx (2) at the end (< 0: off its face)."""
    m = len(y)
    k1, k2, k3, k4, yt = (np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m))
    fs, ua, out = np.empty(12), np.empty(6), np.empty(19)
    for _ in range(n):
        _rhs(y, u, kvh, A, lines, arcs, k1, fs, ua, out)
        for i in range(m):
            yt[i] = y[i] + 0.5 * h * k1[i]
        _rhs(yt, u, kvh, A, lines, arcs, k2, fs, ua, out)
        for i in range(m):
            yt[i] = y[i] + 0.5 * h * k2[i]
        _rhs(yt, u, kvh, A, lines, arcs, k3, fs, ua, out)
        for i in range(m):
            yt[i] = y[i] + h * k3[i]
        _rhs(yt, u, kvh, A, lines, arcs, k4, fs, ua, out)
        for i in range(m):
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    gaps = np.empty(2)
    finite = True
    for i in range(18):
        if not math.isfinite(y[i]):
            finite = False
    if not finite:
        gaps[0] = gaps[1] = math.nan
        return gaps
    _, _, c1, _, _, c2, _, _ = _evaluate_kernel(y, A[:_P_END], lines, arcs)
    gaps[0], gaps[1] = c1.dx, c2.dx
    return gaps


@njit
def hand_rows(T, Y, U, kvh, A, lines, arcs, Q, fs, xo, tau, gamma, contacts, energy):
    """The Result's rows at times T (n), states Y (n, N_STATE) and held commands U (n, 6)."""
    xdot, out, ua = np.empty(19), np.empty(19), np.empty(6)
    f_d = A[_G_END]
    for i in range(len(T)):
        y = Y[i]
        state_row(y, fs[i], xo[i])
        for j in range(6):
            ua[j] = U[i, j] - kvh * fs[i, 6 + j]
            tau[i, j] = ua[j]
        g = gamma_kernel(T[i], A[_C_END:_G_END])
        gamma[i] = g
        rolling_kernel(y[:19], ua, A[:_P_END], lines, arcs, xdot, out)
        for j in range(14):
            contacts[i, j] = out[j]
        energy_kernel(fs[i], out[6], out[13], out[14:19], y[19], g, f_d, Q, energy[i])


class KernelPlant:
    """The plant of a scenario on the rolling model's kernels: :meth:`advance_to` steps it at
    the held torque, stopping at each multiple of `period` (s) to log its row, keep the sample
    of the boundary and run the checks."""

    def __init__(self, s, period: float, hand_damping: float):
        self.s, self.T, self.kvh = s, float(period), float(hand_damping)
        self.K = K = _Kernels(s)
        self.init = solve_initial_state(
            s, lambda q, xo: static_normal_forces(K.A[:_P_END], K.lines, K.arcs, q, xo),
            float(np.sqrt(s.initial.force / s.tips.stiffness)))
        self.y = np.zeros(N_STATE)
        self.y[0:6], self.y[6:9] = self.init.q, self.init.object_pose
        self.time = 0.0
        self.k = 0  # the last boundary reached: k T
        self.u = np.zeros(6)
        n_rows = int(round(s.simulation.duration / self.T)) + 2
        self._T, self._Y, self._U = np.zeros(n_rows), np.zeros((n_rows, N_STATE)), \
            np.zeros((n_rows, 6))
        self.rows = 0
        self.gap_since = None
        self.boundary_state = self.state()
        self._log()

    def state(self) -> np.ndarray:
        """[q, q̇] (12) now."""
        return np.r_[self.y[0:6], self.y[9:15]]

    def apply(self, u) -> None:
        """Holds the torque u (6) from now on (a row logged now records it)."""
        self.u = np.array(u, float)
        if self.rows and self._T[self.rows - 1] == self.time:
            self._U[self.rows - 1] = self.u

    def warm_up(self) -> None:
        """Compiles (or loads) the kernels before the first period."""
        y = self.y.copy()
        advance_rk4(y, self.u, self.kvh, MAX_STEP, 1, self.K.A, self.K.lines, self.K.arcs)
        self._rows(1)

    def _log(self) -> None:
        if self.rows < len(self._T):
            self._T[self.rows], self._Y[self.rows], self._U[self.rows] = self.time, self.y, self.u
            self.rows += 1

    def advance_to(self, t: float) -> tuple[str, float, str] | None:
        """Steps to t at the held torque; None, or (status, its time, message) where the run
        must end (sim.py's checks, at each boundary and at t)."""
        while self.time < t - 1e-12:
            boundary = (self.k + 1) * self.T
            end = min(t, boundary)
            n = max(1, math.ceil((end - self.time) / MAX_STEP - 1e-9))
            gaps = advance_rk4(self.y, self.u, self.kvh, (end - self.time) / n, n, self.K.A,
                               self.K.lines, self.K.arcs)
            at_boundary = end >= boundary - 1e-12
            self.time = boundary if at_boundary else end
            if not np.all(np.isfinite(gaps)):
                return ("diverged", self.time,
                        f"the state became NaN/inf at t = {self.time:.4f} s")
            if at_boundary:
                self.k += 1
                self.boundary_state = self.state()
                self._log()
            off = [i for i in range(2) if gaps[i] < 0]
            if not off:
                self.gap_since = None
                continue
            self.gap_since = self.time if self.gap_since is None else self.gap_since
            if self.time - self.gap_since >= GAP_GRACE_S - 1e-12:
                which = " and ".join(f"tip {i + 1}" for i in off)
                return ("grasp_lost", self.gap_since,
                        f"{which} lost contact with the object at t = {self.gap_since:.4f} s")
        return None

    def _rows(self, n: int) -> dict:
        out = {"finger_state": np.zeros((n, 12)), "object_state": np.zeros((n, 6)),
               "torque": np.zeros((n, 6)), "gamma": np.zeros(n), "contacts": np.zeros((n, 14)),
               "energy": np.zeros((n, ENERGY_SIZE))}
        K = self.K
        hand_rows(self._T[:n], self._Y[:n], self._U[:n], self.kvh, K.A, K.lines, K.arcs, K.Q,
                  *out.values())
        # the hand's sources, as the diagram's stand-in logs them: the schedule, a constant f_d
        out["f_d"] = np.full(n, K.A[_G_END])
        out["gamma_ahead"] = float(K.gamma_ahead(self._T[n - 1])[0]) if n else 0.0
        return out

    def logs(self) -> tuple[np.ndarray, dict]:
        """(t, the Result's arrays) of the rows logged so far, one per boundary (the torque of
        a row: what the plant applied from its time on)."""
        return self._T[:self.rows].copy(), self._rows(self.rows)
