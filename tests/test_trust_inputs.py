"""Run inputs checked before the run, and their costs bounded: an --out name longer
than the file system allows, `view`'s port and --max-time, a save on a full disk, a γ_s source in
degrees wired from Python. (The scenario's own fields, meshes and files: test_scenario.py.)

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
