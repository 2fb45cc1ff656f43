"""The scenario's typed schema: every number a run depends on, as dataclasses that Drake's typed
YAML (``pydrake.common.yaml.yaml_load_typed``) loads and ``yaml_dump_typed`` writes.

A scenario file holds any subset of the fields below; the rest take the paper's values
(Section 6, Tables I-II) or the defaults measured in docs/design.md. Angles a person types end in
``_deg``; everything else is SI. Loading and layering: drake_pinch.scenario; the checks:
drake_pinch.validation; the fields a plant alone reads are checked by that plant's config
(drake_pinch.backends).
"""

import dataclasses
from dataclasses import dataclass, field

from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig

from .backends import DEFAULT_BACKEND

SHAPES = ("parallel", "trapezoid", "halfdisk", "disk", "polygon")
# 3-D objects of Section 7 (for the 3-D hand only): a cube of side `side`, a sphere of
# `radius`, a convex user mesh (`mesh`, a Wavefront .obj in metres).
SHAPES_3D = ("cube", "sphere", "mesh")
SHAPES = SHAPES + SHAPES_3D
GAMMA_KINDS = ("constant", "transition")


class ScenarioError(ValueError):
    """A scenario that cannot run; the message names the field and what is allowed."""


@dataclass
class Fingers:
    """The two identical 3-R fingers of Table I (finger 1 at x = 0, finger 2 at x = spacing)."""

    masses: list[float] = field(default_factory=lambda: [0.045, 0.03, 0.015])  # kg
    lengths: list[float] = field(default_factory=lambda: [0.04, 0.03, 0.02])  # m
    inertias: list[float] = field(default_factory=lambda: [6e-6, 4e-6, 2e-6])  # central I_z, kg m²
    spacing: float = 0.02  # d, m


@dataclass
class Tips:
    """Soft hemispherical tips (one material for both, assumption iv)."""

    radius: float = 0.01  # r, m
    # The MultibodyPlant tips (backends/hydroelastic.py). E = k/π would be the paper's k, but
    # saturates at ~1.7 N (docs/design.md §6).
    hydroelastic_modulus: float = 2.5e5  # Pa
    # m, the tip mesh's edge along the rolling direction (models.tip_mesh_vtk, planar rings):
    # 2 mm holds the law to ~3 % with ~30 % fewer contact polygons than Drake's sphere at 2.5 mm
    resolution_hint: float = 0.002
    relaxation_time: float = 5e-4  # s per geometry; SAP's 0.1 s default over-damps rolling
    friction: float = 1.0  # μ, static = dynamic
    # The paper's own contact law, eq. (7) (backends/rolling.py): f = k Δx² + ξ Δẋ.
    stiffness: float = 5e4  # k, N/m²
    damping: float = 3.0  # ξ, N s/m
    # The 3-D hand only (backends/prototype.py): "hydroelastic" (compliant-hydroelastic
    # spheres, above) or "deformable":
    # Drake's DeformableModel (FEM, linear tetrahedra) fixed to link 3, which has tangential
    # compliance (drake_pinch.backends.prototype; docs/section7.md, "Deformable tips").
    model: str = "hydroelastic"
    fem_youngs_modulus: float = 1e5  # Pa, a soft silicone (Shore ~00-50 to ~10A: 0.05-0.5 MPa)
    fem_poissons_ratio: float = 0.45  # nearly incompressible rubber (< 0.5)
    fem_mass_density: float = 1100.0  # kg/m³, silicone rubber
    fem_stiffness_damping: float = 0.005  # s, Rayleigh stiffness damping (Drake's example 0.05)
    fem_resolution_hint: float = 0.01  # m: 129 vertices on the r = 15 mm sphere
    # Vertices within this fraction of r from the centre are fixed to link 3 (a rigid core;
    # on the 129-vertex mesh: the centre and the shells at 0.25, 0.35 and 0.5 r).
    fem_core_fraction: float = 0.52


