"""γ_s schedules: constant, or the paper's exponential transition; its value at a time
(:func:`gamma_at`) and as a TrajectorySource's trajectory (:func:`gamma_trajectory`).

:data:`PAPER_TRANSITION` is the transition of Section 6 (Figs. 13-16), written once here: use it
as ``scenario_variant(s, controller__gamma=PAPER_TRANSITION)``.
"""

from __future__ import annotations

import copy
import math

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from .jit import njit
from .scenario import Gamma

#: The paper's γ_s: 90° until t0 = 2 s, then (π/2) e^{-10 (t - 2)} towards 0°.
PAPER_TRANSITION = Gamma(kind="transition", gamma_deg=90.0, from_deg=90.0, to_deg=0.0, t0=2.0,
                         rate=10.0)


def paper_transition() -> Gamma:
    """A fresh copy of :data:`PAPER_TRANSITION` (safe to modify)."""
    return copy.deepcopy(PAPER_TRANSITION)


def gamma_params(g: Gamma) -> np.ndarray:
    """The schedule as the parameter vector of :func:`gamma_kernel`: [kind (0 constant,
    1 transition), γ_a (rad), γ_b (rad), t0 (s), rate (1/s)]; a constant has γ_a = γ_b."""
    if g.kind == "constant":
        v = math.radians(g.gamma_deg)
        return np.array([0.0, v, v, 0.0, 0.0])
    return np.array([1.0, math.radians(g.from_deg), math.radians(g.to_deg), float(g.t0),
                     float(g.rate)])


@njit
def gamma_kernel(t, G):
    """γ_s(t) (rad) of the schedule G = gamma_params(g) (compiled: the lsoda harness
    evaluates it inside its right-hand side)."""
    if G[0] == 0.0 or t < G[3]:
        return G[1]
    return G[2] + (G[1] - G[2]) * math.exp(-G[4] * (t - G[3]))


def gamma_at(g: Gamma, t: float) -> float:
    """γ_s(t) in radians (used by tests and plots; the diagram uses a TrajectorySource)."""
    return float(gamma_kernel(float(t), gamma_params(g)))


def gamma_trajectory(g: Gamma, duration: float, ahead: float = 0.0) -> PiecewisePolynomial:
    """γ_s(t) in rad on [0, duration + 1 + ahead].

    constant: a zero-order hold of gamma_deg. transition: γ_a before t0, then
    γ_b + (γ_a - γ_b) e^{-c (t - t0)}, as a cubic Hermite spline through exact values and slopes
    at 1 ms knots over the first 20/c seconds of the decay (interpolation error ~1e-10 rad),
    coarser after; the step in slope at t0 is kept (a knot sits on t0).

    ahead: a further piece past duration + 1, never reached by the run, that lets the
    source's future be read (backends.Sources.gamma_ahead: the settle rule's look-ahead over
    simulation.settle.horizon); knots every 10 ms (and on t0), within ~1e-6 rad of the schedule.
    The pieces up to duration + 1 do not depend on it.
    """
    trajectory = _trajectory(g, duration + 1.0)
    if ahead > 0:
        trajectory.ConcatenateInTime(_ahead(g, duration + 1.0, duration + 1.0 + ahead))
    return trajectory


def _ahead(g: Gamma, start: float, end: float) -> PiecewisePolynomial:
    """The schedule on [start, end]: γ_a (a hold) up to t0, then a cubic Hermite spline
    through exact values and slopes at 10 ms knots from max(start, t0) (a hold for a
    constant)."""
    a = np.radians(g.gamma_deg if g.kind == "constant" else g.from_deg)
    if g.kind == "constant" or end <= g.t0:
        return PiecewisePolynomial.ZeroOrderHold([start, end], np.array([[a, a]]))
    b, c, t0 = np.radians(g.to_deg), g.rate, g.t0
    first = max(start, t0)
    t = np.unique(np.concatenate([first + 1e-2 * np.arange(int((end - first) / 1e-2) + 1),
                                  [end]]))
    t = t[t <= end]
    decay = np.exp(-c * (t - t0))
    post = PiecewisePolynomial.CubicHermite(t, (b + (a - b) * decay)[None, :],
                                            (-c * (a - b) * decay)[None, :])
    if first == start:
        return post
    pre = PiecewisePolynomial.FirstOrderHold([start, t0], np.array([[a, a]]))
    pre.ConcatenateInTime(post)
    return pre


def _trajectory(g: Gamma, end: float) -> PiecewisePolynomial:
    """gamma_trajectory's pieces on [0, end]."""
    if g.kind == "constant":
        v = np.radians(g.gamma_deg)
        return PiecewisePolynomial.ZeroOrderHold([0.0, end], np.array([[v, v]]))
    a, b = np.radians(g.from_deg), np.radians(g.to_deg)
    c, t0 = g.rate, g.t0
    if end <= t0 + 2e-3:  # the run ends before the decay starts
        return PiecewisePolynomial.ZeroOrderHold([0.0, end], np.array([[a, a]]))
    fine = np.arange(t0, min(end, t0 + 20.0 / c), 1e-3)
    tail = np.linspace(fine[-1], max(end, fine[-1] + 1e-3), 50)[1:] if end > fine[-1] else []
    t = np.concatenate([[0.0] if t0 > 0 else [], fine, tail])
    t = np.unique(t)
    decay = np.where(t < t0, 1.0, np.exp(-c * np.clip(t - t0, 0, None)))
    values = b + (a - b) * decay
    slopes = np.where(t < t0, 0.0, -c * (a - b) * decay)
    if t0 > 0:
        # Left of t0 the slope is 0: split the knot at t0 into a constant piece and the decay.
        pre = PiecewisePolynomial.FirstOrderHold([0.0, t0], np.array([[a, a]]))
        post = PiecewisePolynomial.CubicHermite(t[t >= t0], values[t >= t0][None, :],
                                                slopes[t >= t0][None, :])
        pre.ConcatenateInTime(post)
        return pre
    return PiecewisePolynomial.CubicHermite(t, values[None, :], slopes[None, :])
