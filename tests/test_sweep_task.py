"""The runner's Task (drake_pinch.sweep.task): the scenario text a worker parses is, byte for
byte, Drake's `yaml_dump_typed` (a sweep's table identifies its rows by the SHA-256 of that
text, so a different text would rerun every finished run on --resume), and a Task's hash is
that of its text and seed."""

import dataclasses
import pickle
from importlib import resources
from pathlib import Path

import pytest
from pydrake.common.yaml import yaml_dump_typed

from drake_pinch.scenario import load_scenario, parse_scenario, preset_names
from drake_pinch.sweep import Task, input_hash, load_spec, scenario_yaml


@pytest.mark.parametrize("name", preset_names())
def test_every_preset_is_written_as_drake_writes_it(name):
    s = load_scenario(name)
    assert scenario_yaml(s) == yaml_dump_typed(s)


@pytest.mark.parametrize("text", [
    "é γ_s", "tab\there", "two\nlines", "'quoted'", '"double"', "yes", "null", "1e3", "~",
    "#comment", "- dash", "a: b", " leading", "trailing ", "", "x" * 200, "word " * 40, "\x07bell",
])
def test_strings_are_quoted_escaped_and_folded_as_drake_does(text):
    """Every string field goes through the same representer; libyaml's emitter picks the
    same style (plain, quoted, escaped, folded at 80 columns) as PyYAML's."""
    s = load_scenario("paper-parallel")
    s.name = text
    assert scenario_yaml(s) == yaml_dump_typed(s)


def test_each_scenario_is_its_own_text_whatever_was_written_before():
    """Sections already written are reused by their data: a value written differently (-0.0
    and 0.0, a float one digit off, a list one item longer) is written anew."""
    s = load_scenario("paper-parallel")
    for gamma in (0.0, -0.0, 0.0, 1e-300, 5e-324, float("inf"), float("nan"), 0.1, 0.1 + 1e-17,
                  0.30000000000000004):
        s.controller.gamma.gamma_deg = gamma
        assert scenario_yaml(s) == yaml_dump_typed(s), gamma
    s.object.vertices = [[0.01, 0.0], [0.0, 0.01], [-0.01, 0.0]]
    assert scenario_yaml(s) == yaml_dump_typed(s)
    s.object.vertices.append([0.0, -0.01])
    assert scenario_yaml(s) == yaml_dump_typed(s)


def test_the_expanded_runs_of_the_rolling_study_are_drake_texts():
    """The region-of-attraction study on the rolling model, each numeric axis cut to its two
    ends: all six objects (three random polygons), every run's text as Drake writes it."""
    text = resources.files("drake_pinch.studies").joinpath("roa_rolling.yaml").read_text()
    runs = load_spec(Path("roa_rolling.yaml"), text.replace("num: 12", "num: 2")).runs
    assert len(runs) == 48
    for run in runs:
        s = parse_scenario(run.scenario_yaml, force=True)
        assert yaml_dump_typed(s) == run.scenario_yaml
        assert run.hash == input_hash(run.scenario_yaml, run.seed)


@dataclasses.dataclass
class _A:
    x: float = 1.0


@dataclasses.dataclass
class _B:
    y: list[float] = dataclasses.field(default_factory=lambda: [1.0, 2.5e-9])


@dataclasses.dataclass
class _Variants:
    """A variant's struct alternative is written with its tag (`!_B`), a primitive
    alternative with Drake's explicit tag (`!!float`): the latter takes Drake's own path."""

    struct: _A | _B = dataclasses.field(default_factory=_B)
    scalar: str | float = 0.5
    empty: dict[str, float] = dataclasses.field(default_factory=dict)


@pytest.mark.parametrize("data", [_Variants(), _Variants(scalar="text"),
                                  _Variants(struct=_A(), scalar="text")])
def test_variants_are_written_as_drake_writes_them(data):
    assert scenario_yaml(data) == yaml_dump_typed(data)


def test_a_task_hash_is_its_text_and_seed_and_survives_the_trip_to_a_worker():
    s = load_scenario("paper-parallel")
    a = Task.of(s, 3, seed="1;2", values={"object.mass": 0.05})
    assert a.scenario_yaml == yaml_dump_typed(s)
    assert a.hash == input_hash(a.scenario_yaml, "1;2") != input_hash(a.scenario_yaml)
    kept = dataclasses.replace(a, keep="runs/00003")  # where the Result goes: not the input
    assert kept.hash == a.hash and kept.keep == "runs/00003"
    back = pickle.loads(pickle.dumps(kept))
    assert back == kept and back.hash == a.hash