@dataclass
class ObjectSpec:
    """The grasped object: a planar convex profile extruded to `thickness` in z."""

    shape: str = "parallel"
    mass: float = 0.04  # kg
    thickness: float = 0.02  # m (z extent)
    width: float = 0.02  # m: parallel width, trapezoid small base
    height: float | None = None  # m: parallel 0.04, trapezoid 0.05 when left out
    radius: float = 0.02  # m: halfdisk, disk
    side_angles_deg: list[float] = field(default_factory=lambda: [15.0, 10.0])  # trapezoid
    vertices: list[list[float]] = field(default_factory=list)  # polygon, CCW, m
    side: float = 0.048  # m: cube (Table V, read as 0.048 m)
    mesh: str = ""  # cube/sphere: unused; mesh: path of a convex .obj (m), COM at its centroid


@dataclass
class Gamma:
    """The desired relative finger orientation γ_s(t).

    constant: γ_s = gamma_deg. transition: γ_s = from_deg before t0, then
    to_deg + (from_deg - to_deg)·exp(-rate (t - t0)) (the paper: 90° → 0°, t0 = 2 s, rate 10/s).
    """

    kind: str = "constant"
    gamma_deg: float = 90.0
    from_deg: float = 90.0
    to_deg: float = 0.0
    t0: float = 2.0  # s
    rate: float = 10.0  # 1/s


@dataclass
class Controller:
    """Eq. (11)-(12)."""

    f_d: float = 4.0  # N
    k_v: float = 0.005  # N m s/rad
    gamma: Gamma = field(default_factory=Gamma)


@dataclass
class Initial:
    """The start: fingers at rest, each tip pressing its face with `force`."""

    relative_orientation_deg: float = 95.0  # φ2(0) - φ1(0)
    phi1_deg: float = -47.5  # φ1(0); φ2(0) = φ1(0) + relative_orientation_deg
    object_position: list[float] = field(default_factory=lambda: [0.01, 0.065])  # COM in {P}, m
    object_angle_deg: float = 0.0  # θ_o(0)
    # Height of each contact above the object's COM, in the object frame (m). Unequal heights
    # tilt the interaction line, so α(0) ≠ 0 and the start is not an equilibrium.
    contact_heights: list[float] = field(default_factory=lambda: [0.004, -0.004])
    force: float = 2.0  # initial normal force of each tip, N
    elbows: list[int] = field(default_factory=lambda: [-1, 1])  # sign of q2 for each finger


#: simulation.simulator.integration_scheme that lets the backend choose (the paper's plant:
#: bogacki_shampine3 at accuracy >= 1e-9, runge_kutta5 below; backends/rolling.py).
AUTO_SCHEME = "auto"
#: simulation.simulator.integration_scheme for sweeps on the paper's plant: its explicit scheme
#: while the grasp moves, an implicit one with a longer step once it is slow, logged at step
#: ends (backends/rolling.py, SchemeSwitch). Other backends treat it as "auto".
FAST_SCHEME = "fast"
#: simulation.simulator.integration_scheme, the default: on the paper's plant its compiled
#: kernels integrated by scipy's LSODA, outside Drake (drake_pinch.backends.lsoda); where that
#: harness cannot run a scenario, and on other backends, it means "auto".
LSODA_SCHEME = "lsoda"


def _default_simulator() -> SimulatorConfig:
    # Drake's SimulatorConfig, for continuous plants; discrete plants ignore it.
    return SimulatorConfig(integration_scheme=LSODA_SCHEME, max_step_size=0.01, accuracy=1e-8,
                           use_error_control=True)


def _default_plant() -> MultibodyPlantConfig:
    # Drake's MultibodyPlantConfig, for MultibodyPlant backends. 4 ms reaches ~1x
    # real time on 2 cores; the equilibrium does not depend on it (README, "Speed"); 1 ms for
    # transients closer to a 1 kHz loop.
    return MultibodyPlantConfig(time_step=4e-3, discrete_contact_approximation="sap",
                                contact_model="hydroelastic")


#: Deprecated aliases (kept for one release): simulation.<alias> -> simulation.<section>.<field>.
SIMULATION_ALIASES = {"time_step": ("plant", "time_step"), "accuracy": ("simulator", "accuracy")}


