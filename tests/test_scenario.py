"""Scenarios: the presets hold the paper's Section 6 values, a scenario survives YAML, files
and overrides layer through Drake's typed loader, and every value is validated before the run
with one line naming the field (drake_pinch.validation: costs, the digital loop's samples, tip
radii typed in millimetres, objects thinner than the contact patch, Section 7's meshes, scenario
files that are folders or devices; the `no_run` fixture fails any test that starts a run)."""

import dataclasses
import json
import math
import os

import pytest
from conftest import cli_err, one_line_exit_2
from pydrake.common.yaml import yaml_dump_typed
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig

from drake_pinch.backends.hydroelastic_config import MAX_TIP_TETRAHEDRA, tip_tetrahedra
from drake_pinch.cli import main
from drake_pinch.scenario import (
    Scenario,
    ScenarioError,
    check_finite,
    load_scenario,
    parse_scenario,
    preset_names,
    scenario_variant,
    validate,
)
from drake_pinch.typed_yaml import load_typed, yaml_data

PAPER = ["paper-parallel", "paper-trapezoid", "paper-halfdisk", "paper-disk"]


@pytest.mark.parametrize("preset", PAPER)
def test_paper_presets_hold_section_6_values(preset):
    s = load_scenario(preset)
    assert preset in preset_names() and s.name == preset
    assert s.object.shape == preset.removeprefix("paper-")
    # f_d = 4 N, k_v = 0.005 N m s/rad, φ2(0) - φ1(0) = 95°, θ_o(0) = 0, 2 N per tip at start.
    assert (s.controller.f_d, s.controller.k_v) == (4.0, 0.005)
    assert s.initial.relative_orientation_deg == 95.0 and s.initial.object_angle_deg == 0.0
    assert s.initial.force == 2.0


@pytest.mark.parametrize("preset", PAPER)
def test_yaml_round_trip(preset):
    s = load_scenario(preset)
    s.controller.gamma.kind, s.controller.gamma.gamma_deg = "constant", 12.5
    s.simulation.backend, s.simulation.duration = "rolling", 1.25
    back = parse_scenario(yaml_dump_typed(s), "round trip")
    assert back == s


@pytest.mark.parametrize("yaml_text, expected", [
    ("controller: {gamma: {kind: transition, t0: .nan}}",
     "controller.gamma.t0 must be a finite number, got nan"),
    ("controller: {gamma: {kind: transition, rate: .inf}}",
     "controller.gamma.rate must be a finite number, got inf"),
    ("object: {shape: polygon, vertices: [[0, 0], [0.02, .nan], [0, 0.02]]}",
     "object.vertices[1][1] must be a finite number, got nan"),
    ("initial: {object_position: [.nan, 0.065]}",
     "initial.object_position[0] must be a finite number, got nan"),
    ("initial: {relative_orientation_deg: .nan}",
     "initial.relative_orientation_deg must be a finite number, got nan"),
    ("initial: {phi1_deg: -.inf}", "initial.phi1_deg must be a finite number, got -inf"),
    ("initial: {contact_heights: [0.004, .nan]}",
     "initial.contact_heights[1] must be a finite number"),
    ("fingers: {masses: [0.045, .nan, 0.015]}", "fingers.masses[1] must be a finite number"),
    ("simulation: {duration: nan}", "simulation.duration must be a finite number"),
])
def test_every_number_must_be_finite(tmp_path, capsys, no_run, yaml_text, expected):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml_text + "\n")
    code, err = cli_err(capsys, ["run", str(path), "--out", str(tmp_path / "o")])
    one_line_exit_2(code, err, expected)
    assert "unreachable" not in err


def test_non_finite_command_line_values(tmp_path, capsys, no_run):
    for option in ("--duration", "--time-step", "--gamma-deg"):
        code, err = cli_err(capsys, ["run", "paper-parallel", option, "nan", "--out",
                                   str(tmp_path / "o")])
        one_line_exit_2(code, err, "must be a finite number, got nan")


@pytest.mark.parametrize("yaml_text, expected", [
    ("object:\n  mass: 0.04\n  mass: 0.05\n",
     "duplicate key 'object.mass' at line 3 (first at line 2)"),
    ("name: a\ndescription: x\nname: b\n", "duplicate key 'name' at line 3 (first at line 1)"),
    ("controller: {gamma: {t0: 1, t0: 2}}\n", "duplicate key 'controller.gamma.t0'"),
])
def test_duplicate_keys_are_an_error(tmp_path, capsys, no_run, yaml_text, expected):
    path = tmp_path / "dup.yaml"
    path.write_text(yaml_text)
    code, err = cli_err(capsys, ["run", str(path), "--out", str(tmp_path / "o")])
    one_line_exit_2(code, err, expected)
    assert f"file '{path}'" in err


