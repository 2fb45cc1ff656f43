"""The paper's own model, eq. (1)-(10): rolling soft tips as a continuous Drake system.

Two planar 3-R fingers and a rigid planar object (no gravity, assumption v) coupled by one rolling
constraint per tip, eq. (4)-(5), with Lagrange multipliers λ_i (the tangential contact forces) and
the soft-tip normal force law f_i = k Δx_i² + ξ Δẋ_i, eq. (7). The equations of motion (8)-(9),

    M_s ẍ + C_s ẋ + D f + A λ = [u1; u2; 0],        Aᵀ ẋ = 0,      x = [q1, q2, p_o, θ_o],

are solved for ẍ and λ at every derivative evaluation (an index-1 form, Aᵀẍ = -Ȧᵀẋ - κ Aᵀẋ,
with Baumgarte stabilisation κ of the velocity-level constraint; its residual max_i |A_iᵀẋ| is
logged). Contact geometry is exact for any convex profile of drake_pinch.profiles: the contact
point c_i is the profile point nearest to the tip centre, Δx_i = r - (signed distance), the inward
normal n_i = -(outward normal) and t_i = R(90°) n_i; the normal's rate is that of the profile's
curvature there (straight edge, arc, or a vertex, treated as an arc of radius 0).

Sign convention (docs/design.md, "The paper's model"): with a counter-clockwise θ_o the θ_o
entries of (5) and (10) are the opposite of the printed ones:
    A_i3 = [-t_iᵀ, -t_iᵀ p̂_oci] = [-t_iᵀ, -n_iᵀ p_oci],
    D_i3 = [-n_iᵀ, -n_iᵀ p̂_oci] = [-n_iᵀ, t_iᵀ p_oci].
The force on the object from tip i is n_i f_i + t_i λ_i. The law (7) is used as printed (f_i is
not clamped at 0), so the Lyapunov balance (32)-(33), V(t) + ∫W dt = V(0) for a constant γ_s, holds
exactly; it is the "energy" output below. A tip whose centre leaves the object's r-neighbourhood
(Δx_i ≤ 0) has neither force nor constraint.

Finger dynamics M_i(q), C_i(q, q̇)q̇ are the closed-form planar-chain expressions (COM at
mid-link, the scenario's central inertias), written with plain floats: per derivative this
system does a few hundred float operations and no MultibodyPlant work.

Ports of the system (`RollingPinchPlant`):
    Input  "torque" (6): joint torques [u1; u2] (the controller's full eq. (11), damping included:
        this backend is continuous, so implicit_damping is False).
    Input  "gamma_s" (1): γ_s, used only by the "energy" output (z = 1 - cos φ, φ = φ2 - φ1 - γ_s).
        The builder of the diagram must connect it to the same source as the controller's
        "gamma_s"; left unconnected, γ_s(t) of scenario.controller.gamma is used.
    Input  "f_d" (1, optional): f_d for the "energy" output; scenario.controller.f_d when
        unconnected. Connect it to the controller's f_d source if that one is connected.
    Output "finger_state" (12), "object_state" (6), "contacts" (14): layout of
        drake_pinch.backends (λ_i needs the torque input: "contacts" has direct feedthrough).
    Output "energy" (ENERGY_SIZE), ENERGY_FIELDS:
        [V, W, ∫W dt, residual, V + ∫W dt, kinetic, f_d |p_t1 - p_t2|, f_d r z, b_1 + b_2]
        V of eq. (32) (J), W of eq. (33) (W), ∫₀ᵗ W dt (J, a state of this system, zeroed by
        set_state), residual = max_i |A_iᵀ ẋ| (m/s), then V's four terms.

State: continuous, [x (9), ẋ (9), ∫W dt (1)].

`RollingBackend` (registry name "rolling") adds it to a diagram; `configure_simulator(simulator,
scenario)` chooses the integrator measured fastest for it (see INTEGRATOR below).
"""

from __future__ import annotations

import copy
import math

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig
from pydrake.systems.framework import BasicVector, LeafSystem

