"""Hostile input: every value validated before the run, outputs only
where the user said, every option checked before the run, corrupt results named, progress
without carriage returns off a terminal.

Bad input is caught before a simulation: the `no_run` fixture makes any simulation, view or
reproduction fail the test, so each of these tests also proves "before the run".
"""

import dataclasses
import io
import json
import math
import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig

import drake_pinch.models as models
from drake_pinch import metrics
from drake_pinch.cli import build_parser, main
from drake_pinch.progress import Progress
from drake_pinch.result import ResultFileError
from drake_pinch.scenario import (
    MAX_TIP_TETRAHEDRA,
    Scenario,
    ScenarioError,
    _check_finite,
    _check_types,
    load_scenario,
    tip_tetrahedra,
    validate,
)
from drake_pinch.text import printable, safe_folder_name

ROOT = os.geteuid() == 0


def _main(capsys, argv):
    code = main(argv)
    cap = capsys.readouterr()
    return code, cap.err


def _one_line_exit_2(code, err, expected):
    assert code == 2, err
    assert expected in err, err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err


def _cli_unprivileged(args, cwd):
    """Runs the CLI in a subprocess without root's capabilities (root may write into a
    read-only folder and open any port; the checks are about the user's rights). As root,
    util-linux's setpriv drops every capability."""
    prefix = []
    if ROOT:
        assert shutil.which("setpriv"), "running as root: util-linux's setpriv is needed to " \
            "drop root's rights for this test"
        prefix = ["setpriv", "--bounding-set=-all", "--inh-caps=-all", "--"]
    return subprocess.run([*prefix, sys.executable, "-m", "drake_pinch.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120,
                          env={**os.environ, "MPLBACKEND": "Agg"})


@pytest.fixture
def locked(tmp_path):
    """A folder nobody may write into."""
    d = tmp_path / "locked"
    d.mkdir()
    d.chmod(0o555)
    yield d
    d.chmod(0o755)


# --- item 5: every value validated ------------------------------------------------------------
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
    code, err = _main(capsys, ["run", str(path), "--out", str(tmp_path / "o")])
    _one_line_exit_2(code, err, expected)
    assert "unreachable" not in err


def test_non_finite_command_line_values(tmp_path, capsys, no_run):
    for option in ("--duration", "--time-step", "--gamma-deg"):
        code, err = _main(capsys, ["run", "paper-parallel", option, "nan", "--out",
                                   str(tmp_path / "o")])
        _one_line_exit_2(code, err, "must be a finite number, got nan")


@pytest.mark.parametrize("yaml_text, expected", [
    ("object:\n  mass: 0.04\n  mass: 0.05\n",
     "duplicate key 'object.mass' at line 3 (first at line 2)"),
    ("name: a\ndescription: x\nname: b\n", "duplicate key 'name' at line 3 (first at line 1)"),
    ("controller: {gamma: {t0: 1, t0: 2}}\n", "duplicate key 'controller.gamma.t0'"),
])
def test_duplicate_keys_are_an_error(tmp_path, capsys, no_run, yaml_text, expected):
    path = tmp_path / "dup.yaml"
    path.write_text(yaml_text)
    code, err = _main(capsys, ["run", str(path), "--out", str(tmp_path / "o")])
    _one_line_exit_2(code, err, expected)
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
    code, err = _main(capsys, ["run", str(path), "--out", str(tmp_path / "o")])
    _one_line_exit_2(code, err, expected)


def test_numbers_written_as_yaml_strings_are_still_numbers(tmp_path):
    """YAML 1.1 reads 1e-2 (no dot) as a string; yaml_load_typed converts it, so must we."""
    path = tmp_path / "ok.yaml"
    path.write_text("object: {mass: 1e-2}\nsimulation: {duration: '0.5'}\n")
    s = load_scenario(path)
    assert s.object.mass == 0.01 and s.simulation.duration == 0.5


def test_embedded_drake_config_structs_are_walked_too():
    """The checks go through dataclasses and pydrake config structs (``__fields__``) alike, so
    a Drake config embedded in the schema is checked without naming its fields."""
    @dataclasses.dataclass
    class Holder:
        simulator: SimulatorConfig = dataclasses.field(default_factory=SimulatorConfig)
        plant: list[MultibodyPlantConfig] = dataclasses.field(default_factory=list)

    with pytest.raises(ScenarioError, match=r"^plant\[0\]\.time_step must be a number, "
                                            r"got 'fast'$"):
        _check_types({"plant": [{"time_step": "fast"}]}, Holder, "")
    with pytest.raises(ScenarioError, match=r"unknown field 'simulator\.acuracy'; allowed "
                                            r"here: accuracy, integration_scheme"):
        _check_types({"simulator": {"acuracy": 1e-3}}, Holder, "")
    h = Holder(plant=[MultibodyPlantConfig()])
    _check_finite(h, "")
    h.plant[0].penetration_allowance = math.nan
    with pytest.raises(ScenarioError, match=r"plant\[0\]\.penetration_allowance must be a "
                                            r"finite number, got nan"):
        _check_finite(h, "")


def test_encoding_error_names_the_file(tmp_path, capsys, no_run):
    path = tmp_path / "latin1.yaml"
    path.write_bytes("name: caf\xe9\n".encode("latin-1"))
    code, err = _main(capsys, ["run", str(path), "--out", str(tmp_path / "o")])
    _one_line_exit_2(code, err, f"file '{path}' is not UTF-8 text: byte 0xe9 at offset 9")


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
    code, err = _main(capsys, ["run", str(path), "--out", str(tmp_path / "o")])
    _one_line_exit_2(code, err, expected)
    assert "--force" in err
    load_scenario(path, force=True)  # --force lets it through (not run here: it is absurd)
    assert not (tmp_path / "o").exists()  # refused before anything was written


def test_cost_bounds_apply_after_the_command_line_overrides(tmp_path, capsys, no_run):
    code, err = _main(capsys, ["run", "paper-parallel", "--duration", "1e6", "--time-step",
                               "1e-5", "--out", str(tmp_path / "o")])
    _one_line_exit_2(code, err, "1e+11 plant steps")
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


# --- item 3: output only where the user said --------------------------------------------------
def test_safe_folder_name():
    assert safe_folder_name("paper-parallel-rolling") == ("paper-parallel-rolling", [])
    assert safe_folder_name("/abs/x")[0] == "_abs_x"
    assert safe_folder_name("../../x")[0] == "____x"
    name, changes = safe_folder_name("a\x1b[2Jb/..")
    assert "/" not in name and ".." not in name and "\x1b" not in name
    assert changes == ["path separators", "control characters", "'..'"]
    assert safe_folder_name("..")[0] == "_" and safe_folder_name("")[0] == "unnamed"
    assert len(safe_folder_name("x" * 1000)[0]) == 100
    assert printable("ok\x1b[31mred\u202eodd\n") == "ok\\x1b[31mred\\u202eodd\\n"


@pytest.mark.parametrize("name, folder", [("/abs/x", "_abs_x"), ("../../x", "____x")])
def test_scenario_name_cannot_leave_runs(tmp_path, monkeypatch, capsys, no_run, name, folder):
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    path = work / "n.yaml"
    path.write_text(f"name: {json.dumps(name)}\n")
    with pytest.raises(no_run):  # the folder is made before the run, which no_run stops
        main(["run", str(path), "--debug"])
    err = capsys.readouterr().err
    assert (work / "runs" / f"{folder}-hydroelastic").is_dir()
    assert f"writing to 'runs/{folder}-hydroelastic'" in err and "path separators" in err
    assert sorted(p.name for p in tmp_path.rglob("*")) == sorted(
        ["a", "b", "n.yaml", "runs", f"{folder}-hydroelastic"])
    assert not Path("/abs/x-hydroelastic").exists()


def test_control_characters_in_the_name_are_escaped_and_the_run_stays_in_runs(
        tmp_path, monkeypatch):
    """A real (short) run: the name's terminal escapes reach neither the terminal nor the
    folder name; the progress bar, on a pipe, writes lines without carriage returns."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "n.yaml").write_text('name: "../evil\\e[2J\\e]0;owned\\a"\n')
    p = subprocess.run([sys.executable, "-m", "drake_pinch.cli", "run", "n.yaml",
                        "--duration", "0.6"], capture_output=True, text=True, timeout=300,
                       env={**os.environ, "MPLBACKEND": "Agg"})
    assert p.returncode == 0, p.stderr
    out = p.stdout + p.stderr
    assert "\x1b" not in out and "\x07" not in out
    assert "drake-pinch: ../evil\\x1b[2J\\x1b]0;owned\\x07 (parallel, hydroelastic)" in p.stderr
    (folder,) = (tmp_path / "runs").iterdir()
    assert folder.name == "__evil_[2J_]0;owned_-hydroelastic"
    assert (folder / "result.npz").is_file() and (folder / "summary.json").is_file()
    # item 8: no carriage return off a terminal; the last progress line says 100 %
    assert "\r" not in p.stderr
    progress = [ln for ln in p.stderr.splitlines() if "s simulated [" in ln]
    assert progress and "100%" in progress[-1] and "0.60/0.60" in progress[-1]


def test_temporary_model_folders_are_removed_at_exit(tmp_path):
    code = ("from drake_pinch.models import model_sources\n"
            "from drake_pinch.scenario import load_scenario\n"
            "from pathlib import Path\n"
            "s = load_scenario('paper-trapezoid'); s.object.mass = 0.05\n"
            "src = model_sources(s)\n"
            "assert Path(src['object']).is_file() and src['finger'].startswith('package://')\n"
            "print(Path(src['object']).parent.parent)\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120, env={**os.environ, "TMPDIR": str(tmp_path)})
    assert p.returncode == 0, p.stderr
    root = Path(p.stdout.strip())
    assert root.parent == tmp_path and root.name.startswith("drake_pinch_models_")
    assert not root.exists()
    assert list(tmp_path.iterdir()) == []


def test_model_folders_share_one_root_per_process():
    s = load_scenario("paper-halfdisk")
    s.object.mass = 0.05
    a, b = models.model_sources(s)["object"], models.model_sources(s)["object"]
    assert a != b and Path(a).parent.parent == Path(b).parent.parent


# --- item 4: everything checked before the run ------------------------------------------------
def test_unwritable_out_is_found_before_the_run(tmp_path, locked):
    for out in (locked, locked / "sub"):
        p = _cli_unprivileged(["run", "paper-parallel", "--out", str(out)], tmp_path)
        assert p.returncode == 2, p.stderr
        assert f"--out '{out}'" in p.stderr and "Permission denied" in p.stderr
        assert "simulated" not in p.stderr  # the run did not start
        assert p.stderr.count("\n") == 1


def test_out_that_is_a_file(tmp_path, capsys, no_run):
    f = tmp_path / "file"
    f.write_text("x")
    for argv in (["run", "paper-parallel", "--out", str(f)], ["reproduce", "--out", str(f)]):
        code, err = _main(capsys, argv)
        _one_line_exit_2(code, err, f"--out '{f}' is a file, not a folder")
    assert f.read_text() == "x"


def test_html_a_folder_or_unwritable(tmp_path, capsys, no_run, locked):
    code, err = _main(capsys, ["run", "paper-parallel", "--html", str(tmp_path),
                               "--out", str(tmp_path / "o")])
    _one_line_exit_2(code, err, f"argument --html: '{tmp_path}' is a folder")
    code, err = _main(capsys, ["run", "paper-parallel", "--html",
                               str(tmp_path / "nowhere" / "r.html")])
    _one_line_exit_2(code, err, "does not exist")
    p = _cli_unprivileged(["run", "paper-parallel", "--html", str(locked / "r.html"),
                           "--out", str(tmp_path / "o")], tmp_path)
    assert p.returncode == 2 and "argument --html" in p.stderr and "not writable" in p.stderr
    assert not (tmp_path / "o").exists()


def _unprivileged_port_start() -> int:
    try:
        return int(Path("/proc/sys/net/ipv4/ip_unprivileged_port_start").read_text())
    except (OSError, ValueError):
        return 1024


def test_port_out_of_range(capsys, no_run):
    for port in ("70000", "0", "-1", "http"):
        code, err = _main(capsys, ["view", "paper-parallel", "--port", port])
        _one_line_exit_2(code, err, "argument --port: must be a port number in 1-65535")


@pytest.mark.skipif(_unprivileged_port_start() <= 80,
                    reason="this kernel lets any user open port 80")
def test_privileged_port(tmp_path):
    p = _cli_unprivileged(["view", "paper-parallel", "--port", "80"], tmp_path)
    assert p.returncode == 2, p.stderr
    assert p.stderr.strip() == (
        "drake-pinch: error: argument --port: port 80 is privileged (below 1024) and Meshcat "
        "does not open such ports; use 1024-65535, or leave --port out for the first free one "
        "from 7000")


def test_port_in_use(capsys, no_run):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        code, err = _main(capsys, ["view", "paper-parallel", "--port", str(port)])
    _one_line_exit_2(code, err, f"port {port} cannot be opened on localhost: Address already "
                                "in use")


def test_realtime_rate(capsys, no_run):
    for rate in ("-1", "nan", "inf", "fast"):
        code, err = _main(capsys, ["view", "paper-parallel", "--realtime-rate", rate])
        _one_line_exit_2(code, err, "argument --realtime-rate: must be a finite number > 0")
    # 0 is kept and documented: Drake's Simulator paces nothing at a target rate of 0
    args = build_parser().parse_args(["view", "paper-parallel", "--realtime-rate", "0"])
    assert args.realtime_rate == 0.0
    assert main(["view", "--help"]) == 0
    assert "(0: as fast as possible; default 1)" in " ".join(capsys.readouterr().out.split())


def test_reproduce_jobs_and_only(tmp_path, capsys, no_run):
    for jobs in ("0", "-2", "two"):
        code, err = _main(capsys, ["reproduce", "--jobs", jobs, "--out", str(tmp_path)])
        _one_line_exit_2(code, err, "argument --jobs: must be a whole number >= 1")
    # item 8: --only takes whole names ('disk' would also have picked the half-disk cases)
    code, err = _main(capsys, ["reproduce", "--only", "disk", "--out", str(tmp_path / "r")])
    _one_line_exit_2(code, err, "--only: no case named 'disk'; the cases are parallel-gamma0")
    assert "halfdisk-transition-rolling" in err


def test_argparse_errors_are_one_line(capsys):
    code, err = _main(capsys, ["run", "paper-parallel", "--no-such-option"])
    _one_line_exit_2(code, err, "drake-pinch: error: unrecognized arguments: --no-such-option")
    code, err = _main(capsys, ["run"])
    _one_line_exit_2(code, err, "the following arguments are required: scenario")


# --- item 6: corrupt, truncated or wrong-shaped results ---------------------------------------
@pytest.fixture(scope="module")
def saved(tmp_path_factory, case):
    out = tmp_path_factory.mktemp("saved")
    metrics.save(case("paper-parallel", duration=0.05), out)
    return out


def _copy(saved, dest):
    dest.mkdir()
    for f in saved.iterdir():
        (dest / f.name).write_bytes(f.read_bytes())
    return dest


def _npz_edit(folder, edit):
    with np.load(folder / "result.npz") as z:
        arrays = {k: z[k] for k in z.files}
    edit(arrays)
    np.savez(folder / "result.npz", **arrays)


@pytest.mark.parametrize("damage, file, expected", [
    (lambda d: (d / "summary.json").write_text("[1, 2]"), "summary.json",
     "holds a JSON list, not an object"),
    (lambda d: (d / "summary.json").write_text("{}"), "summary.json",
     "lacks 'scenario', 'backend', 'status' and"),
    (lambda d: (d / "summary.json").write_text('{"status": "ok", "fin'), "summary.json",
     "not valid JSON"),
    (lambda d: (d / "summary.json").write_text(json.dumps(
        {**json.loads((d / "summary.json").read_text()), "final": []})), "summary.json",
     "'final' is a JSON list, not a JSON object"),
    (lambda d: (d / "result.npz").write_bytes((d / "result.npz").read_bytes()[:2000]),
     "result.npz", "not a readable npz archive"),
    (lambda d: _npz_edit(d, lambda a: a.pop("torque")), "result.npz",
     "lacks the arrays torque"),
    (lambda d: _npz_edit(d, lambda a: a.update(object_state=a["object_state"][:-1])),
     "result.npz", "array 'object_state' has shape"),
    (lambda d: _npz_edit(d, lambda a: a.update(meta=np.array("[]"))), "result.npz",
     "'meta' must be a JSON object"),
    (lambda d: _npz_edit(d, lambda a: a.update(scenario_yaml=np.array("tips: {radius: -1}"))),
     "result.npz", "its scenario is invalid: tips.radius must be a positive number"),
])
def test_summary_of_a_damaged_result(tmp_path, capsys, saved, damage, file, expected):
    d = _copy(saved, tmp_path / "r")
    damage(d)
    with pytest.raises(ResultFileError) as e:
        metrics.load_summary(d)
    assert e.value.path == d / file
    code, err = _main(capsys, ["summary", str(d)])
    _one_line_exit_2(code, err, f"{d / file}: {expected}")


def test_summary_of_an_intact_result(capsys, saved):
    assert main(["summary", str(saved), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "ok"


# --- item 8: progress ------------------------------------------------------------------------
def test_progress_off_a_terminal_writes_lines_not_carriage_returns():
    stream = io.StringIO()
    bar = Progress(5.0, "  ", "s simulated", stream=stream)
    for k in range(51):
        bar.update_to(k * 0.1, "1.00x real time")
    bar.close()
    bar.close()  # once
    text = stream.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    # one line per 10 % (0 %, 10 %, ..., 90 %) and the final one
    assert len(lines) == 11
    assert [ln.split("%")[0].strip() for ln in lines] == [str(p) for p in range(0, 101, 10)]
    assert lines[-1].startswith("  100%") and "5.00/5.00 s simulated" in lines[-1]
