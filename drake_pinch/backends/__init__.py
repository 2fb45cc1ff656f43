"""Plant backends: one class per plant, found by name in a registry.

A backend adds the fingers and the object to a DiagramBuilder and exports the same ports
(:class:`PlantPorts`), so the controller, loggers, metrics, plots and Meshcat never know which one
runs. Everything that differs between plants lives in its :class:`Backend` subclass: how it builds
itself, how its Simulator is configured (an integrator, or a discrete step), how deep a tip sits
for a given force at rest, how the controller's damping term is applied, and the tolerances of its
equilibrium report. ``sim.py``, ``cli.py``, ``view.py`` and ``visualize.py`` name no backend.

Port contract (all vectors, SI units, frame {P}):
    finger_state (12): [q11, q12, q13, q21, q22, q23, q̇11, ..., q̇23], the joints the
        controller drives (for a 3-D hand: the planar flexion joints).
    object_state (6):  [x_o, y_o, θ_o, ẋ_o, ẏ_o, θ̇_o] (object COM and angle in the grasp plane)
    contacts (14):     per tip i = 1, 2, CONTACT_FIELDS (7 numbers), tip 1 first
    torque input (6):  joint torques [u1; u2] for the joints of finger_state
    gaps (2), optional: [Δx_1, Δx_2], the contacts' "dx" fields alone (a cheap loss check)

A 3-D plant (``prototype``) exports the planar ports as projections onto the grasp plane {P}
(the Section 4 metrics then apply in that plane), plus optional 3-D ports (None elsewhere):
    contacts_3d (18):   per tip [c (3), n (3), F (3)] in the world frame {W}: the contact
        surface's centroid, the object's inward unit normal nearest the tip centre, and the
        contact force on the object (c and F NaN / 0 out of contact), tip 1 first
    object_pose_3d (13): [p_WCm (3), quaternion R_WO (w, x, y, z), ω_WO (3), v_WCm (3)]: the
        object's COM, orientation, angular and COM velocity in {W}
    held_joints (4):    [q1 of finger 1, q1 of finger 2, q̇1, q̇1]: the joints held by the
        plant's own PD (not driven by the controller)
    plane_pose:         X_WP, a RigidTransform (not a port): the grasp plane {P} in {W}

Adding a plant: write ``backends/<name>.py`` with a Backend subclass and add one line to
``_REGISTRY`` below (or call :func:`register_backend` from your own code); where it reads
scenario fields of its own (``tips.*`` of its contact model), a :class:`BackendConfig` beside it
checks them, registered in ``_CONFIGS``.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

# One contact sample per tip: normal force f_i (N, ≥ 0, along n_i on the object), tangential
# force λ_i (N, along t_i = R(90°) n_i on the object), contact point c_i (m), inward object
# normal n_i (unit), tip deformation Δx_i (m, undeformed-sphere penetration).
CONTACT_FIELDS = ("f", "lambda", "cx", "cy", "nx", "ny", "dx")
CONTACT_SIZE = len(CONTACT_FIELDS)
# The contact_cone port, per tip (2 x CONE_SIZE): the friction cone of the 3-D contact force F
# on the object with its inward normal n: f_n = F.n (N), |f_t| = |F - f_n n| (N, the whole
# tangential force: the in-plane part of the contacts port and the out-of-plane friction that
# carries the object's weight), f_t,z = f_t.z_P (N, the out-of-plane part along {P}'s normal),
# margin = |f_t| / (mu f_n) (1: on the cone), slip = 1 when margin >= SLIP_MARGIN (NaN where
# the tip does not touch).
CONE_FIELDS = ("f_n", "f_t", "f_t_z", "margin", "slip")
CONE_SIZE = len(CONE_FIELDS)
# SAP's regularised friction keeps each point of a hydroelastic patch inside its cone while it
# sticks and puts it on the cone while it slides; the patch's total force reaches the cone only
# when the whole patch slides (partial slip stays inside it). Within 1 % of the edge counts as
# slipping.
SLIP_MARGIN = 0.99


@dataclass
class PlantPorts:
    """The ports a backend exports (layout in the module docstring).

    Attributes:
        torque_input: the six joint torques to apply.
        finger_state, object_state, contacts: output ports.
        scene_graph: the SceneGraph holding the bodies' geometry (drawn by Meshcat), or None.
        plant: the simulated MultibodyPlant, where the backend is one (its contact results feed
            Drake's ContactVisualizer), else None.
        contacts_3d, object_pose_3d, held_joints: 3-D output ports (module docstring), or
            None for a planar plant.
        plane_pose: X_WP (pydrake RigidTransform) for a 3-D plant, None for a planar one
            (whose {P} is the world frame).
        gaps: optional output port (2): Δx_i per tip, the same numbers as the "dx" fields of
            contacts, computed without the rest of the contact sample; the run's grasp-loss
            check (sim.py) reads it at every plant step where the backend has one (else it
            reads contacts). Export it where contacts costs more than the geometry.
        contact_cone: optional output port (10) of a 3-D plant: per tip f_n, |f_t|, f_t.z_P,
            |f_t| / (mu f_n) and a slip flag (CONE_FIELDS);
            logged into Result.extras and drawn by the Meshcat view (visualize.ConeGauges).
    """

    torque_input: object
    finger_state: object
    object_state: object
    contacts: object
    scene_graph: object = None
    plant: object = None
    contacts_3d: object = None
    object_pose_3d: object = None
    held_joints: object = None
    plane_pose: object = None
    gaps: object = None
    contact_cone: object = None


@dataclass
class Sources:
    """The controller's set-points, as output ports of the diagram being built.

    Attributes:
        gamma_s: γ_s (rad), 1-vector.
        f_d: f_d (N), 1-vector.
    """

    gamma_s: object
    f_d: object

    def __post_init__(self):
        self._ahead = None  # a context to evaluate γ_s ahead in (gamma_ahead)

    def gamma_ahead(self, root_context, horizon: float, t: float | None = None) -> float:
        """|γ_s(t + horizon) - γ_s(t)| (rad), t the time of the diagram's `root_context` (or
        the given t), as the γ_s source gives it: evaluated on a copy of the context (state,
        parameters) at those two times. A source without inputs (a TrajectorySource, a
        ConstantVectorSource, a Sine) copies its own context only; one with inputs copies the
        whole diagram's, so what feeds it and depends on time (a Sine into an Adder) gives its
        future, and what has state (the plant, for a γ_s computed from the grasp) holds it:
        such a source's future is the one its inputs give at the current state."""
        system = self.gamma_s.get_system()
        own = system.GetMyContextFromRoot(root_context)
        if system.num_input_ports() == 0:
            if self._ahead is None:
                self._ahead = system.CreateDefaultContext()
            self._ahead.SetTimeStateAndParametersFrom(own)
            ahead = self._ahead
        else:
            if self._ahead is None:
                self._ahead = root_context.Clone()
            else:
                self._ahead.SetTimeStateAndParametersFrom(root_context)
            ahead = system.GetMyContextFromRoot(self._ahead)
        t = own.get_time() if t is None else float(t)
        values = []
        for when in (t, t + horizon):
            self._ahead.SetTime(when)  # a root context (the subsystem's own, or the copy)
            values.append(float(self.gamma_s.Eval(ahead)[0]))
        return abs(values[1] - values[0])


