"""Scenarios: every number a run depends on, as dataclasses loaded from YAML and validated.

A scenario file holds any subset of the fields below; the rest take the paper's values
(Section 6, Tables I-II) or the defaults measured in docs/design.md. Angles a person types end in
``_deg``; everything else is SI. Load with :func:`load_scenario` (a preset name or a path).
"""

import copy
import dataclasses
import math
import re
import types
import typing
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_data, yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from .backends import backend_names
from .profiles import profile_for
from .text import printable

SHAPES = ("parallel", "trapezoid", "halfdisk", "disk", "polygon")
# 3-D objects of Section 7 (backend "prototype" only): a cube of side `side`, a sphere of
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
    # Hydroelastic backend. E = k/π would be the paper's k, but saturates at ~1.7 N
    # (docs/design.md §6).
    hydroelastic_modulus: float = 2.5e5  # Pa
    # m, the tip mesh's edge along the rolling direction (models.tip_mesh_vtk, planar rings):
    # 2 mm holds the law to ~3 % with ~30 % fewer contact polygons than Drake's sphere at 2.5 mm
    resolution_hint: float = 0.002
    relaxation_time: float = 5e-4  # s per geometry; SAP's 0.1 s default over-damps rolling
    friction: float = 1.0  # μ, static = dynamic
    # Rolling backend, eq. (7): f = k Δx² + ξ Δẋ.
    stiffness: float = 5e4  # k, N/m²
    damping: float = 3.0  # ξ, N s/m
    # Prototype only: "hydroelastic" (compliant-hydroelastic spheres, above) or "deformable":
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


#: simulation.simulator.integration_scheme that lets the backend choose (the rolling backend:
#: bogacki_shampine3 at accuracy >= 1e-9, runge_kutta5 below; drake_pinch.backends.rolling).
AUTO_SCHEME = "auto"
#: simulation.simulator.integration_scheme for sweeps on the rolling backend: its explicit scheme
#: while the grasp moves, an implicit one with a longer step once it is slow, logged at step
#: ends (drake_pinch.backends.rolling, SchemeSwitch). Other backends treat it as "auto".
FAST_SCHEME = "fast"
#: simulation.simulator.integration_scheme, the default: on the rolling backend its compiled
#: kernels integrated by scipy's LSODA, outside Drake (drake_pinch.backends.lsoda); where that
#: harness cannot run a scenario, and on other backends, it means "auto".
LSODA_SCHEME = "lsoda"


def _default_simulator() -> SimulatorConfig:
    # Drake's SimulatorConfig, for continuous plants (rolling); discrete plants ignore it.
    return SimulatorConfig(integration_scheme=LSODA_SCHEME, max_step_size=0.01, accuracy=1e-8,
                           use_error_control=True)


def _default_plant() -> MultibodyPlantConfig:
    # Drake's MultibodyPlantConfig, for MultibodyPlant backends (hydroelastic). 4 ms reaches ~1x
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
    use_error_control, ...; used by continuous plants: the rolling backend). Its default
    integration_scheme ``lsoda`` (LSODA_SCHEME) runs the rolling backend outside Drake; ``auto``
    lets the backend choose a Drake integrator. ``plant`` is Drake's
    MultibodyPlantConfig (time_step, discrete_contact_approximation, contact_model, ...; used by
    the hydroelastic backend).

    Deprecated aliases, mapped into those at load (and by validate): ``time_step`` for
    ``plant.time_step`` and ``accuracy`` for ``simulator.accuracy``. Giving an alias and its
    field with different values is an error. They read None after validation.
    """

    duration: float = 5.0  # s
    backend: str = "hydroelastic"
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
    """The prototype hand of Section 7 (backend ``prototype``; the planar backends ignore it).

    Two 4-DOF fingers: joint 1 turns a finger out of the grasp plane (axis x of {P} at the
    finger base), joints 2-4 are the planar flexion joints the controller drives (their masses,
    lengths and spacing are ``fingers.*``, Table III). The grasp-plane frame {P} sits in the
    world at `position` with roll-pitch-yaw `rpy_deg`; gravity is -9.81 m/s² along world z.

    Default: the grasp plane horizontal (rpy_deg = [0, 0, 0], gravity along -z of {P}) and
    joint 1's PD gains read at the motor shaft (joint1_gains_at_motor). The paper gives no
    picture of the set-up (Fig. 18 is missing) and no units for k_P, k_D; it says that the PD
    kept the first joints "stationary during the planar grasping experiments as validated by
    the acquired results", that the desired relative orientation "is roughly achieved" for
    every γ_s with both objects, and that the small error "may be attributed to the tangential
    deformation of the fingertips and the object weight". Measured (docs/section7.md): with
    0.9 N m/rad at the joint no pose satisfies all three: horizontal, joint 1 sags 5-7° and the
    tilt drives the object outwards along the equilibrium manifold (5 cm in 8 s); vertical with
    the fingers up, the grasp collapses within 1 s (the uncompensated link weights are an
    inverted pendulum); vertical with the fingers down ([-90, 0, 0]), joint 1 carries no load
    but the link weights bend the fingers towards hanging and φ2 - φ1 ends ~30° short of
    γ_s = 90°. With the encoder and the PD on the motor shaft behind the 5.4:1 gear, the joint
    feels k_P·5.4² = 26.2 N m/rad: in the horizontal plane joint 1 then sags 0.17°, φ2 - φ1 is
    within 2° of γ_s (cube 0°, sphere 90°), the object's weight loads the tips tangentially, and
    the grasp settles in ~1.3 s. ``joint1_gains_at_motor: false`` takes the gains at the joint.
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


