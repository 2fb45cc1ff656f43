"""The paper's model-free grasping controller, eq. (11)-(12), as a Drake LeafSystem."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from .fingers.chain import tip_kinematics
from .fingers.kinematics import FingerKinematics
from .jit import njit


class PinchController(LeafSystem):
    """u_i = -k_v q̇_i - (-1)^i f_d J_vi^T (p_t2 - p_t1)/|p_t2 - p_t1| - (-1)^i r f_d sin φ J_ωi^T,
    φ = φ2 - φ1 - γ_s (eq. 11-12).

    It sees only the fingers' joint state, its own fingers-only kinematic model and the
    undeformed tip radius r (Remark 1): no object, contact or force data reach it.

    Input ports:
        finger_state: [q1 (3), q2 (3), q̇1 (3), q̇2 (3)], rad and rad/s.
        gamma_s: γ_s, rad.
        f_d: desired grasping force, N (required: connect a source, e.g. a
            ConstantVectorSource).

    Output ports:
        torque: the full eq. (11), six joint torques [u1; u2], N m.
        torque_without_damping: eq. (11) without -k_v q̇, for a plant that integrates the
            damping term implicitly (see the README, "How the damping is integrated").
    """

    def __init__(self, fingers: tuple[FingerKinematics, FingerKinematics], tip_radius: float,
                 k_v: float):
        super().__init__()
        self.fingers = fingers
        self.r = float(tip_radius)
        self.k_v = float(k_v)
        self._bases = tuple(tuple(float(v) for v in f.base) for f in fingers)
        self._lengths = tuple(float(v) for v in fingers[0].lengths)
        if tuple(fingers[1].lengths) != tuple(fingers[0].lengths):
            raise ValueError("the two fingers must have the same link lengths")
        # The controller's own finger model, for the compiled kernel.
        self._params = np.array([*self._bases[0], *self._bases[1], *self._lengths, self.r])
        self._state = self.DeclareVectorInputPort("finger_state", 12)
        self._gamma = self.DeclareVectorInputPort("gamma_s", 1)
        self._fd = self.DeclareVectorInputPort("f_d", 1)
        self.DeclareVectorOutputPort("torque", 6, self._calc_torque)
        self.DeclareVectorOutputPort("torque_without_damping", 6, self._calc_spring)

    def torques(self, x, gamma_s: float, f_d: float) -> np.ndarray:
        """Eq. (11) without the damping term, for the state x = [q1, q2, q̇1, q̇2]."""
        out = np.zeros(6)
        controller_torques(np.asarray(x, dtype=float), float(gamma_s), float(f_d),
                           self._params, 0.0, out)
        return out

    def _calc(self, context, output: BasicVector, k_v: float):
        fd = self._fd.Eval(context)[0]
        gamma = self._gamma.Eval(context)[0]
        if not (abs(gamma) < math.pi and fd > 0):  # a source wired from Python, checked
            _input_out_of_range(gamma, fd, context.get_time())  # at its first sample
        controller_torques(self._state.Eval(context), gamma, fd,
                           self._params, k_v, output.get_mutable_value())

    def _calc_spring(self, context, output: BasicVector):
        self._calc(context, output, 0.0)

    def _calc_torque(self, context, output: BasicVector):
        self._calc(context, output, self.k_v)


def _input_out_of_range(gamma: float, fd: float, t: float) -> None:
    """Raises ScenarioError for a γ_s outside (-π, π) rad (V of eq. (32) is positive definite
    only there; the usual cause is a value in degrees) or an f_d that is not > 0 N."""
    from .scenario import ScenarioError

    if not abs(gamma) < math.pi:
        raise ScenarioError(
            f"γ_s = {gamma:g} rad at t = {t:g} s, outside (-π, π): the controller's gamma_s "
            f"input is in radians; did you pass degrees? ({gamma:g}° = "
            f"{math.radians(gamma):.4g} rad)")
    raise ScenarioError(f"f_d = {fd:g} N at t = {t:g} s: the controller's f_d input must be a "
                        "force > 0 N")


@njit
def controller_torques(x, gamma_s, f_d, P, k_v, out):
    """Writes eq. (11) into out (6) for the state x = [q1, q2, q̇1, q̇2], γ_s and f_d, with the
    controller's finger model P = [base 1 (2), base 2 (2), L (3), r] and damping gain k_v (0:
    without the damping term). Compiled; the forward kinematics is chain.tip_kinematics, the
    plant kernel's own."""
    L1, L2, L3 = P[4], P[5], P[6]
    p1x, p1y, c11, s11, c12, s12, c13, s13 = tip_kinematics(x[0], x[1], x[2], P[0], P[1],
                                                            L1, L2, L3)
    p2x, p2y, c21, s21, c22, s22, c23, s23 = tip_kinematics(x[3], x[4], x[5], P[2], P[3],
                                                            L1, L2, L3)
    ux, uy = p2x - p1x, p2y - p1y
    norm = math.sqrt(ux * ux + uy * uy)
    ux, uy = ux / norm, uy / norm
    phi = (x[3] + x[4] + x[5]) - (x[0] + x[1] + x[2])  # φ2 - φ1
    m = P[7] * f_d * math.sin(phi - gamma_s)  # r f_d sin φ, φ = φ2 - φ1 - γ_s (12)
    # J_vᵀ u: column k of J_v is Σ_{j≥k} L_j (-sin θ_j, cos θ_j).
    g13 = L3 * (-s13 * ux + c13 * uy)
    g12 = g13 + L2 * (-s12 * ux + c12 * uy)
    g11 = g12 + L1 * (-s11 * ux + c11 * uy)
    g23 = L3 * (-s23 * ux + c23 * uy)
    g22 = g23 + L2 * (-s22 * ux + c22 * uy)
    g21 = g22 + L1 * (-s21 * ux + c21 * uy)
    # i = 1: -(-1)^1 = +1; i = 2: -(-1)^2 = -1.
    out[0] = f_d * g11 + m - k_v * x[6]
    out[1] = f_d * g12 + m - k_v * x[7]
    out[2] = f_d * g13 + m - k_v * x[8]
    out[3] = -f_d * g21 - m - k_v * x[9]
    out[4] = -f_d * g22 - m - k_v * x[10]
    out[5] = -f_d * g23 - m - k_v * x[11]