@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n# and another\n", "---\n"])
def test_empty_or_comment_only_file_is_all_defaults(tmp_path, text):
    path = tmp_path / "empty.yaml"
    path.write_text(text)
    assert load_scenario(path) == Scenario()


@pytest.mark.parametrize("yaml_text, expected", [
    ("object: {mass: heavy}", "object.mass must be a number, got 'heavy'"),
    ("fingers: {masses: [0.045, light, 0.015]}",
     "fingers.masses[1] must be a number, got 'light'"),
    ("fingers: {masses: 3}", "fingers.masses must be a list, got 3"),
    ("initial: {elbows: [-1, 0.5]}", "initial.elbows[1] must be an integer, got 0.5"),
    ("simulation: {progress: 3}", "simulation.progress must be true or false, got 3"),
    ("name: 12", "name must be a string, got 12"),
    ("tips: 5", "tips must be a mapping of fields, got 5"),
    ("object: {mass: !kg 3}", "is not valid YAML"),
])
def test_wrong_type_names_the_field_path_and_the_type(tmp_path, capsys, no_run, yaml_text,
                                                      expected):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml_text + "\n")
    code, err = cli_err(capsys, ["run", str(path), "--out", str(tmp_path / "o")])
    one_line_exit_2(code, err, expected)


def test_numbers_written_as_yaml_strings_are_still_numbers(tmp_path):
    """YAML 1.1 reads 1e-2 (no dot) as a string; yaml_load_typed converts it, so must we."""
    path = tmp_path / "ok.yaml"
    path.write_text("object: {mass: 1e-2}\nsimulation: {duration: '0.5'}\n")
    s = load_scenario(path)
    assert s.object.mass == 0.01 and s.simulation.duration == 0.5


def test_embedded_drake_config_structs_are_walked_too():
    """Drake's loader decides each value; the walk that names the field goes through
    dataclasses and pydrake config structs (``__fields__``) alike, so a Drake config embedded in
    the schema is checked without naming its fields."""
    @dataclasses.dataclass
    class Holder:
        simulator: SimulatorConfig = dataclasses.field(default_factory=SimulatorConfig)
        plant: list[MultibodyPlantConfig] = dataclasses.field(default_factory=list)

    def load(text):
        return load_typed(Holder, text, yaml_data(text, "t"), "")

    with pytest.raises(ScenarioError, match=r"^plant\[0\]\.time_step must be a number, "
                                            r"got 'fast' \(str\)$"):
        load("plant: [{time_step: fast}]")
    with pytest.raises(ScenarioError, match=r"unknown field 'simulator\.acuracy'; allowed "
                                            r"here: accuracy, integration_scheme"):
        load("simulator: {acuracy: 1.0e-3}")
    assert load("plant: [{time_step: '1e-3'}]").plant[0].time_step == 1e-3
    h = Holder(plant=[MultibodyPlantConfig()])
    check_finite(h)
    h.plant[0].penetration_allowance = math.nan
    with pytest.raises(ScenarioError, match=r"plant\[0\]\.penetration_allowance must be a "
                                            r"finite number, got nan"):
        check_finite(h)


def test_encoding_error_names_the_file(tmp_path, capsys, no_run):
    path = tmp_path / "latin1.yaml"
    path.write_bytes("name: caf\xe9\n".encode("latin-1"))
    code, err = cli_err(capsys, ["run", str(path), "--out", str(tmp_path / "o")])
    one_line_exit_2(code, err, f"file '{path}' is not UTF-8 text: byte 0xe9 at offset 9")


@pytest.mark.parametrize("yaml_text, expected", [
    ("simulation: {duration: 1e9, time_step: 1e-9}",
     "= 1e+18 plant steps, more than the limit of 5e+07"),
    ("tips: {resolution_hint: 1e-4}",
     "tips.resolution_hint 0.0001 m meshes each tip with ~1.3e+08 tetrahedra, more than the "
     "limit of 2.1e+06"),
    ("simulation: {duration: 2e4, log_period: 1e-3, backend: rolling}",
     "= 2e+07 logged samples, more than the limit of 1e+06"),
])
def test_absurd_cost_is_refused_unless_forced(tmp_path, capsys, no_run, yaml_text, expected):
    path = tmp_path / "costly.yaml"
    path.write_text(yaml_text + "\n")
    code, err = cli_err(capsys, ["run", str(path), "--out", str(tmp_path / "o")])
    one_line_exit_2(code, err, expected)
    assert "--force" in err
    load_scenario(path, force=True)  # --force lets it through (not run here: it is absurd)
    assert not (tmp_path / "o").exists()  # refused before anything was written