from ..gamma import gamma_at
from ..profiles import Arc, Line, moment_of_inertia, profile_for
from ..scenario import AUTO_SCHEME, Scenario
from . import CONTACT_SIZE, Backend, PlantPorts, Sources
from .drawing import add_drawing

ENERGY_FIELDS = ("V", "W", "W_integral", "residual", "V_plus_W_integral", "kinetic", "grip",
                 "orientation", "tips")
ENERGY_SIZE = len(ENERGY_FIELDS)

#: Integration schemes set by configure_simulator. Measured on the default scenario (5 s, both
#: objects): at accuracy 1e-6..1e-8 bogacki_shampine3 is the fastest (the step is bounded by the
#: stiff joint damping, k_v/λmin(M) ≈ 3·10³ 1/s, more than by accuracy, and it costs three
#: derivatives a step); at 1e-10 runge_kutta5 is (fewer steps). The implicit schemes (radau3,
#: implicit_euler, velocity_implicit_euler) need 5-400× more derivatives at these accuracies.
INTEGRATOR = "bogacki_shampine3"
INTEGRATOR_TIGHT = "runge_kutta5"  # for accuracy < TIGHT_ACCURACY
TIGHT_ACCURACY = 1e-9
#: Largest step (s), the default simulation.simulator.max_step_size (drake_pinch.scenario);
#: the stiff modes keep the actual step below ~1 ms anyway.
MAX_STEP = 0.01
#: Smallest step (s) before a run counts as diverged (measured smallest: 5.5·10⁻⁶ s, the first).
MIN_STEP = 1e-10
#: Baumgarte rate κ (1/s) of the velocity-level rolling constraint, d/dt(Aᵀẋ) = -κ Aᵀẋ.
BAUMGARTE = 50.0

_INF = math.inf
_NAN_QUERY = (math.nan,) * 5 + (_INF,)
_FINGER_STATE = np.r_[0:6, 9:15]
_OBJECT_STATE = np.r_[6:9, 15:18]


class _FastProfile:
    """Nearest-point queries on a convex profile with plain floats (Profile.query takes
    ~50 µs; it also returns the edge normal, and a wrong sign, for an outside point whose
    nearest boundary point is a vertex)."""

    def __init__(self, profile):
        self.lines = []  # (ax, ay, ex, ey, 1/|e|², outward nx, ny): from a to a + e
        self.arcs = []  # (cx, cy, R, a0, a1), counter-clockwise from a0 to a1
        for e in profile.edges:
            if isinstance(e, Line):
                ax, ay = float(e.p0[0]), float(e.p0[1])
                ex, ey = float(e.p1[0]) - ax, float(e.p1[1]) - ay
                le = math.hypot(ex, ey)
                # Outward normal: to the right of the direction (the interior lies left).
                self.lines.append((ax, ay, ex, ey, 1.0 / (le * le), ey / le, -ex / le))
            elif isinstance(e, Arc):
                self.arcs.append((float(e.center[0]), float(e.center[1]), float(e.radius),
                                  float(e.a0), float(e.a1)))
            else:  # pragma: no cover
                raise TypeError(f"unknown edge type {type(e).__name__}")

    def query(self, px, py):
        """Returns (d, cx, cy, nx, ny, rho): the signed distance from p to the boundary
        (negative inside), the nearest boundary point c, the outward normal there and the
        boundary's radius of curvature (inf on a straight edge, 0 at a vertex). The nearest
        point of an inside point of a convex profile is never a vertex."""
        best = _INF
        out = _NAN_QUERY  # p is not finite (an integrator's diverging trial step)
        for ax, ay, ex, ey, inv, nx, ny in self.lines:
            s = ((px - ax) * ex + (py - ay) * ey) * inv
            if s <= 0.0 or s >= 1.0:
                cx, cy = (ax, ay) if s <= 0.0 else (ax + ex, ay + ey)
                d2 = (px - cx) ** 2 + (py - cy) ** 2
                if d2 < best:
                    d = math.sqrt(d2)
                    if d > 0.0:
                        best, out = d2, (d, cx, cy, (px - cx) / d, (py - cy) / d, 0.0)
                    else:
                        best, out = d2, (0.0, cx, cy, nx, ny, 0.0)
            else:
                cx, cy = ax + s * ex, ay + s * ey
                d = (px - cx) * nx + (py - cy) * ny
                if d * d < best:
                    best, out = d * d, (d, cx, cy, nx, ny, _INF)
        for ccx, ccy, R, a0, a1 in self.arcs:
            a = math.atan2(py - ccy, px - ccx)
            a = a0 + (a - a0) % (2.0 * math.pi)
            if a <= a1:
                ux, uy = math.cos(a), math.sin(a)
                cx, cy = ccx + R * ux, ccy + R * uy
                d = math.hypot(px - ccx, py - ccy) - R
                if d * d < best:
                    best, out = d * d, (d, cx, cy, ux, uy, R)
            else:
                for aa in (a0, a1):
                    cx, cy = ccx + R * math.cos(aa), ccy + R * math.sin(aa)
                    d2 = (px - cx) ** 2 + (py - cy) ** 2
                    if d2 < best:
                        d = math.sqrt(d2)
                        if d > 0.0:
                            best, out = d2, (d, cx, cy, (px - cx) / d, (py - cy) / d, 0.0)
                        else:
                            best, out = d2, (0.0, cx, cy, math.cos(aa), math.sin(aa), 0.0)
        return out


