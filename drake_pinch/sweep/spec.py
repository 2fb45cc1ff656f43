"""The sweep's SPEC: a YAML file of one base scenario and axes of any scenario field, read,
checked and expanded into one :class:`~drake_pinch.sweep.task.Task` per run.

The format, its bounds and what is checked: docs/sweeps.md. A path is dotted with list
indices (``initial.contact_heights[0]``); see :func:`set_field`. Every generated scenario is
validated before anything runs; a bad SPEC raises :class:`SpecError` naming the axis or
field. A run's ``index`` is its place in the SPEC; its identity is its input hash (a resumed
SPEC may list the same axes in another order, and then numbers its new runs its own way).
"""

from __future__ import annotations

import copy
import json
import math
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..scenario import (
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
from ..scenario import set_field as _set_field
from ..text import printable
from .task import Task

__all__ = ["MAX_SWEEP_RUNS", "STUDY_FIELDS", "Point", "Spec", "SpecError", "get_field",
           "load_spec", "parse_path", "random_convex_polygon", "set_field", "study_names",
           "study_spec"]


class SpecError(ValueError):
    """A sweep SPEC that cannot run; the message names the axis or field and what is allowed."""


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
class Spec:
    name: str
    description: str
    base: Scenario
    fixed: dict
    axes: list[list[Point]]
    paths: list[str]  # one table column per path, in axis order
    study: str | None = None
    source: str = ""
    runs: list[Task] = field(default_factory=list)  # in SPEC order, duplicates dropped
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
#: is validated and kept as text (~5 kB) before anything runs: 10⁵ runs are ~0.5 GB and up to
#: a quarter of an hour of checks (docs/results.md); the largest study shipped (roa_rolling) has
#: 10,368.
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
    if study is not None:
        _check_study_fields(study, base, keys, where)
    spec = Spec(name=name, description=str(raw.get("description") or ""), base=base,
                fixed=dict(fixed), axes=axes, paths=paths, study=study, source=text)
    _make_runs(spec, where, force)
    return spec


def _check_study_fields(study: str, base: Scenario, keys: dict, where: str) -> None:
    """A field the study's figures read per run is either an axis spelled as they read it
    (its own column) or not varied at all (taken from the base): refuses an axis that varies
    it under another path (a whole list, another index spelling), which the figures would
    otherwise read as the base's value."""
    for path in STUDY_FIELDS[study]:
        key = field_key(base, path)
        for other, label in keys.items():
            overlaps = key[:len(other)] == other or other[:len(key)] == key
            if overlaps and not label.endswith(f"('{path}')"):
                raise SpecError(f"{where}: {label} varies '{path}', which the '{study}' "
                                f"figures read per run: give '{path}' an axis path of its "
                                "own, spelled so (or leave 'study' out)")


def _combos(axes: list[list[Point]]) -> Iterator[tuple[Point, ...]]:
    if not axes:
        yield ()
        return
    for p in axes[0]:
        for rest in _combos(axes[1:]):
            yield (p, *rest)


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
            task = Task.of(s, len(spec.runs), seed=seed, values=values)
        except (ScenarioError, TypeError, AttributeError, IndexError) as e:
            shown = ", ".join(f"{k} = {_short(v)}" for k, v in values.items())
            first = (str(e).strip().splitlines() or [type(e).__name__])[0]
            raise SpecError(f"{where}: run {len(spec.runs) + spec.duplicates} ({shown}): "
                            f"{printable(first)}") from None
        if task.hash in seen:
            spec.duplicates += 1
            continue
        seen.add(task.hash)
        spec.runs.append(task)


def _short(v) -> str:
    try:
        t = json.dumps(v)
    except (TypeError, ValueError):
        t = repr(v)
    return printable(t if len(t) <= 40 else t[:37] + "...")



# ----------------------------------------------------------------------------------------------
# Studies shipped with the package

#: The scenario fields each study's figures read per run. A field the SPEC does not vary is the
#: same in every run: the figures take it from the SPEC's base scenario (``base`` + ``set``).
STUDY_FIELDS = {
    "roa": ("simulation.backend", "object.shape", "initial.contact_heights[0]",
            "initial.contact_heights[1]", "initial.relative_orientation_deg"),
    "roa_rolling": ("simulation.backend", "simulation.simulator.integration_scheme",
                    "object.shape", "object.vertices", "initial.contact_heights[0]",
                    "initial.contact_heights[1]", "initial.relative_orientation_deg"),
    "robustness": ("simulation.backend", "object.mass", "tips.friction",
                   "tips.hydroelastic_modulus"),
    "gains": ("simulation.backend", "controller.k_v", "controller.f_d"),
    "sensing": ("simulation.backend", "digital.sample_period", "digital.encoder_resolution_deg"),
    "section7": ("simulation.backend", "object.shape", "initial.contact_heights[0]",
                 "initial.contact_heights[1]", "initial.relative_orientation_deg"),
}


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