class Backend(ABC):
    """One plant model. Construct it with a validated Scenario, then call :meth:`add_to` once.

    Class attributes:
        name: the registry name (``simulation.backend`` in a scenario).
        implicit_damping: True when the plant integrates the controller's -k_v q̇ itself; the
            controller's ``torque_without_damping`` output then feeds ``torque_input``.
        tolerances: the equilibrium report's tolerances (drake_pinch.metrics): parallel_deg,
            parallel_deg_other (non-parallel faces), force_N, angle_deg, angle_deg_other,
            speed (rad/s), dx2 (m², eq. 24; None to leave that relation out).
    """

    name: ClassVar[str]
    implicit_damping: ClassVar[bool]
    tolerances: ClassVar[dict]

    #: True where the diagram's loggers must publish at step ends (sim.py's step hook), not
    #: periodically (the rolling backend's integration_scheme fast). A backend may make it a
    #: property of its scenario.
    logs_at_steps: ClassVar[bool] = False
    #: The integrator switches of a run (backends.integrators.SchemeSwitch, set by
    #: configure_simulator), None where there are none.
    scheme_switch = None
    #: The window (s) of the report's rest statistic on this plant (drake_pinch.settle,
    #: rest_window): 0, the instantaneous joint speed, where the plant's joint speeds are
    #: smooth; > 0 where they jitter (a discrete plant under gravity).
    rest_window: ClassVar[float] = 0.0
    #: How Section 6's reproduction (drake_pinch.reproduce.section6) runs this plant: None
    #: where it is not one of Section 6's planar plants; else {"duration": each case's cap (s),
    #: "scheme": the simulation.simulator.integration_scheme its cases run (None: the
    #: scenario's), "style": its matplotlib line style in the figures
    #: (drake_pinch.figures.section6)}.
    section6: ClassVar[dict | None] = None

    def __init__(self, scenario):
        self.scenario = scenario
        self.ports: PlantPorts | None = None

    def runner(self, meshcat=None, html=None, realtime_rate: float = 0.0,
               extended: bool = False):
        """What sim.simulate runs the scenario with, for its arguments: None (the default) for
        the Drake diagram (sim.run_diagram), or a function run(scenario, meshcat=, progress=,
        realtime_rate=, html=, stats=, observer=) -> Result with simulate's contract (a
        backend's own harness for the scenarios it can run, e.g. the rolling backend's lsoda).
        `extended`: the run adds systems to the diagram or brings its own γ_s / f_d sources,
        which only the diagram hosts."""
        return None

    def compiled_kernels(self) -> bool:
        """True where the scenario's plant runs on compiled kernels outside the Drake diagram
        (the rolling backend under integration_scheme lsoda): the stand-in hand then steps
        those kernels itself (drake_pinch.hardware.kernel_plant)."""
        return False

    @classmethod
    def start_for_gamma(cls, scenario, gamma0_deg: float) -> dict:
        """Where a run of `scenario` asked for γ_s(0) = gamma0_deg (run/view --gamma-deg,
        --transition) starts, as scenario_variant changes: {} (the scenario's own start) by
        default; a plant whose cases move their start with γ_s(0) says how."""
        return {}

    @abstractmethod
    def add_to(self, builder) -> PlantPorts:
        """Adds the plant to `builder`; returns (and keeps in self.ports) its ports."""

    def add_observers(self, builder, sources: Sources) -> dict:
        """Adds systems that watch the plant (after the controller's sources exist); returns
        {name: output port} of extra time series to log (Result field of the same name)."""
        return {}

    def configure_simulator(self, simulator) -> None:  # noqa: B027 (optional hook)
        """Sets the integrator (continuous plants); call before Initialize(). Default: none."""

    def log_period(self, requested: float) -> float:
        """The logging period actually used for a requested one (s): a discrete plant logs
        at least one plant step apart (its state is held between steps; a finer log would only
        repeat it). The run's checks do not depend on it (sim.CHECK_PERIOD)."""
        return requested

    @abstractmethod
    def nominal_depth(self, force: float) -> float:
        """A first guess of the tip deformation Δx (m) that presses with `force` (N) at rest."""

    @abstractmethod
    def static_normal_forces(self, root_context, q: np.ndarray, xo: np.ndarray
                             ) -> tuple[float, float]:
        """Each tip's normal force at rest in pose (q (6), x_o (3)), as this backend's contact
        model gives it (the initial-state solver iterates on it); may leave the pose set."""

    @abstractmethod
    def set_state(self, root_context, q, v, xo, vo) -> None:
        """Sets q (6), q̇ (6), object pose x_o (3) and velocity (3) in the root context."""


