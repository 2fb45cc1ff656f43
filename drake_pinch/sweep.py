"""``drake-pinch sweep``: many runs of one base scenario over axes of any scenario field, on a
local process pool or a Dask cluster, into one table (``results.csv``).

A SPEC is a YAML file::

    name: my-sweep                      # names the default output folder
    description: what it asks           # optional
    study: roa                          # optional: also draw that study's maps (its axes)
    base: paper-parallel                # a preset, or a scenario file (relative to the SPEC)
    set:                                # optional: fields every run shares
      simulation.duration: 2.0
    axes:                               # the runs are the product of these axes
      - {path: controller.k_v, logspace: {start: 0.002, stop: 0.02, num: 4}}
      - {path: tips.friction, values: [0.5, 1.0]}
      - zip:                            # equal-length axes stepped together
          - {path: "initial.contact_heights[0]", linspace: {start: 0.002, stop: 0.01, num: 5}}
          - {path: "initial.contact_heights[1]", linspace: {start: -0.002, stop: -0.01, num: 5}}
      - {path: object.mass, uniform: {low: 0.02, high: 0.08, num: 8, seed: 1}}
      - {path: tips.friction, normal: {mean: 1.0, std: 0.1, num: 8, seed: 2}}
      - latin_hypercube: {num: 16, seed: 3, ranges: {object.mass: [0.02, 0.08],
                                                     tips.friction: [0.5, 1.5]}}
      - {path: object.vertices, random_polygon: {num: 10, seed: 4, vertices: [5, 9],
                                                 half_width: [0.008, 0.011],
                                                 half_height: [0.012, 0.022]}}

``logspace`` takes the end values themselves (numpy's geomspace). A path is dotted with list
indices (``initial.contact_heights[0]``); see :func:`set_field`. Every generated scenario is
validated before anything runs; a bad SPEC raises :class:`SpecError` naming the axis or field.

Runs: each worker receives its scenario as YAML text (``yaml_dump_typed``) and builds its own
diagram, so nothing of pydrake is pickled. A run's input hash is the SHA-256 of that text (plus
its seed, for sampled axes). Rows are appended to ``results.csv`` as runs finish (one write
and fsync per row, taken back if it fails); ``resume`` skips every hash already in the table
and drops a last line cut short by a kill. Runs that raise on their own input, diverge or lose
the grasp are rows with their status and message; they never stop the sweep. A run the machine
or the cluster failed (no space, a killed worker, a lost scheduler) is no row: the sweep stops
with RunLost and ``resume`` runs it again. One sweep at a time writes a folder (OutLock). The
format, the bounds and the exit codes for users: docs/sweeps.md. The ``index`` column is the
run's place in the SPEC that ran it; a row is identified by its hash (a resumed SPEC may list
the same axes in another order, and then numbers its new runs its own way).

The table is CSV only. Parquet (pyarrow, a ~40 MB wheel) was left out: a Parquet file is
written whole, so it cannot take the one-fsync'ed-row-per-finished-run appends that make a
killed sweep lose nothing, and a sweep's table (10⁴ rows × ~40 columns is a few MB) reads in
well under a second as CSV. ``pandas.read_csv(p).to_parquet(q)`` converts one when wanted.
"""

from __future__ import annotations

import contextlib
import copy
import csv
import errno
import hashlib
import io
import json
import math
import os
import re
import socket
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .progress import Progress
from .scenario import (
    Scenario,
    ScenarioError,
    _parse_path,
    _yaml11_float,
    field_key,
    get_field,
    load_scenario,
    read_text_file,
    validate,
    yaml_data,
)
from .scenario import set_field as _set_field
from .text import printable

CLUSTER_HINT = "pip install 'drake_pinch[cluster]'"


class SpecError(ValueError):
    """A sweep SPEC that cannot run; the message names the axis or field and what is allowed."""


class EngineError(RuntimeError):
    """The engine cannot start: a missing extra or an unreachable scheduler (exit 2)."""


class OutInUse(ValueError):
    """--out is locked by another sweep (exit 2); the message names the holder."""


class RunLost(RuntimeError):
    """The sweep stopped because of the machine or the cluster, not because of a run's input:
    a row that could not be written, a run that failed for want of disk or memory, a killed
    worker process, a lost scheduler (exit 3). Every row already in the table is whole;
    ``--resume`` runs the rest."""


# ----------------------------------------------------------------------------------------------
# Setting a field by dotted path: scenario's parser and setter (one of each in the project)


def parse_path(path: str) -> list[str | int]:
    """'initial.contact_heights[0]' -> ['initial', 'contact_heights', 0] (scenario's parser)."""
    if not isinstance(path, str) or not path:
        raise ScenarioError(f"a field path must be a non-empty string, got {_short(path)}")
    return _parse_path(path)


def set_field(scenario: Scenario, path: str, value, check: bool = True) -> Scenario:
    """scenario.set_field (dotted path with list indices, the value converted to the field's
    declared type or refused), then, with `check`, the whole scenario re-validated."""
    _set_field(scenario, path, value)
    if check:
        validate(scenario)
    return scenario


# ----------------------------------------------------------------------------------------------
# SPEC: axes and the runs they make

SPEC_KEYS = ("name", "description", "base", "set", "axes", "study")
GRID_KINDS = ("values", "linspace", "logspace")
RANDOM_KINDS = ("uniform", "normal", "random_polygon")
JOINT_KINDS = ("zip", "latin_hypercube")


@dataclass
class Point:
    """One step of an axis: the fields it sets and the seed that drew them (if sampled)."""

    values: dict
    seeds: tuple = ()


@dataclass
class Run:
    index: int
    values: dict  # axis path -> value
    scenario_yaml: str
    seed: str  # "" or the seeds of the sampled axes, ';'-joined
    hash: str


@dataclass
class Spec:
    name: str
    description: str
    base: Scenario
    fixed: dict
    axes: list[list[Point]]
    paths: list[str]  # one table column per path, in axis order
    study: str | None = None
    source: str = ""
    runs: list[Run] = field(default_factory=list)
    duplicates: int = 0


def _mapping(v, where: str, keys: Iterable[str]) -> dict:
    keys = tuple(keys)
    if not isinstance(v, dict):
        raise SpecError(f"{where} must be a mapping with {', '.join(keys)}; got {v!r}")
    extra = [k for k in v if k not in keys]
    missing = [k for k in keys if k not in v]
    if extra:
        raise SpecError(f"{where}: unknown key '{extra[0]}'; allowed: {', '.join(keys)}")
    if missing:
        raise SpecError(f"{where}: missing '{missing[0]}' (needs {', '.join(keys)})")
    return v