@dataclass
class Settle:
    """``simulation.settle``: the rule by which a run counts as settled (drake_pinch.settle:
    every relation of the report within tolerance over the last ``hold`` seconds, and no
    residual nor angle creeping out of it within ``horizon`` seconds at its fitted rate) and
    the optional stop once it has: with ``enabled`` the run stops at the first check (every
    ``period`` seconds of simulated time) where it has settled; ``simulation.duration`` is the
    cap. Off by default for ``run``; ``reproduce`` turns it on."""

    enabled: bool = False
    hold: float = 1.0  # s
    horizon: float = 10.0  # s
    period: float = 0.01  # s


@dataclass(eq=False)
class Simulation:
    """How a run is simulated.

    ``simulator`` is Drake's SimulatorConfig (integration_scheme, max_step_size, accuracy,
    use_error_control, ...; used by continuous plants: backends/rolling.py). Its default
    integration_scheme ``lsoda`` (LSODA_SCHEME) runs that plant outside Drake; ``auto``
    lets the backend choose a Drake integrator. ``plant`` is Drake's
    MultibodyPlantConfig (time_step, discrete_contact_approximation, contact_model, ...; used by
    the MultibodyPlant backends).

    Deprecated aliases, mapped into those at load (and by validate): ``time_step`` for
    ``plant.time_step`` and ``accuracy`` for ``simulator.accuracy``. Giving an alias and its
    field with different values is an error. They read None after validation.
    """

    duration: float = 5.0  # s
    backend: str = DEFAULT_BACKEND  # a name in drake_pinch.backends.backend_names()
    simulator: SimulatorConfig = field(default_factory=_default_simulator)
    plant: MultibodyPlantConfig = field(default_factory=_default_plant)
    log_period: float = 1e-3  # s between logged samples (at least one plant step)
    progress: bool = True
    time_step: float | None = None  # deprecated alias of plant.time_step (s)
    accuracy: float | None = None  # deprecated alias of simulator.accuracy
    settle: Settle = field(default_factory=Settle)  # the stop once settled

    def __eq__(self, other) -> bool:
        # Drake's config classes compare by identity: compare their fields instead.
        if not isinstance(other, Simulation):
            return NotImplemented
        return all(_config_values(getattr(self, f.name)) == _config_values(getattr(other, f.name))
                   for f in dataclasses.fields(self))


def _config_values(value):
    fields = getattr(type(value), "__fields__", None)
    return value if fields is None else tuple(getattr(value, f.name) for f in fields)


@dataclass
class Motor:
    """``hand.drive.motor``: each flexion joint's DC motor, electrically (drake_pinch.drive).

    The controller's joint torque τ becomes an armature voltage V = R τ/(N k_t) (+ k_e N q̇ of
    the measured joint speed with ``back_emf_compensation``), clipped to ±``voltage_limit``;
    the delivered joint torque is N k_t i with i = (V - k_e N q̇)/R (the true speed; the
    armature inductance is left out: L/R of a motor of this class is ~0.1 ms, below the 1 ms
    loop). k_e = k_t = nominal_voltage / no_load_speed. Off by default (an ideal torque source).
    """

    enabled: bool = False
    # V at which Table IV's 9550 rpm is the no-load speed. Assumed: the paper's 10 V limit.
    nominal_voltage: float = 10.0
    no_load_speed_rpm: float = 9550.0  # Table IV "maximum speed", read as the no-load speed
    # Ω. Derived: Table IV's "257" read as the stall torque 0.257 N m at the nominal voltage,
    # R = V k_t / τ_stall = 10 V x 0.0100 N m/A / 0.257 N m.
    armature_resistance: float = 0.389
    voltage_limit: float = 10.0  # V, Section 7 (Fig. 23: "the limit of 10 V")
    back_emf_compensation: bool = True  # the command adds k_e N q̇ of the measured speed


@dataclass
class Drive:
    """``hand.drive``: the drive train of all four joints of each finger (docs/section7.md,
    "The drive train"). Every part is off by default (the values the ablation uses, and their
    sources, are in docs/scenarios.md)."""

    # kg m² of the motor's rotor; the plant adds gear_ratio² x this to each joint's mass-matrix
    # diagonal (Drake's JointActuator rotor inertia and gear ratio). 0: none.
    rotor_inertia: float = 0.0
    joint_viscous: float = 0.0  # N m s/rad at the joint (Drake's joint damping, implicit)
    # N m at the joint: Coulomb friction, a saturated viscous law solved by SAP (an actuator
    # per joint, PD with kd = joint_coulomb / coulomb_speed and effort limit joint_coulomb).
    joint_coulomb: float = 0.0
    coulomb_speed: float = 1e-3  # rad/s below which the Coulomb friction is viscous
    motor: Motor = field(default_factory=Motor)


