"""The paper's model-free grasping controller, eq. (11)-(12), as a Drake LeafSystem."""

from __future__ import annotations

from math import cos, sin, sqrt

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from .kinematics import FingerKinematics


class PinchController(LeafSystem):
    """u_i = -k_v q̇_i - (-1)^i f_d J_vi^T (p_t2 - p_t1)/|p_t2 - p_t1| - (-1)^i r f_d sin φ J_ωi^T,
    φ = φ2 - φ1 - γ_s (eq. 11-12).

    It sees only the fingers' joint state, its own fingers-only kinematic model and the
    undeformed tip radius r (Remark 1): no object, contact or force data reach it.

    Input ports:
        finger_state: [q1 (3), q2 (3), q̇1 (3), q̇2 (3)], rad and rad/s.
        gamma_s: γ_s, rad.
        f_d: desired grasping force, N (optional; the `f_d` parameter when unconnected).

    Output ports:
        torque: the full eq. (11), six joint torques [u1; u2], N m.
        torque_without_damping: eq. (11) without -k_v q̇, for a plant that integrates the
            damping term implicitly (see the README, "How the damping is integrated").
    """

    def __init__(self, fingers: tuple[FingerKinematics, FingerKinematics], tip_radius: float,
                 f_d: float, k_v: float):
        super().__init__()
        self.fingers = fingers
        self.r = float(tip_radius)
        self.f_d = float(f_d)
        self.k_v = float(k_v)
        self._bases = tuple(tuple(float(v) for v in f.base) for f in fingers)
        self._lengths = tuple(float(v) for v in fingers[0].lengths)
        if tuple(fingers[1].lengths) != tuple(fingers[0].lengths):
            raise ValueError("the two fingers must have the same link lengths")
        self._memo = None
        self._state = self.DeclareVectorInputPort("finger_state", 12)
        self._gamma = self.DeclareVectorInputPort("gamma_s", 1)
        self._fd = self.DeclareVectorInputPort("f_d", 1)
        self.DeclareVectorOutputPort("torque", 6, self._calc_torque)
        self.DeclareVectorOutputPort("torque_without_damping", 6, self._calc_spring)

    def torques(self, x, gamma_s: float, f_d: float | None = None) -> np.ndarray:
        """Eq. (11) without the damping term, for the state x = [q1, q2, q̇1, q̇2].

        Written in plain floats: this runs at every derivative evaluation of the continuous
        rolling backend, where numpy's per-call overhead on 3-vectors dominated (FingerKinematics
        holds the same kinematics in numpy, for everything else).
        """
        f_d = self.f_d if f_d is None else f_d
        (b1x, b1y), (b2x, b2y) = self._bases
        L1, L2, L3 = self._lengths
        q = [float(v) for v in x[:6]]
        # Link angles from +x: θ_j = π/2 + Σ_{k≤j} q_k; dx_j = L_j cos θ_j = -L_j sin(Σq), etc.
        a1 = q[0]
        a2 = a1 + q[1]
        a3 = a2 + q[2]
        c1, s1, c2, s2, c3, s3 = cos(a1), sin(a1), cos(a2), sin(a2), cos(a3), sin(a3)
        e1 = q[3]
        e2 = e1 + q[4]
        e3 = e2 + q[5]
        d1, t1, d2, t2, d3, t3 = cos(e1), sin(e1), cos(e2), sin(e2), cos(e3), sin(e3)
        p1x = b1x - L1 * s1 - L2 * s2 - L3 * s3
        p1y = b1y + L1 * c1 + L2 * c2 + L3 * c3
        p2x = b2x - L1 * t1 - L2 * t2 - L3 * t3
        p2y = b2y + L1 * d1 + L2 * d2 + L3 * d3
        ux, uy = p2x - p1x, p2y - p1y
        norm = sqrt(ux * ux + uy * uy)
        ux, uy = ux / norm, uy / norm
        m = self.r * f_d * sin(e3 - a3 - gamma_s)  # r f_d sin φ, φ = φ2 - φ1 - γ_s (12)
        # J_vᵀ u: column k of J_v is Σ_{j≥k} L_j (-cos(Σq), -sin(Σq)) for this convention.
        g13 = L3 * (-c3 * ux - s3 * uy)
        g12 = g13 + L2 * (-c2 * ux - s2 * uy)
        g11 = g12 + L1 * (-c1 * ux - s1 * uy)
        g23 = L3 * (-d3 * ux - t3 * uy)
        g22 = g23 + L2 * (-d2 * ux - t2 * uy)
        g21 = g22 + L1 * (-d1 * ux - t1 * uy)
        # i = 1: -(-1)^1 = +1; i = 2: -(-1)^2 = -1.
        return np.array([f_d * g11 + m, f_d * g12 + m, f_d * g13 + m,
                         -f_d * g21 - m, -f_d * g22 - m, -f_d * g23 - m])

    def _spring(self, context) -> tuple[np.ndarray, np.ndarray]:
        x = self._state.Eval(context)
        g = self._gamma.Eval(context)[0]
        fd = self._fd.Eval(context)[0] if self._fd.HasValue(context) else self.f_d
        # Both outputs are read every step: compute the kinematics once per distinct input.
        key = (x.tobytes(), g, fd)
        if self._memo is None or self._memo[0] != key:
            self._memo = (key, self.torques(x, g, fd))
        return x, self._memo[1]

    def _calc_spring(self, context, output: BasicVector):
        output.SetFromVector(self._spring(context)[1])

    def _calc_torque(self, context, output: BasicVector):
        x, u = self._spring(context)
        output.SetFromVector(u - self.k_v * x[6:12])