def _number(v, where: str) -> float:
    v = _yaml11_float(v)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise SpecError(f"{where} must be a finite number, got {v!r}")
    return float(v)


def _count(v, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise SpecError(f"{where} must be a whole number >= 1 (an axis cannot be empty), "
                        f"got {v!r}")
    return v


def _seed(v, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise SpecError(f"{where} must be a whole number >= 0, got {v!r}")
    return v


def _pair(v, where: str, integer: bool = False) -> tuple:
    if not (isinstance(v, list) and len(v) == 2):
        raise SpecError(f"{where} must be [low, high], got {v!r}")
    lo, hi = (_count(x, where) if integer else _number(x, where) for x in v)
    if hi < lo:
        raise SpecError(f"{where} must be [low, high] with low <= high, got {v!r}")
    return lo, hi


def random_convex_polygon(rng: np.random.Generator, n_vertices: tuple[int, int],
                          half_width: tuple[float, float],
                          half_height: tuple[float, float]) -> list[list[float]]:
    """A convex polygon, counter-clockwise, centred on its vertex mean: `n` points on an
    ellipse of random half-axes at jittered angles (points on an ellipse are in convex
    position), so its x extent is about 2·half_width (the gap between the fingers) and its y
    extent about 2·half_height (room for the contacts)."""
    n = int(rng.integers(n_vertices[0], n_vertices[1] + 1))
    a = rng.uniform(*half_width)
    b = rng.uniform(*half_height)
    base = np.arange(n) * 2 * np.pi / n + rng.uniform(0, 2 * np.pi)
    ang = np.sort(base + rng.uniform(-0.3, 0.3, n) * np.pi / n)
    P = np.stack([a * np.cos(ang), b * np.sin(ang)], axis=1)
    P -= P.mean(axis=0)
    return [[float(f"{x:.6g}"), float(f"{y:.6g}")] for x, y in P]


def _axis_1d(ax: dict, where: str) -> tuple[str, list[Point]]:
    """A single-path axis: {path: P, <kind>: ...}."""
    kinds = [k for k in (*GRID_KINDS, *RANDOM_KINDS) if k in ax]
    extra = [k for k in ax if k not in ("path", *GRID_KINDS, *RANDOM_KINDS)]
    if extra:
        raise SpecError(f"{where}: unknown key '{extra[0]}'; an axis has 'path' and one of "
                        f"{', '.join((*GRID_KINDS, *RANDOM_KINDS))} (or is a "
                        f"{' or '.join(JOINT_KINDS)} mapping)")
    if "path" not in ax:
        raise SpecError(f"{where}: missing 'path' (the scenario field it varies)")
    if len(kinds) != 1:
        raise SpecError(f"{where} ('{ax['path']}') needs exactly one of "
                        f"{', '.join((*GRID_KINDS, *RANDOM_KINDS))}")
    path, kind, arg = ax["path"], kinds[0], ax[kinds[0]]
    where = f"{where} ('{path}')"
    try:
        parse_path(path)
    except ScenarioError as e:
        raise SpecError(f"{where}: {e}") from None
    seeds: tuple = ()
    if kind == "values":
        if not isinstance(arg, list):
            raise SpecError(f"{where}: values must be a list, got {arg!r}")
        vals = list(arg)
    elif kind in ("linspace", "logspace"):
        m = _mapping(arg, f"{where}.{kind}", ("start", "stop", "num"))
        lo, hi = _number(m["start"], f"{where}.{kind}.start"), _number(
            m["stop"], f"{where}.{kind}.stop")
        num = _count(m["num"], f"{where}.{kind}.num")
        if kind == "logspace":
            if lo <= 0 or hi <= 0:
                raise SpecError(f"{where}.logspace: start and stop must be > 0 (they are the "
                                f"end values, spaced geometrically), got {lo}, {hi}")
            vals = np.geomspace(lo, hi, num).tolist()
        else:
            vals = np.linspace(lo, hi, num).tolist()
    elif kind == "uniform":
        m = _mapping(arg, f"{where}.uniform", ("low", "high", "num", "seed"))
        lo, hi = _pair([m["low"], m["high"]], f"{where}.uniform low/high")
        seed = _seed(m["seed"], f"{where}.uniform.seed")
        vals = np.random.default_rng(seed).uniform(
            lo, hi, _count(m["num"], f"{where}.uniform.num")).tolist()
        seeds = (seed,)
    elif kind == "normal":
        m = _mapping(arg, f"{where}.normal", ("mean", "std", "num", "seed"))
        mu, sd = _number(m["mean"], f"{where}.normal.mean"), _number(m["std"],
                                                                     f"{where}.normal.std")
        if sd < 0:
            raise SpecError(f"{where}.normal.std must be >= 0, got {sd}")
        seed = _seed(m["seed"], f"{where}.normal.seed")
        vals = np.random.default_rng(seed).normal(
            mu, sd, _count(m["num"], f"{where}.normal.num")).tolist()
        seeds = (seed,)
    else:  # random_polygon: each sample drawn from its own seed, seed + k
        m = _mapping(arg, f"{where}.random_polygon",
                     ("num", "seed", "vertices", "half_width", "half_height"))
        num = _count(m["num"], f"{where}.random_polygon.num")
        seed = _seed(m["seed"], f"{where}.random_polygon.seed")
        nv = _pair(m["vertices"], f"{where}.random_polygon.vertices", integer=True)
        if nv[0] < 3:
            raise SpecError(f"{where}.random_polygon.vertices: a polygon needs >= 3 vertices")
        hw = _pair(m["half_width"], f"{where}.random_polygon.half_width")
        hh = _pair(m["half_height"], f"{where}.random_polygon.half_height")
        pts = [Point({path: random_convex_polygon(np.random.default_rng(seed + k), nv, hw,
                                                   hh)}, (seed + k,)) for k in range(num)]
        return path, pts
    if not vals:
        raise SpecError(f"{where}: the axis is empty; give at least one value")
    return path, [Point({path: v}, seeds) for v in vals]


def _axis(ax, where: str) -> tuple[list[str], list[Point]]:
    if not isinstance(ax, dict):
        raise SpecError(f"{where} must be a mapping (path + values/linspace/..., zip or "
                        f"latin_hypercube), got {ax!r}")
    if "zip" in ax:
        if len(ax) != 1:
            raise SpecError(f"{where}: a zip axis holds only 'zip' (a list of axes)")
        subs = ax["zip"]
        if not isinstance(subs, list) or len(subs) < 1:
            raise SpecError(f"{where}.zip must be a non-empty list of axes, got {subs!r}")
        parts = [_axis_1d(s, f"{where}.zip[{k}]") if isinstance(s, dict) else
                 _axis(s, f"{where}.zip[{k}]") for k, s in enumerate(subs)]
        n = {len(p[1]) for p in parts}
        if len(n) != 1:
            raise SpecError(f"{where}.zip: the zipped axes have different lengths "
                            f"({', '.join(f'{p[0]}: {len(p[1])}' for p in parts)})")
        pts = [Point({k: v for p in ps for k, v in p.values.items()},
                     tuple(s for p in ps for s in p.seeds)) for ps in zip(*[p[1] for p in parts])]
        return [p[0] for p in parts], pts
    if "latin_hypercube" in ax:
        if len(ax) != 1:
            raise SpecError(f"{where}: a latin_hypercube axis holds only 'latin_hypercube'")
        m = _mapping(ax["latin_hypercube"], f"{where}.latin_hypercube",
                     ("num", "seed", "ranges"))
        num = _count(m["num"], f"{where}.latin_hypercube.num")
        seed = _seed(m["seed"], f"{where}.latin_hypercube.seed")
        ranges = m["ranges"]
        if not isinstance(ranges, dict) or not ranges:
            raise SpecError(f"{where}.latin_hypercube.ranges must map each path to "
                            f"[low, high]; the axis is empty")
        paths = list(ranges)
        bounds = []
        for p in paths:
            try:
                parse_path(p)
            except ScenarioError as e:
                raise SpecError(f"{where}.latin_hypercube: {e}") from None
            bounds.append(_pair(ranges[p], f"{where}.latin_hypercube.ranges['{p}']"))
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=len(paths), seed=np.random.default_rng(seed)).random(num)
        lo, hi = np.array(bounds).T
        X = lo + u * (hi - lo)
        return paths, [Point(dict(zip(paths, row.tolist())), (seed,)) for row in X]
    path, pts = _axis_1d(ax, where)
    return [path], pts


def _yaml_load(text: str, where: str):
    """The SPEC's data through scenario's loader and its guards (duplicate keys, alias
    expansion)."""
    try:
        return yaml_data(text, where)
    except ScenarioError as e:
        raise SpecError(str(e)) from None


#: Runs one SPEC may make (the product of its axes' lengths, counted before any axis is
#: expanded); more is refused unless forced (`drake-pinch sweep --force`). Each run's scenario
#: is validated and kept as text (~5 kB) before anything runs: 10⁵ runs are ~0.5 GB and a
#: minute of checks; the largest study shipped (roa) has 416.
MAX_SWEEP_RUNS = 100_000


def _axis_count(ax) -> int:
    """The number of points an axis makes, read from its raw mapping without expanding it
    (a malformed axis counts 1: _axis reports it)."""
    if not isinstance(ax, dict):
        return 1
    if "zip" in ax and isinstance(ax["zip"], list):
        return max([_axis_count(a) for a in ax["zip"]] or [1])
    for kind in ("latin_hypercube", *RANDOM_KINDS, "linspace", "logspace"):
        m = ax.get(kind)
        if isinstance(m, dict):
            num = m.get("num")
            return num if isinstance(num, int) and not isinstance(num, bool) and num > 0 else 1
    vals = ax.get("values")
    return len(vals) if isinstance(vals, list) and vals else 1


def load_spec(source: str | Path, text: str | None = None, force: bool = False) -> Spec:
    """Reads a SPEC file (or `text`, with relative base paths taken from `source`'s folder),
    builds every run and validates each generated scenario.

    The file is read as a scenario is (scenario.yaml_data: duplicate keys and alias expansion
    refused); the run count is taken from the axes before any is expanded and refused above
    MAX_SWEEP_RUNS; each run's scenario passes validate (its cost bounds too). `force` lifts
    both bounds.

    Raises:
        SpecError: naming the key, axis or field, and what is allowed.
    """
    source = Path(source)
    where = f"SPEC '{printable(str(source))}'"
    if text is None:
        try:
            text = read_text_file(source, "SPEC file")
        except ScenarioError as e:
            raise SpecError(str(e)) from None
    raw = _yaml_load(text, where)
    if not isinstance(raw, dict):
        raise SpecError(f"{where} must be a mapping with keys {', '.join(SPEC_KEYS)}")
    for k in raw:
        if k not in SPEC_KEYS:
            raise SpecError(f"{where}: unknown key '{printable(str(k))}'; allowed: "
                            f"{', '.join(SPEC_KEYS)}")
    if "base" not in raw:
        raise SpecError(f"{where}: missing 'base' (a preset name or a scenario file)")
    name = raw.get("name") or source.stem
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise SpecError(f"{where}: name must be letters, digits, '.', '_' or '-', got "
                        f"{_short(name)}")
    for key in ("base", "description", "study"):
        if raw.get(key) is not None and not isinstance(raw[key], str):
            raise SpecError(f"{where}: {key} must be a string, got {_short(raw[key])}")
    base_ref = raw["base"]
    base_path = source.parent / base_ref
    try:
        base = load_scenario(base_path if base_path.suffix in (".yaml", ".yml")
                             and base_path.exists() else base_ref)
    except ScenarioError as e:
        raise SpecError(f"{where}: base: {e}") from None
    base.simulation.progress = False
    fixed = raw.get("set") or {}
    if not isinstance(fixed, dict):
        raise SpecError(f"{where}: 'set' must map field paths to values, got {_short(fixed)}")
    fixed_keys = {}
    try:
        for p, v in fixed.items():
            parse_path(p)
            fixed_keys[field_key(base, p)] = p
            set_field(base, p, v, check=False)  # validated with the axes' values, per run
    except ScenarioError as e:
        raise SpecError(f"{where}: set: {e}") from None
    axes_raw = raw.get("axes")
    if not isinstance(axes_raw, list) or not axes_raw:
        raise SpecError(f"{where}: 'axes' must be a non-empty list of axes")
    counts = [_axis_count(ax) for ax in axes_raw]
    total = math.prod(counts)
    if total > MAX_SWEEP_RUNS and not force:
        raise SpecError(f"{where}: the axes make {' x '.join(map(str, counts))} = {total:.3g} "
                        f"runs, more than the limit of {MAX_SWEEP_RUNS:.0e}: fewer points per "
                        "axis (or rerun with --force)")
    axes, paths, keys = [], [], {}
    for k, ax in enumerate(axes_raw):
        ps, pts = _axis(ax, f"{where}: axes[{k}]")
        for p in ps:
            label = f"axes[{k}] ('{p}')"
            try:
                key = field_key(base, p)
            except ScenarioError as e:
                raise SpecError(f"{where}: {label}: {e}") from None
            for other, other_label in [*keys.items(), *((fk, f"set '{fp}'")
                                                        for fk, fp in fixed_keys.items())]:
                if key[:len(other)] == other or other[:len(key)] == key:
                    raise SpecError(f"{where}: {label} addresses the same field as "
                                    f"{other_label}; vary each field in one axis only")
            keys[key] = label
        paths += ps
        axes.append(pts)
    study = raw.get("study")
    if study is not None and study not in study_names():
        raise SpecError(f"{where}: study '{printable(study)}' has no figures; studies: "
                        f"{', '.join(study_names())} (or leave 'study' out)")
    spec = Spec(name=name, description=str(raw.get("description") or ""), base=base,
                fixed=dict(fixed), axes=axes, paths=paths, study=study, source=text)
    _make_runs(spec, where, force)
    return spec


def _combos(axes: list[list[Point]]) -> Iterator[tuple[Point, ...]]:
    if not axes:
        yield ()
        return
    for p in axes[0]:
        for rest in _combos(axes[1:]):
            yield (p, *rest)


def scenario_yaml(s: Scenario) -> str:
    from pydrake.common.yaml import yaml_dump_typed

    return yaml_dump_typed(s)


def input_hash(yaml_text: str, seed: str = "") -> str:
    h = hashlib.sha256(yaml_text.encode())
    if seed:
        h.update(f"\nseed: {seed}".encode())
    return h.hexdigest()


def _make_runs(spec: Spec, where: str, force: bool = False) -> None:
    seen = set()
    for combo in _combos(spec.axes):
        values = {k: v for p in combo for k, v in p.values.items()}
        seed = ";".join(str(s) for p in combo for s in p.seeds)
        s = copy.deepcopy(spec.base)
        try:
            for path, v in values.items():
                set_field(s, path, v, check=False)
            validate(s, force=force)
            values = {path: get_field(s, path) for path in values}  # as the run sees them
            # The runs share the SPEC's name: the hash covers what a run depends on, not its
            # place in the sweep, so reordering the axes or growing a grid keeps the finished
            # runs.
            s.name = spec.name
            text = scenario_yaml(s)
        except (ScenarioError, TypeError, AttributeError, IndexError) as e:
            shown = ", ".join(f"{k} = {_short(v)}" for k, v in values.items())
            first = (str(e).strip().splitlines() or [type(e).__name__])[0]
            raise SpecError(f"{where}: run {len(spec.runs) + spec.duplicates} ({shown}): "
                            f"{printable(first)}") from None
        h = input_hash(text, seed)
        if h in seen:
            spec.duplicates += 1
            continue
        seen.add(h)
        spec.runs.append(Run(len(spec.runs), values, text, seed, h))


def _short(v) -> str:
    try:
        t = json.dumps(v)
    except (TypeError, ValueError):
        t = repr(v)
    return printable(t if len(t) <= 40 else t[:37] + "...")


# ----------------------------------------------------------------------------------------------
# The worker: one scenario in, one row out

METRICS = (
    "index", "hash", "seed", "status", "message", "status_time_s", "sim_time_s",
    "equilibrium_ok", "res_parallel_deg", "res_fc_N", "res_eq27_deg", "res_eq23_deg",
    "res_eq24_m2", "res_qdot_rad_s", "settling_time_s", "rest_time_s",
    "max_force_angle_deg", "max_force_angle_after_10ms_deg", "friction_cone_deg",
    "fc1_N", "fc2_N", "dx1_m", "dx2_m", "alpha_deg", "phi0_deg", "rel_orientation_deg",
    "gamma_s_deg", "beta1_deg", "beta2_deg", "eq27_error_deg", "wall_time_s", "cpu_time_s",
)
TIMING = ("wall_time_s", "cpu_time_s")  # the only columns that differ between repeats
STATUS_ERROR = "error"
#: A run that failed because of the machine, not its input (no space, no memory, a file that
#: could not be written): never a row; the sweep stops (exit 3) and --resume runs it again.
STATUS_MACHINE = "machine"
#: The errno values of such failures.
MACHINE_ERRNOS = frozenset(getattr(errno, n) for n in (
    "ENOSPC", "EDQUOT", "EROFS", "EIO", "ENOMEM", "EMFILE", "ENFILE", "EACCES", "EPERM")
    if hasattr(errno, n))


def machine_failure(e: BaseException) -> bool:
    """True for an exception that says the machine failed the run (disk, memory, permission),
    not the run's physics or input."""
    return isinstance(e, MemoryError) or (isinstance(e, OSError)
                                          and e.errno in MACHINE_ERRNOS)


def _signed_max(vals):
    vals = [v for v in vals if v is not None]
    return max(vals, key=abs) if vals else None


def _residuals(report: dict) -> dict:
    """The equilibrium report's residuals grouped into fixed columns (signed, largest |·|)."""

    def pick(pred):
        return _signed_max([v["residual"] for k, v in report.items() if pred(k)])

    return {
        "res_parallel_deg": pick(lambda k: "parallel" in k),
        "res_fc_N": pick(lambda k: k.startswith("f_c")),
        "res_eq27_deg": pick(lambda k: "(27)" in k),
        "res_eq23_deg": pick(lambda k: "(23)" in k),
        "res_eq24_m2": pick(lambda k: "(24)" in k),
        "res_qdot_rad_s": pick(lambda k: "qdot" in k),
    }


def rest_time(result) -> float | None:
    """First time after which the joints stay at rest and both contact forces stay at f_d
    (the speed and force tolerances of the equilibrium report): a static grasp, whatever the
    angle relations; None when the run does not end so."""
    from .metrics import series, tolerances

    ser = series(result)
    tol = tolerances(result)
    fd = result.f_d[:, None]  # the logged f_d
    with np.errstate(invalid="ignore"):
        ok = (np.all(np.abs(ser.f_c - fd) <= tol["force_N"], axis=1)
              & (np.max(np.abs(ser.qdot), axis=1) <= tol["speed"])
              & (np.linalg.norm(ser.v_obj, axis=1) <= tol["speed"]))
    if len(ok) == 0 or not ok[-1]:
        return None
    bad = np.nonzero(~ok)[0]
    return float(ser.t[bad[-1] + 1]) if len(bad) else float(ser.t[0])


def row_from_result(result) -> dict:
    """The table's metric columns of one finished run, from metrics.summarize(result)."""
    from .metrics import summarize

    sm = summarize(result)
    f = sm["final"]
    beta = f.get("beta_deg") or [None, None]
    rel, gam = f.get("relative_orientation_deg"), f.get("gamma_s_deg")
    err = None if rel is None or gam is None else rel - gam
    ok = result.status == "ok"
    row = {
        "status": sm["status"], "message": sm["status_message"] or "",
        "status_time_s": sm["status_time"], "sim_time_s": sm["duration"],
        "equilibrium_ok": bool(sm["equilibrium_ok"]) and ok,
        **_residuals(sm["equilibrium"]),
        "settling_time_s": sm["settling_time"] if ok else None,
        "rest_time_s": rest_time(result) if ok else None,
        "max_force_angle_deg": sm["max_force_angle_deg"],
        "max_force_angle_after_10ms_deg": sm["max_force_angle_after_10ms_deg"],
        "friction_cone_deg": math.degrees(math.atan(result.scenario.tips.friction)),
        "fc1_N": f["contact_force"][0], "fc2_N": f["contact_force"][1],
        "dx1_m": f["deformation"][0], "dx2_m": f["deformation"][1],
        "alpha_deg": f["alpha_deg"], "phi0_deg": f["phi0_deg"],
        "rel_orientation_deg": rel, "gamma_s_deg": gam,
        "beta1_deg": beta[0], "beta2_deg": beta[1],
        # eq. (27): phi2 - phi1 - gamma_s should equal beta_i; the error is what remains.
        "eq27_error_deg": None if err is None or beta[0] is None else
        _signed_max([err - beta[0], err - beta[1]]),
    }
    return row


def execute(task: dict) -> dict:
    """Runs one task in a worker (a pool process or a Dask worker) and returns its row.

    task: {"index", "hash", "seed", "yaml" (the scenario), "keep" (a folder for result.npz +
    summary.json, or None), "html" (also write keep/recording.html)}. Never raises for a run's
    own failure: the row's status is "error" and the message says what happened.
    """
    os.environ.setdefault("MPLBACKEND", "Agg")
    from .metrics import Settler
    from .scenario import parse_scenario
    from .sim import simulate

    t0, c0 = time.perf_counter(), time.process_time()
    base = {"index": task["index"], "hash": task["hash"], "seed": task.get("seed", "")}
    try:
        s = parse_scenario(task["yaml"], f"run {task['index']}")
        s.simulation.progress = False
        kwargs = {}
        if task.get("html"):
            from .visualize import start_meshcat

            kwargs = {"meshcat": start_meshcat(),
                      "html": str(Path(task["keep"]) / "recording.html")}
        result = simulate(s, observer=Settler.for_run(s), **kwargs)
        try:
            row = row_from_result(result)
        except Exception as e:  # e.g. a run that diverged at its first step: keep its status
            first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            row = {"status": result.status if result.status != "ok" else STATUS_ERROR,
                   "message": f"{result.status_message} (no metrics: {first})".strip(),
                   "status_time_s": result.status_time}
        if task.get("keep"):
            from .metrics import save

            save(result, task["keep"])  # result.npz + summary.json
    except Exception as e:  # a row, never an aborted sweep
        first = str(e).strip().splitlines()[0] if str(e).strip() else ""
        row = {"status": STATUS_MACHINE if machine_failure(e) else STATUS_ERROR,
               "message": f"{type(e).__name__}: {first}"}
    # CPU time of this process: the cost of a run, whatever else shares the machine.
    row["wall_time_s"], row["cpu_time_s"] = time.perf_counter() - t0, time.process_time() - c0
    return {**base, **row}


# ----------------------------------------------------------------------------------------------
# Engines


def _worker_init(parent: int) -> None:
    """A pool worker's start. It leaves Ctrl-C to the parent, which stops it (a run interrupted
    in a worker would otherwise come back as a row with status 'interrupted'); SIGTERM, the
    parent's way to stop it, removes its temporary model folders and ends it at once
    (_worker_exit; the runs' own SIGTERM handling is off, sim.END_RUN_ON_SIGNALS); and it dies
    with its parent, also when the parent is killed with SIGKILL (_die_with_parent)."""
    import signal

    from . import sim

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _worker_exit)
    sim.END_RUN_ON_SIGNALS = False
    _die_with_parent(parent)