class BackendConfig:
    """What one plant asks of a scenario: the checks of the fields only it reads (``tips.*``
    of its contact model, the 3-D hand), and its cost estimate for the bounds of
    drake_pinch.validation. Registered beside the Backend (``_CONFIGS``); its module stays
    light to import, since every scenario load runs it. Class methods only; raise
    drake_pinch.schema.ScenarioError naming the field.

    Class attributes:
        three_d: the plant takes the 3-D objects (schema.SHAPES_3D) and the ``hand`` section.
        tip_models: the values of ``tips.model`` it builds.
        discrete: its state advances in ``simulation.plant.time_step`` steps (else its steps
            are error-controlled: see :meth:`plant_steps`).
    """

    three_d: ClassVar[bool] = False
    tip_models: ClassVar[tuple[str, ...]] = ("hydroelastic",)
    discrete: ClassVar[bool] = True

    @classmethod
    def check(cls, scenario) -> None:
        """Checks the fields this plant alone reads (after the checks every plant shares)."""

    @classmethod
    def plant_steps(cls, scenario) -> tuple[float, str]:
        """(a lower bound on the run's plant steps, how it was computed, for the message)."""
        m = scenario.simulation
        return (m.duration / m.plant.time_step,
                "simulation.duration / simulation.plant.time_step")

    @classmethod
    def logged_period(cls, scenario) -> float:
        """The period (s) the run logs at: a discrete plant at least one step apart."""
        m = scenario.simulation
        return max(m.log_period, m.plant.time_step) if cls.discrete else m.log_period

    @classmethod
    def check_cost(cls, scenario, hint: str) -> None:
        """Refuses what makes this plant's run absurdly costly beyond its steps and samples
        (`hint` ends the message: how to force it)."""