# ----------------------------------------------------------------------------------------------
#: Cost bounds (validate refuses more unless force=True; `drake-pinch run --force`).
#: 5e7 plant steps: ~2.3 days at the measured ~250 hydroelastic steps per wall second.
MAX_PLANT_STEPS = 5e7
#: 1e6 logged samples (1000 s at the default 1 ms): ~40 doubles per sample over all loggers,
#: ~0.3 GB, up to several times that while running and saving (Drake's logs grow by doubling;
#: the Result and the metrics copy them). 5e6 (a 5 s rolling run at log_period 1e-6) was killed
#: for memory on a 24 GiB machine.
MAX_LOG_SAMPLES = 1e6
#: Tetrahedra of one soft tip's mesh: 8**7 ≈ 2.1e6 (refinement level 6, see tip_tetrahedra),
#: 1/64 of level 8 (Drake's cap, 1.3e8), which took 3.4 GB: ~55 MB.
MAX_TIP_TETRAHEDRA = 8**7
#: The rolling backend's step is error-controlled, not time_step: its stiff joint damping
#: keeps the step below ~1 ms, so duration / 1 ms is a lower bound on its steps.
ROLLING_STEP_BOUND = 1e-3


def tip_tetrahedra(radius: float, resolution_hint: float) -> int:
    """Estimated tetrahedra in Drake's mesh of a compliant-hydroelastic sphere.

    Drake meshes a soft sphere by refining an octahedron of 8 tetrahedra L times, each time
    splitting every tetrahedron into 8 (the dense strategy, interior vertices included), so it
    has 8**(L + 1) tetrahedra. L is the smallest level whose equator chords (4·2**L of them)
    are no longer than the hint e: L = ceil(log2(π / asin(e / 2r))) - 2, at least 0, capped
    at 8 (Drake's geometry/proximity/make_sphere_mesh.h). r = 10 mm, e = 2.5 mm: L = 3, 4096.
    """
    e = min(resolution_hint, 2 * radius)
    level = math.ceil(math.log2(math.pi / math.asin(e / (2 * radius)))) - 2
    return 8 ** (min(max(level, 0), 8) + 1)


def _check_cost(s: Scenario) -> None:
    """Refuses a scenario whose run would take absurd time or memory (the limits above)."""
    m = s.simulation
    hint = " (or rerun with --force)"
    discrete = m.backend != "rolling"  # the continuous plant's step is error-controlled
    if discrete:
        steps = m.duration / m.plant.time_step
        how = "simulation.duration / simulation.plant.time_step"
    else:
        steps = m.duration / ROLLING_STEP_BOUND
        how = f"simulation.duration / {ROLLING_STEP_BOUND:g} s (the rolling backend's step)"
    if steps > MAX_PLANT_STEPS:
        raise ScenarioError(f"{how} = {steps:.3g} plant steps, more than the limit of "
                            f"{MAX_PLANT_STEPS:.0e}: shorten the run or lengthen the step{hint}")
    if s.digital.sample_period > 0:  # each sample of the digital loop is a discrete update
        samples = m.duration / s.digital.sample_period
        if samples > MAX_PLANT_STEPS:
            raise ScenarioError(
                f"simulation.duration / digital.sample_period = {samples:.3g} controller "
                f"samples, more than the limit of {MAX_PLANT_STEPS:.0e}: lengthen the sample "
                f"period (the hardware's is 1e-3 s) or shorten the run{hint}")
    period = max(m.log_period, m.plant.time_step) if discrete else m.log_period
    samples = m.duration / period
    if samples > MAX_LOG_SAMPLES:
        raise ScenarioError(
            f"simulation.duration / simulation.log_period = {samples:.3g} logged samples, more "
            f"than the limit of {MAX_LOG_SAMPLES:.0e}: lengthen the log period{hint}")
    if discrete:  # hydroelastic tips
        n = tip_tetrahedra(s.tips.radius, s.tips.resolution_hint)
        if n > MAX_TIP_TETRAHEDRA:
            smallest = 2 * s.tips.radius * math.sin(math.pi / 2**8)  # level 6
            raise ScenarioError(
                f"tips.resolution_hint {s.tips.resolution_hint:g} m meshes each tip with "
                f"~{n:.2g} tetrahedra, more than the limit of {MAX_TIP_TETRAHEDRA:.2g}: use "
                f"at least {smallest:.3g} m for tips.radius {s.tips.radius:g} m{hint}")


def preset_names() -> list[str]:
    pkg = resources.files("drake_pinch.scenarios")
    return sorted(p.name[:-5] for p in pkg.iterdir() if p.name.endswith(".yaml"))


def _struct_fields(schema) -> dict | None:
    """{field name: type} of a dataclass or a pydrake config struct (``__fields__``), else
    None. Every schema walk below goes through this, so new fields and embedded Drake configs
    (SimulatorConfig, MultibodyPlantConfig) are checked without naming them."""
    if isinstance(schema, type) and dataclasses.is_dataclass(schema):
        return typing.get_type_hints(schema)
    fields = getattr(schema, "__fields__", None)
    if isinstance(schema, type) and fields is not None:
        return {f.name: f.type for f in fields}
    return None


