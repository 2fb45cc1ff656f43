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
exactly; backends.lyapunov.LyapunovMonitor watches it (RollingBackend.add_observers adds it).
A tip whose centre leaves the object's r-neighbourhood (Δx_i ≤ 0) has neither force nor constraint.

Finger dynamics M_i(q), C_i(q, q̇)q̇ are the closed-form planar-chain expressions of
drake_pinch.fingers.chain; the contact geometry is the profile's FastProfile query. Per derivative
this system does a few hundred float operations and no MultibodyPlant work, in one compiled call
(rolling_kernel, numba; plain Python where numba is missing, see jit.JIT) that writes into the
derivative vector; the output ports read a cache entry filled by the same kernel.

Ports of the system (`RollingPinchPlant`):
    Input  "torque" (6): joint torques [u1; u2] (the controller's full eq. (11), damping included:
        this backend is continuous, so implicit_damping is False).
    Output "finger_state" (12), "object_state" (6), "contacts" (14): layout of
        drake_pinch.backends (λ_i needs the torque input: "contacts" has direct feedthrough).
    Output "energy_terms" (5), lyapunov.PLANT_TERMS: [K, Δẋ_1, Δẋ_2, residual, E_tips], the
        kinetic energy (J), the tips' deformation rates (m/s, 0 where a tip does not touch),
        the constraint residual max_i |A_iᵀ ẋ| (m/s) and E_tips: what only the plant knows of V
        and W.

State: continuous, [x (9), ẋ (9), E_tips (1)], E_tips = ∫ ξ Σ_i Δẋ_i² dt, the energy the tips'
damping has dissipated (J; zeroed by set_state). Integrating it here, inside the derivative the
plant computes anyway, spares the Lyapunov monitor an evaluation of the plant per derivative.