def _worker_exit(signum=15, frame=None) -> None:
    from .models import remove_model_folders

    with contextlib.suppress(Exception):
        remove_model_folders()
    os._exit(128 + signum)


#: Seconds between a worker's checks that its parent is alive (the watchdog thread).
WATCHDOG_PERIOD_S = 1.0


def _die_with_parent(parent: int) -> None:
    """Linux's parent-death signal (prctl PR_SET_PDEATHSIG: SIGTERM, so _worker_exit cleans
    up), and a watchdog thread that polls the parent's pid, for other systems and for a
    main thread that does not get to run the signal handler. The signal fires when the
    parent's thread that started the worker ends: the pools here are driven from the main
    thread (ProcessPoolExecutor starts spawn workers in the thread that submits)."""
    import signal
    import threading

    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass

    def watch():
        while os.getppid() == parent:
            time.sleep(WATCHDOG_PERIOD_S)
        _worker_exit()

    if os.getppid() != parent:  # the parent died before the signal was armed
        _worker_exit()
    threading.Thread(target=watch, name="drake-pinch-watchdog", daemon=True).start()


RUNS_PER_POOL = 50  # per worker: a fresh pool after that many runs (see _local_results)


def _local_results(tasks: list[dict], jobs: int) -> Iterator[dict]:
    """A spawn-context process pool of `jobs` workers. pydrake 1.51 does not free Python
    LeafSystems, so a worker's memory grows with each run: the tasks go in batches of
    RUNS_PER_POOL per worker, each on a fresh pool. (ProcessPoolExecutor's own
    max_tasks_per_child hangs on Python 3.11 once every worker has retired at the same time:
    no replacement is started.)"""
    size = RUNS_PER_POOL * jobs
    for k in range(0, len(tasks), size):
        yield from _pool_results(tasks[k:k + size], jobs)