def _show(value) -> str:
    """A value as a message quotes it: short, and with control characters escaped."""
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    text = repr(value)
    return printable(text if len(text) <= 60 else text[:57] + "...")


def _is_number_text(value: str, kind) -> bool:
    try:  # yaml_load_typed converts numeric text with Python's parsers (YAML 1.1 reads 1e-3
        kind(value)  # as a string), so the check accepts what it will accept
    except ValueError:
        return False
    return True


def _check_types(value, schema, path: str) -> None:
    """Checks the raw YAML `value` against the type `schema` before yaml_load_typed sees it,
    so that a wrong type is reported with its field path and the type expected; raises
    ScenarioError. Unknown fields are reported with the fields allowed there."""
    origin = typing.get_origin(schema)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(schema)
        if value is None and type(None) in args:
            return
        others = [a for a in args if a is not type(None)]
        if len(others) == 1:
            _check_types(value, others[0], path)
        return  # a real sum type: yaml_load_typed decides
    if origin is list:
        if not isinstance(value, list):
            raise ScenarioError(f"{path} must be a list, got {_show(value)}")
        (item,) = typing.get_args(schema) or (typing.Any,)
        for i, v in enumerate(value):
            _check_types(v, item, f"{path}[{i}]")
        return
    fields = _struct_fields(schema)
    if fields is not None:
        if not isinstance(value, dict):
            raise ScenarioError(f"{path or 'the scenario'} must be a mapping of fields, got "
                                f"{_show(value)}")
        if "_tag" in value:
            raise ScenarioError(f"{path or 'the scenario'}: YAML tag {_show(value['_tag'])} "
                                "is not allowed here")
        for key, v in value.items():
            where = f"{path}.{key}" if path else str(key)
            if key not in fields:
                raise ScenarioError(f"unknown field '{printable(where)}'; allowed here: "
                                    f"{', '.join(sorted(fields))}")
            _check_types(v, fields[key], where)
        return
    ok = {
        float: lambda v: (isinstance(v, (int, float)) and not isinstance(v, bool))
        or (isinstance(v, str) and _is_number_text(v, float)),
        int: lambda v: (isinstance(v, int) and not isinstance(v, bool))
        or (isinstance(v, float) and v.is_integer())
        or (isinstance(v, str) and _is_number_text(v, int)),
        bool: lambda v: isinstance(v, bool) or v in ("true", "false"),
        str: lambda v: isinstance(v, str),
    }.get(schema)
    names = {float: "a number", int: "an integer", bool: "true or false", str: "a string"}
    if ok is not None and not ok(value):
        raise ScenarioError(f"{path} must be {names[schema]}, got {_show(value)}")


def _check_finite(obj, path: str) -> None:
    """Every number in the scenario (any depth: dataclasses, pydrake config structs, lists)
    must be finite; raises ScenarioError naming the first that is not."""
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return
    if isinstance(obj, (int, float)):
        if not math.isfinite(obj):
            raise ScenarioError(f"{path} must be a finite number, got {obj}")
        return
    if isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            _check_finite(v, f"{path}[{i}]")
        return
    fields = _struct_fields(type(obj))
    for name in fields or ():
        _check_finite(getattr(obj, name), f"{path}.{name}" if path else name)


def _duplicate_keys(text: str, where: str) -> None:
    """Raises ScenarioError on a key given twice in one mapping (PyYAML and Drake keep the last
    silently). Walks PyYAML's node graph, which is built without constructing any value; an
    alias is walked once, so a billion-laughs document costs no more than its text."""
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError:
        return  # the raw load reports malformed YAML with its own message
    seen, todo = set(), [(root, "")]
    while todo:
        node, path = todo.pop()
        if node is None or id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, yaml.MappingNode):
            first, children = {}, []
            for key, value in node.value:
                name = key.value if isinstance(key, yaml.ScalarNode) else None
                full = f"{path}.{name}" if path else str(name)
                if name is not None and name != "<<":
                    line = key.start_mark.line + 1
                    if name in first:
                        raise ScenarioError(
                            f"{where}: duplicate key '{printable(full)}' at line {line} (first "
                            f"at line {first[name]}); give each field once")
                    first[name] = line
                children.append((value, full))
            todo.extend(reversed(children))
        elif isinstance(node, yaml.SequenceNode):
            todo.extend(reversed([(v, f"{path}[{i}]") for i, v in enumerate(node.value)]))


#: Values a YAML text may expand to, aliases expanded (a scenario has ~150; a large sweep SPEC a
#: few 10⁴): "billion laughs" (an alias of an alias of ...) is refused before anything expands.
MAX_YAML_VALUES = 1_000_000


