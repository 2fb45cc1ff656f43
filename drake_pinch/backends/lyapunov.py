"""The Lyapunov function of the paper's stability proof, eq. (32)-(33), as a Drake system.

V = K + f_d |p_t1 - p_t2| + f_d r (1 - cos φ) + Σ_i k Δx_i³ / 3,   φ = φ2 - φ1 - γ_s,
W = -dV/dt = k_v |q̇|² + ξ Σ_i Δẋ_i²   (constant γ_s and f_d),

so V(t) + ∫₀ᵗ W dt = V(0) holds exactly along the rolling model (eq. 1-10). `LyapunovMonitor`
watches a plant and integrates W; it needs the controller's parameters (k_v, f_d, γ_s) and the
tips' (r, k, ξ), which is why it is its own system: the plant reads no controller parameters.

Ports:
    Input  "finger_state" (12): the plant's [q1, q2, q̇1, q̇2].
    Input  "contacts" (14): the plant's contacts (backends.CONTACT_FIELDS per tip): Δx_i.
    Input  "plant_terms" (PLANT_TERMS): what only the plant knows, [K, Δẋ_1, Δẋ_2, residual,
        E_tips]: the kinetic energy K (J, fingers and object), Δẋ_i (m/s, 0 for a tip that does
        not touch), the rolling-constraint residual max_i |A_iᵀẋ| (m/s) and the energy the
        tips' damping has dissipated, E_tips = ∫ ξ Σ Δẋ_i² dt (J, a state of the plant).
    Input  "gamma_s" (1), "f_d" (1): the controller's set-points: connect the controller's
        sources (required: the monitor reads no set-point from the scenario).
    Output "energy" (ENERGY_SIZE), ENERGY_FIELDS:
        [V, W, ∫W dt, residual, V + ∫W dt, kinetic, f_d |p_t1 - p_t2|, f_d r z, b_1 + b_2]
        V of eq. (32) (J), W of eq. (33) (W), ∫₀ᵗ W dt = ∫ k_v |q̇|² dt + E_tips (J), the
        residual, then V's four terms.

State: continuous, [∫ k_v |q̇|² dt] (the controller damping's share of ∫W, which needs k_v);
zero in a new context (reset_integral zeroes it). Its derivative reads only finger_state, so
the monitor costs the plant no extra evaluation per derivative.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ..fingers.chain import tip_kinematics
from ..initial import finger_models
from ..jit import njit
from ..scenario import Scenario
from . import CONTACT_FIELDS, CONTACT_SIZE

ENERGY_FIELDS = ("V", "W", "W_integral", "residual", "V_plus_W_integral", "kinetic", "grip",
                 "orientation", "tips")
ENERGY_SIZE = len(ENERGY_FIELDS)
PLANT_TERMS = ("kinetic", "dxd_1", "dxd_2", "residual", "tips_dissipated")

_DX = (CONTACT_FIELDS.index("dx"), CONTACT_SIZE + CONTACT_FIELDS.index("dx"))


class LyapunovMonitor(LeafSystem):
    """V, W and ∫W dt of eq. (32)-(33) for a two-finger plant (module docstring).

    Args:
        scenario: k_v (controller), r, k and ξ (tips) and the fingers' kinematics are read from
            it; γ_s and f_d come from the input ports.
    """

    def __init__(self, scenario: Scenario):
        super().__init__()
        s = scenario
        self.scenario = s
        self.r = float(s.tips.radius)
        self.k = float(s.tips.stiffness)
        self.xi = float(s.tips.damping)
        self.k_v = float(s.controller.k_v)
        self.fingers = finger_models(s)
        self._bases = tuple(tuple(float(v) for v in f.base) for f in self.fingers)
        self._lengths = tuple(float(v) for v in self.fingers[0].lengths)
        #: The compiled kernels' parameters (energy_kernel): bases, link lengths, r, k, ξ, k_v.
        self.params = np.array([*self._bases[0], *self._bases[1], *self._lengths, self.r,
                                self.k, self.xi, self.k_v])
        self.DeclareContinuousState(1)
        self._finger = self.DeclareVectorInputPort("finger_state", 12)
        self._contacts = self.DeclareVectorInputPort("contacts", 2 * CONTACT_SIZE)
        self._terms = self.DeclareVectorInputPort("plant_terms", len(PLANT_TERMS))
        self._gamma = self.DeclareVectorInputPort("gamma_s", 1)
        self._fd = self.DeclareVectorInputPort("f_d", 1)
        self.DeclareVectorOutputPort("energy", ENERGY_SIZE, self._calc_energy)

    def DoCalcTimeDerivatives(self, context, derivatives):
        derivatives.get_mutable_vector().SetAtIndex(
            0, damping_power(self._finger.Eval(context), self.k_v))

    def gamma_s(self, context) -> float:
        return float(self._gamma.Eval(context)[0])

    def f_d_of(self, context) -> float:
        return float(self._fd.Eval(context)[0])

    def energy(self, finger_state, contacts, terms, damping_integral: float, gamma_s: float,
               f_d: float) -> np.ndarray:
        """The "energy" output for given inputs and state ∫ k_v |q̇|² dt (see ENERGY_FIELDS)."""
        out = np.zeros(ENERGY_SIZE)
        energy_kernel(np.asarray(finger_state, dtype=float), float(contacts[_DX[0]]),
                      float(contacts[_DX[1]]), np.asarray(terms, dtype=float),
                      float(damping_integral), float(gamma_s), float(f_d), self.params, out)
        return out

    def _calc_energy(self, context, output: BasicVector):
        output.SetFromVector(self.energy(
            self._finger.Eval(context), self._contacts.Eval(context), self._terms.Eval(context),
            context.get_continuous_state_vector()[0], self.gamma_s(context),
            self.f_d_of(context)))

    def reset_integral(self, root_context) -> None:
        """Zeroes ∫ k_v |q̇|² dt (the monitor's state) in a root context (the plant's set_state
        zeroes its E_tips)."""
        self.GetMyMutableContextFromRoot(root_context).SetContinuousState([0.0])


@njit
def damping_power(finger_state, k_v):
    """k_v |q̇|² (W) at finger_state [q1, q2, q̇1, q̇2] (12): the derivative of the monitor's
    state, the controller damping's share of W."""
    w = 0.0
    for j in range(6, 12):
        w += finger_state[j] * finger_state[j]
    return k_v * w