@dataclass
class Hand:
    """The 3-D hand of Section 7 (backends/prototype.py; the planar plants ignore it).

    Two 4-DOF fingers: joint 1 turns a finger out of the grasp plane (axis x of {P} at the
    finger base), joints 2-4 are the planar flexion joints the controller drives (their masses,
    lengths and spacing are ``fingers.*``, Table III). The grasp-plane frame {P} sits in the
    world at `position` with roll-pitch-yaw `rpy_deg`; gravity is -9.81 m/s² along world z.

    Default: the grasp plane horizontal (rpy_deg = [0, 0, 0], gravity along -z of {P}) and
    joint 1's PD gains read at the motor shaft (``joint1_gains_at_motor``). The paper gives no
    picture of the set-up and no units for k_P, k_D; why these defaults (what each plane
    orientation and each reading of the gains does to the grasp): docs/section7.md.
    """

    position: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # p_WP, m
    rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # R_WP
    gravity: bool = True  # False: no gravity on anything (the ablation)
    # Table III "mass center": distance of each link's COM from its proximal joint, m.
    com: list[float] = field(default_factory=lambda: [0.023, 0.035, 0.01])
    # Square cross-section of each link (not in the paper; inertias are those of a solid box
    # of length x width x width with the link's mass, about its COM), m.
    link_widths: list[float] = field(default_factory=lambda: [0.016, 0.016, 0.016])
    # The body between joint 1 and joint 2 (both at the finger base; not in Table III).
    hub_mass: float = 0.01  # kg
    joint1_kp: float = 0.9  # N m/rad, the paper's PD on joint 1
    joint1_kd: float = 0.008  # N m s/rad
    # True: the PD gains act on the motor shaft (encoder angle and motor torque, both behind the
    # gear), so the joint feels joint1_kp x gear_ratio² (26.2 N m/rad) and joint1_kd x
    # gear_ratio²; with the plane horizontal this keeps joint 1 within 0.2° (docs/section7.md).
    # False: the printed gains at the joint.
    joint1_gains_at_motor: bool = True
    gear_ratio: float = 5.4  # Table IV
    object_resolution_hint: float = 0.004  # m, rigid sphere / mesh tessellation
    drive: Drive = field(default_factory=Drive)  # friction, rotor, motor


@dataclass
class Digital:
    """The digital loop of the hardware (drake_pinch.digital), each part switched on alone.

    Every part is off by default (the paper's idealised world of Sections 2-6).
    """

    sample_period: float = 0.0  # s; > 0: controller sampled with a zero-order hold (1e-3)
    # s after each sample at which the torque is latched (read-compute-write); < sample_period.
    compute_delay: float = 1e-4
    encoder_resolution_deg: float = 0.0  # > 0: joint angles quantised (Table IV: 0.0167)
    velocity_estimate: bool = False  # q̇ from the sampled angles (difference + low-pass)
    velocity_cutoff_hz: float = 50.0  # first-order low-pass on the difference
    torque_limit: float = 0.0  # N m per joint; > 0 saturates (Table IV: 0.257 x 5.4 = 1.388)
    noise_deg: float = 0.0  # std of Gaussian noise on each sampled angle
    seed: int = 0  # noise generator seed


@dataclass
class Scenario:
    name: str = "custom"
    description: str = ""
    fingers: Fingers = field(default_factory=Fingers)
    tips: Tips = field(default_factory=Tips)
    object: ObjectSpec = field(default_factory=ObjectSpec)
    controller: Controller = field(default_factory=Controller)
    initial: Initial = field(default_factory=Initial)
    simulation: Simulation = field(default_factory=Simulation)
    hand: Hand = field(default_factory=Hand)
    digital: Digital = field(default_factory=Digital)

