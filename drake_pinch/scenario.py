"""Scenarios: every number a run depends on, loaded from YAML with Drake's typed loader and
validated.

A scenario file holds any subset of the fields of :class:`Scenario` (drake_pinch.schema); the
rest take the paper's values (Section 6, Tables I-II) or the defaults measured in
docs/design.md. Angles a person types end in ``_deg``; everything else is SI. Load with
:func:`load_scenario` (a preset name or a path).

Layering, as Drake's hardware_sim and manipulation's LoadScenario do: the schema's defaults,
then the file (``yaml_load_typed(defaults=...)``), then any override text
(``load_scenario(spec, overrides="{controller: {f_d: 3}}")``, ``drake-pinch run --set``), then
single fields by dotted path (:func:`set_field`, the command line's options, sweep axes). Drake
decides what a field accepts; a refusal names the field (drake_pinch.typed_yaml). The rooms:
drake_pinch.schema (the dataclasses), drake_pinch.typed_yaml (reading YAML, Drake's errors as
one line), drake_pinch.fields (the dotted-path parser and setter), drake_pinch.validation (the
checks and cost bounds; each plant's own fields: its BackendConfig in drake_pinch.backends).
"""

import copy
from importlib import resources
from pathlib import Path

from .fields import field_key, get_field, parse_path, set_field
from .schema import (
    AUTO_SCHEME,
    FAST_SCHEME,
    GAMMA_KINDS,
    LSODA_SCHEME,
    SHAPES,
    SHAPES_3D,
    SIMULATION_ALIASES,
    Controller,
    Digital,
    Drive,
    Fingers,
    Gamma,
    Hand,
    Initial,
    Motor,
    ObjectSpec,
    Scenario,
    ScenarioError,
    Settle,
    Simulation,
    Tips,
)
from .text import printable
from .typed_yaml import MAX_YAML_VALUES, load_typed, read_text_file, show, yaml_data, yaml_number
from .validation import MAX_LOG_SAMPLES, MAX_PLANT_STEPS, check_finite, map_aliases, validate

# The names sweep.py imports (one parser and one number rule in the project).
_parse_path = parse_path
_yaml11_float = yaml_number

__all__ = [
    "AUTO_SCHEME", "FAST_SCHEME", "GAMMA_KINDS", "LSODA_SCHEME", "MAX_LOG_SAMPLES",
    "MAX_PLANT_STEPS", "MAX_YAML_VALUES", "SHAPES", "SHAPES_3D", "SIMULATION_ALIASES",
    "Controller", "Digital", "Drive", "Fingers", "Gamma", "Hand", "Initial", "Motor",
    "ObjectSpec", "Scenario", "ScenarioError", "Settle", "Simulation", "Tips", "check_finite",
    "field_key", "get_field", "load_scenario", "parse_path", "parse_scenario", "preset_names",
    "read_text_file", "scenario_variant", "set_field", "validate", "yaml_data", "yaml_number",
]


def preset_names() -> list[str]:
    pkg = resources.files("drake_pinch.scenarios")
    return sorted(p.name[:-5] for p in pkg.iterdir() if p.name.endswith(".yaml"))


def load_scenario(spec: str | Path, force: bool = False, overrides: str | None = None
                  ) -> Scenario:
    """Loads a preset (by name) or a YAML file, layers the YAML text `overrides` on it (any
    subset of the fields, as a file gives them), and validates it (see :func:`validate` for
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
    s = parse_scenario(text, where, force=force, check=overrides is None)
    if overrides is None:
        return s
    return parse_scenario(overrides, "--set", force=force, defaults=s)


def parse_scenario(text: str, where: str = "scenario", force: bool = False,
                   defaults: Scenario | None = None, check: bool = True) -> Scenario:
    """A Scenario from YAML text layered onto `defaults` (the schema's defaults when None;
    ``yaml_load_typed(defaults=...)``: a mapping updates, a list overwrites); an empty or
    comment-only text changes nothing. Validated unless `check` is False."""
    raw = yaml_data(text, where)
    base = copy.deepcopy(defaults) if defaults is not None else Scenario()
    if raw is None or raw == {}:  # empty, or only comments (README: left-out fields default)
        scenario = base
    elif not isinstance(raw, dict):
        raise ScenarioError(f"{where} must be a mapping of fields, got {show(raw)}")
    else:
        _alias_conflicts(raw, where)
        scenario = load_typed(Scenario, text, raw, where, defaults=base)
    map_aliases(scenario)  # a deprecated alias of this layer, into its field before the next
    return validate(scenario, force=force) if check else scenario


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
