"""The paper's model-free grasping controller, eq. (11)-(12), as a Drake LeafSystem."""

from __future__ import annotations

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
        self._memo = None
        self._state = self.DeclareVectorInputPort("finger_state", 12)
        self._gamma = self.DeclareVectorInputPort("gamma_s", 1)
        self._fd = self.DeclareVectorInputPort("f_d", 1)
        self.DeclareVectorOutputPort("torque", 6, self._calc_torque)
        self.DeclareVectorOutputPort("torque_without_damping", 6, self._calc_spring)

    def torques(self, x: np.ndarray, gamma_s: float, f_d: float | None = None) -> np.ndarray:
        """Eq. (11) without the damping term, for the state x = [q1, q2, q̇1, q̇2]."""
        f_d = self.f_d if f_d is None else f_d
        q1, q2 = x[0:3], x[3:6]
        p1, phi1 = self.fingers[0].tip(q1)
        p2, phi2 = self.fingers[1].tip(q2)
        J1, Jw = self.fingers[0].jacobian(q1)
        J2, _ = self.fingers[1].jacobian(q2)
        d = p2 - p1
        u = d / np.linalg.norm(d)
        s = np.sin(phi2 - phi1 - gamma_s)
        # i = 1: -(-1)^1 = +1; i = 2: -(-1)^2 = -1.
        u1 = f_d * (J1.T @ u) + self.r * f_d * s * Jw[0]
        u2 = -f_d * (J2.T @ u) - self.r * f_d * s * Jw[0]
        return np.concatenate([u1, u2])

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