def _expanded_size(text: str, where: str) -> None:
    """Counts the values of PyYAML's node graph with every alias expanded, without expanding
    any (each node counted once, its size memoised), and raises ScenarioError above
    MAX_YAML_VALUES or on an alias that contains itself."""
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError:
        return  # the raw load reports malformed YAML with its own message
    if root is None:
        return
    size: dict[int, int] = {}
    todo = [(root, False)]
    open_nodes: set[int] = set()
    while todo:
        node, children_done = todo.pop()
        key = id(node)
        if key in size:
            continue
        kids = ([v for pair in node.value for v in pair] if isinstance(node, yaml.MappingNode)
                else node.value if isinstance(node, yaml.SequenceNode) else [])
        if children_done:
            open_nodes.discard(key)
            size[key] = 1 + sum(size[id(k)] for k in kids)
            if size[key] > MAX_YAML_VALUES:
                raise ScenarioError(
                    f"{where}: the YAML expands to more than {MAX_YAML_VALUES:.0e} values "
                    f"(aliases of aliases, near line {node.start_mark.line + 1}); write the "
                    "values out")
            continue
        if key in open_nodes:
            raise ScenarioError(f"{where}: an alias contains itself (near line "
                                f"{node.start_mark.line + 1})")
        open_nodes.add(key)
        todo.append((node, True))
        for k in kids:
            if id(k) in open_nodes:
                raise ScenarioError(f"{where}: an alias contains itself (near line "
                                    f"{k.start_mark.line + 1})")
            if id(k) not in size:
                todo.append((k, False))


def yaml_data(text: str, where: str):
    """The data of a YAML text (pydrake's loader) behind the guards every file of the project
    is read with: no key given twice in one mapping, aliases expanding to at most
    MAX_YAML_VALUES values. Raises ScenarioError naming `where` (one line)."""
    _duplicate_keys(text, where)
    _expanded_size(text, where)
    try:
        return yaml_load_data(data=text)
    except Exception as e:  # malformed YAML
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ScenarioError(f"{where} is not valid YAML: {printable(first)}") from None


def read_text_file(path: Path, what: str) -> str:
    """The UTF-8 text of a file a user names, or ScenarioError saying why not in one line:
    missing, a folder, not a regular file (/dev/null, a pipe), unreadable, not UTF-8."""
    shown = printable(str(path))
    if path.is_dir():
        raise ScenarioError(f"{what} '{shown}' is a folder; give a YAML file")
    if not path.exists():
        raise ScenarioError(f"{what} '{shown}' does not exist")
    if not path.is_file():
        raise ScenarioError(f"{what} '{shown}' is not a regular file (a device or a pipe); "
                            "give a YAML file")
    try:
        data = path.read_bytes()
    except OSError as e:
        raise ScenarioError(f"{what} '{shown}' cannot be read: {e.strerror}") from None
    try:
        return data.decode("utf-8-sig")  # a byte-order mark is allowed
    except UnicodeDecodeError as e:
        raise ScenarioError(f"{what} '{shown}' is not UTF-8 text: byte 0x{data[e.start]:02x} "
                            f"at offset {e.start}") from None


def load_scenario(spec: str | Path, force: bool = False) -> Scenario:
    """Loads a preset (by name) or a YAML file and validates it (see :func:`validate` for
    `force`).

    Raises:
        ScenarioError: with a message naming the file or field and what is allowed.
    """
    spec = str(spec)
    if spec in preset_names():
        text = resources.files("drake_pinch.scenarios").joinpath(spec + ".yaml").read_text()
        where = f"preset '{spec}'"
    else:
        path = Path(spec)
        shown = printable(spec)
        if path.suffix not in (".yaml", ".yml") and not path.exists():
            raise ScenarioError(
                f"'{shown}' is neither a preset ({', '.join(preset_names())}) nor a YAML file"
            )
        text = read_text_file(path, "scenario file")
        where = f"file '{shown}'"
    return parse_scenario(text, where, force=force)


def parse_scenario(text: str, where: str = "scenario", force: bool = False) -> Scenario:
    """A Scenario from YAML text; an empty or comment-only text is all defaults."""
    raw = yaml_data(text, where)
    if raw is None or raw == {}:  # empty, or only comments (README: left-out fields default)
        return validate(Scenario(), force=force)
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where} must be a mapping of fields, got {_show(raw)}")
    _check_types(raw, Scenario, "")
    _alias_conflicts(raw, where)
    try:
        scenario = yaml_load_typed(schema=Scenario, data=text)
    except Exception as e:  # not expected after _check_types; kept one line
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ScenarioError(f"{where}: {printable(first)}") from None
    return validate(scenario, force=force)


def _positive(value: float, name: str) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ScenarioError(f"{name} must be a positive number, got {value!r}")


def _list_of(values, n: int, name: str) -> None:
    if len(values) != n:
        raise ScenarioError(f"{name} must have {n} entries, got {len(values)}")


