"""Closed-form dynamics of one planar 3-R finger, with plain floats (the rolling plant's hot path).

Convention (docs/design.md): at q = 0 a finger points along +y; link j points along the absolute
angle θ_j = π/2 + Σ_{k≤j} q_k, and the tip centre is at the end of link 3. Each link's centre of
mass is at its middle, with the scenario's central inertia. In absolute angles the Lagrangian is
L = ½ Σ_ab μ_ab cos(θ_a - θ_b) θ̇_a θ̇_b (:func:`chain_coefficients`), so M_q = Tᵀ M_θ T with T the
lower-triangular matrix of ones, and C(q, q̇)q̇ follows from the sin(θ_a - θ_b) terms. A test checks
M and C against MultibodyPlant.CalcMassMatrix / CalcBiasTerm on models/fingers/finger.sdf.

The functions here are compiled with numba (drake_pinch.jit's `njit`, cached on disk): the
rolling plant's derivative kernel and the controller's torque kernel call them, so the plant and
the controller share one compiled forward kinematics (`tip_kinematics`; the controller calls it
with its own finger model's constants). Without numba the same code runs as Python.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ..jit import njit

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


class FingerDynamics(NamedTuple):
    """Kinematics and dynamics of one finger at (q, q̇), in the plant's frame {P}.

    Attributes:
        px, py: the tip centre p_t (m).
        jx, jy: the rows of the tip Jacobian J_v (3 each): ṗ_t = [jx·q̇, jy·q̇].
        vx, vy: the tip velocity ṗ_t (m/s).
        bias_x, bias_y: J̇_v q̇ (m/s²).
        minv: M(q)⁻¹ (3×3, rows).
        cqd: C(q, q̇) q̇ (N m).
        m: M(q) (3×3, rows).
        phid: φ̇ = Σ q̇, the distal link's angular velocity (J_ω q̇, J_ω = [1 1 1]).
    """

    px: float
    py: float
    jx: Vec3
    jy: Vec3
    vx: float
    vy: float
    bias_x: float
    bias_y: float
    minv: Mat3
    cqd: Vec3
    m: Mat3
    phid: float



def chain_coefficients(masses, lengths, inertias) -> Mat3:
    """μ_ab of the planar chain in absolute link angles: M_θ[a][b] = μ_ab cos(θ_a - θ_b)."""
    m, L, inertia = list(masses), list(lengths), list(inertias)
    lc = [x / 2 for x in L]
    mu = [[0.0] * 3 for _ in range(3)]
    for a in range(3):
        mu[a][a] = inertia[a] + m[a] * lc[a] ** 2 + L[a] ** 2 * sum(m[a + 1:])
        for b in range(a + 1, 3):
            mu[a][b] = mu[b][a] = L[a] * (m[b] * lc[b] + L[b] * sum(m[b + 1:]))
    return tuple(tuple(float(v) for v in row) for row in mu)


@njit
def tip_kinematics(q0: float, q1: float, q2: float, bx: float, by: float, L1: float, L2: float,
                   L3: float):
    """Forward kinematics of one finger with base (bx, by): the tip centre and the links'
    absolute directions, (px, py, cos θ1, sin θ1, cos θ2, sin θ2, cos θ3, sin θ3). The distal
    link's angle is φ = q0 + q1 + q2 (θ3 = π/2 + φ). Checked against FingerKinematics."""
    t1 = 0.5 * math.pi + q0
    t2 = t1 + q1
    t3 = t2 + q2
    c1, s1, c2, s2, c3, s3 = (math.cos(t1), math.sin(t1), math.cos(t2), math.sin(t2),
                              math.cos(t3), math.sin(t3))
    px = bx + L1 * c1 + L2 * c2 + L3 * c3
    py = by + L1 * s1 + L2 * s2 + L3 * s3
    return px, py, c1, s1, c2, s2, c3, s3


