"""Results are written atomically (a kill at any moment of a save leaves the old
result or the new one, whole, with a summary that matches it), and SIGTERM / SIGHUP end a run as
Ctrl-C does (the data up to then saved with status interrupted)."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import alive, default_signals, descendants

from drake_pinch import metrics
from drake_pinch.result import Result, file_sha256

# Runs in a subprocess: saves result B over a copy of result A once per kill point k, in a
# forked child that os._exit's at the k-th os.write / os.fsync / os.replace of the save (the
# writes in 4 KiB chunks, so that a kill also lands inside a file's bytes). Prints n, the
# number of those calls in a whole save.
_KILLER = r"""
import os, shutil, sys
from drake_pinch import metrics, result as result_module
from drake_pinch.result import Result

a, b, work = sys.argv[1:4]
B = Result.load(b)
result_module._CHUNK = 4096
state = {"calls": 0, "kill_at": None}
real = {name: getattr(os, name) for name in ("write", "fsync", "replace")}

def counted(name):
    def call(*args, **kwargs):
        state["calls"] += 1
        if state["calls"] == state["kill_at"]:
            real["_exit"](9)
        return real[name](*args, **kwargs)
    return call

real["_exit"] = os._exit
for name in ("write", "fsync", "replace"):
    setattr(os, name, counted(name))