def validate(s: Scenario, force: bool = False) -> Scenario:
    """Checks every field a run depends on; raises ScenarioError on the first problem.

    Every number at any depth must be finite. With force=False a run that would take absurd
    time or memory (MAX_PLANT_STEPS, MAX_LOG_SAMPLES, MAX_TIP_TETRAHEDRA) is refused too.
    """
    _map_aliases(s)
    _check_finite(s, "")
    f = s.fingers
    for name, vals in (("masses", f.masses), ("lengths", f.lengths), ("inertias", f.inertias)):
        _list_of(vals, 3, f"fingers.{name}")
        for i, v in enumerate(vals):
            _positive(v, f"fingers.{name}[{i}]")
    _positive(f.spacing, "fingers.spacing")
    t = s.tips
    for name in ("radius", "hydroelastic_modulus", "resolution_hint", "relaxation_time",
                 "friction", "stiffness", "damping"):
        _positive(getattr(t, name), f"tips.{name}")
    o = s.object
    if o.shape not in SHAPES:
        raise ScenarioError(f"object.shape '{o.shape}' is unknown; allowed: {', '.join(SHAPES)}")
    for name in ("mass", "thickness", "width", "radius"):
        _positive(getattr(o, name), f"object.{name}")
    if o.height is not None:
        _positive(o.height, "object.height")
    _list_of(o.side_angles_deg, 2, "object.side_angles_deg")
    for i, a in enumerate(o.side_angles_deg):
        if not -60 < a < 60:
            raise ScenarioError(f"object.side_angles_deg[{i}] must lie in (-60, 60), got {a}")
    if o.shape == "polygon":
        if len(o.vertices) < 3:
            raise ScenarioError("object.vertices needs at least 3 [x, y] points for a polygon")
        for k, v in enumerate(o.vertices):
            if len(v) != 2:
                raise ScenarioError(f"object.vertices[{k}] must be [x, y], got {v}")
    if o.shape == "mesh" and o.mesh:
        _check_mesh(Path(o.mesh))  # before the profile reads it
    try:
        profile_for(o)
    except ValueError as e:
        field_name = "object.vertices" if o.shape == "polygon" else "object"
        raise ScenarioError(f"{field_name}: {e}") from None
    c = s.controller
    _positive(c.f_d, "controller.f_d")
    _positive(c.k_v, "controller.k_v")
    g = c.gamma
    if g.kind not in GAMMA_KINDS:
        raise ScenarioError(
            f"controller.gamma.kind '{g.kind}' is unknown; allowed: {', '.join(GAMMA_KINDS)}"
        )
    for name in ("gamma_deg", "from_deg", "to_deg"):
        v = getattr(g, name)
        if not -180 < v < 180:
            raise ScenarioError(f"controller.gamma.{name} must lie in (-180, 180), got {v}")
    _positive(g.rate, "controller.gamma.rate")
    if g.t0 < 0:
        raise ScenarioError(f"controller.gamma.t0 must be >= 0, got {g.t0}")
    i = s.initial
    _list_of(i.object_position, 2, "initial.object_position")
    _list_of(i.contact_heights, 2, "initial.contact_heights")
    _list_of(i.elbows, 2, "initial.elbows")
    for k, e in enumerate(i.elbows):
        if e not in (-1, 1):
            raise ScenarioError(f"initial.elbows[{k}] must be -1 or 1, got {e}")
    _positive(i.force, "initial.force")
    # V of eq. (32) holds z = 1 - cos φ, positive definite only for |φ| < 180°.
    gamma0 = g.gamma_deg if g.kind == "constant" else g.from_deg
    phi0 = i.relative_orientation_deg - gamma0
    if not -180 < phi0 < 180:
        raise ScenarioError(
            f"initial.relative_orientation_deg - γ_s(0) = {phi0:.1f}° puts φ(0) outside "
            "(-180°, 180°), where V of eq. (32) is not positive definite; choose "
            "controller.gamma or initial.relative_orientation_deg closer together"
        )
    m = s.simulation
    _positive(m.duration, "simulation.duration")
    _positive(m.plant.time_step, "simulation.plant.time_step")
    _positive(m.simulator.accuracy, "simulation.simulator.accuracy")
    _positive(m.simulator.max_step_size, "simulation.simulator.max_step_size")
    _positive(m.log_period, "simulation.log_period")
    if m.backend not in backend_names():
        raise ScenarioError(
            f"simulation.backend '{m.backend}' is unknown; allowed: {', '.join(backend_names())}"
        )
    if m.plant.time_step > 0.01:
        raise ScenarioError(
            f"simulation.plant.time_step must be <= 0.01 s, got {m.plant.time_step}")
    schemes = (AUTO_SCHEME, *GetIntegrationSchemes(), FAST_SCHEME, LSODA_SCHEME)
    if m.simulator.integration_scheme not in schemes:
        raise ScenarioError(f"simulation.simulator.integration_scheme "
                            f"'{m.simulator.integration_scheme}' is unknown; allowed: "
                            f"{', '.join(schemes)}")
    _check_run_inputs(s)
    _validate_hand_and_digital(s)
    _check_settle(m.settle)
    if not force:
        _check_cost(s)
    return s


def _alias_conflicts(raw: dict, where: str) -> None:
    """A file that gives a deprecated alias and its field with different values is an error."""
    sim = raw.get("simulation")
    if not isinstance(sim, dict):
        return
    for alias, (section, name) in SIMULATION_ALIASES.items():
        given = sim.get(section)
        if sim.get(alias) is None or not isinstance(given, dict) or name not in given:
            continue
        if sim[alias] != given[name]:
            raise ScenarioError(
                f"{where}: simulation.{alias} (deprecated) = {sim[alias]!r} and "
                f"simulation.{section}.{name} = {given[name]!r} disagree; give only "
                f"simulation.{section}.{name}")


def _map_aliases(s: Scenario) -> None:
    """Moves the deprecated simulation.time_step / accuracy into the embedded configs."""
    m = s.simulation
    for alias, (section, name) in SIMULATION_ALIASES.items():
        value = getattr(m, alias)
        if value is not None:
            setattr(getattr(m, section), name, value)
            setattr(m, alias, None)


# -- variants ----------------------------------------------------------------------------------
_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[-?\d+\])*)")