def _chain_coefficients(masses, lengths, inertias):
    """μ_ab of the planar chain in absolute link angles: M_θ[a][b] = μ_ab cos(θ_a - θ_b)."""
    m, L, inertia = list(masses), list(lengths), list(inertias)
    lc = [x / 2 for x in L]
    mu = [[0.0] * 3 for _ in range(3)]
    for a in range(3):
        mu[a][a] = inertia[a] + m[a] * lc[a] ** 2 + L[a] ** 2 * sum(m[a + 1:])
        for b in range(a + 1, 3):
            mu[a][b] = mu[b][a] = L[a] * (m[b] * lc[b] + L[b] * sum(m[b + 1:]))
    return mu


def _finger(q, v, bx, L, mu):
    """Kinematics and dynamics of one finger with plain floats.

    Returns (px, py, Jx, Jy, vx, vy, bias_x, bias_y, Minv, Cqd, M): the tip centre, the rows
    of J_v (3 each), the tip velocity, J̇_v q̇, M(q)⁻¹ (3×3), C(q, q̇)q̇ (3) and M(q) (3×3).
    Closed form in absolute link angles θ_j (L = ½ Σ μ_ab cos(θa - θb) θ̇a θ̇b); checked
    against MultibodyPlant CalcMassMatrix/CalcBiasTerm (agreement to round-off).
    """
    L1, L2, L3 = L
    t1 = 0.5 * math.pi + q[0]
    t2 = t1 + q[1]
    t3 = t2 + q[2]
    c1, s1, c2, s2, c3, s3 = (math.cos(t1), math.sin(t1), math.cos(t2), math.sin(t2),
                              math.cos(t3), math.sin(t3))
    w1 = v[0]
    w2 = w1 + v[1]
    w3 = w2 + v[2]
    px = bx + L1 * c1 + L2 * c2 + L3 * c3
    py = L1 * s1 + L2 * s2 + L3 * s3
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
    Minv = ((k11 * inv_det, k12 * inv_det, k13 * inv_det),
            (k12 * inv_det, k22 * inv_det, k23 * inv_det),
            (k13 * inv_det, k23 * inv_det, k33 * inv_det))
    Cqd = (h1 + h2 + h3, h2 + h3, h3)
    M = ((a11, a12, a13), (a12, a22, a23), (a13, a23, a33))
    return px, py, (j1x, j2x, j3x), (j1y, j2y, j3y), vx, vy, bias_x, bias_y, Minv, Cqd, M


def _mv(A, x):
    return (A[0][0] * x[0] + A[0][1] * x[1] + A[0][2] * x[2],
            A[1][0] * x[0] + A[1][1] * x[1] + A[1][2] * x[2],
            A[2][0] * x[0] + A[2][1] * x[1] + A[2][2] * x[2])


