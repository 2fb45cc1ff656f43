"""Faults on the sweep path, as an operator meets them: a second sweep on the same folder, a
full disk, a killed sweep, a scheduler that is not one; and hostile SPEC files. Real processes,
real signals, a real full file system (a small tmpfs, as root) where the platform allows.

The runs here are 0.1 s hydroelastic runs of the paper's parallel object (each a few seconds
with the worker's start), so that every fault is met with runs in flight; their physics is
the business of test_sweep.py, which checks the same runs at full length.
"""

import errno
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from conftest import alive, descendants

import drake_pinch.sweep as sweep_module
import drake_pinch.sweep.table as table_module
from drake_pinch.cli import main
from drake_pinch.sweep import (
    MAX_SWEEP_RUNS,
    METRICS,
    OutInUse,
    OutLock,
    RunLost,
    SpecError,
    Table,
    load_spec,
    read_table,
)

ROOT = os.geteuid() == 0
ENV = {**os.environ, "MPLBACKEND": "Agg"}

QUICK = """
name: quick
base: paper-parallel
set:
  simulation.duration: {duration}
axes:
  - {{path: controller.gamma.gamma_deg, values: {values}}}
"""


def _spec(tmp_path, duration=0.1, values="[0, 10]", name="spec.yaml"):
    p = tmp_path / name
    p.write_text(QUICK.format(duration=duration, values=values))
    return str(p)


def _one_line(err: str, code: int, expected_code: int, expected: str) -> None:
    assert code == expected_code, err
    assert expected in err, err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err


def _cli(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "drake_pinch.cli", *args], env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _wait(pred, proc=None, timeout=120.0, what="the condition"):
    t0 = time.monotonic()
    while not pred():
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the process ended before {what}: {proc.stderr.read()}")
        assert time.monotonic() - t0 < timeout, f"no {what} after {timeout} s"
        time.sleep(0.1)


# --- SPEC files loaded as safely and strictly as scenarios ------------------------------------
def _laughs(levels=9) -> str:
    """An alias of an alias of ... (10**levels strings from a few hundred bytes)."""
    text = "&a1 [x, x, x, x, x, x, x, x, x, x]"
    for k in range(2, levels + 1):
        text = f"&a{k} [{text}, " + ", ".join([f"*a{k - 1}"] * 9) + "]"
    return text


LAUGHS = _laughs()


@pytest.mark.parametrize("body, expected", [
    (f"description: {LAUGHS}\naxes: [{{path: object.mass, values: [0.04]}}]",
     "the YAML expands to more than 1e+06 values"),
    (f"set: {{description: {LAUGHS}}}\naxes: [{{path: object.mass, values: [0.04]}}]",
     "the YAML expands to more than 1e+06 values"),
    (f"axes: [{{path: object.mass, values: {LAUGHS}}}]",
     "the YAML expands to more than 1e+06 values"),
    (f"study: {LAUGHS}\naxes: [{{path: object.mass, values: [0.04]}}]",
     "the YAML expands to more than 1e+06 values"),
    ("axes: [{path: object.mass, values: [0.04]}]\naxes: [{path: tips.friction, "
     "values: [1.0]}]", "duplicate key 'axes' at line 4 (first at line 3)"),
    ("axes:\n  - path: object.mass\n    values: [0.04]\n    values: [0.05]",
     "duplicate key 'axes[0].values' at line 6 (first at line 5)"),
    ("axes:\n  - {path: object.mass, linspace: {start: 0.02, stop: 0.08, num: 1000}}\n"
     "  - {path: object.vertices, random_polygon: {num: 100000000, seed: 1, vertices: [5, 9],"
     " half_width: [0.008, 0.011], half_height: [0.012, 0.022]}}",
     "the axes make 1000 x 100000000 = 1e+11 runs, more than the limit of 1e+05: fewer points "
     "per axis (or rerun with --force)"),
    ("axes:\n  - {path: 'initial.contact_heights[0]', values: [0.004]}\n"
     "  - {path: 'initial.contact_heights[-2]', values: [0.003]}",
     "axes[1] ('initial.contact_heights[-2]') addresses the same field as axes[0] "
     "('initial.contact_heights[0]')"),
    ("axes:\n  - {path: initial.contact_heights, values: [[0.004, -0.004]]}\n"
     "  - {path: 'initial.contact_heights[1]', values: [0.003]}",
     "axes[1] ('initial.contact_heights[1]') addresses the same field as axes[0]"),
    ("set: {tips.friction: 0.8}\naxes: [{path: tips.friction, values: [1.0]}]",
     "axes[0] ('tips.friction') addresses the same field as set 'tips.friction'"),
    ("axes: [{path: tips, values: [1]}]",
     "tips is a section, not a value (its fields: damping, fem_core_fraction,"),
    ("set: {simulation.plant.time_step: fast}\naxes: [{path: object.mass, values: [0.04]}]",
     "set: simulation.plant.time_step must be a number, got 'fast' (str)"),
    ("axes: [{path: simulation.plant.time_step, values: [fast]}]",
     "run 0 (simulation.plant.time_step = \"fast\"): simulation.plant.time_step must be a "
     "number, got 'fast'"),
    ("axes: [{path: simulation.simulator.use_error_control, values: [3]}]",
     "simulation.simulator.use_error_control must be true or false, got 3"),
    ("axes: [{path: object.mass, values: [0.04, -1]}]",
     "run 1 (object.mass = -1): object.mass must be a positive number, got -1.0"),
    ("set: {simulation.backend: rolling}\naxes: [{path: simulation.log_period, values: "
     "[1e-9]}]", "logged samples, more than the limit"),
], ids=["laughs description", "laughs set", "laughs values", "laughs study", "duplicate axes",
        "duplicate in an axis", "run count", "[0] and [-2]", "list and item", "set and axis",
        "a section", "Drake field type (set)", "Drake field type (axis)", "bool field",
        "invalid value", "run cost"])