def _parse_path(path: str) -> list:
    """'initial.contact_heights[0]' -> ['initial', 'contact_heights', 0]."""
    tokens = []
    for part in path.split("."):
        m = _TOKEN.fullmatch(part)
        if m is None:
            raise ScenarioError(f"'{path}' is not a field path (names joined by '.', list "
                                "indices in [], e.g. initial.contact_heights[0])")
        tokens.append(m.group(1))
        tokens += [int(k) for k in re.findall(r"-?\d+", m.group(2))]
    return tokens


def _names_of(obj) -> list[str]:
    if dataclasses.is_dataclass(obj):
        return [f.name for f in dataclasses.fields(obj)]
    return [f.name for f in getattr(type(obj), "__fields__", ())]  # Drake's config classes


_FLOAT_TEXT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def _yaml11_float(v):
    """YAML 1.1 (PyYAML, under pydrake's loader) reads 1.0e5 as a string: take it as 1.0e5."""
    return float(v) if isinstance(v, str) and _FLOAT_TEXT.match(v.strip()) else v


def _type_name(tp) -> str:
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is str:
        return "a string"
    if tp is bool:
        return "true or false"
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is list:
        return f"a list of {_type_name(args[0]).removeprefix('a ').removeprefix('an ')}s"
    if origin in (typing.Union, types.UnionType):
        return " or ".join("null" if a is type(None) else _type_name(a) for a in args)
    return getattr(tp, "__name__", str(tp))


def _coerce(value, tp, where: str):
    """`value` as type `tp` (float, int, str, bool, list[...], X | None), or ScenarioError."""

    def bad():
        return ScenarioError(f"{where} must be {_type_name(tp)}, got {_show(value)} "
                             f"({type(value).__name__})")

    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        for a in args:
            if a is type(None):
                continue
            try:
                return _coerce(value, a, where)
            except ScenarioError:
                pass
        raise bad()
    if tp is float:
        value = _yaml11_float(value)
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating,
                                                             np.integer)):
            raise bad()
        return float(value)
    if tp is int:
        if isinstance(value, bool):
            raise bad()
        if isinstance(value, (int, np.integer)):
            return int(value)
        if isinstance(value, (float, np.floating)) and float(value).is_integer():
            return int(value)
        raise bad()
    if tp is str:
        if not isinstance(value, str):
            raise bad()
        return value
    if tp is bool:
        if not isinstance(value, (bool, np.bool_)):
            raise bad()
        return bool(value)
    if origin is list:
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if not isinstance(value, (list, tuple)):
            raise bad()
        return [_coerce(v, args[0], f"{where}[{k}]") for k, v in enumerate(value)]
    raise ScenarioError(f"{where} cannot be set this way (type {_type_name(tp)})")


def set_field(scenario: Scenario, path: str, value) -> Scenario:
    """Sets one field of `scenario` (in place) by its dotted path, e.g. ``controller.f_d``,
    ``initial.contact_heights[0]`` or ``simulation.plant.time_step``. The value is copied and,
    in the dataclasses, converted to the field's declared type (an int where a float is
    declared, a list of numbers for a list field) or refused. Does not validate
    (scenario_variant does).

    Raises:
        ScenarioError: naming the path and the names (or indices) allowed where it went wrong.
    """
    tokens = _parse_path(path)
    obj, where, tp = scenario, "", Scenario
    for k, token in enumerate(tokens):
        last = k == len(tokens) - 1
        if isinstance(token, int):
            if not isinstance(obj, list):
                raise ScenarioError(f"unknown field '{path}': '{where}' is not a list")
            if not -len(obj) <= token < len(obj):
                raise ScenarioError(f"unknown field '{path}': '{where}' has {len(obj)} entries; "
                                    f"allowed indices: 0..{len(obj) - 1}")
            args = typing.get_args(tp)
            tp = args[0] if typing.get_origin(tp) is list and args else None
            where += f"[{token}]"
            if last:
                obj[token] = copy.deepcopy(value) if tp is None else _coerce(value, tp, where)
            else:
                obj = obj[token]
            continue
        names = _names_of(obj)
        if token not in names:
            here = f"'{where}'" if where else "a scenario"
            raise ScenarioError(f"unknown field '{path}': {here} has no field '{token}'; "
                                f"allowed here: {', '.join(sorted(names)) or '(none)'}")
        tp = _field_type(obj, token)
        where = f"{where}.{token}" if where else token
        if last:
            if tp is not None and _struct_fields(tp) is not None:
                _set_section(obj, token, tp, value, where)
            elif tp is None:
                setattr(obj, token, copy.deepcopy(value))
            else:
                setattr(obj, token, _coerce(value, tp, where))
        else:
            obj = getattr(obj, token)
    return scenario


def _field_type(obj, name: str):
    """The declared type of field `name` of a dataclass or of a Drake config struct."""
    if dataclasses.is_dataclass(obj):
        return typing.get_type_hints(type(obj)).get(name)
    for f in getattr(type(obj), "__fields__", ()):
        if f.name == name:
            return f.type
    return None


def _set_section(obj, name: str, tp, value, where: str) -> None:
    """A whole section (Tips, Gamma, SimulatorConfig, ...) is set only from an object of its
    own type; anything else (a number, a mapping) is refused naming the section's fields."""
    if isinstance(value, tp):
        setattr(obj, name, copy.deepcopy(value))
        return
    fields = ", ".join(sorted(_struct_fields(tp)))
    raise ScenarioError(f"{where} is a section, not a value (its fields: {fields}); set one "
                        f"field, e.g. {where}.{sorted(_struct_fields(tp))[0]}, got "
                        f"{_show(value)}")


