"""The rolling model's compiled kernels, eq. (1)-(10) (drake_pinch.backends.rolling describes the
model): one call of ``rolling_kernel`` evaluates everything at a state and torque. The Drake
plant (rolling.RollingPinchPlant) and the lsoda harness (backends.lsoda) both call these
functions, with the parameters ``model_arrays`` packs from a scenario.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..fingers.chain import FingerDynamics, chain_coefficients, finger_dynamics, mat_vec
from ..jit import njit
from ..profiles import moment_of_inertia, nearest_point, profile_for

#: Baumgarte rate κ (1/s) of the velocity-level rolling constraint, d/dt(Aᵀẋ) = -κ Aᵀẋ.
BAUMGARTE = 50.0

_INF = math.inf

class Contact(NamedTuple):
    """Geometry and constraint rows of one touching tip (RollingPinchPlant._contact).

    Attributes:
        af, ao: the rolling-constraint row (4)-(5), finger part A_ii (3) and object part A_i3 (3).
        df, do: the row of Δẋ_i (10), finger part D_ii (3) and object part D_i3 (3).
        dx, dxd: the deformation Δx_i (m) and its rate Δẋ_i (m/s).
        adot: the constraint's bias Ȧ_iẋ; av: its residual A_iẋ (m/s).
        cx, cy: the contact point c_i; nx, ny: the inward normal n_i.
    """

    af: tuple[float, float, float]
    ao: tuple[float, float, float]
    df: tuple[float, float, float]
    do: tuple[float, float, float]
    dx: float
    dxd: float
    adot: float
    av: float
    cx: float
    cy: float
    nx: float
    ny: float


class Evaluation(NamedTuple):
    """One evaluation of the model at a state (RollingPinchPlant._evaluate).

    Attributes:
        fks: FingerDynamics per finger.
        contacts: Contact per tip, None where it does not touch.
        forces: the normal forces f_i (7) (0 where a tip does not touch).
    """

    fks: tuple[FingerDynamics, FingerDynamics]
    contacts: tuple[Contact | None, Contact | None]
    forces: tuple[float, float]


# ----------------------------------------------------------------------------------------------
# The model, compiled (drake_pinch.jit.njit). One call of rolling_kernel evaluates everything
# the plant's ports need at a state and torque: [ẋ (18) | contacts (14) | energy_terms (4)].
_N_X = 19  # [x (9), ẋ (9), E_tips]
_XDOT, _CONTACTS, _TERMS = slice(0, 19), slice(19, 33), slice(33, 38)
_OUT_SIZE = 38
# Layout of the parameter vector: r, k, ξ, κ, base x of finger 2, m_o, I_o, L (3), μ (3×3 rows).
_P_SIZE = 19
_ZERO3 = (0.0, 0.0, 0.0)


@njit
def tip_contact(fk, xo, yo, co, so, vox, voy, wo, r, lines, arcs):
    """(touching, Contact) of one tip. For a tip that does not touch (Δx = r - distance ≤ 0)
    only dx, the nearest point (cx, cy) and the inward normal there are set."""
    px, py, Jx, Jy, vx, vy, bx, by = (fk.px, fk.py, fk.jx, fk.jy, fk.vx, fk.vy, fk.bias_x,
                                      fk.bias_y)
    # Tip centre in the object frame.
    dx, dy = px - xo, py - yo
    lx, ly = co * dx + so * dy, -so * dx + co * dy
    dist, cxo, cyo, nox, noy, rho = nearest_point(lines, arcs, lx, ly)
    nx, ny = -(co * nox - so * noy), -(so * nox + co * noy)  # inward normal n_i
    if not dist < r:  # out of reach of the undeformed tip (or not finite)
        return False, Contact(_ZERO3, _ZERO3, _ZERO3, _ZERO3, r - dist, 0.0, 0.0, 0.0,
                              xo + co * cxo - so * cyo, yo + so * cxo + co * cyo, nx, ny)
    # Δx ≥ r (tip centre inside the object) is outside the model's validity; the formulas
    # stay smooth there so that an integrator's trial step can be rejected.
    tx, ty = -ny, nx  # t_i = R(90°) n_i
    rd = dist  # r - Δx_i
    Dx = r - dist  # Δx_i
    cx, cy = px + rd * nx, py + rd * ny  # eq. (1): c_i = p_t + (r - Δx) n_i
    pocx, pocy = cx - xo, cy - yo
    n_poc = nx * pocx + ny * pocy
    t_poc = tx * pocx + ty * pocy
    # A_i = [t J_v + (r - Δx) J_ω | -tᵀ | -nᵀ p_oc]; D_i = [n J_v | -nᵀ | tᵀ p_oc].
    Af = (tx * Jx[0] + ty * Jy[0] + rd, tx * Jx[1] + ty * Jy[1] + rd,
          tx * Jx[2] + ty * Jy[2] + rd)
    Ao = (-tx, -ty, -n_poc)
    Df = (nx * Jx[0] + ny * Jy[0], nx * Jx[1] + ny * Jy[1], nx * Jx[2] + ny * Jy[2])
    Do = (-nx, -ny, t_poc)
    # Normal velocity Δẋ_i = D_i ẋ; rate ω_n of n_i (line: θ̇_o; arc of radius ρ: θ̇_o plus
    # the tip centre's tangential velocity relative to the object over ρ + r - Δx).
    n_vt = nx * vx + ny * vy
    Dxd = n_vt - nx * vox - ny * voy + t_poc * wo
    if rho == _INF:
        wn = wo
    else:
        # v_o at p_t: ṗ_o + θ̇_o R(90°)(p_t - p_o); e⊥ = R(90°) n_out = -t.
        rvx = vx - (vox - wo * dy)
        rvy = vy - (voy + wo * dx)
        wn = wo - (tx * rvx + ty * rvy) / (rho + rd)
    phid = fk.phid
    cdx = vx - Dxd * nx + rd * wn * tx
    cdy = vy - Dxd * ny + rd * wn * ty
    # Ȧ_i ẋ, with ṫ = -ω_n n, ṅ = ω_n t, d(r - Δx)/dt = -Δẋ.
    Adot = (-wn * n_vt + tx * bx + ty * by - Dxd * phid + wn * (nx * vox + ny * voy)
            - wo * (wn * t_poc + nx * (cdx - vox) + ny * (cdy - voy)))
    Av = tx * vx + ty * vy + rd * phid - tx * vox - ty * voy - n_poc * wo
    return True, Contact(Af, Ao, Df, Do, Dx, Dxd, Adot, Av, cx, cy, nx, ny)


@njit
def _finger_block(fk, touch, c, f, u0, u1, u2):
    """y = M_i⁻¹(u_i - C_i q̇_i - D_iiᵀ f_i), Y = M_i⁻¹ A_iiᵀ and the object's -D_i3ᵀ f_i."""
    Mi, Cq = fk.minv, fk.cqd
    h0, h1, h2 = u0 - Cq[0], u1 - Cq[1], u2 - Cq[2]
    ho = _ZERO3
    if touch:
        Df, Do = c.df, c.do
        h0 -= Df[0] * f
        h1 -= Df[1] * f
        h2 -= Df[2] * f
        ho = (-(Do[0] * f), -(Do[1] * f), -(Do[2] * f))
    r0, r1, r2 = Mi
    y = (r0[0] * h0 + r0[1] * h1 + r0[2] * h2,
         r1[0] * h0 + r1[1] * h1 + r1[2] * h2,
         r2[0] * h0 + r2[1] * h1 + r2[2] * h2)
    a0, a1, a2 = c.af
    Y = (r0[0] * a0 + r0[1] * a1 + r0[2] * a2,
         r1[0] * a0 + r1[1] * a1 + r1[2] * a2,
         r2[0] * a0 + r2[1] * a1 + r2[2] * a2)
    return y, Y, ho


