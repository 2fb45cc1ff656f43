"""The integrator policy of the rolling backend: which Drake integrator runs the diagram
(``configure_simulator``: the scheme measured fastest for the scenario's accuracy) and, for
integration_scheme "fast" (scenario.FAST_SCHEME), when to switch between an explicit and an
implicit scheme during the run (``SchemeSwitch``).

The switch reads the grasp from the plant's state and its kernel's cache, and the command from
the controller's source ports (backends.Sources: γ_s and f_d as they are, and γ_s ahead by
previewing its source), never from the scenario's schedule: a run with its own γ_s or f_d
source switches on what that source gives.
"""

from __future__ import annotations

import copy

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, ResetIntegratorFromFlags

from ..scenario import AUTO_SCHEME, FAST_SCHEME, LSODA_SCHEME, Scenario
from . import CONTACT_SIZE, Sources
from .rolling_model import _CONTACTS, _TERMS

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
#: seen and, for γ_s, as its source gives it over the next COMMAND_LOOKAHEAD.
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
    to explicit as soon as it no longer is slow at HYSTERESIS × the bounds, or the γ_s source
    will change within COMMAND_LOOKAHEAD (Sources.gamma_ahead) (the paper's transition at 2 s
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

    def __init__(self, plant, sources: Sources, scenario: Scenario):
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
        if self.sources.gamma_ahead(root_context, COMMAND_LOOKAHEAD) > factor * SLOW_COMMAND:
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