def test_a_bad_spec_is_exit_2_naming_the_axis_and_field(tmp_path, capsys, body, expected):
    spec = tmp_path / "spec.yaml"
    spec.write_text("name: bad\nbase: paper-parallel\n" + body + "\n")
    code = main(["sweep", str(spec), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    _one_line(err, code, 2, expected)
    assert f"SPEC '{spec}'" in err
    assert not (tmp_path / "out").exists()


def test_the_run_count_bound_is_counted_before_expansion_and_lifted_by_force(tmp_path):
    text = ("name: big\nbase: paper-parallel\naxes:\n"
            "  - {path: object.mass, linspace: {start: 0.02, stop: 0.08, num: 400}}\n"
            "  - {path: tips.friction, linspace: {start: 0.5, stop: 1.5, num: 300}}\n")
    spec = tmp_path / "big.yaml"
    spec.write_text(text)
    t0 = time.monotonic()
    with pytest.raises(SpecError, match="400 x 300 = 1.2e"):
        load_spec(spec)
    assert time.monotonic() - t0 < 5.0  # refused from the counts, nothing expanded
    assert 400 * 300 > MAX_SWEEP_RUNS
    small = tmp_path / "ok.yaml"
    small.write_text(text.replace("num: 400", "num: 2").replace("num: 300", "num: 2"))
    assert len(load_spec(small).runs) == 4
    forced = tmp_path / "forced.yaml"
    forced.write_text("name: f\nbase: paper-parallel\nset: {simulation.backend: rolling}\n"
                      "axes: [{path: simulation.log_period, values: [1e-9]}]\n")
    with pytest.raises(SpecError, match="logged samples"):
        load_spec(forced)
    assert len(load_spec(forced, force=True).runs) == 1


@pytest.mark.parametrize("target, expected", [
    ("folder", "SPEC file '{p}' is a folder"),
    ("/dev/null", "SPEC file '/dev/null' is not a regular file"),
    ("missing.yaml", "SPEC file '{p}' does not exist"),
])
def test_a_spec_path_that_is_not_a_file(tmp_path, capsys, target, expected):
    p = target if target.startswith("/") else str(tmp_path / target)
    if target == "folder":
        Path(p).mkdir()
    code = main(["sweep", p, "--out", str(tmp_path / "out")])
    _one_line(capsys.readouterr().err, code, 2, expected.format(p=p))


# --- one writer per table ---------------------------------------------------------------------
def test_a_second_sweep_on_a_locked_folder_exits_2_naming_the_holder(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time\nfrom pathlib import Path\n"
         "from drake_pinch.sweep import OutLock\nlock = OutLock(Path(sys.argv[1]))\n"
         "print('locked', flush=True)\ntime.sleep(600)\n", str(out)],
        env=ENV, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        for extra in ([], ["--resume"]):
            code = main(["sweep", _spec(tmp_path), "--out", str(out), *extra])
            _one_line(capsys.readouterr().err, code, 2,
                      f"--out '{out}' is in use by another sweep (pid {holder.pid} on "
                      f"{socket.gethostname()} since ")
        assert not (out / "results.csv").exists()
    finally:
        holder.kill()  # SIGKILL: no release; the kernel drops the flock
        holder.wait()
    with OutLock(out) as lock:  # a dead holder never blocks, and is named
        assert lock.stale.startswith(f"pid {holder.pid} on ")
        with pytest.raises(OutInUse, match=f"pid {os.getpid()} on "):
            OutLock(out)
    with OutLock(out) as lock:  # released cleanly: nobody named
        assert lock.stale == ""


def test_a_row_that_cannot_be_written_is_taken_back(tmp_path, monkeypatch):
    """A write that fails half-way (ENOSPC after part of the line) leaves the table as it was
    before the row, and stops with RunLost naming the cause."""
    path = tmp_path / "results.csv"
    table = Table(path, list(METRICS), resume=False)
    table.append({"hash": "a" * 64, "status": "ok"})
    before = path.read_bytes()
    real_write = os.write

    def half_then_full(fd, data):
        if os.readlink(f"/proc/self/fd/{fd}") == str(path):
            monkeypatch.setattr(table_module.os, "write", failing)
            return real_write(fd, data[: len(data) // 2])
        return real_write(fd, data)

    def failing(fd, data):
        if os.readlink(f"/proc/self/fd/{fd}") == str(path):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_write(fd, data)

    monkeypatch.setattr(table_module.os, "write", half_then_full)
    with pytest.raises(RunLost, match=r"could not write a row to .*: No space left on device; "
                                      r"the 1 rows before it are whole"):
        table.append({"hash": "b" * 64, "status": "ok"})
    assert path.read_bytes() == before
    monkeypatch.setattr(table_module.os, "write", real_write)
    again = Table(path, list(METRICS), resume=True)
    assert again.done == {"a" * 64}


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_a_table_on_a_full_device_is_run_lost():
    with pytest.raises(RunLost, match="No space left on device"):
        Table(Path("/dev/full"), list(METRICS), resume=False)


@pytest.fixture
def small_fs(tmp_path):
    """A 1 MiB tmpfs (root only: the tests using it are skipped otherwise): a file system that
    really fills."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    p = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mnt)],
                       capture_output=True, text=True)
    assert p.returncode == 0, f"mount of a small tmpfs failed as root: {p.stderr}"
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], check=False)


def _fill(folder: Path) -> Path:
    filler = folder / "filler"
    fd = os.open(filler, os.O_WRONLY | os.O_CREAT, 0o644)
    try:
        while True:
            os.write(fd, b"\0" * 4096)
    except OSError as e:
        assert e.errno == errno.ENOSPC
    finally:
        os.close(fd)
    return filler


@pytest.mark.skipif(not ROOT, reason="mounting a small tmpfs needs root")
def test_a_disk_that_fills_during_a_sweep_is_exit_3_and_resume_completes(tmp_path, small_fs):
    """The disk fills after the sweep has started: the run that cannot save its result is no
    row (it failed on the machine, not on its input), the sweep stops with exit 3 naming the
    cause, and --resume on the freed disk completes the table with every run once."""
    spec = _spec(tmp_path)
    out = small_fs / "out"
    proc = _cli("sweep", spec, "--jobs", "1", "--keep-runs", "--out", str(out))
    table = out / "results.csv"
    _wait(lambda: table.exists() and table.stat().st_size > 0, proc, what="the table")
    filler = _fill(small_fs)
    _, err = proc.communicate(timeout=180)
    assert proc.returncode == 3, err
    assert "because of the machine" in err and "No space left on device" in err, err
    assert "--resume" in err and "Traceback" not in err
    lines = table.read_text().splitlines()
    assert len(lines) == 1  # the header: no row for a run the disk lost
    filler.unlink()
    proc = _cli("sweep", spec, "--jobs", "1", "--keep-runs", "--resume", "--out", str(out))
    _, err = proc.communicate(timeout=180)
    assert proc.returncode == 0, err
    rows = read_table(table)
    assert len(rows) == 2 and {r["status"] for r in rows} == {"ok"}
    assert len({r["hash"] for r in rows}) == 2


# --- no orphans -------------------------------------------------------------------------------
@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads the process table from /proc")
def test_sigkill_of_a_sweep_leaves_no_worker_and_the_lock_free(tmp_path):
    spec = _spec(tmp_path, duration=30.0, values="[0, 10, 20]")
    out = tmp_path / "out"
    proc = _cli("sweep", spec, "--jobs", "2", "--out", str(out),
                start_new_session=True)
    _wait(lambda: len(descendants(proc.pid)) >= 2, proc, what="two workers")
    time.sleep(3.0)  # the workers import pydrake and start their runs
    workers = descendants(proc.pid)
    proc.send_signal(signal.SIGKILL)  # the sweep only: its workers are on their own
    proc.wait()
    deadline = time.monotonic() + 5.0
    while any(alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = [w for w in workers if alive(w)]
    for w in left:  # do not leave them to the rest of the suite
        os.kill(w, signal.SIGKILL)
    assert not left, "a worker outlived its sweep by 5 s"
    with OutLock(out) as lock:
        assert lock.stale.startswith(f"pid {proc.pid} on ")


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads the process table from /proc")
def test_a_killed_pool_worker_is_exit_3_not_a_row(tmp_path):
    """A worker process killed under its run (the OOM killer, an operator): the machine lost
    the run, so it is no row; exit 3 with the --resume hint; the rows before it are whole."""
    spec = _spec(tmp_path, duration=30.0, values="[0, 10]")
    out = tmp_path / "out"
    proc = _cli("sweep", spec, "--jobs", "1", "--out", str(out))
    _wait(lambda: len(descendants(proc.pid)) >= 1, proc, what="a worker")
    time.sleep(4.0)  # the worker imports pydrake and starts its run
    for w in descendants(proc.pid):
        with open(f"/proc/{w}/cmdline", "rb") as fh:
            if b"resource_tracker" not in fh.read():
                os.kill(w, signal.SIGKILL)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 3, err
    last = err.strip().splitlines()[-1]
    assert "a worker process died" in last and "--resume" in last and "Traceback" not in err
    assert read_table(out / "results.csv") == []  # the header only: no row for a lost run


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads the process table from /proc")
def test_sigterm_of_a_sweep_of_generated_models_leaves_no_model_folder(tmp_path):
    """Generated models (another object mass than the shipped file's) live in a temporary
    folder per worker; SIGTERM of the sweep stops the workers and removes those folders."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    spec = tmp_path / "spec.yaml"
    spec.write_text("name: masses\nbase: paper-parallel\nset: {simulation.duration: 30.0}\n"
                    "axes:\n  - {path: object.mass, values: [0.05, 0.06]}\n")
    proc = subprocess.Popen(
        [sys.executable, "-m", "drake_pinch.cli", "sweep", str(spec), "--jobs", "1", "--out",
         str(tmp_path / "out")], env={**ENV, "TMPDIR": str(tmp)}, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True)
    _wait(lambda: any(p.name.startswith("drake_pinch_models_") for p in tmp.iterdir()), proc,
          what="a model folder")
    workers = descendants(proc.pid)
    time.sleep(2.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 3 and "--resume" in err, err
    deadline = time.monotonic() + 10.0
    while any(alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(alive(w) for w in workers)
    assert [p.name for p in tmp.iterdir() if p.name.startswith("drake_pinch_models_")] == []


# --- fail fast on the cluster path ------------------------------------------------------------
def _silent_listener():
    """A TCP server on 127.0.0.1 that accepts connections and never says a word."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    conns = []

    def serve():
        while True:
            try:
                conns.append(srv.accept()[0])
            except OSError:
                return

    threading.Thread(target=serve, daemon=True).start()
    return srv, f"tcp://127.0.0.1:{srv.getsockname()[1]}"


def _http_server():
    import http.server

    class Quiet(http.server.BaseHTTPRequestHandler):
        timeout = 5.0  # a request that never ends its first line

        def log_message(self, *args):
            pass

    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    srv.daemon_threads = True
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    return srv, f"tcp://127.0.0.1:{srv.server_address[1]}"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("kind", ["refused", "silent", "http"])
def test_a_scheduler_address_that_is_not_a_scheduler_is_exit_2_within_the_timeout(
        tmp_path, capsys, monkeypatch, kind):
    pytest.importorskip("distributed")
    monkeypatch.setattr(sweep_module, "CONNECT_TIMEOUT_S", 2.0)
    srv = None
    if kind == "refused":
        address = f"tcp://127.0.0.1:{_free_port()}"
        expected = f"the Dask scheduler at {address} does not answer: Connection refused"
    else:
        srv, address = _silent_listener() if kind == "silent" else _http_server()
        expected = f"{address} accepts connections but is not a Dask scheduler (no Dask " \
                   "handshake within 2 s"
    try:
        t0 = time.monotonic()
        code = main(["sweep", _spec(tmp_path), "--engine", "dask", "--scheduler", address,
                     "--out", str(tmp_path / "out")])
        elapsed = time.monotonic() - t0
    finally:
        if srv is not None:
            (srv.shutdown() if kind == "http" else None)
            srv.server_close() if kind == "http" else srv.close()
    _one_line(capsys.readouterr().err, code, 2, expected)
    assert elapsed < 2.0 + 10.0  # the stated timeout and the SPEC's loading, not Dask's 30 s
    assert not (tmp_path / "out").exists()  # before the table is created


def _start(args, env=None):
    return subprocess.Popen(args, env=env or ENV, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)


def _stop(procs):
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads the process table from /proc")
def test_lost_workers_and_a_lost_scheduler_are_never_a_silent_wait_nor_exit_0(tmp_path):
    """A real scheduler (allowed-failures 0: a run whose worker dies is not retried, so Dask's
    retry budget is spent at the first loss) and a worker. (1) The worker is killed under a
    run: the run is an `error` row (KilledWorker), a final row, exit 0. (2) No worker left:
    exit 3 with the --resume hint after --worker-timeout. (3) The scheduler is killed: exit 3,
    not exit 0 with rows missing."""
    pytest.importorskip("distributed")
    import json

    dask = str(Path(sys.executable).with_name("dask"))
    sfile = tmp_path / "scheduler.json"
    senv = {**ENV, "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0"}
    procs = [_start([dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                     "--no-dashboard", "--scheduler-file", str(sfile)], senv)]
    try:
        _wait(lambda: sfile.exists() and sfile.stat().st_size > 0, procs[0],
              what="the scheduler")
        address = json.loads(sfile.read_text())["address"]
        worker = [dask, "worker", address, "--nworkers", "1", "--nthreads", "1", "--host",
                  "127.0.0.1", "--no-dashboard", "--no-nanny"]
        procs.append(_start(worker))
        spec1 = _spec(tmp_path, duration=0.1, values="[0, 10]", name="a.yaml")
        spec2 = _spec(tmp_path, duration=30.0, values="[0, 10]", name="b.yaml")
        spec3 = _spec(tmp_path, duration=30.0, values="[0]", name="c.yaml")

        # (1) the worker is killed while it runs a 30 s run
        sweep = _cli("sweep", spec3, "--engine", "dask", "--scheduler", address, "--out",
                     str(tmp_path / "one"), "--worker-timeout", "60")
        time.sleep(8.0)  # the worker imports pydrake and starts the run
        os.killpg(procs[1].pid, signal.SIGKILL)
        _, err = sweep.communicate(timeout=60)
        assert sweep.returncode == 0, err
        rows = read_table(tmp_path / "one/results.csv")
        assert len(rows) == 1 and rows[0]["status"] == "error", rows
        assert "KilledWorker" in rows[0]["message"]

        # (2) no worker at all: the sweep stops after --worker-timeout, exit 3
        t0 = time.monotonic()
        sweep = _cli("sweep", spec1, "--engine", "dask", "--scheduler", address, "--out",
                     str(tmp_path / "two"), "--worker-timeout", "3")
        _, err = sweep.communicate(timeout=60)
        assert sweep.returncode == 3, err
        assert f"no Dask worker at {address} for 3 s with 2 runs left" in err
        assert "--resume" in err and "Traceback" not in err
        assert time.monotonic() - t0 < 40

        # (3) the scheduler is killed under a sweep
        procs.append(_start(worker))
        sweep = _cli("sweep", spec2, "--engine", "dask", "--scheduler", address, "--out",
                     str(tmp_path / "three"))
        first = sweep.stderr.readline()  # the sweep's first line: connected, runs sent
        assert "to run on dask" in first, first + sweep.stderr.read()
        time.sleep(2.0)
        os.killpg(procs[0].pid, signal.SIGKILL)
        _, err = sweep.communicate(timeout=120)
        assert sweep.returncode == 3, err
        assert f"lost the Dask scheduler at {address}" in err and "--resume" in err
        assert "Traceback" not in err and "drake-pinch: error: lost" in \
            err.strip().splitlines()[-1], err
    finally:
        _stop(procs[::-1])


def test_the_documented_example_is_the_file_and_the_tested_sweep(tmp_path):
    """docs/sweeps.md shows docs/example-sweep.yaml verbatim, and its runs are test_sweep.py's
    SMALL sweep (whose physics that file checks: four static grasps at f_d = 4 N)."""
    from test_sweep import SMALL

    docs = Path(__file__).resolve().parent.parent / "docs"
    example = docs / "example-sweep.yaml"
    assert example.read_text() in (docs / "sweeps.md").read_text()
    small = tmp_path / "small.yaml"
    small.write_text(SMALL)
    assert [r.values for r in load_spec(example).runs] == \
        [r.values for r in load_spec(small).runs]