@njit
def _constraint_row(c, y, Y, yox, yoy, yot, inv_m, inv_I, kappa):
    """(a_i M_s⁻¹ a_iᵀ, a_i y + Ȧ_i ẋ + κ A_i ẋ) of a touching tip."""
    Af, Ao = c.af, c.ao
    g = (Af[0] * Y[0] + Af[1] * Y[1] + Af[2] * Y[2]
         + (Ao[0] * Ao[0] + Ao[1] * Ao[1]) * inv_m + Ao[2] * Ao[2] * inv_I)
    rhs = (Af[0] * y[0] + Af[1] * y[1] + Af[2] * y[2]
           + Ao[0] * yox + Ao[1] * yoy + Ao[2] * yot + c.adot + kappa * c.av)
    return g, rhs


@njit
def accelerations(fk1, t1, c1, fk2, t2, c2, f1, f2, u, m_o, I_o, kappa):
    """(ẍ (9-tuple), λ_1, λ_2): eq. (8)-(9) in index-1 form, for the fingers' dynamics, the
    contacts (t_i: touching) and normal forces f_i, and the torques u (6)."""
    inv_m, inv_I = 1.0 / m_o, 1.0 / I_o
    # Unconstrained accelerations y = M_s⁻¹ ([u - C q̇; 0] - Σ D_iᵀ f_i), the columns
    # Y_i = M_i⁻¹ A_iiᵀ, and the rows (a_i M_s⁻¹ a_jᵀ) λ = a_i y + Ȧ_i ẋ + κ A_i ẋ.
    y1, Y1, ho1 = _finger_block(fk1, t1, c1, f1, u[0], u[1], u[2])
    y2, Y2, ho2 = _finger_block(fk2, t2, c2, f2, u[3], u[4], u[5])
    hox = 0.0 + ho1[0] + ho2[0]
    hoy = 0.0 + ho1[1] + ho2[1]
    hot = 0.0 + ho1[2] + ho2[2]
    yox, yoy, yot = hox * inv_m, hoy * inv_m, hot * inv_I
    g1, rhs1, g2, rhs2 = 1.0, 0.0, 1.0, 0.0
    if t1:
        g1, rhs1 = _constraint_row(c1, y1, Y1, yox, yoy, yot, inv_m, inv_I, kappa)
    if t2:
        g2, rhs2 = _constraint_row(c2, y2, Y2, yox, yoy, yot, inv_m, inv_I, kappa)
    g12 = 0.0
    if t1 and t2:
        A1, A2 = c1.ao, c2.ao
        g12 = (A1[0] * A2[0] + A1[1] * A2[1]) * inv_m + A1[2] * A2[2] * inv_I
    det = g1 * g2 - g12 * g12
    lam1 = (g2 * rhs1 - g12 * rhs2) / det
    lam2 = (g1 * rhs2 - g12 * rhs1) / det
    if t1:
        y1 = (y1[0] - Y1[0] * lam1, y1[1] - Y1[1] * lam1, y1[2] - Y1[2] * lam1)
        Ao = c1.ao
        yox -= Ao[0] * inv_m * lam1
        yoy -= Ao[1] * inv_m * lam1
        yot -= Ao[2] * inv_I * lam1
    if t2:
        y2 = (y2[0] - Y2[0] * lam2, y2[1] - Y2[1] * lam2, y2[2] - Y2[2] * lam2)
        Ao = c2.ao
        yox -= Ao[0] * inv_m * lam2
        yoy -= Ao[1] * inv_m * lam2
        yot -= Ao[2] * inv_I * lam2
    return (y1[0], y1[1], y1[2], y2[0], y2[1], y2[2], yox, yoy, yot), lam1, lam2


