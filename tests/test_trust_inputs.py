"""Run inputs checked before the run, and the costs left unbounded before: the digital loop's
samples, a rolling run's logged samples, Section 7's settings and meshes, tip radii typed in
millimetres, objects thinner than the contact patch, files that are folders or devices, a save
on a full disk, `view`'s port and --max-time, a γ_s source in degrees wired from Python.

The bad-input cases run under the `no_run` fixture (conftest.py): any simulation fails the
test, so each also proves "before the run".
"""

import errno
import os
import subprocess

import numpy as np
import pytest
from pydrake.systems.primitives import ConstantVectorSource

from drake_pinch import metrics
from drake_pinch.cli import main
from drake_pinch.result import Result
from drake_pinch.scenario import ScenarioError, load_scenario, scenario_variant

ROOT = os.geteuid() == 0


def _exit(capsys, argv, code_expected, expected, started=False):
    """The exit code and one error line (after the run's own first line, with `started`)."""
    code = main(argv)
    err = capsys.readouterr().err
    assert code == code_expected, err
    lines = err.strip().splitlines()
    assert "Traceback" not in err and len(lines) == 1 + started, err
    assert expected in lines[-1], err
    return err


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
    _exit(capsys, ["run", str(path), "--out", str(tmp_path / "o")], 2, expected)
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
    _exit(capsys, ["run", str(scenario), "--out", str(tmp_path / "o")], 2,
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
    _exit(capsys, ["run", p, "--out", str(tmp_path / "o")], 2, expected.format(p=p))


def test_an_out_name_longer_than_the_file_system_allows(tmp_path, capsys, no_run):
    out = str(tmp_path / ("x" * 300))
    for argv in (["run", "paper-parallel"], ["sweep", "--study", "gains"]):
        _exit(capsys, [*argv, "--out", out], 2,
              "--out: the name 'xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx...' is 300 bytes long")


@pytest.mark.parametrize("argv, expected", [
    (["--port", "80"], "argument --port: port 80 is privileged (below 1024) and Meshcat does "
                       "not open such ports"),
    (["--max-time", "nan"], "argument --max-time: must be a finite number of seconds >= 0, "
                            "got 'nan'"),
    (["--max-time", "-1"], "argument --max-time: must be a finite number of seconds >= 0"),
    (["--max-time", "inf"], "argument --max-time: must be a finite number of seconds >= 0"),
])
def test_view_port_and_max_time_are_checked_before_starting(capsys, no_run, argv, expected):
    _exit(capsys, ["view", "paper-parallel", *argv], 2, expected)


def _save_fails_with_enospc(monkeypatch):
    import drake_pinch.result

    def full(path, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(drake_pinch.result, "write_atomic", full)


def test_a_save_that_fails_is_exit_3_and_keeps_the_previous_result(tmp_path, capsys,
                                                                   monkeypatch):
    out = tmp_path / "o"
    argv = ["run", "paper-parallel", "--duration", "0.05", "--no-progress", "--out", str(out)]
    assert main(argv) == 0
    before = Result.load(out)
    summary = metrics.load_summary(out)
    capsys.readouterr()
    _save_fails_with_enospc(monkeypatch)
    _exit(capsys, [*argv[:3], "0.1", *argv[4:]], 3,
          "could not save: No space left on device", started=True)
    after = Result.load(out)
    assert np.array_equal(after.t, before.t) and after.t[-1] < 0.06  # not the 0.1 s run
    assert metrics.load_summary(out) == summary


@pytest.mark.skipif(not ROOT, reason="mounting a small tmpfs needs root")
def test_a_save_on_a_really_full_disk_is_exit_3(tmp_path, capsys):
    mnt = tmp_path / "small"
    mnt.mkdir()
    p = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)],
                       capture_output=True, text=True)
    assert p.returncode == 0, f"mount of a small tmpfs failed as root: {p.stderr}"
    try:
        _exit(capsys, ["run", "paper-parallel", "--duration", "0.05", "--no-progress",
                       "--out", str(mnt / "o")], 3, "could not save: No space left on device",
              started=True)
        left = sorted(p.name for p in (mnt / "o").iterdir())
        assert not [n for n in left if n.startswith(".")], left  # no temporary file left
        if "result.npz" in left:  # what was written before the disk filled is whole
            assert Result.load(mnt / "o").t[-1] < 0.06
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


@pytest.mark.parametrize("gamma, fd, expected", [
    (45.0, 4.0, "γ_s = 45 rad at t = 0 s, outside (-π, π): the controller's gamma_s input is "
                "in radians; did you pass degrees? (45° = 0.7854 rad)"),
    (0.5, -1.0, "f_d = -1 N at t = 0 s: the controller's f_d input must be a force > 0 N"),
])
def test_a_source_wired_from_python_is_range_checked_at_its_first_sample(gamma, fd, expected):
    from drake_pinch.sim import build_diagram, make_simulator

    s = scenario_variant(load_scenario("paper-parallel"), {"simulation.progress": False})
    pd = build_diagram(s, gamma_source=ConstantVectorSource([gamma]),
                       fd_source=ConstantVectorSource([fd]), log=False)
    with pytest.raises(ScenarioError) as e:
        simulator, _, _ = make_simulator(pd, s)
        simulator.AdvanceTo(0.01)
    assert expected in str(e.value)


def test_a_source_in_radians_runs():
    """The same wiring in radians: 0.5 rad held, the grasp at f_d = 4 N after 0.2 s."""
    from drake_pinch.sim import build_diagram, make_simulator

    s = scenario_variant(load_scenario("paper-parallel"), {"simulation.progress": False})
    pd = build_diagram(s, gamma_source=ConstantVectorSource([0.5]),
                       fd_source=ConstantVectorSource([4.0]), log=False)
    simulator, context, _ = make_simulator(pd, s)
    simulator.AdvanceTo(0.2)
    assert context.get_time() == pytest.approx(0.2)
