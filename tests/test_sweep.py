"""`drake-pinch sweep`: the SPEC checks, the field setter, the Dask engine against the local
one (a real scheduler and two workers started with the `dask` CLI), and kill + --resume.

The sweeps here are 1 s hydroelastic runs of the parallel object from starts near the paper's:
each settles in < 1 s (a static grasp at f_d = 4 N), so every row must end ok with both contact
forces within the equilibrium report's 0.02 N of f_d.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import drake_pinch.sweep as sweep_module
from drake_pinch.cli import main
from drake_pinch.scenario import ScenarioError, load_scenario
from drake_pinch.sweep import TIMING, get_field, load_spec, read_table, set_field

SMALL = """
name: small
base: paper-parallel
set:
  simulation.duration: 1.0
axes:
  - {path: controller.gamma.gamma_deg, values: [0, 20]}
  - zip:
      - {path: "initial.contact_heights[0]", linspace: {start: 0.002, stop: 0.004, num: 2}}
      - {path: "initial.contact_heights[1]", linspace: {start: -0.002, stop: -0.004, num: 2}}
"""


def _spec(tmp_path, text, name="spec.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def _rows(path):
    return sorted(read_table(path), key=lambda r: r["index"])


# ---------------------------------------------------------------------------------------------
def test_set_field_by_path_converts_checks_and_names_the_allowed_fields():
    s = load_scenario("paper-parallel")
    set_field(s, "controller.gamma.gamma_deg", 30)
    assert get_field(s, "controller.gamma.gamma_deg") == 30.0
    assert isinstance(s.controller.gamma.gamma_deg, float)
    set_field(s, "initial.contact_heights[1]", -0.003)
    assert s.initial.contact_heights == [0.004, -0.003]
    square = [[-0.01, -0.02], [0.01, -0.02], [0.01, 0.02], [-0.01, 0.02]]
    set_field(s, "object.shape", "polygon", check=False)
    set_field(s, "object.vertices", square)
    assert s.object.vertices == square
    with pytest.raises(ScenarioError, match=r"unknown field 'controller.gama': 'controller' has "
                                            r"no field 'gama'; allowed here: f_d, gamma, k_v"):
        set_field(s, "controller.gama", 1.0)
    with pytest.raises(ScenarioError, match=r"'initial.contact_heights' has 2 entries; "
                                            r"allowed indices: 0..1"):
        set_field(s, "initial.contact_heights[2]", 0.0)
    with pytest.raises(ScenarioError, match="tips.friction must be a number, got 'high'"):
        set_field(s, "tips.friction", "high")
    with pytest.raises(ScenarioError, match="tips.friction must be a positive number"):
        set_field(s, "tips.friction", -1.0)


@pytest.mark.parametrize("axes, message", [
    ("[{path: controller.gama.gamma_deg, values: [1.0]}]",
     "unknown field 'controller.gama.gamma_deg': 'controller' has no field 'gama'; allowed here: "
     "f_d, gamma, k_v"),
    ("[{path: object.mass, values: []}]", "the axis is empty"),
    ("[{path: object.mass, linspace: {start: 0.01, stop: 0.1, num: 0}}]",
     "an axis cannot be empty"),
    ("[{path: object.mass, values: [0.04, heavy]}]",
     "object.mass must be a number, got 'heavy' (str)"),
    ("[{path: tips.friction, values: [1.0, -0.5]}]",
     "run 1 (tips.friction = -0.5): tips.friction must be a positive number"),
], ids=["unknown path", "empty axis", "empty linspace", "wrong type", "invalid scenario"])
def test_bad_spec_exits_2_with_one_message(tmp_path, capsys, axes, message):
    spec = _spec(tmp_path, f"name: bad\nbase: paper-parallel\naxes: {axes}\n")
    code = main(["sweep", spec, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "out").exists()  # nothing ran, nothing written


def test_spec_axes_grid_zip_and_seeded_samples(tmp_path):
    spec = load_spec(_spec(tmp_path, """
name: kinds
base: paper-parallel
set: {object.shape: polygon}
axes:
  - {path: controller.k_v, logspace: {start: 0.002, stop: 0.02, num: 3}}
  - latin_hypercube: {num: 4, seed: 7, ranges: {object.mass: [0.02, 0.08],
                                                tips.friction: [0.5, 1.5]}}
  - {path: object.vertices, random_polygon: {num: 2, seed: 3, vertices: [5, 8],
                                             half_width: [0.008, 0.011],
                                             half_height: [0.012, 0.02]}}