shutil.copytree(a, os.path.join(work, "count"))
metrics.save(B, os.path.join(work, "count"))
n = state["calls"]
for k in range(1, n + 1):
    folder = os.path.join(work, f"k{k:03d}")
    shutil.copytree(a, folder)
    pid = os.fork()
    if pid == 0:
        state["calls"], state["kill_at"] = 0, k
        metrics.save(B, folder)
        real["_exit"](0)  # not reached: killed at the k-th call
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 9, (k, status)
print(n)
"""


def _same(r: Result, other: Result) -> bool:
    return r.status == other.status and all(
        np.array_equal(getattr(r, k), getattr(other, k), equal_nan=True)
        for k in ("t", "finger_state", "object_state", "torque", "gamma", "contacts"))


@pytest.mark.skipif(not hasattr(os, "fork"), reason="the kill injection forks")
def test_a_kill_at_every_step_of_a_save_leaves_the_old_or_the_new_result_whole(case, tmp_path):
    old = case("paper-parallel", duration=0.05)
    new = case("paper-trapezoid", duration=0.05)
    a, b, work = tmp_path / "a", tmp_path / "b", tmp_path / "work"
    metrics.save(old, a)
    metrics.save(new, b)
    work.mkdir()
    p = subprocess.run([sys.executable, "-c", _KILLER, str(a), str(b), str(work)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    n = int(p.stdout.split()[-1])
    assert n >= 4  # two files, each written and fsync'ed at least
    summaries = {"old": metrics.load_summary(a), "new": metrics.load_summary(b)}
    results = {"old": Result.load(a), "new": Result.load(b)}
    assert summaries["old"] != summaries["new"]
    seen = []
    for k in range(1, n + 1):
        folder = work / f"k{k:03d}"
        loaded = Result.load(folder)
        which = [w for w, r in results.items() if _same(loaded, r)]
        assert len(which) == 1, f"kill at call {k}: result.npz is neither the old nor the new"
        # the summary is that result's, whichever summary.json the kill left beside it
        assert metrics.load_summary(folder) == summaries[which[0]], k
        assert metrics.load_summary(folder, check=False) == summaries[which[0]], k
        names = {f.name for f in folder.iterdir() if not f.name.startswith(".")}
        assert names == {"result.npz", "summary.json"}, (k, names)
        seen.append(which[0])
    # the first kills leave the old result, the later ones the new; never back again
    assert seen[0] == "old" and seen[-1] == "new"
    assert seen == sorted(seen, key=lambda w: w == "new")
    # a kill between the two renames: the new result.npz beside the old summary.json, which
    # names another result.npz (its hash) and is recomputed
    stale = [k for k in range(1, n + 1) if json.loads(
        (work / f"k{k:03d}" / "summary.json").read_text())[metrics.HASH_KEY]
        != file_sha256(work / f"k{k:03d}" / "result.npz")]
    assert stale and all(seen[k - 1] == "new" for k in stale)


def test_summary_json_pairs_with_its_result_npz(case, tmp_path):
    """summary.json records the sha256 of its result.npz; a summary.json beside another
    result.npz (the hash differs) is recomputed from that result.npz."""
    a, b = tmp_path / "a", tmp_path / "b"
    metrics.save(case("paper-parallel", duration=0.05), a)
    metrics.save(case("paper-trapezoid", duration=0.05), b)
    written = json.loads((a / "summary.json").read_text())
    umask = os.umask(0)
    os.umask(umask)
    for name in ("result.npz", "summary.json"):  # not the temporary file's 0600
        assert (a / name).stat().st_mode & 0o777 == 0o666 & ~umask, name
    assert len(written[metrics.HASH_KEY]) == 64 and metrics.HASH_KEY not in metrics.load_summary(a)
    shutil.copy(b / "result.npz", a / "result.npz")
    assert metrics.load_summary(a) == metrics.load_summary(b)
    assert metrics.load_summary(a)["scenario"] == "paper-trapezoid"


def _run_until_started(tmp_path, duration: str):
    out = tmp_path / "run"
    p = subprocess.Popen(
        [sys.executable, "-m", "drake_pinch.cli", "run", "paper-parallel", "--duration",
         duration, "--out", str(out)], stderr=subprocess.PIPE, stdout=subprocess.PIPE,
        text=True, env={**os.environ, "MPLBACKEND": "Agg"}, preexec_fn=default_signals)
    lines = []
    for line in p.stderr:  # the first progress bar line: the simulator is advancing
        lines.append(line)
        if "s simulated [" in line:
            break
    else:
        p.wait()
        raise AssertionError("the run printed no progress: " + "".join(lines))
    return p, out


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT],
                         ids=["SIGTERM", "SIGHUP", "SIGINT"])
def test_a_signal_ends_a_run_as_ctrl_c_does(tmp_path, sig):
    duration = 60.0  # far more than the test waits: the signal lands mid-run
    p, out = _run_until_started(tmp_path, str(duration))
    time.sleep(1.0)
    p.send_signal(sig)
    stdout, stderr = p.communicate(timeout=120)
    assert p.returncode == 3, stderr
    by = "the user" if sig == signal.SIGINT else signal.Signals(sig).name
    assert f"interrupted by {by}" in stderr
    summary = metrics.load_summary(out)
    result = Result.load(out)
    assert summary["status"] == result.status == "interrupted"
    assert 0.0 < result.status_time < duration
    # the data up to the signal: samples on the log clock up to the interruption
    assert len(result.t) > 10 and result.t[-1] == pytest.approx(result.status_time, abs=5e-3)
    assert np.all(np.isfinite(result.finger_state))


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads the process table from /proc")
def test_sigterm_stops_reproduce_and_its_workers(tmp_path):
    """reproduce runs its cases in worker processes: SIGTERM stops it as Ctrl-C does (exit 3)
    and takes the workers with it, instead of leaving them running the case (the trapezoid
    at 45°, the longest: 108 s simulated, several seconds even on the lsoda harness)."""
    p = subprocess.Popen(
        [sys.executable, "-m", "drake_pinch.cli", "reproduce", "--backend", "rolling",
         "--only", "trapezoid-gamma45-rolling", "--jobs", "1", "--out", str(tmp_path / "r")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "MPLBACKEND": "Agg"}, preexec_fn=default_signals)
    deadline = time.monotonic() + 120
    workers = set()
    while not workers and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.2)
        workers = descendants(p.pid)
    assert workers, "reproduce started no worker"
    time.sleep(1.0)  # the worker is importing pydrake or running the case
    workers = descendants(p.pid) | workers
    p.send_signal(signal.SIGTERM)
    _, stderr = p.communicate(timeout=60)
    assert p.returncode == 3, stderr
    assert "interrupted" in stderr
    deadline = time.monotonic() + 10
    while any(alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not any(alive(w) for w in workers), "a worker outlived reproduce"