class RollingPinchPlant(LeafSystem):
    """Two soft-tipped fingers rolling on a rigid planar object, eq. (1)-(10).

    See the module docstring for the ports, the state and the energy layout.

    Args:
        scenario: fingers, tips (radius, stiffness k, damping ξ), object and controller (f_d,
            k_v and γ_s for the energy output) are read from it.
        baumgarte: κ (1/s) of the constraint stabilisation.
    """

    def __init__(self, scenario: Scenario, baumgarte: float = BAUMGARTE):
        super().__init__()
        s = scenario
        self.scenario = s
        self.r = float(s.tips.radius)
        self.k = float(s.tips.stiffness)
        self.xi = float(s.tips.damping)
        self.kappa = float(baumgarte)
        self.f_d = float(s.controller.f_d)
        self.k_v = float(s.controller.k_v)
        self.L = tuple(float(x) for x in s.fingers.lengths)
        self.bases = (0.0, float(s.fingers.spacing))
        self.mu = _chain_coefficients(s.fingers.masses, s.fingers.lengths, s.fingers.inertias)
        self.profile = profile_for(s.object)
        self._geo = _FastProfile(self.profile)
        self.m_o = float(s.object.mass)
        self.I_o = float(moment_of_inertia(self.profile, s.object.mass))

        self.DeclareContinuousState(9, 9, 1)
        self._torque = self.DeclareVectorInputPort("torque", 6)
        self._gamma = self.DeclareVectorInputPort("gamma_s", 1)
        self._fd = self.DeclareVectorInputPort("f_d", 1)
        # Time is a prerequisite of the state outputs although they do not use it: Drake's
        # error-controlled integrators restore xc after a rejected step through a live
        # reference (no out-of-date notice), together with a time change that does notify.
        # Without the time ticket, finger_state would stay at the rejected trial state and
        # the controller would be evaluated on it (measured with runge_kutta5: NaN blow-up).
        state = {self.time_ticket(), self.xc_ticket()}
        self.DeclareVectorOutputPort("finger_state", 12, self._calc_finger_state,
                                     prerequisites_of_calc=state)
        self.DeclareVectorOutputPort("object_state", 6, self._calc_object_state,
                                     prerequisites_of_calc=state)
        self.DeclareVectorOutputPort(
            "contacts", 2 * CONTACT_SIZE, self._calc_contacts,
            prerequisites_of_calc=state | {
                self.input_port_ticket(self._torque.get_index())})
        self.DeclareVectorOutputPort(
            "energy", ENERGY_SIZE, self._calc_energy,
            prerequisites_of_calc=state | {self.input_port_ticket(self._gamma.get_index()),
                                   self.input_port_ticket(self._fd.get_index())})

    # ------------------------------------------------------------------------------------------
    # The model.
    def _contact(self, fk, xo, yo, co, so, vox, voy, wo):
        """Geometry and constraint rows of one tip; None when it does not touch.

        Returns (A_ii, A_i3, D_ii, D_i3, Δx, Δẋ, Ȧ_iẋ, A_iẋ, cx, cy, nx, ny): the rows of
        the rolling constraint (4)-(5) and of Δẋ (10) (3 + 3 each), the deformation and its
        rate, the constraint's bias and residual, the contact point and the inward normal.
        """
        px, py, Jx, Jy, vx, vy, bx, by = fk[:8]
        # Tip centre in the object frame.
        dx, dy = px - xo, py - yo
        lx, ly = co * dx + so * dy, -so * dx + co * dy
        dist, cxo, cyo, nox, noy, rho = self._geo.query(lx, ly)
        if dist >= self.r:
            return None  # out of reach of the undeformed tip
        # Δx ≥ r (tip centre inside the object) is outside the model's validity; the formulas
        # stay smooth there so that an integrator's trial step can be rejected.
        nx, ny = -(co * nox - so * noy), -(so * nox + co * noy)  # inward normal n_i
        tx, ty = -ny, nx  # t_i = R(90°) n_i
        rd = dist  # r - Δx_i
        Dx = self.r - dist  # Δx_i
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
        phid = fk[11]
        cdx = vx - Dxd * nx + rd * wn * tx
        cdy = vy - Dxd * ny + rd * wn * ty
        # Ȧ_i ẋ, with ṫ = -ω_n n, ṅ = ω_n t, d(r - Δx)/dt = -Δẋ.
        Adot = (-wn * n_vt + tx * bx + ty * by - Dxd * phid + wn * (nx * vox + ny * voy)
                - wo * (wn * t_poc + nx * (cdx - vox) + ny * (cdy - voy)))
        Av = tx * vx + ty * vy + rd * phid - tx * vox - ty * voy - n_poc * wo
        return Af, Ao, Df, Do, Dx, Dxd, Adot, Av, cx, cy, nx, ny

    def _evaluate(self, x, u, want_accel=True):
        """Everything the ports need, from the state x (19 floats) and torques u (6).

        Returns a dict: fks (per finger, _finger's tuple + φ̇), contacts (per tip, _contact's
        tuple or None), forces (f_i), and with want_accel also accel (ẍ, 9) and lambda (λ_i).
        """
        xo, yo, th = x[6], x[7], x[8]
        vox, voy, wo = x[15], x[16], x[17]
        co, so = math.cos(th), math.sin(th)
        fk1 = _finger(x[0:3], x[9:12], self.bases[0], self.L, self.mu)
        fk1 += (x[9] + x[10] + x[11],)
        fk2 = _finger(x[3:6], x[12:15], self.bases[1], self.L, self.mu)
        fk2 += (x[12] + x[13] + x[14],)
        c1 = self._contact(fk1, xo, yo, co, so, vox, voy, wo)
        c2 = self._contact(fk2, xo, yo, co, so, vox, voy, wo)
        k, xi = self.k, self.xi
        f1 = 0.0 if c1 is None else k * c1[4] * c1[4] + xi * c1[5]
        f2 = 0.0 if c2 is None else k * c2[4] * c2[4] + xi * c2[5]
        out = {"fks": (fk1, fk2), "contacts": (c1, c2), "forces": (f1, f2)}
        if not want_accel:
            return out
        inv_m, inv_I = 1.0 / self.m_o, 1.0 / self.I_o
        kappa = self.kappa
        # Unconstrained accelerations y = M_s⁻¹ ([u - C q̇; 0] - Σ D_iᵀ f_i), the columns
        # Y_i = M_i⁻¹ A_iiᵀ, and the rows (a_i M_s⁻¹ a_jᵀ) λ = a_i y + Ȧ_i ẋ + κ A_i ẋ.
        hox = hoy = hot = 0.0
        blocks = []
        for fk, c, f, u0, u1, u2 in ((fk1, c1, f1, u[0], u[1], u[2]),
                                     (fk2, c2, f2, u[3], u[4], u[5])):
            Mi, Cq = fk[8], fk[9]
            h0, h1, h2 = u0 - Cq[0], u1 - Cq[1], u2 - Cq[2]
            if c is not None:
                Df, Do = c[2], c[3]
                h0 -= Df[0] * f
                h1 -= Df[1] * f
                h2 -= Df[2] * f
                hox -= Do[0] * f
                hoy -= Do[1] * f
                hot -= Do[2] * f
            r0, r1, r2 = Mi
            y = (r0[0] * h0 + r0[1] * h1 + r0[2] * h2,
                 r1[0] * h0 + r1[1] * h1 + r1[2] * h2,
                 r2[0] * h0 + r2[1] * h1 + r2[2] * h2)
            if c is None:
                blocks.append((y, None))
                continue
            a0, a1, a2 = c[0]
            Y = (r0[0] * a0 + r0[1] * a1 + r0[2] * a2,
                 r1[0] * a0 + r1[1] * a1 + r1[2] * a2,
                 r2[0] * a0 + r2[1] * a1 + r2[2] * a2)
            blocks.append((y, Y))
        yox, yoy, yot = hox * inv_m, hoy * inv_m, hot * inv_I
        g = [1.0, 1.0]
        rhs = [0.0, 0.0]
        for i, c in enumerate((c1, c2)):
            if c is None:
                continue
            y, Y = blocks[i]
            Af, Ao = c[0], c[1]
            g[i] = (Af[0] * Y[0] + Af[1] * Y[1] + Af[2] * Y[2]
                    + (Ao[0] * Ao[0] + Ao[1] * Ao[1]) * inv_m + Ao[2] * Ao[2] * inv_I)
            rhs[i] = (Af[0] * y[0] + Af[1] * y[1] + Af[2] * y[2]
                      + Ao[0] * yox + Ao[1] * yoy + Ao[2] * yot + c[6] + kappa * c[7])
        if c1 is not None and c2 is not None:
            A1, A2 = c1[1], c2[1]
            g12 = (A1[0] * A2[0] + A1[1] * A2[1]) * inv_m + A1[2] * A2[2] * inv_I
        else:
            g12 = 0.0
        det = g[0] * g[1] - g12 * g12
        lam1 = (g[1] * rhs[0] - g12 * rhs[1]) / det
        lam2 = (g[0] * rhs[1] - g12 * rhs[0]) / det
        acc = []
        for (y, Y), lam, c in ((blocks[0], lam1, c1), (blocks[1], lam2, c2)):
            if c is None:
                acc.extend(y)
            else:
                acc.extend((y[0] - Y[0] * lam, y[1] - Y[1] * lam, y[2] - Y[2] * lam))
                Ao = c[1]
                yox -= Ao[0] * inv_m * lam
                yoy -= Ao[1] * inv_m * lam
                yot -= Ao[2] * inv_I * lam
        acc.extend((yox, yoy, yot))
        out["accel"] = acc
        out["lambda"] = (lam1, lam2)
        return out

    def _W(self, x, ev):
        W = self.k_v * (x[9] * x[9] + x[10] * x[10] + x[11] * x[11] + x[12] * x[12]
                        + x[13] * x[13] + x[14] * x[14])
        for c in ev["contacts"]:
            if c is not None:
                W += self.xi * c[5] * c[5]
        return W

    # ------------------------------------------------------------------------------------------
    # Drake callbacks.
    def DoCalcTimeDerivatives(self, context, derivatives):
        x = context.get_continuous_state_vector().CopyToVector().tolist()
        u = self._torque.Eval(context).tolist()
        ev = self._evaluate(x, u)
        xd = x[9:18] + ev["accel"] + [self._W(x, ev)]
        derivatives.get_mutable_vector().SetFromVector(np.array(xd))

    def _state(self, context):
        return context.get_continuous_state_vector().CopyToVector()

    def _calc_finger_state(self, context, output: BasicVector):
        x = self._state(context)
        output.SetFromVector(x[_FINGER_STATE])

    def _calc_object_state(self, context, output: BasicVector):
        x = self._state(context)
        output.SetFromVector(x[_OBJECT_STATE])

    def _calc_contacts(self, context, output: BasicVector):
        x = self._state(context).tolist()
        u = self._torque.Eval(context).tolist()
        ev = self._evaluate(x, u)
        out = np.zeros(2 * CONTACT_SIZE)
        for i, (c, fk) in enumerate(zip(ev["contacts"], ev["fks"])):
            if c is None:  # separated: no force; Δx = r - distance < 0, nearest point, normal
                out[CONTACT_SIZE * i:CONTACT_SIZE * (i + 1)] = (0.0, 0.0) + self._gap(fk, x)
            else:
                out[CONTACT_SIZE * i:CONTACT_SIZE * (i + 1)] = (
                    ev["forces"][i], ev["lambda"][i], c[8], c[9], c[10], c[11], c[4])
        output.SetFromVector(out)

    def _gap(self, fk, x):
        """(cx, cy, nx, ny, Δx) of a tip that does not touch (Δx = r - distance ≤ 0)."""
        xo, yo, co, so = x[6], x[7], math.cos(x[8]), math.sin(x[8])
        dx, dy = fk[0] - xo, fk[1] - yo
        dist, cxo, cyo, nox, noy, _ = self._geo.query(co * dx + so * dy, -so * dx + co * dy)
        return (xo + co * cxo - so * cyo, yo + so * cxo + co * cyo,
                -(co * nox - so * noy), -(so * nox + co * noy), self.r - dist)

    def gamma_s(self, context) -> float:
        if self._gamma.HasValue(context):
            return float(self._gamma.Eval(context)[0])
        return gamma_at(self.scenario.controller.gamma, context.get_time())

    def f_d_of(self, context) -> float:
        return float(self._fd.Eval(context)[0]) if self._fd.HasValue(context) else self.f_d

    def energy(self, x, gamma_s: float, f_d: float | None = None) -> np.ndarray:
        """The "energy" output for a state x (19) and γ_s, f_d (see ENERGY_FIELDS)."""
        f_d = self.f_d if f_d is None else f_d
        x = list(x)
        ev = self._evaluate(x, [0.0] * 6, want_accel=False)
        (fk1, fk2) = ev["fks"]
        kin = 0.0
        for fk, v in ((fk1, x[9:12]), (fk2, x[12:15])):
            Mv = _mv(fk[10], v)
            kin += 0.5 * (v[0] * Mv[0] + v[1] * Mv[1] + v[2] * Mv[2])
        kin += 0.5 * (self.m_o * (x[15] ** 2 + x[16] ** 2) + self.I_o * x[17] ** 2)
        grip = f_d * math.hypot(fk2[0] - fk1[0], fk2[1] - fk1[1])
        phi = (x[3] + x[4] + x[5]) - (x[0] + x[1] + x[2]) - gamma_s
        orient = f_d * self.r * (1.0 - math.cos(phi))
        tips = 0.0
        resid = 0.0
        for c in ev["contacts"]:
            if c is not None:
                tips += self.k * c[4] ** 3 / 3.0
                resid = max(resid, abs(c[7]))
        V = kin + grip + orient + tips
        Wi = x[18]
        return np.array([V, self._W(x, ev), Wi, resid, V + Wi, kin, grip, orient, tips])

    def _calc_energy(self, context, output: BasicVector):
        x = self._state(context)
        output.SetFromVector(self.energy(x, self.gamma_s(context), self.f_d_of(context)))

    # ------------------------------------------------------------------------------------------
    # Helpers for the backend contract.
    def deformations(self, q6, xo3) -> tuple[float, float]:
        """Δx_1, Δx_2 (m, 0 where a tip does not touch) in a pose."""
        x = list(np.concatenate([q6, xo3, np.zeros(10)]).astype(float))
        ev = self._evaluate(x, [0.0] * 6, want_accel=False)
        return tuple(0.0 if c is None else c[4] for c in ev["contacts"])

    def static_normal_forces(self, q6, xo3) -> tuple[float, float]:
        """k Δx_i² per tip at rest in a pose (0 for a tip that does not touch). (The
        PlantHandles version also takes the root context first, and ignores it.)"""
        d1, d2 = self.deformations(q6, xo3)
        return self.k * d1 * d1, self.k * d2 * d2

    def constraint_rows(self, x) -> np.ndarray:
        """Aᵀ (2×9) at state x (zero row for a tip not in contact); for tests and projection."""
        x = list(x) + [0.0] * (19 - len(x))
        ev = self._evaluate(x, [0.0] * 6, want_accel=False)
        G = np.zeros((2, 9))
        for i, c in enumerate(ev["contacts"]):
            if c is not None:
                G[i, 3 * i:3 * i + 3] = c[0]
                G[i, 6:9] = c[1]
        return G

    def mass_matrix(self, x) -> np.ndarray:
        """M_s (9×9) at state x."""
        Ms = np.zeros((9, 9))
        for i in range(2):
            fk = _finger(list(x[3 * i:3 * i + 3]), [0.0] * 3, self.bases[i], self.L, self.mu)
            Ms[3 * i:3 * i + 3, 3 * i:3 * i + 3] = np.array(fk[10])
        Ms[6:9, 6:9] = np.diag([self.m_o, self.m_o, self.I_o])
        return Ms

    def set_state(self, root_context, q6, v6, xo3, vo3, project: bool = True) -> None:
        """Sets [q, x_o, q̇, ẋ_o] and zeroes ∫W dt. With `project` the velocities are projected
        M_s-orthogonally onto the rolling constraint Aᵀẋ = 0 (what an impulsive constraint
        would do); zero velocities are left unchanged."""
        x = np.concatenate([q6, xo3]).astype(float)
        v = np.concatenate([v6, vo3]).astype(float)
        if project and np.any(v):
            G = self.constraint_rows(np.concatenate([x, v]))
            G = G[np.any(G != 0, axis=1)]
            if len(G):
                Minv_GT = np.linalg.solve(self.mass_matrix(x), G.T)
                v = v - Minv_GT @ np.linalg.solve(G @ Minv_GT, G @ v)
        context = self.GetMyMutableContextFromRoot(root_context)
        context.SetContinuousState(np.concatenate([x, v, [0.0]]))


