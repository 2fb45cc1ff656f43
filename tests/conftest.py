"""Shared fixtures. Simulations are cached per pytest run: a Result is reused by every test that
asks for the same case (Python LeafSystems are not garbage-collected in pydrake 1.51, and a 5 s
hydroelastic run costs seconds)."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")

import pytest  # noqa: E402

from drake_pinch.gamma import PAPER_TRANSITION  # noqa: E402
from drake_pinch.scenario import load_scenario, scenario_variant  # noqa: E402
from drake_pinch.sim import simulate  # noqa: E402

_CACHE = {}


def run_case(preset, gamma_deg=None, transition=False, backend="hydroelastic", duration=5.0):
    key = (preset, gamma_deg, transition, backend, duration)
    if key not in _CACHE:
        changes = {"simulation.backend": backend, "simulation.duration": duration,
                   "simulation.progress": False}
        if transition:
            changes["controller.gamma"] = PAPER_TRANSITION
        elif gamma_deg is not None:
            changes.update({"controller.gamma.kind": "constant",
                            "controller.gamma.gamma_deg": gamma_deg})
        _CACHE[key] = simulate(scenario_variant(load_scenario(preset), changes))
    return _CACHE[key]


@pytest.fixture(scope="session")
def case():
    return run_case


class _Ran(Exception):
    pass


@pytest.fixture
def no_run(monkeypatch):
    """Any simulation, live view or reproduction fails the test (raises the returned
    exception class)."""
    def refuse(*args, **kwargs):
        raise _Ran("a simulation started although the input was bad")

    import drake_pinch.reproduce.section6
    import drake_pinch.reproduce.section7
    import drake_pinch.sim
    import drake_pinch.view
    import drake_pinch.visualize

    monkeypatch.setattr(drake_pinch.sim, "simulate", refuse)
    monkeypatch.setattr(drake_pinch.view, "run_view", refuse)
    monkeypatch.setattr(drake_pinch.visualize, "start_meshcat", refuse)
    monkeypatch.setattr(drake_pinch.reproduce.section6, "run_cases", refuse)
    monkeypatch.setattr(drake_pinch.reproduce.section7, "run_cases", refuse)
    return _Ran  # what a test expects where the run is meant to start


def cli_err(capsys, argv) -> tuple[int, str]:
    """`drake-pinch ARGV` in this process: (exit code, what it wrote on stderr)."""
    from drake_pinch.cli import main

    code = main(argv)
    return code, capsys.readouterr().err


def one_line_exit_2(code: int, err: str, expected: str) -> None:
    """Bad input's contract: exit 2 and one readable line on stderr that says `expected`."""
    assert code == 2, err
    assert expected in err, err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err


def default_signals() -> None:
    """For Popen(preexec_fn=...): in the child before exec, the default dispositions of SIGINT,
    SIGTERM and SIGHUP, whatever this test process (or its own parent) set: an ignored signal
    stays ignored across exec, and a shell ignores SIGINT in what it starts in the background
    (`bash .ci/run &`), where a Ctrl-C test would then wait for an exit that never comes."""
    import signal

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)


def descendants(pid: int) -> set[int]:
    """The live (not zombie) descendants of `pid`: children, theirs, ... (Linux /proc)."""
    import os

    parents = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if fields[0] != "Z":
                parents[int(entry)] = int(fields[1])
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        kids = {c for c, pp in parents.items() if pp == p}
        out |= kids
        todo += kids
    return out


def alive(pid: int) -> bool:
    """Whether process pid still runs (a zombie does not count)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False
