"""Drake's typed YAML, with one-line errors that name the field.

Every YAML text of the project (scenarios, their overrides, sweep SPECs) is read through
:func:`yaml_data` (no key given twice, aliases bounded), and every scenario value reaches its
dataclass through ``pydrake.common.yaml.yaml_load_typed``, layered onto what is already there with
``defaults=`` (Drake's LoadScenario convention: a mapping updates, a sequence overwrites). Drake
decides what a field accepts; where it refuses, :func:`load_typed` finds the field and says, in
one line, which field, what it must be and what it got.
"""

import dataclasses
import functools
import types
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_dump, yaml_load_data, yaml_load_typed

from .schema import ScenarioError
from .text import printable


def show(value) -> str:
    """A value as a message quotes it: short, and with control characters escaped."""
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    text = repr(value)
    return printable(text if len(text) <= 60 else text[:57] + "...")


@functools.cache
def struct_fields(schema) -> dict | None:
    """{field name: type} of a dataclass or a pydrake config struct (``__fields__``), else
    None: the walks below take embedded Drake configs (SimulatorConfig, MultibodyPlantConfig)
    as they take the dataclasses, without naming them."""
    if isinstance(schema, type) and dataclasses.is_dataclass(schema):
        return typing.get_type_hints(schema)
    fields = getattr(schema, "__fields__", None)
    if isinstance(schema, type) and fields is not None:
        return {f.name: f.type for f in fields}
    return None


def type_name(tp) -> str:
    """A field's type as a message says it ("a number", "a list of numbers", ...)."""
    names = {float: "a number", int: "an integer", str: "a string", bool: "true or false"}
    if tp in names:
        return names[tp]
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is list:
        return f"a list of {type_name(args[0]).removeprefix('a ').removeprefix('an ')}s"
    if origin in (typing.Union, types.UnionType):
        return " or ".join("null" if a is type(None) else type_name(a) for a in args)
    return getattr(tp, "__name__", str(tp))


def _optional(tp):
    """X for X | None, else None."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is type(None):
            return args[0]
    return None


@functools.cache
def _holder(tp):
    """A one-field dataclass of type `tp`: the unit Drake's loader converts one value in."""
    return dataclasses.make_dataclass("Value", [("v", tp, dataclasses.field(default=None))])


def _drake_accepts(tp, value) -> bool:
    try:
        yaml_load_typed(schema=_holder(tp), data=yaml_dump({"v": value}))
    except Exception:  # Drake's loader raises RuntimeError, ValueError, TypeError, ...
        return False
    return True


def why_not(schema, value, path: str = "", leaves: bool = True) -> str | None:
    """Why the YAML data `value` does not load as `schema`, naming the field path, or None.

    Walks mappings into dataclasses and Drake config structs (unknown keys named with the
    fields allowed there) and sequences into lists; at each leaf (a scalar, X | None, a sum
    type) Drake's loader itself decides (``leaves``; without it only the structure is checked:
    pydrake's Python loader would iterate a string given for a list, character by character).
    """
    fields = struct_fields(schema)
    if fields is not None:
        name = path or "the scenario"
        if not isinstance(value, dict):
            return f"{name} must be a mapping of fields, got {show(value)}"
        if "_tag" in value:
            return f"{name}: YAML tag {show(value['_tag'])} is not allowed here"
        for key, v in value.items():
            where = f"{path}.{key}" if path else str(key)
            if key not in fields:
                return (f"unknown field '{printable(where)}'; allowed here: "
                        f"{', '.join(sorted(fields))}")
            why = why_not(fields[key], v, where, leaves)
            if why:
                return why
        return None
    inner = _optional(schema)
    if inner is not None and value is not None and (struct_fields(inner) is not None
                                                    or typing.get_origin(inner) is list):
        return why_not(inner, value, path, leaves)
    if typing.get_origin(schema) is list:
        if not isinstance(value, list):
            return f"{path} must be a list, got {show(value)}"
        (item,) = typing.get_args(schema)
        for i, v in enumerate(value):
            why = why_not(item, v, f"{path}[{i}]", leaves)
            if why:
                return why
        return None
    if leaves and not _drake_accepts(schema, value):
        return f"{path} must be {type_name(schema)}, got {show(value)} ({type(value).__name__})"
    return None


def load_typed(schema, text: str, raw, where: str, defaults=None, path: str = ""):
    """yaml_load_typed(schema, text, defaults=defaults): `raw` is the same text's data
    (:func:`yaml_data`), walked to name the field where Drake refuses; `path` is where `schema`
    sits in the scenario (e.g. "simulation.plant"), for the message. Raises ScenarioError:
    "<where>: <field> must be ..., got ..." (`where` "": the message starts at the field)."""
    prefix = f"{where}: " if where else ""
    why = why_not(schema, raw, path, leaves=False)
    if why is None:
        try:
            return yaml_load_typed(schema=schema, data=text, defaults=defaults)
        except Exception as e:  # Drake's message names the key, not its path: find the path
            why = (why_not(schema, raw, path)
                   or (str(e).strip().splitlines() or [type(e).__name__])[0])
    raise ScenarioError(f"{prefix}{printable(why)}")


def yaml_number(v):
    """A number of a YAML text as Drake's loader reads one into a float field: numeric text
    too (YAML 1.1, under pydrake's loader, reads 1e-3 as a string); anything else unchanged."""
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            return v
    return v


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