@njit
def _evaluate_kernel(x, P, lines, arcs):
    """Fingers' dynamics, contacts and normal forces at the state x (18)."""
    r, k, xi = P[0], P[1], P[2]
    L = (P[7], P[8], P[9])
    mu = ((P[10], P[11], P[12]), (P[13], P[14], P[15]), (P[16], P[17], P[18]))
    xo, yo, th = x[6], x[7], x[8]
    vox, voy, wo = x[15], x[16], x[17]
    co, so = math.cos(th), math.sin(th)
    fk1 = finger_dynamics(x[0:3], x[9:12], 0.0, L, mu)
    fk2 = finger_dynamics(x[3:6], x[12:15], P[4], L, mu)
    t1, c1 = tip_contact(fk1, xo, yo, co, so, vox, voy, wo, r, lines, arcs)
    t2, c2 = tip_contact(fk2, xo, yo, co, so, vox, voy, wo, r, lines, arcs)
    f1 = k * c1.dx * c1.dx + xi * c1.dxd if t1 else 0.0
    f2 = k * c2.dx * c2.dx + xi * c2.dxd if t2 else 0.0
    return fk1, t1, c1, fk2, t2, c2, f1, f2


@njit
def rolling_kernel(x, u, P, lines, arcs, xdot, out):
    """Writes the time derivative of the state x (19) into xdot (19) and [contacts (14,
    CONTACT_FIELDS per tip) | energy_terms (5)] into out (19), for the torques u (6), the
    parameters P (_P_SIZE) and the profile's FastProfile arrays."""
    fk1, t1, c1, fk2, t2, c2, f1, f2 = _evaluate_kernel(x, P, lines, arcs)
    acc, lam1, lam2 = accelerations(fk1, t1, c1, fk2, t2, c2, f1, f2, u, P[5], P[6], P[3])
    for j in range(9):
        xdot[j] = x[9 + j]
        xdot[9 + j] = acc[j]
    dxd1 = c1.dxd if t1 else 0.0
    dxd2 = c2.dxd if t2 else 0.0
    xdot[18] = P[2] * dxd1 * dxd1 + P[2] * dxd2 * dxd2  # ξ Σ Δẋ_i²: the tips' dissipation
    o = 0
    for t, c, f, lam in ((t1, c1, f1, lam1), (t2, c2, f2, lam2)):
        out[o] = f if t else 0.0
        out[o + 1] = lam if t else 0.0
        out[o + 2], out[o + 3], out[o + 4], out[o + 5], out[o + 6] = c.cx, c.cy, c.nx, c.ny, c.dx
        o += 7
    kin = 0.0
    for fk, v0, v1, v2 in ((fk1, x[9], x[10], x[11]), (fk2, x[12], x[13], x[14])):
        Mv = mat_vec(fk.m, (v0, v1, v2))
        kin += 0.5 * (v0 * Mv[0] + v1 * Mv[1] + v2 * Mv[2])
    kin += 0.5 * (P[5] * (x[15] ** 2 + x[16] ** 2) + P[6] * x[17] ** 2)
    resid = 0.0
    if t1:
        resid = max(resid, abs(c1.av))
    if t2:
        resid = max(resid, abs(c2.av))
    out[14] = kin
    out[15] = dxd1
    out[16] = dxd2
    out[17] = resid
    out[18] = x[18]