`RollingBackend` (registry name "rolling") adds it to a diagram; its integrators (the scheme
measured fastest, and integration_scheme "fast"'s switches) are drake_pinch.backends.integrators'.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from ..fingers.chain import chain_coefficients, finger_dynamics
from ..scenario import FAST_SCHEME, LSODA_SCHEME, Scenario
from . import CONTACT_SIZE, Backend, PlantPorts, Sources
from .drawing import add_drawing
from .integrators import SchemeSwitch, configure_simulator
from .lyapunov import ENERGY_FIELDS, ENERGY_SIZE, PLANT_TERMS, LyapunovMonitor
from .rolling_model import (  # noqa: F401 (the kernels, also importable from here)
    _CONTACTS,
    _N_X,
    _OUT_SIZE,
    _P_SIZE,
    _TERMS,
    _XDOT,
    BAUMGARTE,
    Contact,
    Evaluation,
    _evaluate_kernel,
    accelerations,
    model_arrays,
    rolling_kernel,
    static_normal_forces,
    tip_contact,
)

__all__ = ["ENERGY_FIELDS", "ENERGY_SIZE", "RollingBackend", "RollingPinchPlant"]


_FINGER_STATE = np.r_[0:6, 9:15]
_OBJECT_STATE = np.r_[6:9, 15:18]


class RollingPinchPlant(LeafSystem):
    """Two soft-tipped fingers rolling on a rigid planar object, eq. (1)-(10).

    See the module docstring for the ports and the state.

    Args:
        scenario: fingers, tips (radius, stiffness k, damping ξ) and object are read from it
            (no controller parameter).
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
        self.L = tuple(float(x) for x in s.fingers.lengths)
        self.bases = (0.0, float(s.fingers.spacing))
        self.mu = chain_coefficients(s.fingers.masses, s.fingers.lengths, s.fingers.inertias)
        P, self._lines, self._arcs, self.profile = model_arrays(s, self.kappa)
        self.m_o = float(s.object.mass)
        self.I_o = float(P[6])
        self._P = P
        self._scratch = np.zeros(_OUT_SIZE - _N_X)  # the derivative's unused ports part

        self.DeclareContinuousState(9, 9, 1)
        self._torque = self.DeclareVectorInputPort("torque", 6)
        # Time is a prerequisite of everything computed from the state although nothing uses
        # it: Drake's error-controlled integrators restore xc after a rejected step through a
        # live reference (no out-of-date notice), together with a time change that does
        # notify. Without the time ticket, finger_state would stay at the rejected trial state
        # and the controller would be evaluated on it (measured with runge_kutta5: NaN blow-up).
        state = {self.time_ticket(), self.xc_ticket()}
        # One kernel call per (state, torque) fills [ẋ | contacts | energy_terms] for the
        # output ports (read at log times); the derivative calls the kernel itself.
        self._eval = self.DeclareCacheEntry(
            "rolling_kernel", ValueProducer(allocate=Value[object](np.zeros(_OUT_SIZE)).Clone,
                                            calc=self._calc_kernel),
            state | {self.input_port_ticket(self._torque.get_index())})
        self.DeclareVectorOutputPort("finger_state", 12, self._calc_finger_state,
                                     prerequisites_of_calc=state)
        self.DeclareVectorOutputPort("object_state", 6, self._calc_object_state,
                                     prerequisites_of_calc=state)
        evaluated = {self._eval.ticket()}
        self.DeclareVectorOutputPort("contacts", 2 * CONTACT_SIZE, self._calc_contacts,
                                     prerequisites_of_calc=evaluated)
        self.DeclareVectorOutputPort("energy_terms", len(PLANT_TERMS), self._calc_energy_terms,
                                     prerequisites_of_calc=evaluated)

    # ------------------------------------------------------------------------------------------
    # The model (Python views of the compiled kernel, for tests and the methods below).
    def _evaluate(self, x) -> Evaluation:
        """Kinematics, contact geometry and normal forces at the state x (18)."""
        fk1, t1, c1, fk2, t2, c2, f1, f2 = _evaluate_kernel(
            np.asarray(x, dtype=float), self._P, self._lines, self._arcs)
        return Evaluation((fk1, fk2), (c1 if t1 else None, c2 if t2 else None), (f1, f2))

    def evaluate_all(self, x, u) -> np.ndarray:
        """[ẋ (19) | contacts (14) | energy_terms (5)] at the state x (19; 18: E_tips = 0) and
        torques u (6)."""
        out = np.zeros(_OUT_SIZE)
        x = np.concatenate([np.asarray(x, dtype=float), [0.0] * (_N_X - len(x))])
        rolling_kernel(x, np.asarray(u, dtype=float), self._P, self._lines, self._arcs,
                       out[_XDOT], out[_XDOT.stop:])
        return out

    # ------------------------------------------------------------------------------------------
    # Drake callbacks.
    def _state(self, context):
        return context.get_continuous_state_vector().CopyToVector()

    def _calc_kernel(self, context, value):
        out = value.get_mutable_value()
        rolling_kernel(self._state(context), self._torque.Eval(context), self._P, self._lines,
                       self._arcs, out[_XDOT], out[_XDOT.stop:])

    def DoCalcTimeDerivatives(self, context, derivatives):
        # The kernel writes into the derivative vector itself (a BasicVector's numpy view).
        rolling_kernel(self._state(context), self._torque.Eval(context), self._P, self._lines,
                       self._arcs, derivatives.get_mutable_vector().get_mutable_value(),
                       self._scratch)

    def _calc_finger_state(self, context, output: BasicVector):
        output.SetFromVector(self._state(context)[_FINGER_STATE])

    def _calc_object_state(self, context, output: BasicVector):
        output.SetFromVector(self._state(context)[_OBJECT_STATE])

    def _calc_contacts(self, context, output: BasicVector):
        output.SetFromVector(self._eval.Eval(context)[_CONTACTS])

    def _calc_energy_terms(self, context, output: BasicVector):
        output.SetFromVector(self._eval.Eval(context)[_TERMS])

    def energy_terms(self, x) -> np.ndarray:
        """[K, Δẋ_1, Δẋ_2, residual, E_tips] (lyapunov.PLANT_TERMS) at the state x (18 or
        19)."""
        return self.evaluate_all(x, np.zeros(6))[_TERMS]

    # ------------------------------------------------------------------------------------------
    # The backend contract.
    def deformations(self, q6, xo3) -> tuple[float, float]:
        """Δx_1, Δx_2 (m, 0 where a tip does not touch) in a pose."""
        x = list(np.concatenate([q6, xo3, np.zeros(9)]).astype(float))
        return tuple(0.0 if c is None else c.dx for c in self._evaluate(x).contacts)

    def static_normal_forces(self, q6, xo3) -> tuple[float, float]:
        """k Δx_i² per tip at rest in a pose (0 for a tip that does not touch). (The
        PlantHandles version also takes the root context first, and ignores it.)"""
        return static_normal_forces(self._P, self._lines, self._arcs, q6, xo3)

    def constraint_rows(self, x) -> np.ndarray:
        """Aᵀ (2×9) at state x (zero row for a tip not in contact); for tests and projection."""
        x = list(x) + [0.0] * (18 - len(x))
        G = np.zeros((2, 9))
        for i, c in enumerate(self._evaluate(x).contacts):
            if c is not None:
                G[i, 3 * i:3 * i + 3] = c.af
                G[i, 6:9] = c.ao
        return G

    def mass_matrix(self, x) -> np.ndarray:
        """M_s (9×9) at state x."""
        Ms = np.zeros((9, 9))
        for i in range(2):
            fk = finger_dynamics(np.asarray(x[3 * i:3 * i + 3], dtype=float), np.zeros(3),
                                 self.bases[i], self.L, self.mu)
            Ms[3 * i:3 * i + 3, 3 * i:3 * i + 3] = np.array(fk.m)
        Ms[6:9, 6:9] = np.diag([self.m_o, self.m_o, self.I_o])
        return Ms

    def set_state(self, root_context, q6, v6, xo3, vo3, project: bool = True) -> None:
        """Sets [q, x_o, q̇, ẋ_o] and zeroes E_tips. With `project` the velocities are projected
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
    """The paper's model, eq. (1)-(10), as one continuous LeafSystem (module docstring), with
    a LyapunovMonitor as its observer."""

    name = "rolling"
    implicit_damping = False  # continuous: the controller's full eq. (11) is applied
    # The paper's model holds Section 4 exactly, so only integration error remains.
    tolerances = {"parallel_deg": 1e-3, "parallel_deg_other": 1e-3, "force_N": 1e-4,
                  "angle_deg": 1e-3, "angle_deg_other": 1e-3, "speed": 1e-3, "dx2": 1e-9}
    # Section 6's cases (drake_pinch.reproduce.section6) run on the compiled kernels under LSODA
    # (scenario.LSODA_SCHEME, the default, stated so that a changed default does not change
    # reproduce; the settle times below were measured with "fast" and agree with lsoda's to the
    # 10 ms settle check, tests/test_lsoda.py): measured (summary.md's "settling time" / "ended
    # at"), every case settles before the 150 s cap: the disk in ~1 s (stops at ~2.4 s),
    # parallel 11-20 s (stops at 21-37 s), half-disk 15-21 s (28-41 s), the transitions (γ_s
    # from 2 s) 23-28 s (42-52 s) and the trapezoid, which converges with τ ≈ 10 s, 43-64 s
    # (70-109 s); 150 s leaves the slowest ~40 % margin (14 of 14 settled; `reproduce
    # --backend both`, 2 workers, quiet 2-core machine: the 28 cases in 91 s, 1 min 59 s with
    # the figures, docs/results.md).
    section6 = {"duration": 150.0, "scheme": LSODA_SCHEME, "style": "--"}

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
        """Adds the LyapunovMonitor (V, W, ∫W dt of eq. 32-33) fed by the plant and the
        controller's sources; returns {"energy": its output}."""
        monitor = builder.AddSystem(LyapunovMonitor(self.scenario))
        monitor.set_name("lyapunov_monitor")
        plant = self.system
        for name in ("finger_state", "contacts"):
            builder.Connect(plant.GetOutputPort(name), monitor.GetInputPort(name))
        builder.Connect(plant.GetOutputPort("energy_terms"), monitor.GetInputPort("plant_terms"))
        builder.Connect(sources.gamma_s, monitor.GetInputPort("gamma_s"))
        builder.Connect(sources.f_d, monitor.GetInputPort("f_d"))
        self.monitor = monitor
        self.sources = sources
        return {"energy": monitor.GetOutputPort("energy")}

    sources = None  # the controller's Sources (add_observers)
    monitor = None  # the LyapunovMonitor (add_observers)

    def compiled_kernels(self) -> bool:
        return self.scenario.simulation.simulator.integration_scheme == LSODA_SCHEME

    def runner(self, meshcat=None, html=None, realtime_rate: float = 0.0,
               extended: bool = False):
        """integration_scheme lsoda: the compiled kernels under LSODA (backends.lsoda), where
        it can run the scenario; otherwise the diagram."""
        if self.scenario.simulation.simulator.integration_scheme == LSODA_SCHEME:
            from .lsoda import lsoda_runner

            return lsoda_runner(self.scenario, meshcat, html, realtime_rate, extended)
        return None

    @property
    def logs_at_steps(self) -> bool:
        """True where the loggers must not publish periodically (integration_scheme "fast":
        a periodic log would cap the implicit scheme's step at the log period); sim.py then
        publishes them at step ends, at least log_period apart."""
        return self.scenario.simulation.simulator.integration_scheme == FAST_SCHEME

    def configure_simulator(self, simulator) -> None:
        configure_simulator(simulator, self.scenario)
        self.scheme_switch = None
        s = self.scenario
        if self.logs_at_steps and not s.digital.sample_period > 0:
            self.scheme_switch = SchemeSwitch(self.system, self.sources, s)

    def nominal_depth(self, force: float) -> float:
        return float(np.sqrt(force / self.scenario.tips.stiffness))  # f = k Δx² at rest, (7)

    def static_normal_forces(self, root_context, q, xo) -> tuple[float, float]:
        return self.system.static_normal_forces(q, xo)

    def set_state(self, root_context, q, v, xo, vo) -> None:
        self.system.set_state(root_context, q, v, xo, vo)
        if self.monitor is not None:
            self.monitor.reset_integral(root_context)