@njit
def finger_dynamics(q, v, bx: float, L, mu) -> FingerDynamics:
    """FingerDynamics of the finger with base (bx, 0), link lengths L (3-tuple) and chain
    coefficients μ (3×3 tuple) at joint angles q (3) and rates v (3) (arrays)."""
    L1, L2, L3 = L
    px, py, c1, s1, c2, s2, c3, s3 = tip_kinematics(q[0], q[1], q[2], bx, 0.0, L1, L2, L3)
    w1 = v[0]
    w2 = w1 + v[1]
    w3 = w2 + v[2]
    # J_v columns: column k sums links k..3 of L_j e⊥(θ_j), e⊥ = (-sin, cos).
    j3x, j3y = -L3 * s3, L3 * c3
    j2x, j2y = j3x - L2 * s2, j3y + L2 * c2
    j1x, j1y = j2x - L1 * s1, j2y + L1 * c1
    vx = j1x * v[0] + j2x * v[1] + j3x * v[2]
    vy = j1y * v[0] + j2y * v[1] + j3y * v[2]
    bias_x = -(L1 * w1 * w1 * c1 + L2 * w2 * w2 * c2 + L3 * w3 * w3 * c3)
    bias_y = -(L1 * w1 * w1 * s1 + L2 * w2 * w2 * s2 + L3 * w3 * w3 * s3)
    # Mass matrix in absolute angles, then M_q = Tᵀ M_θ T (T lower-triangular ones).
    c12 = c1 * c2 + s1 * s2
    c13 = c1 * c3 + s1 * s3
    c23 = c2 * c3 + s2 * s3
    s12 = s1 * c2 - c1 * s2  # sin(θ1 - θ2)
    s13 = s1 * c3 - c1 * s3
    s23 = s2 * c3 - c2 * s3
    m11, m22, m33 = mu[0][0], mu[1][1], mu[2][2]
    m12, m13, m23 = mu[0][1] * c12, mu[0][2] * c13, mu[1][2] * c23
    # h_θa = Σ_b μ_ab sin(θa - θb) w_b²
    h1 = mu[0][1] * s12 * w2 * w2 + mu[0][2] * s13 * w3 * w3
    h2 = -mu[0][1] * s12 * w1 * w1 + mu[1][2] * s23 * w3 * w3
    h3 = -mu[0][2] * s13 * w1 * w1 - mu[1][2] * s23 * w2 * w2
    # M_q[i][j] = Σ_{a≥i, b≥j} M_θ[a][b]
    r3 = (m13, m23, m33)  # row 3 of M_θ
    r23 = (m12 + m13, m22 + m23, m23 + m33)  # rows 2 + 3
    a33 = r3[2]
    a23 = r3[1] + r3[2]
    a13 = r3[0] + r3[1] + r3[2]
    a22 = r23[1] + r23[2]
    a12 = r23[0] + r23[1] + r23[2]
    a11 = (m11 + m12 + m13) + a12
    # Symmetric 3×3 inverse by cofactors.
    k11 = a22 * a33 - a23 * a23
    k12 = a13 * a23 - a12 * a33
    k13 = a12 * a23 - a13 * a22
    k22 = a11 * a33 - a13 * a13
    k23 = a12 * a13 - a11 * a23
    k33 = a11 * a22 - a12 * a12
    inv_det = 1.0 / (a11 * k11 + a12 * k12 + a13 * k13)
    minv = ((k11 * inv_det, k12 * inv_det, k13 * inv_det),
            (k12 * inv_det, k22 * inv_det, k23 * inv_det),
            (k13 * inv_det, k23 * inv_det, k33 * inv_det))
    cqd = (h1 + h2 + h3, h2 + h3, h3)
    M = ((a11, a12, a13), (a12, a22, a23), (a13, a23, a33))
    return FingerDynamics(px, py, (j1x, j2x, j3x), (j1y, j2y, j3y), vx, vy, bias_x, bias_y,
                          minv, cqd, M, w3)


@njit
def mat_vec(A: Mat3, x) -> Vec3:
    """A x for a 3×3 A given by rows."""
    return (A[0][0] * x[0] + A[0][1] * x[1] + A[0][2] * x[2],
            A[1][0] * x[0] + A[1][1] * x[1] + A[1][2] * x[2],
            A[2][0] * x[0] + A[2][1] * x[1] + A[2][2] * x[2])
