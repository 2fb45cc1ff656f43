"""The checks of a scenario that has loaded (drake_pinch.schema, every field of its type): the
values a run depends on, in range and consistent with each other, and the cost bounds. The
fields a single plant reads are checked by that plant's BackendConfig (drake_pinch.backends).
"""

import math
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import GetIntegrationSchemes

from .backends import BackendConfig, backend_config, backend_names
from .profiles import profile_for
from .schema import (
    AUTO_SCHEME,
    FAST_SCHEME,
    GAMMA_KINDS,
    LSODA_SCHEME,
    SHAPES,
    SHAPES_3D,
    SIMULATION_ALIASES,
    Drive,
    Scenario,
    ScenarioError,
    Settle,
)
from .text import printable
from .typed_yaml import show, struct_fields

#: Cost bounds (validate refuses more unless force=True; `drake-pinch run --force`).
#: 5e7 plant steps: ~2.3 days at the measured ~250 MultibodyPlant steps per wall second.
MAX_PLANT_STEPS = 5e7
#: 1e6 logged samples (1000 s at the default 1 ms): ~40 doubles per sample over all loggers,
#: ~0.3 GB, up to several times that while running and saving (Drake's logs grow by doubling;
#: the Result and the metrics copy them). 5e6 (a 5 s rolling run at log_period 1e-6) was killed
#: for memory on a 24 GiB machine.
MAX_LOG_SAMPLES = 1e6


def positive(value: float, name: str) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ScenarioError(f"{name} must be a positive number, got {value!r}")


def list_of(values, n: int, name: str) -> None:
    if len(values) != n:
        raise ScenarioError(f"{name} must have {n} entries, got {len(values)}")


def _finite(value, name: str) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value)):
        raise ScenarioError(f"{name} must be a finite number, got {value!r}")



def _check_cost(s: Scenario, config: type[BackendConfig]) -> None:
    """Refuses a scenario whose run would take absurd time or memory (the limits above, and
    the plant's own: BackendConfig.check_cost)."""
    m = s.simulation
    hint = " (or rerun with --force)"
    steps, how = config.plant_steps(s)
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
    samples = m.duration / config.logged_period(s)
    if samples > MAX_LOG_SAMPLES:
        raise ScenarioError(
            f"simulation.duration / simulation.log_period = {samples:.3g} logged samples, more "
            f"than the limit of {MAX_LOG_SAMPLES:.0e}: lengthen the log period{hint}")
    config.check_cost(s, hint)


def check_finite(obj, path: str = "") -> None:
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
            check_finite(v, f"{path}[{i}]")
        return
    for name in struct_fields(type(obj)) or ():
        check_finite(getattr(obj, name), f"{path}.{name}" if path else name)


def map_aliases(s: Scenario) -> None:
    """Moves the deprecated simulation.time_step / accuracy into the embedded configs."""
    m = s.simulation
    for alias, (section, name) in SIMULATION_ALIASES.items():
        value = getattr(m, alias)
        if value is not None:
            setattr(getattr(m, section), name, value)
            setattr(m, alias, None)


def _needs(what: str, wanted) -> str:
    """'<what> needs simulation.backend 'a' (or 'b')', from the registry."""
    names = [n for n in backend_names() if wanted(backend_config(n))]
    return f"{what} needs simulation.backend {' or '.join(repr(n) for n in names) or '(none)'}"


def _check_plant_choice(s: Scenario, config: type[BackendConfig]) -> None:
    """The object and the tip model against what the chosen plant builds."""
    o, t = s.object, s.tips
    if o.shape in SHAPES_3D and not config.three_d:
        raise ScenarioError(_needs(f"object.shape '{o.shape}' is 3-D: it",
                                   lambda c: c.three_d))
    models = []
    for n in backend_names():
        models += [m for m in backend_config(n).tip_models if m not in models]
    if t.model not in models:
        raise ScenarioError(f"tips.model '{printable(str(t.model))}' is not one of "
                            f"{', '.join(models)}")
    if t.model not in config.tip_models:
        raise ScenarioError(_needs(f"tips.model '{t.model}'", lambda c: t.model in c.tip_models))



