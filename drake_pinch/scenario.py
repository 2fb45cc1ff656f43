"""Scenarios: every number a run depends on, as dataclasses loaded from YAML and validated.

A scenario file holds any subset of the fields below; the rest take the paper's values
(Section 6, Tables I-II) or the defaults measured in DESIGN.md. Angles a person types end in
``_deg``; everything else is SI. Load with :func:`load_scenario` (a preset name or a path).
"""

import dataclasses
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from pydrake.common.yaml import yaml_load_data, yaml_load_typed

from .backends import backend_names
from .profiles import profile_for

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
    # Hydroelastic backend. E = k/π would be the paper's k, but saturates at ~1.7 N (DESIGN.md §3).
    hydroelastic_modulus: float = 2.5e5  # Pa
    resolution_hint: float = 0.0025  # m; R/4 keeps the force within ~6 % of the law
    relaxation_time: float = 5e-4  # s per geometry; SAP's 0.1 s default over-damps rolling
    friction: float = 1.0  # μ, static = dynamic
    # Rolling backend, eq. (7): f = k Δx² + ξ Δẋ.
    stiffness: float = 5e4  # k, N/m²
    damping: float = 3.0  # ξ, N s/m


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


@dataclass
class Simulation:
    duration: float = 5.0  # s
    backend: str = "hydroelastic"
    # s, discrete plant (hydroelastic). 4 ms reaches ~1x real time on 2 cores; the equilibrium
    # does not depend on it (README, "Speed"); 1 ms for transients closer to a 1 kHz loop.
    time_step: float = 4e-3
    accuracy: float = 1e-8  # error-controlled integrator (rolling)
    log_period: float = 1e-3  # s between logged samples (at least one plant step)
    progress: bool = True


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
_SECTIONS = {c.__name__: c for c in (Fingers, Tips, ObjectSpec, Gamma, Controller, Initial,
                                     Simulation, Hand, Digital)}


def preset_names() -> list[str]:
    pkg = resources.files("drake_pinch.scenarios")
    return sorted(p.name[:-5] for p in pkg.iterdir() if p.name.endswith(".yaml"))


def _unknown_fields(data, schema, path: str) -> None:
    """Raises ScenarioError naming the first field (with its path) the schema does not know."""
    if not isinstance(data, dict):
        return
    fields = {f.name: f for f in dataclasses.fields(schema)}
    for key, value in data.items():
        where = f"{path}.{key}" if path else key
        if key not in fields:
            raise ScenarioError(
                f"unknown field '{where}'; allowed here: {', '.join(sorted(fields))}"
            )
        target = fields[key].type if fields[key].type in _SECTIONS.values() else None
        if target is not None:
            _unknown_fields(value, target, where)


def load_scenario(spec: str | Path) -> Scenario:
    """Loads a preset (by name) or a YAML file and validates it.

    Raises:
        ScenarioError: with a message naming the file or field and what is allowed.
    """
    spec = str(spec)
    if spec in preset_names():
        text = resources.files("drake_pinch.scenarios").joinpath(spec + ".yaml").read_text()
        where = f"preset '{spec}'"
    else:
        path = Path(spec)
        if path.suffix not in (".yaml", ".yml") and not path.exists():
            raise ScenarioError(
                f"'{spec}' is neither a preset ({', '.join(preset_names())}) nor a YAML file"
            )
        if not path.is_file():
            raise ScenarioError(f"scenario file '{spec}' does not exist")
        text = path.read_text()
        where = f"file '{spec}'"
    return parse_scenario(text, where)


def parse_scenario(text: str, where: str = "scenario") -> Scenario:
    try:
        raw = yaml_load_data(data=text)
    except Exception as e:  # malformed YAML
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ScenarioError(f"{where} is not valid YAML: {first}") from None
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where} must be a mapping of fields, got {type(raw).__name__}")
    _unknown_fields(raw, Scenario, "")
    try:
        scenario = yaml_load_typed(schema=Scenario, data=text)
    except Exception as e:
        raise ScenarioError(f"{where}: {str(e).strip().splitlines()[0]}") from None
    validate(scenario)
    return scenario


def _positive(value: float, name: str) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ScenarioError(f"{name} must be a positive number, got {value!r}")


def _list_of(values, n: int, name: str) -> None:
    if len(values) != n:
        raise ScenarioError(f"{name} must have {n} entries, got {len(values)}")


def validate(s: Scenario) -> Scenario:
    """Checks every field a run depends on; raises ScenarioError on the first problem."""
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
    _positive(m.time_step, "simulation.time_step")
    _positive(m.accuracy, "simulation.accuracy")
    _positive(m.log_period, "simulation.log_period")
    if m.backend not in backend_names():
        raise ScenarioError(
            f"simulation.backend '{m.backend}' is unknown; allowed: {', '.join(backend_names())}"
        )
    if m.time_step > 0.01:
        raise ScenarioError(f"simulation.time_step must be <= 0.01 s, got {m.time_step}")
    _validate_hand_and_digital(s)
    return s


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


def gamma_at(g: Gamma, t: float) -> float:
    """γ_s(t) in radians (used by tests and plots; the diagram uses a TrajectorySource)."""
    if g.kind == "constant":
        return math.radians(g.gamma_deg)
    a, b = math.radians(g.from_deg), math.radians(g.to_deg)
    if t < g.t0:
        return a
    return b + (a - b) * math.exp(-g.rate * (t - g.t0))