def model_arrays(scenario, baumgarte: float = BAUMGARTE):
    """(P (_P_SIZE), lines, arcs, profile): the kernels' parameters for a scenario's fingers,
    tips and object, with the Baumgarte rate κ (1/s); lines and arcs are the profile's
    FastProfile arrays."""
    s = scenario
    profile = profile_for(s.object)
    geo = profile.fast()
    P = np.zeros(_P_SIZE)
    P[:7] = (float(s.tips.radius), float(s.tips.stiffness), float(s.tips.damping),
             float(baumgarte), float(s.fingers.spacing), float(s.object.mass),
             float(moment_of_inertia(profile, s.object.mass)))
    P[7:10] = [float(x) for x in s.fingers.lengths]
    P[10:19] = np.ravel(chain_coefficients(s.fingers.masses, s.fingers.lengths,
                                           s.fingers.inertias))
    return P, geo.lines, geo.arcs, profile


def static_normal_forces(P, lines, arcs, q6, xo3) -> tuple[float, float]:
    """k Δx_i² per tip at rest in the pose (q (6), x_o (3)) (0 for a tip that does not
    touch): the initial-state solver's contact law, eq. (7) at rest."""
    x = np.concatenate([np.asarray(q6, float), np.asarray(xo3, float), np.zeros(10)])
    _, t1, c1, _, t2, c2, _, _ = _evaluate_kernel(x, P, lines, arcs)
    d1, d2 = (c1.dx if t1 else 0.0), (c2.dx if t2 else 0.0)
    return P[1] * d1 * d1, P[1] * d2 * d2