def test_cost_bounds_apply_after_the_command_line_overrides(tmp_path, capsys, no_run):
    code, err = cli_err(capsys, ["run", "paper-parallel", "--duration", "1e6", "--time-step",
                               "1e-5", "--out", str(tmp_path / "o")])
    one_line_exit_2(code, err, "1e+11 plant steps")
    with pytest.raises(no_run):  # forced: validation passes and the run starts
        main(["run", "paper-parallel", "--duration", "1e6", "--time-step", "1e-5", "--force",
              "--out", str(tmp_path / "o"), "--debug"])


def test_tip_mesh_estimate_follows_drakes_refinement():
    """8^(L+1) tetrahedra, L the first level whose 4·2^L equator chords are <= the hint."""
    r = 0.01
    assert tip_tetrahedra(r, 0.0025) == 8**4  # the default: chord 2r sin(π/16) = 3.9 mm > 2.5
    assert tip_tetrahedra(r, 2 * r * math.sin(math.pi / 16)) == 8**3
    assert tip_tetrahedra(r, 1.0) == 8  # an octahedron, Drake's coarsest
    assert tip_tetrahedra(r, 1e-9) == 8**9  # Drake's cap, level 8
    assert tip_tetrahedra(r, 2.46e-4) == MAX_TIP_TETRAHEDRA  # the largest accepted level
    validate(load_scenario("paper-parallel"))  # every preset is within the bounds


def test_override_text_layers_on_the_file_as_drakes_loaders_do(tmp_path):
    """A mapping updates the fields below it, a list is given whole; the rest is the file's."""
    s = load_scenario("paper-halfdisk", overrides="{controller: {f_d: 3}, initial: "
                                                  "{contact_heights: [0.003, -0.002]}}")
    base = load_scenario("paper-halfdisk")
    assert s.controller.f_d == 3.0 and isinstance(s.controller.f_d, float)
    assert s.initial.contact_heights == [0.003, -0.002]
    assert s.controller.k_v == base.controller.k_v and s.object == base.object
    assert s.initial.force == base.initial.force
    # A deprecated alias in the file is its field before the next layer: the override wins.
    path = tmp_path / "alias.yaml"
    path.write_text("simulation: {time_step: 0.002}\n")
    assert load_scenario(path, overrides="simulation: {plant: {time_step: 0.001}}"
                         ).simulation.plant.time_step == 0.001
    with pytest.raises(ScenarioError, match=r"^--set: controller\.k_v must be a number, got "
                                            r"'soft' \(str\)$"):
        load_scenario("paper-halfdisk", overrides="controller: {k_v: soft}")


def test_set_reaches_the_plant(tmp_path, capsys):
    """--set f_d and the tip stiffness k of eq. (7) reach the plant: after 2 s each tip presses
    with f_c within 1 % of f_d (the grasp is still closing the last 0.2 %), and its deformation
    is the contact law's at rest, Δx = sqrt(f_c cos φ_f / k) with the k given (eq. 24)."""
    out = tmp_path / "o"
    code = main(["run", "paper-parallel", "--backend", "rolling", "--duration", "2",
                 "--no-progress", "--set", "{controller: {f_d: 3.0}, tips: {stiffness: 4.0e4}}",
                 "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    final = json.loads((out / "summary.json").read_text())["final"]
    assert final["contact_force"] == pytest.approx([3.0, 3.0], rel=1e-2)
    for f, angle, dx in zip(final["contact_force"], final["force_angle_deg"],
                            final["deformation"]):
        assert dx == pytest.approx(math.sqrt(f * math.cos(math.radians(angle)) / 4.0e4),
                                   rel=1e-3)


def test_each_plant_checks_the_fields_it_reads():
    """tips.stiffness is the rolling plant's k (eq. 7): refused there, unread (and so not a
    reason to refuse) by the MultibodyPlant tips, whose own fields are checked instead."""
    text = "tips: {stiffness: -1.0}\nsimulation: {backend: %s}\n"
    with pytest.raises(ScenarioError, match="tips.stiffness must be a positive number"):
        parse_scenario(text % "rolling")
    assert parse_scenario(text % "hydroelastic").tips.stiffness == -1.0
    with pytest.raises(ScenarioError, match="tips.relaxation_time must be a positive number"):
        parse_scenario("tips: {relaxation_time: 0}\nsimulation: {backend: hydroelastic}\n")
    parse_scenario("tips: {relaxation_time: 0}\nsimulation: {backend: rolling}\n")
    with pytest.raises(ScenarioError, match="object.shape 'cube' is 3-D: it needs "
                                            "simulation.backend 'prototype'"):
        parse_scenario("object: {shape: cube}\nsimulation: {backend: rolling}\n")


def _obj(path, vertices):
    path.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in vertices)
                    + "f 1 2 3\n")
    return path


