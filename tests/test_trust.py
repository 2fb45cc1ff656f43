"""Hostile input: outputs only where the user said, every option checked before the run,
corrupt results named, progress without carriage returns off a terminal (the scenario's own
values: test_scenario.py).

Bad input is caught before a simulation: the `no_run` fixture makes any simulation, view or
reproduction fail the test, so each of these tests also proves "before the run".
"""

import io
import json
import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import cli_err, one_line_exit_2

import drake_pinch.models as models
from drake_pinch import metrics
from drake_pinch.cli import build_parser, main
from drake_pinch.progress import Progress
from drake_pinch.result import ResultFileError
from drake_pinch.scenario import load_scenario
from drake_pinch.text import printable, safe_folder_name

ROOT = os.geteuid() == 0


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
        code, err = cli_err(capsys, argv)
        one_line_exit_2(code, err, f"--out '{f}' is a file, not a folder")
    assert f.read_text() == "x"


def test_html_a_folder_or_unwritable(tmp_path, capsys, no_run, locked):
    code, err = cli_err(capsys, ["run", "paper-parallel", "--html", str(tmp_path),
                               "--out", str(tmp_path / "o")])
    one_line_exit_2(code, err, f"argument --html: '{tmp_path}' is a folder")
    code, err = cli_err(capsys, ["run", "paper-parallel", "--html",
                               str(tmp_path / "nowhere" / "r.html")])
    one_line_exit_2(code, err, "does not exist")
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
        code, err = cli_err(capsys, ["view", "paper-parallel", "--port", port])
        one_line_exit_2(code, err, "argument --port: must be a port number in 1-65535")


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
        code, err = cli_err(capsys, ["view", "paper-parallel", "--port", str(port)])
    one_line_exit_2(code, err, f"port {port} cannot be opened on localhost: Address already "
                                "in use")


def test_realtime_rate(capsys, no_run):
    for rate in ("-1", "nan", "inf", "fast"):
        code, err = cli_err(capsys, ["view", "paper-parallel", "--realtime-rate", rate])
        one_line_exit_2(code, err, "argument --realtime-rate: must be a finite number > 0")
    # 0 is kept and documented: Drake's Simulator paces nothing at a target rate of 0
    args = build_parser().parse_args(["view", "paper-parallel", "--realtime-rate", "0"])
    assert args.realtime_rate == 0.0
    assert main(["view", "--help"]) == 0
    assert "(0: as fast as possible; default 1)" in " ".join(capsys.readouterr().out.split())


def test_reproduce_jobs_and_only(tmp_path, capsys, no_run):
    for jobs in ("0", "-2", "two"):
        code, err = cli_err(capsys, ["reproduce", "--jobs", jobs, "--out", str(tmp_path)])
        one_line_exit_2(code, err, "argument --jobs: must be a whole number >= 1")
    # item 8: --only takes whole names ('disk' would also have picked the half-disk cases)
    code, err = cli_err(capsys, ["reproduce", "--only", "disk", "--out", str(tmp_path / "r")])
    one_line_exit_2(code, err, "--only: no case named 'disk'; the cases are parallel-gamma0")
    assert "halfdisk-transition-rolling" in err


def test_argparse_errors_are_one_line(capsys):
    code, err = cli_err(capsys, ["run", "paper-parallel", "--no-such-option"])
    one_line_exit_2(code, err, "drake-pinch: error: unrecognized arguments: --no-such-option")
    code, err = cli_err(capsys, ["run"])
    one_line_exit_2(code, err, "the following arguments are required: scenario")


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
    code, err = cli_err(capsys, ["summary", str(d)])
    one_line_exit_2(code, err, f"{d / file}: {expected}")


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