def get_field(scenario: Scenario, path: str):
    """The value of one field by its dotted path (see :func:`set_field`)."""
    obj = scenario
    for tok in _parse_path(path):
        obj = getattr(obj, tok) if isinstance(tok, str) else obj[tok]
    return obj


def field_key(scenario: Scenario, path: str) -> tuple:
    """The field a path addresses, as a tuple of names and non-negative indices: two paths
    that address the same field of `scenario` (``[0]`` and ``[-2]`` of a 2-list) have the
    same key. Raises ScenarioError for a path that names no field (as set_field does)."""
    obj, key = scenario, []
    for tok in _parse_path(path):
        if isinstance(tok, int) and isinstance(obj, list) and -len(obj) <= tok < len(obj):
            tok %= len(obj)
            obj = obj[tok]
        elif isinstance(tok, str) and tok in _names_of(obj):
            obj = getattr(obj, tok)
        else:
            set_field(copy.deepcopy(scenario), path, obj)  # raises, naming what is allowed
            raise ScenarioError(f"unknown field '{path}'")
        key.append(tok)
    return tuple(key)


def scenario_variant(base: Scenario, changes: dict | None = None, force: bool = False,
                     **kw) -> Scenario:
    """A validated deep copy of `base` with `changes` applied.

    Args:
        changes: {dotted path: value} (see :func:`set_field`), applied in order.
        **kw: more changes, ``__`` standing for ``.``:
            ``scenario_variant(s, controller__gamma=PAPER_TRANSITION, simulation__duration=1)``.

        force: skip the cost bounds (validate's force).

    Raises:
        ScenarioError: an unknown path or a variant that does not validate.
    """
    s = copy.deepcopy(base)
    for path, value in {**(changes or {}), **{k.replace("__", "."): v for k, v in kw.items()}
                        }.items():
        set_field(s, path, value)
    return validate(s, force=force)


def _finite(value, name: str) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value)):
        raise ScenarioError(f"{name} must be a finite number, got {value!r}")


def _validate_hand_and_digital(s: Scenario) -> None:
    """The checks of the `hand` and `digital` sections and of the 3-D shapes."""
    o, h, d = s.object, s.hand, s.digital
    if o.shape in SHAPES_3D and s.simulation.backend != "prototype":
        raise ScenarioError(
            f"object.shape '{o.shape}' is 3-D: it needs simulation.backend 'prototype'")
    if o.shape == "cube":
        _positive(o.side, "object.side")
    if o.shape == "mesh":
        if not o.mesh.endswith(".obj"):
            raise ScenarioError(f"object.mesh must name a .obj file, got {o.mesh!r}")
        if not Path(o.mesh).is_file():
            raise ScenarioError(f"object.mesh file '{o.mesh}' does not exist")
    _list_of(h.position, 3, "hand.position")
    _list_of(h.rpy_deg, 3, "hand.rpy_deg")
    for name, vals in (("position", h.position), ("rpy_deg", h.rpy_deg)):
        for i, v in enumerate(vals):
            _finite(v, f"hand.{name}[{i}]")
    _list_of(h.com, 3, "hand.com")
    _list_of(h.link_widths, 3, "hand.link_widths")
    for i, (c, L) in enumerate(zip(h.com, s.fingers.lengths)):
        _positive(c, f"hand.com[{i}]")
        if c >= L and s.simulation.backend == "prototype":  # only the prototype uses `hand`
            raise ScenarioError(
                f"hand.com[{i}] = {c} m must lie inside link {i + 1} (length {L} m)")
        _positive(h.link_widths[i], f"hand.link_widths[{i}]")
    for name in ("hub_mass", "joint1_kp", "joint1_kd", "object_resolution_hint", "gear_ratio"):
        _positive(getattr(h, name), f"hand.{name}")
    for name in ("sample_period", "compute_delay", "encoder_resolution_deg",
                 "velocity_cutoff_hz", "torque_limit", "noise_deg"):
        v = getattr(d, name)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise ScenarioError(f"digital.{name} must be a number >= 0, got {v!r}")
    if d.sample_period > 0 and not d.compute_delay < d.sample_period:
        raise ScenarioError(
            f"digital.compute_delay ({d.compute_delay} s) must be shorter than "
            f"digital.sample_period ({d.sample_period} s)")
    if d.velocity_estimate and d.velocity_cutoff_hz <= 0:
        raise ScenarioError("digital.velocity_cutoff_hz must be > 0 with velocity_estimate")
    for name in ("velocity_estimate", "noise_deg"):
        if getattr(d, name) and d.sample_period <= 0:
            raise ScenarioError(
                f"digital.{name} needs a sampled controller: set digital.sample_period > 0")
    _validate_drive(h.drive)
    _validate_tip_model(s)


TIP_MODELS = ("hydroelastic", "deformable")