def _pool_results(tasks: list[dict], jobs: int) -> Iterator[dict]:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    pool = ProcessPoolExecutor(max_workers=min(jobs, len(tasks)),
                               mp_context=mp.get_context("spawn"), initializer=_worker_init,
                               initargs=(os.getpid(),))
    finished = False
    try:
        pending = {pool.submit(execute, t): t for t in tasks}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                task = pending.pop(fut)
                try:
                    yield fut.result()
                except BrokenProcessPool:
                    raise RunLost(
                        f"a worker process died (run {task['index']} or one beside it was "
                        "killed); the finished runs are in the table: rerun with --resume"
                    ) from None
        finished = True
    finally:
        if not finished:  # Ctrl-C or an error here: stop the runs under way, now
            for p in list((getattr(pool, "_processes", None) or {}).values()):
                p.terminate()
        pool.shutdown(wait=finished, cancel_futures=True)


def require_dask() -> None:
    """Raises EngineError (with the pip command) when Dask distributed is not installed."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise EngineError(f"--engine dask needs the cluster extra: {CLUSTER_HINT}") from None


#: Seconds a --scheduler address has to accept a connection and answer Dask's handshake.
CONNECT_TIMEOUT_S = 10.0
#: Seconds a sweep waits with runs left and no worker at the scheduler before it stops
#: (exit 3; `drake-pinch sweep --worker-timeout`).
NO_WORKERS_TIMEOUT_S = 120.0


def _connect(scheduler: str, timeout: float):
    """A Client of the scheduler at `scheduler`, or EngineError within about `timeout` s: an
    address that does not accept a connection, or one whose service does not answer Dask's
    handshake (an HTTP server, a silent listener)."""
    from distributed import Client
    from distributed.comm import get_address_host_port

    try:
        host, port = get_address_host_port(scheduler)
    except (ValueError, TypeError) as e:
        raise EngineError(f"--scheduler '{scheduler}' is not a scheduler address "
                          f"(tcp://HOST:PORT): {e}") from None
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as e:
        why = e.strerror or type(e).__name__.replace("Error", " error").lower()
        raise EngineError(f"the Dask scheduler at {scheduler} does not answer: {why} (waited "
                          f"up to {timeout:g} s)") from None
    import threading

    got: dict = {}

    def attempt():  # Client's own timeout does not cover a service that never replies
        try:
            got["client"] = Client(scheduler, timeout=f"{timeout}s",
                                   set_as_default=False)
        except BaseException as e:  # noqa: BLE001 - reported below as one line
            got["error"] = e

    t = threading.Thread(target=attempt, name="drake-pinch-connect", daemon=True)
    t.start()
    t.join(timeout)
    if "client" in got:
        return got["client"]
    e = got.get("error")
    first = "no reply" if e is None else (str(e).strip().splitlines() or [type(e).__name__])[0]
    raise EngineError(f"{scheduler} accepts connections but is not a Dask scheduler (no Dask "
                      f"handshake within {timeout:g} s: {first[:120]})")


def _quiet_dask() -> None:
    """Dask's own log lines (a lost connection logs a traceback) stay out of the one-line
    outcome of a sweep; its workers started here inherit the setting."""
    import logging

    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "critical")
    names = [n for n in logging.root.manager.loggerDict
             if n.split(".")[0] in ("distributed", "tornado")]
    for name in {"distributed", "distributed.client", "tornado", *names}:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)


def dask_client(jobs: int, scheduler: str | None, timeout: float | None = None):
    """(client, cluster): the scheduler at `scheduler` (reached within `timeout` s, default
    CONNECT_TIMEOUT_S), or a LocalCluster of `jobs` workers (cluster None with a scheduler).
    Raises EngineError, before anything is written."""
    require_dask()
    _quiet_dask()
    if scheduler:
        return _connect(scheduler, CONNECT_TIMEOUT_S if timeout is None else timeout), None
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    return Client(cluster), cluster


def _lost_row(task: dict, message: str) -> dict:
    return {"index": task["index"], "hash": task["hash"], "seed": task["seed"],
            "status": STATUS_ERROR, "message": message}


def _dask_results(tasks: list[dict], client, worker_timeout: float = NO_WORKERS_TIMEOUT_S
                  ) -> Iterator[dict]:
    """Rows from the cluster as they finish. A worker lost under a run is Dask's to retry (the
    scheduler reschedules the run, up to its `allowed-failures`); a run that still cannot
    finish (KilledWorker) is an `error` row. No worker for `worker_timeout` s with runs left,
    or the scheduler lost, raises RunLost: never a silent wait."""
    from distributed import KilledWorker

    futures = client.map(execute, tasks, key=[f"drake-pinch-{t['hash']}" for t in tasks],
                         pure=False)
    pending = dict(zip(futures, tasks))
    where = getattr(client, "scheduler", None)
    where = getattr(where, "address", None) or "the scheduler"
    idle_since = None
    try:
        while pending:
            done = [f for f in pending if f.done()]
            for fut in done:
                task = pending.pop(fut)
                if fut.status == "finished":
                    yield fut.result()
                    continue
                e = fut.exception() if fut.status == "error" else None
                if isinstance(e, KilledWorker):
                    yield _lost_row(task, f"KilledWorker: the run ended every worker that "
                                          f"took it (Dask retried it): {e}")
                elif e is not None:
                    first = (str(e).strip().splitlines() or [""])[0]
                    raise RunLost(f"run {task['index']} could not run on the cluster: "
                                  f"{type(e).__name__}: {first}; the finished runs are in "
                                  "the table: rerun with --resume")
                else:
                    raise RunLost(f"lost the Dask scheduler at {where} (run {task['index']} "
                                  f"was {fut.status}); the finished runs are in the table: "
                                  "rerun with --resume")
            if done:
                continue
            if client.status != "running":
                raise RunLost(f"lost the Dask scheduler at {where} ({len(pending)} runs "
                              "left); the finished runs are in the table: rerun with --resume")
            workers = client.scheduler_info().get("workers", {})
            if workers:
                idle_since = None
            elif idle_since is None:
                idle_since = time.monotonic()
            elif time.monotonic() - idle_since > worker_timeout:
                raise RunLost(f"no Dask worker at {where} for {worker_timeout:g} s with "
                              f"{len(pending)} runs left; the finished runs are in the table: "
                              "start workers and rerun with --resume")
            time.sleep(0.2)
    finally:
        if pending:
            with contextlib.suppress(Exception):
                client.cancel(list(pending))


def results(tasks: list[dict], engine: str = "local", jobs: int = 1,
            scheduler: str | None = None, client=None,
            worker_timeout: float = NO_WORKERS_TIMEOUT_S) -> Iterator[dict]:
    """Rows of `tasks` (see :func:`execute`) in the order they finish. The dask engine uses
    `client` when given (see :func:`dask_client`), else connects (and closes) itself."""
    if not tasks:
        return iter(())
    if engine != "dask":
        return _local_results(tasks, jobs)
    if client is not None:
        return _dask_results(tasks, client, worker_timeout)

    def own():
        c, cluster = dask_client(jobs, scheduler)
        try:
            yield from _dask_results(tasks, c, worker_timeout)
        finally:
            _close(c, cluster)

    return own()


def _close(client, cluster) -> None:
    with contextlib.suppress(Exception):
        client.close(timeout=5)
    if cluster is not None:
        with contextlib.suppress(Exception):
            cluster.close(timeout=10)


# ----------------------------------------------------------------------------------------------
# The table


LOCK_FILE = ".sweep.lock"


def _holder_alive(text: str) -> bool | None:
    """Whether the process a lock file names still runs: None when it is on another host
    (or the file names none)."""
    m = re.match(r"pid (\d+) on (\S+)", text)
    if not m or m.group(2) != socket.gethostname():
        return None
    try:
        os.kill(int(m.group(1)), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class OutLock:
    """An exclusive lock on a sweep's folder (``OUT/.sweep.lock``, ``flock``), held for the
    sweep's life: one writer per table. The kernel releases it when the holder exits in any
    way (SIGKILL included), so a lock left by a dead process never blocks; its file then still
    names that process, and taking it over says so. The file records ``pid N on HOST since
    TIME`` of the holder, which a second sweep names when it is refused."""

    def __init__(self, folder: Path):
        import fcntl

        self.path = Path(folder) / LOCK_FILE
        self.stale = ""
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode(errors="replace").strip() or "a process"
            os.close(fd)
            if _holder_alive(holder) is False:
                holder += (", which has ended: a process it started still holds the lock; end "
                           "that process")
            raise OutInUse(f"--out '{folder}' is in use by another sweep ({holder}); wait for "
                           "it to end or choose another --out") from None
        except OSError as e:
            os.close(fd)
            raise OutInUse(f"--out '{folder}' cannot be locked for this sweep: "
                           f"{e.strerror}") from None
        try:
            previous = os.pread(fd, 200, 0).decode(errors="replace").strip()
            if previous:  # the lock was free, so its holder ended without releasing it
                self.stale = previous
            text = (f"pid {os.getpid()} on {socket.gethostname()} since "
                    f"{time.strftime('%Y-%m-%dT%H:%M:%S%z')}\n").encode()
            os.ftruncate(fd, 0)
            os.pwrite(fd, text, 0)
        except OSError as e:
            os.close(fd)
            raise RunLost(f"could not write the lock file {self.path}: {e.strerror}") from None
        self.fd = fd

    def release(self) -> None:
        if self.fd is None:
            return
        with contextlib.suppress(OSError):
            os.ftruncate(self.fd, 0)  # a clean end: the file names nobody
        os.close(self.fd)  # releases the flock
        self.fd = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


class Table:
    """results.csv: header once, then one complete line per finished run, each written with
    a single os.write on an O_APPEND descriptor and fsync'ed. A write that fails (no space,
    no permission) is taken back (the file truncated to its size before it) and raises
    RunLost naming the cause: every line in the table is a whole row."""

    def __init__(self, path: Path, columns: list[str], resume: bool):
        self.path, self.columns = Path(path), list(columns)
        self.done: set[str] = set()
        self.rows_before = 0
        self.rows = 0
        if self.path.exists() and self.path.stat().st_size > 0:
            if not resume:
                raise SpecError(f"{self.path} already exists: pass --resume to continue that "
                                "sweep, or choose another --out")
            self._recover()
        else:
            self._append(self._line(self.columns))

    def _recover(self) -> None:
        data = self.path.read_bytes()
        cut = data.rfind(b"\n") + 1
        if cut < len(data):  # a last line cut short by a kill: drop it
            try:
                with open(self.path, "r+b") as fh:
                    fh.truncate(cut)
                    fh.flush()
                    os.fsync(fh.fileno())
            except OSError as e:
                raise RunLost(f"could not repair {self.path} (a last line cut short): "
                              f"{e.strerror}") from None
            data = data[:cut]
        lines = list(csv.reader(io.StringIO(data.decode())))
        if lines and lines[0] != self.columns and sorted(lines[0]) == sorted(self.columns):
            self.columns = lines[0]  # the same axes in another order: keep the table's
        if not lines or lines[0] != self.columns:
            raise SpecError(f"{self.path} holds another sweep's table (its columns differ from "
                            "this SPEC's); choose another --out")
        h = self.columns.index("hash")
        for k, row in enumerate(lines[1:], 2):
            if len(row) != len(self.columns):
                raise SpecError(f"{self.path} line {k} has {len(row)} fields, not "
                                f"{len(self.columns)}: the table is damaged")
            self.done.add(row[h])
        self.rows_before = self.rows = len(lines) - 1

    @staticmethod
    def _line(values) -> str:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(values)
        return buf.getvalue()

    def _append(self, text: str) -> None:
        data = text.encode()
        try:
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        except OSError as e:
            raise RunLost(f"could not write to {self.path}: {e.strerror}; the rows already "
                          "in it are whole: fix that and rerun with --resume") from None
        try:
            size = os.fstat(fd).st_size
            try:
                rest = data
                while rest:
                    rest = rest[os.write(fd, rest):]
                os.fsync(fd)
            except OSError as e:
                with contextlib.suppress(OSError):  # take the partial line back
                    os.ftruncate(fd, size)
                    os.fsync(fd)
                raise RunLost(f"could not write a row to {self.path}: {e.strerror}; the "
                              f"{self.rows} rows before it are whole: free the space (or fix "
                              "the permission) and rerun with --resume") from None
        finally:
            os.close(fd)

    def append(self, row: dict) -> None:
        self._append(self._line([_cell(row.get(c)) for c in self.columns]))
        self.done.add(row["hash"])
        self.rows += 1


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(v)
    if isinstance(v, (list, tuple, dict)):
        return json.dumps(v, separators=(",", ":"))
    return " ".join(str(v).split())  # one line per row, whatever the message holds


def read_table(path: str | Path) -> list[dict]:
    """results.csv as dicts with numbers, booleans and JSON lists parsed back."""

    def parse(v: str):
        if v == "":
            return None
        if v in ("true", "false"):
            return v == "true"
        if v[0] in "[{":
            try:
                return json.loads(v)
            except ValueError:
                return v
        try:
            return float(v) if any(c in v for c in ".eEn") else int(v)
        except ValueError:
            return v

    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return [{k: (v if k in ("hash", "seed", "message", "status") else parse(v))
             for k, v in r.items()} for r in rows]


# ----------------------------------------------------------------------------------------------
# The sweep


@dataclass
class SweepOutcome:
    total: int
    skipped: int
    ran: int
    failed: int
    wall_s: float
    table: Path


def run_tasks(tasks: list[dict], engine: str = "local", jobs: int = 1,
              scheduler: str | None = None, on_row: Callable[[dict], None] | None = None,
              progress: Progress | None = None, client=None,
              worker_timeout: float = NO_WORKERS_TIMEOUT_S) -> list[dict]:
    """The one parallel machinery of the project: runs `tasks` on the engine, calls
    `on_row(row)` as each finishes (in the parent), updates `progress`, returns the rows."""
    rows = []
    for row in results(tasks, engine, jobs, scheduler, client, worker_timeout):
        if on_row is not None:
            on_row(row)
        rows.append(row)
        if progress is not None:
            progress.update(row["status"] != "ok", f"run {row['index']}: {row['status']}")
    return rows


def sweep(spec: Spec, out: Path, engine: str = "local", jobs: int = 1,
          scheduler: str | None = None, resume: bool = False, keep_runs: bool = False,
          log=None, worker_timeout: float = NO_WORKERS_TIMEOUT_S) -> SweepOutcome:
    """Runs every run of `spec` not yet in OUT/results.csv, appending rows as they finish.

    The engine is started (a scheduler reached) before anything is written; OUT is then
    locked for the sweep's life (OutLock). Raises EngineError or OutInUse (bad input: nothing
    ran) and RunLost (the machine or the cluster failed: the rows written are whole, the
    missing runs are for --resume); a run that fails on its own physics or input is a row.
    """
    log = log or sys.stderr
    client = cluster = None
    if engine == "dask":
        client, cluster = dask_client(jobs, scheduler)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with OutLock(out) as lock:
            if lock.stale:
                print(f"drake-pinch sweep: {out} was locked by {lock.stale}, which ended "
                      "without releasing it; taking the lock over", file=log, flush=True)
            return _sweep_locked(spec, out, engine, jobs, scheduler, resume, keep_runs, log,
                                 client, worker_timeout)
    finally:
        if client is not None:
            _close(client, cluster)


def _sweep_locked(spec, out, engine, jobs, scheduler, resume, keep_runs, log, client,
                  worker_timeout) -> SweepOutcome:
    from .result import write_atomic

    table = Table(out / "results.csv", ["index", *spec.paths, *METRICS[1:]], resume)
    try:
        write_atomic(out / "spec.yaml", spec.source.encode())
    except OSError as e:
        raise RunLost(f"could not write {out / 'spec.yaml'}: {e.strerror}") from None
    todo = [r for r in spec.runs if r.hash not in table.done]
    skipped = len(spec.runs) - len(todo)
    dup = f" ({spec.duplicates} duplicates dropped)" if spec.duplicates else ""
    print(f"drake-pinch sweep '{spec.name}': {len(spec.runs)} runs{dup}, all validated; "
          f"{skipped} already in {table.path}, {len(todo)} to run on {engine} "
          f"({scheduler or f'{jobs} worker(s)'})", file=log, flush=True)
    tasks = [{"index": r.index, "hash": r.hash, "seed": r.seed, "yaml": r.scenario_yaml,
              "keep": str(out / "runs" / f"{r.index:05d}-{r.hash[:12]}") if keep_runs else None,
              "values": r.values} for r in todo]
    by_hash = {r.hash: r for r in todo}
    progress = Progress(len(spec.runs), "  ", "runs", stream=log, initial=skipped)
    t0 = time.perf_counter()
    failed = 0

    def on_row(row):
        nonlocal failed
        if row["status"] == "interrupted":  # not a result: --resume runs it again
            return
        if row["status"] == STATUS_MACHINE:  # the machine failed it: stop, keep it for resume
            raise RunLost(f"run {row['index']} failed because of the machine, not its input "
                          f"({row.get('message', '')}); the finished runs are in "
                          f"{table.path}: fix that and rerun with --resume")
        failed += row["status"] != "ok"
        table.append({**row, **by_hash[row["hash"]].values})

    try:
        run_tasks(tasks, engine, jobs, scheduler, on_row, progress, client, worker_timeout)
    finally:
        progress.close()
    missing = sum(r.hash not in table.done for r in todo)
    if missing:  # never an exit 0 with rows missing
        raise RunLost(f"{missing} of {len(todo)} runs did not finish; the finished runs are in "
                      f"{table.path}: rerun with --resume")
    return SweepOutcome(len(spec.runs), skipped, len(todo), failed,
                        time.perf_counter() - t0, table.path)


# ----------------------------------------------------------------------------------------------
# Studies shipped with the package


def study_names() -> list[str]:
    from importlib import resources

    pkg = resources.files("drake_pinch.studies")
    return sorted(p.name[:-5] for p in pkg.iterdir() if p.name.endswith(".yaml"))


def study_spec(name: str) -> Spec:
    from importlib import resources

    if name not in study_names():
        raise SpecError(f"unknown study '{name}'; studies: {', '.join(study_names())}")
    path = resources.files("drake_pinch.studies").joinpath(name + ".yaml")
    return load_spec(Path(f"{name}.yaml"), path.read_text())