class RollingBackend(Backend):
    """The paper's model, eq. (1)-(10), as one continuous LeafSystem (module docstring)."""

    name = "rolling"
    implicit_damping = False  # continuous: the controller's full eq. (11) is applied
    # The paper's model holds Section 4 exactly, so only integration error remains.
    tolerances = {"parallel_deg": 1e-3, "parallel_deg_other": 1e-3, "force_N": 1e-4,
                  "angle_deg": 1e-3, "angle_deg_other": 1e-3, "speed": 1e-3, "dx2": 1e-9}

    def add_to(self, builder) -> PlantPorts:
        plant = builder.AddSystem(RollingPinchPlant(self.scenario))
        plant.set_name("rolling_plant")
        self.system = plant
        drawing = add_drawing(builder, self.scenario, plant.GetOutputPort("finger_state"),
                              plant.GetOutputPort("object_state"))
        self.ports = PlantPorts(
            torque_input=plant.GetInputPort("torque"),
            finger_state=plant.GetOutputPort("finger_state"),
            object_state=plant.GetOutputPort("object_state"),
            contacts=plant.GetOutputPort("contacts"),
            scene_graph=drawing.scene_graph,
        )
        return self.ports

    def add_observers(self, builder, sources: Sources) -> dict:
        builder.Connect(sources.gamma_s, self.system.GetInputPort("gamma_s"))
        builder.Connect(sources.f_d, self.system.GetInputPort("f_d"))
        return {"energy": self.system.GetOutputPort("energy")}

    def configure_simulator(self, simulator) -> None:
        configure_simulator(simulator, self.scenario)

    def nominal_depth(self, force: float) -> float:
        return float(np.sqrt(force / self.scenario.tips.stiffness))  # f = k Δx² at rest, (7)

    def static_normal_forces(self, root_context, q, xo) -> tuple[float, float]:
        return self.system.static_normal_forces(q, xo)

    def set_state(self, root_context, q, v, xo, vo) -> None:
        self.system.set_state(root_context, q, v, xo, vo)


def configure_simulator(simulator, scenario: Scenario):
    """Applies scenario.simulation.simulator (Drake's SimulatorConfig) to `simulator`; its
    integration_scheme "auto" (the default) picks the scheme measured fastest for this backend at
    that accuracy (INTEGRATOR, or INTEGRATOR_TIGHT below TIGHT_ACCURACY). Call it before
    Initialize(). Returns the integrator.
    """
    config = copy.copy(scenario.simulation.simulator)
    if config.integration_scheme == AUTO_SCHEME:
        config.integration_scheme = INTEGRATOR if config.accuracy >= TIGHT_ACCURACY \
            else INTEGRATOR_TIGHT
    ApplySimulatorConfig(config, simulator)
    integrator = simulator.get_mutable_integrator()
    # A diverging run (an unstable model or scenario) then stops with an error instead of
    # crawling at ever smaller steps; correct runs take no step below ~5·10⁻⁶ s.
    integrator.set_requested_minimum_step_size(MIN_STEP)
    integrator.set_throw_on_minimum_step_size_violation(True)
    return integrator