def validate(s: Scenario, force: bool = False) -> Scenario:
    """Checks every field a run depends on; raises ScenarioError on the first problem.

    Every number at any depth must be finite. With force=False a run that would take absurd
    time or memory (MAX_PLANT_STEPS, MAX_LOG_SAMPLES, MAX_TIP_TETRAHEDRA) is refused too.
    """
    map_aliases(s)
    check_finite(s)
    f = s.fingers
    for name, vals in (("masses", f.masses), ("lengths", f.lengths), ("inertias", f.inertias)):
        list_of(vals, 3, f"fingers.{name}")
        for i, v in enumerate(vals):
            positive(v, f"fingers.{name}[{i}]")
    positive(f.spacing, "fingers.spacing")
    t = s.tips
    for name in ("radius", "friction"):  # the plant's own tip fields: its BackendConfig
        positive(getattr(t, name), f"tips.{name}")
    o = s.object
    if o.shape not in SHAPES:
        raise ScenarioError(f"object.shape '{o.shape}' is unknown; allowed: {', '.join(SHAPES)}")
    for name in ("mass", "thickness", "width", "radius"):
        positive(getattr(o, name), f"object.{name}")
    if o.height is not None:
        positive(o.height, "object.height")
    list_of(o.side_angles_deg, 2, "object.side_angles_deg")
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
    positive(c.f_d, "controller.f_d")
    positive(c.k_v, "controller.k_v")
    g = c.gamma
    if g.kind not in GAMMA_KINDS:
        raise ScenarioError(
            f"controller.gamma.kind '{g.kind}' is unknown; allowed: {', '.join(GAMMA_KINDS)}"
        )
    for name in ("gamma_deg", "from_deg", "to_deg"):
        v = getattr(g, name)
        if not -180 < v < 180:
            raise ScenarioError(f"controller.gamma.{name} must lie in (-180, 180), got {v}")
    positive(g.rate, "controller.gamma.rate")
    if g.t0 < 0:
        raise ScenarioError(f"controller.gamma.t0 must be >= 0, got {g.t0}")
    i = s.initial
    list_of(i.object_position, 2, "initial.object_position")
    list_of(i.contact_heights, 2, "initial.contact_heights")
    list_of(i.elbows, 2, "initial.elbows")
    for k, e in enumerate(i.elbows):
        if e not in (-1, 1):
            raise ScenarioError(f"initial.elbows[{k}] must be -1 or 1, got {e}")
    positive(i.force, "initial.force")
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
    positive(m.duration, "simulation.duration")
    positive(m.plant.time_step, "simulation.plant.time_step")
    positive(m.simulator.accuracy, "simulation.simulator.accuracy")
    positive(m.simulator.max_step_size, "simulation.simulator.max_step_size")
    positive(m.log_period, "simulation.log_period")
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
    config = backend_config(m.backend)
    _check_run_inputs(s)
    _check_plant_choice(s, config)
    _validate_hand_and_digital(s)
    config.check(s)
    _check_settle(m.settle)
    if not force:
        _check_cost(s, config)
    return s




def _validate_hand_and_digital(s: Scenario) -> None:
    """The checks of the `hand` and `digital` sections and of the 3-D shapes."""
    o, h, d = s.object, s.hand, s.digital
    if o.shape == "cube":
        positive(o.side, "object.side")
    if o.shape == "mesh":
        if not o.mesh.endswith(".obj"):
            raise ScenarioError(f"object.mesh must name a .obj file, got {o.mesh!r}")
        if not Path(o.mesh).is_file():
            raise ScenarioError(f"object.mesh file '{o.mesh}' does not exist")
    list_of(h.position, 3, "hand.position")
    list_of(h.rpy_deg, 3, "hand.rpy_deg")
    for name, vals in (("position", h.position), ("rpy_deg", h.rpy_deg)):
        for i, v in enumerate(vals):
            _finite(v, f"hand.{name}[{i}]")
    list_of(h.com, 3, "hand.com")
    list_of(h.link_widths, 3, "hand.link_widths")
    for i, c in enumerate(h.com):
        positive(c, f"hand.com[{i}]")
        positive(h.link_widths[i], f"hand.link_widths[{i}]")
    for name in ("hub_mass", "joint1_kp", "joint1_kd", "object_resolution_hint", "gear_ratio"):
        positive(getattr(h, name), f"hand.{name}")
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



def _validate_drive(dr: Drive) -> None:
    for name in ("rotor_inertia", "joint_viscous", "joint_coulomb"):
        v = getattr(dr, name)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise ScenarioError(f"hand.drive.{name} must be a number >= 0, got {v!r}")
    positive(dr.coulomb_speed, "hand.drive.coulomb_speed")
    for name in ("nominal_voltage", "no_load_speed_rpm", "armature_resistance",
                 "voltage_limit"):
        positive(getattr(dr.motor, name), f"hand.drive.motor.{name}")




def _check_run_inputs(s: Scenario) -> None:
    """Checks a run depends on that the field-by-field checks miss: the tip radius against
    the fingers' geometry, the digital loop's seed (a mesh object's file: _check_mesh, called
    before the profile reads it)."""
    t, d = s.tips, s.digital
    shortest = min(s.fingers.lengths)
    if t.radius > shortest:
        raise ScenarioError(
            f"tips.radius {t.radius:g} m is outside the range the fingers allow, (0, "
            f"{shortest:g}] m (no larger than the shortest link, fingers.lengths): tips.radius "
            f"is in metres ({t.radius * 1e3:g} mm given; 10 mm is 0.01)")
    if isinstance(d.seed, bool) or not isinstance(d.seed, int) or not 0 <= d.seed < 2**32:
        raise ScenarioError(f"digital.seed must be a whole number in 0..2**32-1, got "
                            f"{show(d.seed)}")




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
        positive(getattr(st, name), f"simulation.settle.{name}")
    if st.period > st.hold:
        raise ScenarioError(f"simulation.settle.period ({st.period:g} s) must be at most "
                            f"simulation.settle.hold ({st.hold:g} s): the hold window needs "
                            "at least two checks")