def _validate_tip_model(s: Scenario) -> None:
    t = s.tips
    if t.model not in TIP_MODELS:
        raise ScenarioError(f"tips.model '{printable(str(t.model))}' is not one of "
                            f"{', '.join(TIP_MODELS)}")
    if t.model != "deformable":
        return
    if s.simulation.backend != "prototype":
        raise ScenarioError("tips.model 'deformable' needs simulation.backend 'prototype'")
    pc = s.simulation.plant
    if not pc.time_step > 0 or pc.discrete_contact_approximation not in ("sap", "lagged",
                                                                         "similar"):
        raise ScenarioError(
            "tips.model 'deformable' needs a discrete plant with SAP: simulation.plant."
            "time_step > 0 and discrete_contact_approximation 'sap', 'lagged' or 'similar'")
    for name in ("fem_youngs_modulus", "fem_mass_density", "fem_resolution_hint",
                 "fem_core_fraction"):
        _positive(getattr(t, name), f"tips.{name}")
    if not 0 <= t.fem_poissons_ratio < 0.5:
        raise ScenarioError(
            f"tips.fem_poissons_ratio must be in [0, 0.5), got {t.fem_poissons_ratio!r}")
    if not 0 <= t.fem_stiffness_damping:
        raise ScenarioError(f"tips.fem_stiffness_damping must be >= 0, got "
                            f"{t.fem_stiffness_damping!r}")
    if not t.fem_core_fraction < 1:
        raise ScenarioError(f"tips.fem_core_fraction must be < 1 (a fraction of tips.radius), "
                            f"got {t.fem_core_fraction!r}")


def _validate_drive(dr: Drive) -> None:
    for name in ("rotor_inertia", "joint_viscous", "joint_coulomb"):
        v = getattr(dr, name)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise ScenarioError(f"hand.drive.{name} must be a number >= 0, got {v!r}")
    _positive(dr.coulomb_speed, "hand.drive.coulomb_speed")
    for name in ("nominal_voltage", "no_load_speed_rpm", "armature_resistance",
                 "voltage_limit"):
        _positive(getattr(dr.motor, name), f"hand.drive.motor.{name}")


#: An object thinner than this (m, z extent) is narrower than the hydroelastic contact patch
#: (radius ~6.6 mm at f_d = 4 N with the default tips, docs/design.md): the patch runs off its
#: faces and the contact law no longer holds.
MIN_OBJECT_THICKNESS = 0.013


def _check_run_inputs(s: Scenario) -> None:
    """Checks a run depends on that the field-by-field checks miss: the tip radius against
    the fingers' geometry, the object's thickness against the contact patch, the digital
    loop's seed (a mesh object's file: _check_mesh, called before the profile reads it)."""
    t, o, d = s.tips, s.object, s.digital
    shortest = min(s.fingers.lengths)
    if t.radius > shortest:
        raise ScenarioError(
            f"tips.radius {t.radius:g} m is outside the range the fingers allow, (0, "
            f"{shortest:g}] m (no larger than the shortest link, fingers.lengths): tips.radius "
            f"is in metres ({t.radius * 1e3:g} mm given; 10 mm is 0.01)")
    planar = o.shape not in SHAPES_3D
    if s.simulation.backend == "hydroelastic" and planar and o.thickness < MIN_OBJECT_THICKNESS:
        raise ScenarioError(
            f"object.thickness {o.thickness:g} m is thinner than the hydroelastic contact "
            f"patch (~{MIN_OBJECT_THICKNESS * 1e3:.0f} mm across, docs/design.md): use at least "
            f"{MIN_OBJECT_THICKNESS:g} m")
    if isinstance(d.seed, bool) or not isinstance(d.seed, int) or not 0 <= d.seed < 2**32:
        raise ScenarioError(f"digital.seed must be a whole number in 0..2**32-1, got "
                            f"{_show(d.seed)}")


def _check_mesh(path: Path) -> None:
    """A mesh object's .obj: a file (not a folder), with vertices that enclose a volume."""
    shown = printable(str(path))
    if path.is_dir():
        raise ScenarioError(f"object.mesh '{shown}' is a folder; give a .obj file")
    if not path.is_file():
        return  # named by _validate_hand_and_digital
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError as e:
        raise ScenarioError(f"object.mesh '{shown}' cannot be read: {e.strerror}") from None
    pts = []
    for k, line in enumerate(lines, 1):
        if line.startswith("v "):
            try:
                pts.append([float(x) for x in line.split()[1:4]])
            except ValueError:
                raise ScenarioError(f"object.mesh '{shown}' line {k}: a vertex must be "
                                    "'v x y z' (numbers)") from None
    P = np.array(pts, dtype=float).reshape(-1, 3) if pts else np.zeros((0, 3))
    if len(P) < 4:
        raise ScenarioError(f"object.mesh '{shown}' has {len(P)} vertices: a solid needs at "
                            "least 4 not in one plane")
    if not np.all(np.isfinite(P)):
        raise ScenarioError(f"object.mesh '{shown}' has a vertex that is not a finite number")
    from scipy.spatial import ConvexHull, QhullError

    try:
        volume = ConvexHull(P).volume
    except QhullError:
        volume = 0.0
    extent = float(np.max(np.ptp(P, axis=0)))
    if not volume > 1e-9 * max(extent, 1e-12) ** 3:
        raise ScenarioError(f"object.mesh '{shown}' is flat (its vertices enclose no volume): "
                            "give a solid, convex mesh in metres")


def _check_settle(st: Settle) -> None:
    for name in ("hold", "horizon", "period"):
        _positive(getattr(st, name), f"simulation.settle.{name}")
    if st.period > st.hold:
        raise ScenarioError(f"simulation.settle.period ({st.period:g} s) must be at most "
                            f"simulation.settle.hold ({st.hold:g} s): the hold window needs "
                            "at least two checks")