@pytest.mark.parametrize("yaml_text, expected", [
    ("simulation: {backend: rolling, log_period: 1.0e-6}",
     "simulation.duration / simulation.log_period = 5e+06 logged samples, more than the limit "
     "of 1e+06"),
    ("simulation: {duration: 10}\ndigital: {sample_period: 1.0e-9, compute_delay: 1.0e-10}",
     "simulation.duration / digital.sample_period = 1e+10 controller samples, more than the "
     "limit of 5e+07"),
    ("digital: {seed: -1}", "digital.seed must be a whole number in 0..2**32-1, got -1"),
    ("tips: {radius: 10}",
     "tips.radius 10 m is outside the range the fingers allow, (0, 0.02] m (no larger than the "
     "shortest link, fingers.lengths): tips.radius is in metres (10000 mm given"),
    ("object: {thickness: 0.001}",
     "object.thickness 0.001 m is thinner than the hydroelastic contact patch (~13 mm across"),
], ids=["rolling log samples", "digital samples", "digital seed", "tip radius in mm",
        "thin object"])
def test_bad_run_inputs_are_exit_2_before_the_run(tmp_path, capsys, no_run, yaml_text,
                                                  expected):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml_text + "\n")
    one_line_exit_2(*cli_err(capsys, ["run", str(path), "--out", str(tmp_path / "o")]), expected)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("mesh, expected", [
    ("folder.obj", "object.mesh '{p}' is a folder; give a .obj file"),
    ("flat.obj", "object.mesh '{p}' is flat (its vertices enclose no volume)"),
    ("empty.obj", "object.mesh '{p}' has 0 vertices: a solid needs at least 4"),
    ("point.obj", "object.mesh '{p}' is flat"),
])
def test_a_mesh_that_is_a_folder_empty_or_flat(tmp_path, capsys, no_run, mesh, expected):
    p = tmp_path / mesh
    if mesh == "folder.obj":
        p.mkdir()
    elif mesh == "flat.obj":
        _obj(p, [(0, 0, 0), (0.04, 0, 0), (0.04, 0.04, 0), (0, 0.04, 0)])  # a square, z = 0
    elif mesh == "empty.obj":
        p.write_text("# nothing\n")
    else:
        _obj(p, [(0.01, 0.01, 0.01)] * 5)  # five vertices at one point: zero volume
    scenario = tmp_path / "mesh.yaml"
    scenario.write_text(f"object: {{shape: mesh, mesh: '{p}'}}\n"
                        "simulation: {backend: prototype}\n")
    one_line_exit_2(*cli_err(capsys, ["run", str(scenario), "--out", str(tmp_path / "o")]),
                    expected.format(p=p))


def test_a_solid_mesh_passes_the_check(tmp_path):
    p = _obj(tmp_path / "box.obj", [(x, y, z) for x in (0, 0.04) for y in (0, 0.04)
                                     for z in (0, 0.04)])
    s = load_scenario("proto-cube")
    scenario_variant(s, {"object.shape": "mesh", "object.mesh": str(p)})


@pytest.mark.parametrize("target, expected", [
    ("folder", "scenario file '{p}' is a folder; give a YAML file"),
    ("/dev/null", "scenario file '/dev/null' is not a regular file (a device or a pipe)"),
])
def test_a_scenario_that_is_a_folder_or_a_device(tmp_path, capsys, no_run, target, expected):
    p = target if target.startswith("/") else str(tmp_path / target)
    if target == "folder":
        os.mkdir(p)
    one_line_exit_2(*cli_err(capsys, ["run", p, "--out", str(tmp_path / "o")]),
                    expected.format(p=p))
