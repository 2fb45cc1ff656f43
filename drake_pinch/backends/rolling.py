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
exactly; drake_pinch.lyapunov.LyapunovMonitor watches it (RollingBackend.add_observers adds it).
A tip whose centre leaves the object's r-neighbourhood (Δx_i ≤ 0) has neither force nor constraint.

Finger dynamics M_i(q), C_i(q, q̇)q̇ are the closed-form planar-chain expressions of
drake_pinch.chain; the contact geometry is the profile's FastProfile query. Per derivative this
system does a few hundred float operations and no MultibodyPlant work, in one compiled call
(rolling_kernel, numba; plain Python where numba is missing, see chain.JIT) that writes into the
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

`RollingBackend` (registry name "rolling") adds it to a diagram; `configure_simulator(simulator,
scenario)` chooses the integrator measured fastest for it (see INTEGRATOR below).
"""

from __future__ import annotations

import copy

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.analysis import ApplySimulatorConfig, ResetIntegratorFromFlags
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from ..chain import chain_coefficients, finger_dynamics
from ..gamma import gamma_at
from ..lyapunov import ENERGY_FIELDS, ENERGY_SIZE, PLANT_TERMS, LyapunovMonitor
from ..scenario import AUTO_SCHEME, FAST_SCHEME, LSODA_SCHEME, Scenario
from . import CONTACT_SIZE, Backend, PlantPorts, Sources
from .drawing import add_drawing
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

__all__ = ["ENERGY_FIELDS", "ENERGY_SIZE", "RollingBackend", "RollingPinchPlant", "SchemeSwitch",
           "configure_simulator"]

#: Integration schemes set by configure_simulator. Measured on the default scenario (5 s, both
#: objects): at accuracy 1e-6..1e-8 bogacki_shampine3 is the fastest (the step is bounded by the
#: stiff joint damping, k_v/λmin(M) ≈ 3·10³ 1/s, more than by accuracy, and it costs three
#: derivatives a step); at 1e-10 runge_kutta5 is (fewer steps). Remeasured with the compiled
#: kernels (parallel, γ_s = 0°, 20 s, accuracy 1e-8): bogacki_shampine3 156k derivatives,
#: runge_kutta5 181k (fewer in the first 0.5 s, where accuracy bounds the step; more once
#: settled, where stability does: ~1.4k vs ~1.05k steps/s); the 1 ms log period costs ~10 %.
#: The implicit schemes, whose Jacobian Drake takes by finite differences of the whole diagram,
#: need far more derivatives (first 0.2 s: radau3 73k, implicit_euler 950k,
#: velocity_implicit_euler 900k, against 10.6k for bogacki_shampine3).
INTEGRATOR = "bogacki_shampine3"
INTEGRATOR_TIGHT = "runge_kutta5"  # for accuracy < TIGHT_ACCURACY
TIGHT_ACCURACY = 1e-9
#: An accuracy for sweeps (simulation.simulator.accuracy): measured at 8 s on the parallel and
#: half-disk presets (γ_s = 90°), the final joint angles stay within 7e-6° and the equilibrium
#: report's residuals (°, N) within 2e-6 of those at 1e-10, for 1.5-1.7x less CPU than the
#: default 1e-8 (the stiff damping mode, not accuracy, bounds the step once the grasp settles).
SWEEP_ACCURACY = 1e-6
#: Largest step (s), the default simulation.simulator.max_step_size (drake_pinch.scenario);
#: the stiff modes keep the actual step below ~1 ms anyway.
MAX_STEP = 0.01
#: Smallest step (s) before a run counts as diverged (measured smallest: 5.5·10⁻⁶ s, the first).
MIN_STEP = 1e-10
#: integration_scheme "fast" (scenario.FAST_SCHEME; SchemeSwitch): INTEGRATOR while the grasp
#: moves, then IMPLICIT_SCHEME with steps up to IMPLICIT_MAX_STEP at IMPLICIT_ACCURACY_FACTOR ×
#: the scenario's accuracy once it is slow (SchemeSwitch.slow), and back.
IMPLICIT_SCHEME = "radau3"
IMPLICIT_MAX_STEP = 0.1
#: IMPLICIT_ACCURACY_FACTOR measured on the trapezoid run to its settled pose (the most
#: sensitive case: its pose along the equilibrium manifold remembers the whole creep), against
#: "auto" (itself within 1.4e-6° of accuracy 1e-10 at γ_s = 90°): factor 1: 1.5e-4° (γ_s = 90°),
#: 1.3e-5° (45°), 86k/88k derivatives; 0.3: 1.4e-5°, 7.7e-6°, 107k/119k; 0.1: 9.4e-7°, 9.7e-6°,
#: 148k/153k (auto: 561k/616k). The relations of the report agree to < 1e-7 at all three.
IMPLICIT_ACCURACY_FACTOR = 0.3
#: "Slow" (SchemeSwitch.slow): no joint and not the object turns faster than SLOW_SPEED (rad/s);
#: over one step of IMPLICIT_MAX_STEP no tip's deformation changes by more than SLOW_DEFORMATION
#: of itself, and neither γ_s nor f_d changes by more than SLOW_COMMAND (relative for f_d), as
#: seen and, for γ_s, within the scenario's schedule over the next COMMAND_LOOKAHEAD.
#: SLOW_SPEED measured at accuracy 1e-8 (derivatives of the whole run): parallel γ_s = 0°, 20 s:
#: 1 rad/s switches at 1.29 s, 52.9k; 0.5 rad/s at 1.79 s, 52.1k; 2 at 0.26 s, 65.1k (radau3
#: in the late transient costs more than the explicit scheme); to settled: trapezoid at 45°
#: 88k (1 rad/s) against 93k (5 rad/s), half-disk transition 74k against 92k.
SLOW_SPEED = 1.0
SLOW_DEFORMATION = 0.1
SLOW_COMMAND = 1e-6
COMMAND_LOOKAHEAD = IMPLICIT_MAX_STEP  # one implicit step: the next one cannot pass it
#: Slow for this long (s) before the implicit scheme takes over; back at HYSTERESIS × the bounds.
SLOW_HOLD = 0.05
HYSTERESIS = 2.0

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
    # The model (Python views of the compiled kernel, for tests and the helpers below).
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
    # Helpers for the backend contract.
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

    def compiled_kernels(self) -> bool:
        return self.scenario.simulation.simulator.integration_scheme == LSODA_SCHEME

    def runner(self, meshcat=None, html=None, realtime_rate: float = 0.0):
        """integration_scheme lsoda: the compiled kernels under LSODA (backends.lsoda), where
        it can run the scenario; otherwise the diagram."""
        if self.scenario.simulation.simulator.integration_scheme == LSODA_SCHEME:
            from .lsoda import lsoda_runner

            return lsoda_runner(self.scenario, meshcat, html, realtime_rate)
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
        if getattr(self, "monitor", None) is not None:
            self.monitor.reset_integral(root_context)


def configure_simulator(simulator, scenario: Scenario):
    """Applies scenario.simulation.simulator (Drake's SimulatorConfig) to `simulator`; its
    integration_scheme "auto" (the default) picks the scheme measured fastest for this backend at
    that accuracy (INTEGRATOR, or INTEGRATOR_TIGHT below TIGHT_ACCURACY). Call it before
    Initialize(). Returns the integrator.
    """
    config = copy.copy(scenario.simulation.simulator)
    # "fast" starts explicit; "lsoda" is not a diagram's scheme: its diagram runs "auto"
    if config.integration_scheme in (AUTO_SCHEME, FAST_SCHEME, LSODA_SCHEME):
        config.integration_scheme = INTEGRATOR if config.accuracy >= TIGHT_ACCURACY \
            else INTEGRATOR_TIGHT
    ApplySimulatorConfig(config, simulator)
    return _guard(simulator.get_mutable_integrator())


def _guard(integrator):
    # A diverging run (an unstable model or scenario) then stops with an error instead of
    # crawling at ever smaller steps; correct runs take no step below ~5·10⁻⁶ s.
    integrator.set_requested_minimum_step_size(MIN_STEP)
    integrator.set_throw_on_minimum_step_size_violation(True)
    return integrator


class SchemeSwitch:
    """The integrator switches of integration_scheme "fast" (scenario.FAST_SCHEME).

    Measured (docs/results.md, "rolling: levers"): the 1 ms periodic log capped every step at
    1 ms whatever the scheme; without it, radau3 once slow takes ~9x fewer derivatives than
    bogacki_shampine3 on a run to its settled equilibrium (at accuracy 1e-8, max step 0.1 s:
    93k derivatives on the trapezoid at 45° against 111k at 0.05 s and 144k at 0.02 s;
    accuracy 1e-8 keeps its settled pose within 2e-5° of "auto", 1e-7 and 1e-6 leave it
    5e-4° and 0.016° apart along the equilibrium manifold; IMPLICIT_ACCURACY_FACTOR). The
    explicit scheme of "auto" (INTEGRATOR) is the fastest while the grasp moves: in the first
    ~0.2 s accuracy bounds its step, and radau3, whose Jacobian Drake takes by finite
    differences of the whole diagram, needs ~7x its derivatives there (INTEGRATOR). Once the
    motion is slow, stability bounds the explicit step (the joint-damping mode, ~3·10³ 1/s:
    ~1.4k steps/s) while an implicit scheme steps at its maximum. So: explicit until the grasp
    has been slow (``slow``) for SLOW_HOLD, then IMPLICIT_SCHEME up to IMPLICIT_MAX_STEP; back
    to explicit as soon as it no longer is slow at HYSTERESIS × the bounds, or γ_s of the
    scenario's schedule will change within COMMAND_LOOKAHEAD (the paper's transition at 2 s
    then runs explicit, from one implicit step before it until it is slow again).

    The bounds are per step of IMPLICIT_MAX_STEP, so that nothing can change much between two
    checks of the run's monitor (sim._Monitor, which checks at every step, i.e. every
    IMPLICIT_MAX_STEP at most once implicit, instead of every 1 ms): while implicit, each tip's
    deformation Δx_i changes by at most HYSTERESIS × SLOW_DEFORMATION = 20 % of itself over a
    step at the rate of the step's end, so a tip cannot lose its face between two checks
    without first deforming fast at a check, which switches back to the explicit scheme (steps
    ≤ ~1 ms, checks every 1 ms); only a change of inputs the switch does not watch (a
    disturbance system added with build_diagram's extend) could, and such runs should use
    "auto". A loss is timed to the check that saw it: one implicit step late at most.

    ``due(root_context, t)`` (called by the run's monitor at its checks) says whether to switch;
    ``apply(simulator)`` then replaces the integrator between two AdvanceTo calls (Drake
    re-initializes the simulator at the next AdvanceTo: the diagram has no initialization events
    but the Meshcat one, so nothing else happens; a digital loop has some, and its sample events
    cap the step anyway: the backend does not switch then).
    """

    def __init__(self, plant: RollingPinchPlant, sources: Sources, scenario: Scenario):
        self.plant, self.sources, self.scenario = plant, sources, scenario
        config = scenario.simulation.simulator
        self.explicit = INTEGRATOR if config.accuracy >= TIGHT_ACCURACY else INTEGRATOR_TIGHT
        self.explicit_config = (config.max_step_size, config.accuracy)
        self.implicit_config = (IMPLICIT_MAX_STEP, IMPLICIT_ACCURACY_FACTOR * config.accuracy)
        self.implicit = False
        self.slow_since = None
        self.last = None  # (t, γ_s, f_d) at the previous call
        self.switches: list[tuple[float, str, int]] = []  # (t, scheme taken, derivatives before)
        self.derivatives = self.steps = 0  # of the integrators already replaced

    def _read(self, port, root_context):
        return port.Eval(port.get_system().GetMyContextFromRoot(root_context))

    def slow(self, root_context, t: float, factor: float = 1.0) -> bool:
        """Whether the grasp is slow at `factor` × the bounds (module constants SLOW_*)."""
        plant = self.plant
        pc = plant.GetMyContextFromRoot(root_context)
        x = pc.get_continuous_state_vector().CopyToVector()
        h = IMPLICIT_MAX_STEP
        command = [float(self._read(self.sources.gamma_s, root_context)[0]),
                   float(self._read(self.sources.f_d, root_context)[0])]
        last, self.last = self.last, (t, *command)
        if np.max(np.abs(x[np.r_[9:15, 17]])) > factor * SLOW_SPEED:
            return False
        out = plant._eval.Eval(pc)
        contacts, terms = out[_CONTACTS], out[_TERMS]
        for i in range(2):
            dx = contacts[CONTACT_SIZE * i + 6]
            if dx > 0 and abs(terms[1 + i]) * h > factor * SLOW_DEFORMATION * dx:
                return False
        g = self.scenario.controller.gamma
        if abs(gamma_at(g, t + COMMAND_LOOKAHEAD) - gamma_at(g, t)) > factor * SLOW_COMMAND:
            return False
        if last is None or t <= last[0]:
            return True
        rate = h / (t - last[0])
        return (abs(command[0] - last[1]) * rate <= factor * SLOW_COMMAND
                and abs(command[1] - last[2]) * rate <= factor * SLOW_COMMAND * abs(last[2]))

    def due(self, root_context, t: float) -> bool:
        if self.implicit:
            return not self.slow(root_context, t, HYSTERESIS)
        if not self.slow(root_context, t):
            self.slow_since = None
            return False
        self.slow_since = t if self.slow_since is None else self.slow_since
        return t - self.slow_since >= SLOW_HOLD

    def apply(self, simulator) -> None:
        """Replaces the integrator: explicit <-> implicit (call between AdvanceTo calls)."""
        old = simulator.get_integrator()
        self.derivatives += old.get_num_derivative_evaluations()
        self.steps += old.get_num_steps_taken()
        self.implicit = not self.implicit
        self.slow_since = None
        scheme = IMPLICIT_SCHEME if self.implicit else self.explicit
        max_step, accuracy = self.implicit_config if self.implicit else self.explicit_config
        ResetIntegratorFromFlags(simulator, scheme, max_step)
        integrator = _guard(simulator.get_mutable_integrator())
        integrator.set_target_accuracy(accuracy)
        self.switches.append((simulator.get_context().get_time(), scheme, self.derivatives))

    def counts(self, simulator) -> tuple[int, int]:
        """(derivatives, steps) of the run so far, over every integrator it used."""
        it = simulator.get_integrator()
        return (self.derivatives + it.get_num_derivative_evaluations(),
                self.steps + it.get_num_steps_taken())
