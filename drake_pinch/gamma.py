"""γ_s sources: constant, or the paper's exponential transition, as a TrajectorySource."""

from __future__ import annotations

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from .scenario import Gamma


def gamma_trajectory(g: Gamma, duration: float) -> PiecewisePolynomial:
    """γ_s(t) in rad on [0, duration + 1].

    constant: a zero-order hold of gamma_deg. transition: γ_a before t0, then
    γ_b + (γ_a - γ_b) e^{-c (t - t0)}, as a cubic Hermite spline through exact values and slopes
    at 1 ms knots over the first 20/c seconds of the decay (interpolation error ~1e-10 rad),
    coarser after; the step in slope at t0 is kept (a knot sits on t0).
    """
    end = duration + 1.0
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
