"""What the runner runs: a :class:`Task` (one scenario as YAML text, its input hash, where its
Result is kept) and that text, :func:`scenario_yaml`.

A worker receives its scenario as YAML text and builds its own diagram, so nothing of pydrake
is pickled. A run's input hash is the SHA-256 of that text (plus its seed, for sampled axes):
a sweep's table identifies its rows by it, so the text must stay byte for byte what
``yaml_dump_typed`` writes.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from functools import cached_property


@dataclass(frozen=True)
class Task:
    """One run for the runner (drake_pinch.sweep.runner): a sweep's run, a Section 6 case or a
    Section 7 case.

    index: the run's place in its SPEC, or a case's name (the row's ``index``).
    scenario_yaml: the scenario as the worker parses it (:func:`scenario_yaml`).
    seed: "" or the seeds of the SPEC's sampled axes, ';'-joined.
    values: the SPEC's axis values of the run (axis path -> value, as the run sees them): the
        table's own columns of its row; empty for a case.
    keep: a folder for the run's result.npz + summary.json, or None.
    html: also write keep/recording.html (a Meshcat recording).
    """

    index: int | str
    scenario_yaml: str
    seed: str = ""
    values: dict = field(default_factory=dict)
    keep: str | None = None
    html: bool = False

    @cached_property
    def hash(self) -> str:
        """The input hash: :func:`input_hash` of the text and the seed."""
        return input_hash(self.scenario_yaml, self.seed)

    @classmethod
    def of(cls, scenario, index: int | str, **kwargs) -> Task:
        """The task that runs `scenario` (its text from :func:`scenario_yaml`); `kwargs` are
        the other fields."""
        return cls(index, scenario_yaml(scenario), **kwargs)


def input_hash(yaml_text: str, seed: str = "") -> str:
    h = hashlib.sha256(yaml_text.encode())
    if seed:
        h.update(f"\nseed: {seed}".encode())
    return h.hexdigest()


def scenario_yaml(s) -> str:
    """``pydrake.common.yaml.yaml_dump_typed(s)``, the same text, written by libyaml.

    Drake's function turns the dataclasses into plain data and emits it with PyYAML's
    pure-Python emitter, most of the cost of expanding a SPEC. Here the same plain data (Drake's
    own conversion) goes through PyYAML's C emitter (``yaml.CSafeDumper``) with Drake's layout
    (a mapping on one line only when it is empty, keys in field order), one top-level section
    at a time, each section's text kept for the next scenario (_SECTIONS). PyYAML's emitter is a
    port of libyaml's and writes the same bytes (tests/test_sweep_task.py compares the two on
    every preset, hostile strings and the rolling study's runs). What this path does not cover
    goes through Drake's function: a PyYAML without libyaml, a pydrake without the
    conversion, a variant's primitive alternative (Drake's explicit ``!!`` tag).
    """
    from pydrake.common import yaml as drake_yaml

    to_plain = getattr(drake_yaml, "_yaml_dump_typed_item", None)
    if _FastDumper is None or to_plain is None:
        return drake_yaml.yaml_dump_typed(s)
    root = to_plain(obj=s, schema=type(s))
    if not isinstance(root, dict) or not root:  # Drake's: '{}' or its own error
        return drake_yaml.yaml_dump_typed(s)
    try:
        return "".join(_section_text(key, value) for key, value in root.items())
    except _NotCovered:
        return drake_yaml.yaml_dump_typed(s)


#: The text of each top-level section by its plain data. A document whose root is a block
#: mapping is its sections' texts one after the other, and a section's text depends on its
#: data only (Drake's plain data has no shared list or mapping, so no anchors): the runs of a
#: SPEC share most sections with their base, and each run emits only what its axes changed.
#: The key is the data's repr, which tells apart every plain value that is written differently
#: (int from float from bool, 0.0 from -0.0, each float by its shortest round-trip digits).
_SECTIONS: dict[tuple[str, str], str] = {}
_SECTIONS_MAX = 4096


def _section_text(key: str, value) -> str:
    memo = (key, repr(value))
    text = _SECTIONS.get(memo)
    if text is None:
        import yaml

        text = yaml.dump({key: value}, Dumper=_FastDumper, default_flow_style=None,
                         sort_keys=False)
        if len(_SECTIONS) >= _SECTIONS_MAX:
            _SECTIONS.clear()
        _SECTIONS[memo] = text
    return text


class _NotCovered(Exception):
    """A value the libyaml path does not write as yaml_dump_typed does."""


def _fast_dumper():
    import yaml

    base = getattr(yaml, "CSafeDumper", None)
    if base is None:
        return None

    class FastDumper(base):
        def represent_mapping(self, tag, mapping, flow_style=None):
            node = super().represent_mapping(tag, mapping, flow_style)
            node.flow_style = not node.value  # Drake's flow style: '{}' only when empty
            return node

        def represent_tagged_dict(self, data):  # a variant's struct alternative: "!Name"
            if "_tag" in data:
                data = dict(data)
                return self.represent_mapping(data.pop("_tag"), data)
            return self.represent_dict(data)

        def refuse(self, data):  # Drake's explicit scalars, anything not plain data
            raise _NotCovered(type(data).__name__)

    FastDumper.add_representer(dict, FastDumper.represent_tagged_dict)
    FastDumper.add_representer(None, FastDumper.refuse)
    return FastDumper


_FastDumper = _fast_dumper()
