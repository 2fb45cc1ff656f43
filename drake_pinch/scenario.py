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
    # m, the tip mesh's edge along the rolling direction (models.tip_mesh_vtk, planar rings):
    # 2 mm holds the law to ~3 % with ~30 % fewer contact polygons than Drake's sphere at 2.5 mm
    resolution_hint: float = 0.002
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
class Scenario:
    name: str = "custom"
    description: str = ""
    fingers: Fingers = field(default_factory=Fingers)
    tips: Tips = field(default_factory=Tips)
    object: ObjectSpec = field(default_factory=ObjectSpec)
    controller: Controller = field(default_factory=Controller)
    initial: Initial = field(default_factory=Initial)
    simulation: Simulation = field(default_factory=Simulation)


# ----------------------------------------------------------------------------------------------
_SECTIONS = {c.__name__: c for c in (Fingers, Tips, ObjectSpec, Gamma, Controller, Initial,
                                     Simulation)}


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
    return s


def gamma_at(g: Gamma, t: float) -> float:
    """γ_s(t) in radians (used by tests and plots; the diagram uses a TrajectorySource)."""
    if g.kind == "constant":
        return math.radians(g.gamma_deg)
    a, b = math.radians(g.from_deg), math.radians(g.to_deg)
    if t < g.t0:
        return a
    return b + (a - b) * math.exp(-g.rate * (t - g.t0))