@njit
def energy_kernel(finger_state, dx1, dx2, terms, damping_integral, gamma_s, f_d, Q, out):
    """Writes the "energy" output (ENERGY_FIELDS) into out for finger_state (12), the tips'
    deformations Δx_i (m; ≤ 0: not touching), the plant's terms (PLANT_TERMS), the state
    ∫ k_v |q̇|² dt, γ_s and f_d, with Q = LyapunovMonitor.params."""
    x = finger_state
    kin, dxd1, dxd2, resid, tips_dissipated = terms[0], terms[1], terms[2], terms[3], terms[4]
    r, k, xi, k_v = Q[7], Q[8], Q[9], Q[10]
    W_integral = damping_integral + tips_dissipated
    p1x, p1y = tip_kinematics(x[0], x[1], x[2], Q[0], Q[1], Q[4], Q[5], Q[6])[:2]
    p2x, p2y = tip_kinematics(x[3], x[4], x[5], Q[2], Q[3], Q[4], Q[5], Q[6])[:2]
    grip = f_d * math.hypot(p2x - p1x, p2y - p1y)
    phi = (x[3] + x[4] + x[5]) - (x[0] + x[1] + x[2])  # φ2 - φ1
    orient = f_d * r * (1.0 - math.cos(phi - gamma_s))
    tips = 0.0
    if dx1 > 0.0:  # Δx_i ≤ 0: the tip does not touch
        tips += k * dx1 ** 3 / 3.0
    if dx2 > 0.0:
        tips += k * dx2 ** 3 / 3.0
    V = kin + grip + orient + tips
    W = damping_power(x, k_v) + xi * dxd1 * dxd1 + xi * dxd2 * dxd2
    out[0], out[1], out[2], out[3], out[4] = V, W, W_integral, resid, V + W_integral
    out[5], out[6], out[7], out[8] = kin, grip, orient, tips
