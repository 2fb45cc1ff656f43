"""One field of a scenario by its dotted path: the one parser and setter of the project.

A path is names joined by ``.`` with list indices in ``[]`` (``controller.f_d``,
``initial.contact_heights[0]``, ``simulation.plant.time_step``). :func:`set_field` turns a path
and a value into the YAML data of that one field and layers it onto the scenario with Drake's
``yaml_load_typed(defaults=...)``, as a scenario file is layered onto the defaults
(drake_pinch.typed_yaml): the command line's overrides, sweep axes and ``scenario_variant`` all
set fields through it, so a value is converted (an int where a float is declared) or refused
exactly as in a file.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import re

import numpy as np

from .schema import Scenario, ScenarioError
from .typed_yaml import load_typed, show, struct_fields, type_name

_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[-?\d+\])*)")


def parse_path(path: str) -> list[str | int]:
    """'initial.contact_heights[0]' -> ['initial', 'contact_heights', 0]."""
    if not isinstance(path, str) or not path:
        raise ScenarioError(f"a field path must be a non-empty string, got {show(path)}")
    tokens: list[str | int] = []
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


def _plain(value, where: str, tp):
    """`value` as YAML data (numpy scalars and arrays, tuples made plain), or ScenarioError."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v, where, tp) for v in value]
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise ScenarioError(f"{where} must be {type_name(tp)}, got {show(value)} "
                        f"({type(value).__name__})")


def _walk(scenario: Scenario, path: str):
    """(tokens, the objects along the path, the declared type at its end), naming what is
    allowed where the path leaves the scenario."""
    tokens = parse_path(path)
    obj, where, tp, chain = scenario, "", Scenario, [scenario]
    for token in tokens:
        if isinstance(token, int):
            if not isinstance(obj, list):
                raise ScenarioError(f"unknown field '{path}': '{where}' is not a list")
            if not -len(obj) <= token < len(obj):
                raise ScenarioError(f"unknown field '{path}': '{where}' has {len(obj)} entries; "
                                    f"allowed indices: 0..{len(obj) - 1}")
            (tp,) = [a for a in getattr(tp, "__args__", ()) if a is not type(None)][:1] or [None]
            obj, where = obj[token], f"{where}[{token}]"
            chain.append(obj)
            continue
        names = _names_of(obj)
        if token not in names:
            here = f"'{where}'" if where else "a scenario"
            raise ScenarioError(f"unknown field '{path}': {here} has no field '{token}'; "
                                f"allowed here: {', '.join(sorted(names)) or '(none)'}")
        tp = struct_fields(type(obj))[token]
        where = f"{where}.{token}" if where else token
        obj = getattr(obj, token)
        chain.append(obj)
    return tokens, chain, tp


def set_field(scenario: Scenario, path: str, value) -> Scenario:
    """Sets one field of `scenario` (in place) by its dotted path and returns it. The value is
    layered as YAML through Drake's typed loader (an int where a float is declared, numeric
    text as a number, anything else refused naming the field and its type); a whole section
    (Tips, Gamma, SimulatorConfig, ...) is set only from an object of its own type, copied.
    Does not validate (scenario_variant does).

    Raises:
        ScenarioError: naming the path and what is allowed where it went wrong.
    """
    tokens, chain, tp = _walk(scenario, path)
    fields = struct_fields(tp) if tp is not None else None
    if fields is not None:
        if not isinstance(value, tp):
            first = sorted(fields)[0]
            raise ScenarioError(f"{path} is a section, not a value (its fields: "
                                f"{', '.join(sorted(fields))}); set one field, e.g. "
                                f"{path}.{first}, got {show(value)}")
        parent, name = chain[-2], tokens[-1]
        if isinstance(name, int):
            parent[name] = copy.deepcopy(value)
        else:
            setattr(parent, name, copy.deepcopy(value))
        return scenario
    # The YAML data of the one field, layered onto the section that holds it (the last name of
    # the path); a list on the way is written whole (a YAML sequence overwrites), with the
    # indexed entry replaced.
    last = max(k for k, tok in enumerate(tokens) if isinstance(tok, str))
    data = _plain(value, path, tp)
    for k in range(len(tokens) - 1, last, -1):
        whole = _plain(copy.deepcopy(chain[k]), path, tp)
        whole[tokens[k]] = data
        data = whole
    section, name = chain[last], tokens[last]
    data = {name: data}
    # JSON is YAML (flow style), and writes it ~100x faster than PyYAML's dumper.
    new = load_typed(type(section), json.dumps(data), data, "", defaults=section,
                     path=_text(tokens[:last]))
    setattr(section, name, getattr(new, name))
    return scenario


def _text(tokens) -> str:
    """['initial', 'contact_heights', 0] -> 'initial.contact_heights[0]'."""
    out = ""
    for tok in tokens:
        out += f"[{tok}]" if isinstance(tok, int) else (f".{tok}" if out else tok)
    return out


def get_field(scenario: Scenario, path: str):
    """The value of one field by its dotted path (see :func:`set_field`)."""
    obj = scenario
    for tok in parse_path(path):
        obj = getattr(obj, tok) if isinstance(tok, str) else obj[tok]
    return obj


def field_key(scenario: Scenario, path: str) -> tuple:
    """The field a path addresses, as a tuple of names and non-negative indices: two paths
    that address the same field of `scenario` (``[0]`` and ``[-2]`` of a 2-list) have the
    same key. Raises ScenarioError for a path that names no field (as set_field does)."""
    tokens, chain, _ = _walk(scenario, path)
    return tuple(t % len(chain[k]) if isinstance(t, int) else t for k, t in enumerate(tokens))
