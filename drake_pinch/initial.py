"""The initial state of Section 6: fingers at rest, φ2(0) - φ1(0) = 95°, θ_o = θ_o(0), each tip
pressing its face with the requested normal force.

The contacts sit at the heights ``initial.contact_heights`` on the object's left (finger 1) and
right (finger 2) sides; each tip centre lies on the outward normal there, at r - Δx_i from the
face, and the finger joint angles follow from inverse kinematics with the distal angle φ_i fixed.
The depths Δx_i are iterated until the backend's own contact model gives the requested force.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .fingers.kinematics import finger_models
from .profiles import profile_for
from .scenario import Scenario, ScenarioError

FORCE_RTOL = 0.005  # the solver's own target; the acceptance allows 2 %


@dataclass
class InitialState:
    q: np.ndarray  # (6,) joint angles [q1; q2], rad
    object_pose: np.ndarray  # (3,) x, y, θ
    depths: np.ndarray  # (2,) Δx_i(0), m
    forces: np.ndarray  # (2,) achieved normal forces, N


def _rot(theta: float) -> np.ndarray:
    c, s_ = np.cos(theta), np.sin(theta)
    return np.array([[c, -s_], [s_, c]])


def pose_for_depths(s: Scenario, depths) -> tuple[np.ndarray, np.ndarray]:
    """(q, object_pose) putting each tip at depth Δx_i into its contact point."""
    profile = profile_for(s.object)
    ini = s.initial
    xo = np.array([*ini.object_position, np.radians(ini.object_angle_deg)])
    R = _rot(xo[2])
    phi1 = np.radians(ini.phi1_deg)
    phis = (phi1, phi1 + np.radians(ini.relative_orientation_deg))
    q = []
    for i, (finger, side) in enumerate(zip(finger_models(s), (-1, 1))):
        try:
            c_O = profile.side_point(ini.contact_heights[i], side)
        except ValueError as e:
            raise ScenarioError(f"initial.contact_heights[{i}]: {e}") from None
        n_O = profile.query(c_O + 1e-9 * np.array([side, 0.0])).normal
        p_t = xo[:2] + R @ (c_O + (s.tips.radius - depths[i]) * n_O)
        try:
            q.append(finger.inverse(p_t, phis[i], ini.elbows[i]))
        except ValueError as e:
            raise ScenarioError(
                f"unreachable start pose for finger {i + 1}: {e}. Move "
                "initial.object_position, or change initial.phi1_deg, "
                "initial.relative_orientation_deg or initial.contact_heights"
            ) from None
    return np.concatenate(q), xo


def solve_initial_state(
    s: Scenario, static_forces: Callable[[np.ndarray, np.ndarray], tuple[float, float]],
    depth_guess: float,
) -> InitialState:
    """Iterates the tip depths until static_forces(q, x_o) hits initial.force on both tips.

    Args:
        s: the scenario.
        static_forces: the backend's normal forces at rest for a pose.
        depth_guess: a first Δx from the backend's nominal law.
    Raises:
        ScenarioError: unreachable pose, or a force the contact model cannot produce.
    """
    target = s.initial.force
    d = np.full(2, depth_guess)
    F = np.zeros(2)
    for _ in range(30):
        q, xo = pose_for_depths(s, d)
        F = np.asarray(static_forces(q, xo), dtype=float)
        if np.all(np.abs(F - target) <= FORCE_RTOL * target):
            return InitialState(q, xo, d.copy(), F)
        for i in range(2):
            if F[i] <= 0:
                d[i] *= 1.5  # not yet touching (a curved face): press harder
            else:
                d[i] *= np.clip(np.sqrt(target / F[i]), 0.5, 2.0)  # f ∝ Δx² near the target
            if d[i] >= 0.9 * s.tips.radius:
                raise ScenarioError(
                    f"initial.force = {target} N needs a tip deformation near the tip radius "
                    f"({s.tips.radius} m) on finger {i + 1}; lower initial.force or raise the "
                    "tip's stiffness (tips.hydroelastic_modulus / tips.stiffness)"
                )
    raise ScenarioError(
        f"could not reach initial.force = {target} N (got {F[0]:.3f} N, {F[1]:.3f} N) "
        "within 30 iterations"
    )