# name -> "module:Class", imported on first use (pydrake-heavy modules load lazily).
_REGISTRY: dict[str, str] = {
    "hydroelastic": "drake_pinch.backends.hydroelastic:HydroelasticBackend",
    "rolling": "drake_pinch.backends.rolling:RollingBackend",
    "prototype": "drake_pinch.backends.prototype:PrototypeBackend",
}
# name -> "module:Class" of its BackendConfig (light modules: validation builds no plant).
_CONFIGS: dict[str, str] = {
    "hydroelastic": "drake_pinch.backends.hydroelastic_config:HydroelasticConfig",
    "rolling": "drake_pinch.backends.rolling_config:RollingConfig",
    "prototype": "drake_pinch.backends.prototype_config:PrototypeConfig",
}
#: simulation.backend when a scenario leaves it out.
DEFAULT_BACKEND = "hydroelastic"


#: The planar plants of Section 6 (drake_pinch.reproduce.section6, "both"), the paper's own
#: model last; how each runs there is its class's ``section6``.
SECTION6_BACKENDS = ("hydroelastic", "rolling")


def backend_names() -> tuple[str, ...]:
    return tuple(_REGISTRY)


def register_backend(name: str, target: str, config: str | None = None) -> None:
    """Registers a Backend subclass by "module:Class" (for plants outside this package), and
    optionally its BackendConfig by "module:Class" (default: BackendConfig, no own fields)."""
    _REGISTRY[name] = target
    if config is not None:
        _CONFIGS[name] = config


def _load(target: str):
    module, cls = target.split(":")
    return getattr(importlib.import_module(module), cls)


def backend_class(name: str) -> type[Backend]:
    if name not in _REGISTRY:
        raise KeyError(f"unknown backend '{name}'; allowed: {', '.join(_REGISTRY)}")
    return _load(_REGISTRY[name])


def backend_config(name: str) -> type[BackendConfig]:
    """The BackendConfig of a registered backend (BackendConfig where it registered none)."""
    if name not in _REGISTRY:
        raise KeyError(f"unknown backend '{name}'; allowed: {', '.join(_REGISTRY)}")
    return _load(_CONFIGS[name]) if name in _CONFIGS else BackendConfig


def make_backend(scenario) -> Backend:
    """The backend named by scenario.simulation.backend, constructed for that scenario."""
    return backend_class(scenario.simulation.backend)(scenario)