"""))
    assert len(spec.runs) == 3 * 4 * 2
    kv = sorted({r.values["controller.k_v"] for r in spec.runs})
    assert kv == pytest.approx([0.002, 0.002 * 10 ** 0.5, 0.02])
    # Latin hypercube: each of the 4 strata of each range holds exactly one sample.
    m = sorted({r.values["object.mass"] for r in spec.runs})
    assert sorted(int((x - 0.02) / 0.015) for x in m) == [0, 1, 2, 3]
    again = load_spec(_spec(tmp_path, Path(tmp_path / "spec.yaml").read_text(), "b.yaml"))
    assert [r.hash for r in again.runs] == [r.hash for r in spec.runs]  # seeded: reproducible
    assert {r.seed for r in spec.runs} == {"7;3", "7;4"}


# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def local_rows(tmp_path_factory):
    """SMALL on the local pool of two processes, uninterrupted: the reference table."""
    tmp = tmp_path_factory.mktemp("local")
    assert main(["sweep", _spec(tmp, SMALL), "--jobs", "2", "--out", str(tmp / "out")]) == 0
    rows = _rows(tmp / "out/results.csv")
    _check_physics(rows)
    return rows


def _same_runs(rows, reference):
    """The same runs, bit for bit (floats are written with repr), but for the timings."""
    assert len(rows) == len(reference)
    for a, b in zip(rows, reference):
        assert {k: v for k, v in a.items() if k not in TIMING} == \
            {k: v for k, v in b.items() if k not in TIMING}


def _check_physics(rows):
    assert len(rows) == 4
    for r in rows:
        assert r["status"] == "ok", r["message"]
        assert abs(r["fc1_N"] - 4.0) < 0.02 and abs(r["fc2_N"] - 4.0) < 0.02
        assert r["rest_time_s"] is not None and r["rest_time_s"] < 1.0


def _wait_for_file(path: Path, proc, timeout=60.0):
    t0 = time.monotonic()
    while not path.exists() or path.stat().st_size == 0:
        assert proc.poll() is None, "the dask process stopped"
        assert time.monotonic() - t0 < timeout, f"{path} did not appear"
        time.sleep(0.2)


def test_dask_scheduler_and_two_workers_give_the_local_table(tmp_path, capsys, local_rows):
    """A scheduler and two single-thread workers as separate processes on 127.0.0.1 (ports
    chosen by the OS), the sweep sent with --scheduler; then the same SPEC on the local pool."""
    spec = _spec(tmp_path, SMALL)
    dask = Path(sys.executable).with_name("dask")
    sfile = tmp_path / "scheduler.json"
    env = {**os.environ, "MPLBACKEND": "Agg"}
    procs = []
    try:
        procs.append(subprocess.Popen(
            [str(dask), "scheduler", "--host", "127.0.0.1", "--port", "0",
             "--no-dashboard", "--scheduler-file", str(sfile)], env=env,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path))
        _wait_for_file(sfile, procs[0])
        address = json.loads(sfile.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for _ in range(2):
            procs.append(subprocess.Popen(
                [str(dask), "worker", address, "--nworkers", "1", "--nthreads", "1",
                 "--host", "127.0.0.1", "--no-dashboard", "--no-nanny"], env=env,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path))
        from distributed import Client

        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
            assert len(c.scheduler_info()["workers"]) == 2
        code = main(["sweep", spec, "--engine", "dask", "--scheduler", address,
                     "--out", str(tmp_path / "dask"), "--keep-runs"])
        assert code == 0, capsys.readouterr().err
    finally:
        # Workers first, each waited for while the scheduler is still up (a worker that loses
        # its scheduler while closing can retry for a long time); a slow close is killed: the
        # table is what this test is about.
        for p in procs[::-1]:
            p.terminate()
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    _same_runs(_rows(tmp_path / "dask/results.csv"), local_rows)
    # --keep-runs: each worker saved its run's Result beside the table.
    from drake_pinch.result import Result

    kept = sorted((tmp_path / "dask/runs").glob("*/result.npz"))
    assert len(kept) == 4
    r = Result.load(kept[0].parent)
    assert r.status == "ok" and abs(r.t[-1] - 1.0) < 1e-9


def test_killed_sweep_resumes_without_rerun_duplicate_or_half_row(tmp_path, capsys,
                                                                  local_rows, monkeypatch):
    spec = _spec(tmp_path, SMALL)
    out = tmp_path / "out"
    table = out / "results.csv"
    proc = subprocess.Popen(
        [sys.executable, "-m", "drake_pinch.cli", "sweep", spec, "--jobs", "1", "--out",
         str(out)], start_new_session=True, stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE, env={**os.environ, "MPLBACKEND": "Agg"})
    t0 = time.monotonic()
    try:
        while not table.exists() or len(table.read_text().splitlines()) < 3:  # header + 2
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() - t0 < 120
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its pool worker
        proc.wait()
    before = table.read_text()
    finished = before.splitlines()[1:]
    assert 2 <= len(finished) < 4
    # A kill in the middle of a write leaves half a line: add one, as such a kill would.
    with open(table, "a") as fh:
        fh.write(finished[0][: len(finished[0]) // 2])
    # One run per pool here: the resumed runs also go through the pool recycling.
    monkeypatch.setattr(sweep_module, "RUNS_PER_POOL", 1)
    code = main(["sweep", spec, "--resume", "--jobs", "1", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 0, err
    assert f"{len(finished)} already in" in err
    after = table.read_text()
    assert after.startswith(before)  # the finished rows are kept as they were, not rerun
    rows = _rows(table)
    _same_runs(rows, local_rows)  # every run once, as an uninterrupted sweep gives it
    assert len({r["hash"] for r in rows}) == 4
    assert after.endswith("\n") and after.count("\n") == 5
    # Run again: nothing left to do, nothing appended.
    assert main(["sweep", spec, "--resume", "--out", str(out)]) == 0
    assert table.read_text() == after


def test_dask_engine_without_the_extra_exits_2(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    code = main(["sweep", _spec(tmp_path, SMALL), "--engine", "dask",
                 "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and "pip install 'drake_pinch[cluster]'" in err, err
    assert not (tmp_path / "o").exists()


def test_roa_rolling_counts_and_its_corners_expand():
    """The rolling region-of-attraction study: 12 x 12 x 12 x 6 = 10,368 runs counted from its
    axes before expansion (as the sweep's bound counts them), and the same study with each
    numeric axis cut to its two ends expands to valid scenarios for all six objects on the
    rolling backend's lsoda harness (the whole expansion is minutes of YAML: the sweep's)."""
    from importlib import resources

    import yaml

    from drake_pinch.scenario import parse_scenario
    from drake_pinch.sweep import load_spec
    from drake_pinch.sweep.spec import _axis_count

    text = resources.files("drake_pinch.studies").joinpath("roa_rolling.yaml").read_text()
    raw = yaml.safe_load(text)
    assert [_axis_count(ax) for ax in raw["axes"]] == [12, 12, 12, 6]
    runs = load_spec(Path("roa_rolling.yaml"), text.replace("num: 12", "num: 2")).runs
    assert len(runs) == 2 * 2 * 2 * 6
    shapes = []
    for run in runs:
        s = parse_scenario(run.scenario_yaml, force=True)
        assert s.simulation.backend == "rolling"
        assert s.simulation.simulator.integration_scheme == "lsoda"
        shapes.append((s.object.shape, len(s.object.vertices)))
    assert sorted(set(shapes)) == [("halfdisk", 0), ("parallel", 0), ("polygon", 5),
                                   ("polygon", 6), ("polygon", 8), ("trapezoid", 0)]


def test_every_shipped_study_expands_to_valid_scenarios():
    """Each `drake-pinch sweep --study NAME` spec loads with every generated scenario validated
    (load_spec validates them all before anything runs), with the run counts its header
    states; the region-of-attraction study runs the half-disk longer than the parallel object
    (its far starts take up to ~4.4 s to meet every relation)."""
    from drake_pinch.scenario import parse_scenario
    from drake_pinch.sweep import study_names, study_spec

    counts = {"roa": 416, "robustness": 64, "gains": 36, "sensing": 16, "section7": 126,
              "roa_rolling": 10368}
    assert set(study_names()) == set(counts)
    for name, n in counts.items():
        if name == "roa_rolling":  # minutes of YAML: test_roa_rolling_counts_and_its_corners_expand
            continue
        spec = study_spec(name)
        assert len(spec.runs) == n, name
    lengths = {}
    for run in study_spec("roa").runs:
        s = parse_scenario(run.scenario_yaml, force=True)
        lengths.setdefault(s.object.shape, set()).add(s.simulation.duration)
    assert lengths == {"parallel": {3.0}, "halfdisk": {8.0}}
