"""The ``drake-pinch`` command line: run, list, summary, view, reproduce, sweep, hardware,
control, hil."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from .cli_options import (
    html_file,
    long_name,
    nonnegative_seconds,
    output_folder,
    port,
    positive_int,
    realtime_rate,
)
from .text import printable, safe_folder_name

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT, EXIT_RUN_FAILED, EXIT_NOT_SETTLED = 0, 1, 2, 3, 4


def _fail(message: str, code: int = EXIT_BAD_INPUT) -> int:
    print(f"drake-pinch: error: {printable(message)}", file=sys.stderr)
    return code


# Option checks: drake_pinch.cli_options; argparse turns their errors into one line (_Parser).
class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line, 'drake-pinch: error: ...', and exit 2 (no usage
    block), like every other bad input."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"drake-pinch: error: {printable(message)}\n")


SET_HELP = ("YAML text layered on the scenario as a file's fields are (before the other "
            "options), e.g. --set '{controller: {f_d: 3.0}, tips: {friction: 0.8}}'")


def _apply_overrides(s, args):
    """The command line's options as dotted-path changes (scenario_variant, drake_pinch.fields:
    the setter sweep axes use too), then the whole validation (cost bounds unless --force);
    returns a validated copy. `s` has --set layered on it already (load_scenario)."""
    from .gamma import PAPER_TRANSITION
    from .scenario import scenario_variant

    if args.gamma_deg is not None and args.transition:
        raise ValueError("--gamma-deg and --transition exclude each other")
    changes = {}
    if args.gamma_deg is not None:
        changes["controller.gamma.kind"] = "constant"
        changes["controller.gamma.gamma_deg"] = args.gamma_deg
    if args.transition:
        changes["controller.gamma"] = PAPER_TRANSITION
    if args.duration is not None:
        changes["simulation.duration"] = args.duration
    if args.backend is not None:
        changes["simulation.backend"] = args.backend
    if getattr(args, "time_step", None) is not None:
        changes["simulation.plant.time_step"] = args.time_step
    if args.no_progress:
        changes["simulation.progress"] = False
    out = scenario_variant(s, changes, force=getattr(args, "force", False))
    if args.gamma_deg is not None or args.transition:
        # a plant whose cases move their start with gamma_s(0) (Backend.start_for_gamma)
        from .backends import backend_class
        from .gamma import gamma_at

        g0 = math.degrees(gamma_at(out.controller.gamma, 0.0))
        start = backend_class(out.simulation.backend).start_for_gamma(s, g0)
        if start:
            out = scenario_variant(out, start, force=getattr(args, "force", False))
    return out


def _stop_signals_interrupt() -> None:
    """kill (SIGTERM) and a closed terminal (SIGHUP) stop this command as Ctrl-C does:
    KeyboardInterrupt, so that reproduce and sweep stop their worker processes and keep what
    has finished. (`run` needs nothing here: sim.simulate handles them during the run.)"""
    import signal

    def _interrupt(signum, frame):
        raise KeyboardInterrupt(signal.Signals(signum).name)

    for name in ("SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), _interrupt)


def cmd_list(args) -> int:
    from .scenario import load_scenario, preset_names

    for name in preset_names():
        s = load_scenario(name)
        print(f"{name:18s} {s.description}")
    return EXIT_OK


def cmd_run(args) -> int:
    from . import metrics
    from .figures.quicklook import quicklook
    from .scenario import ScenarioError, load_scenario
    from .sim import simulate

    try:
        # force=True here: the cost bounds apply to the scenario after the overrides
        s = _apply_overrides(load_scenario(args.scenario, force=True, overrides=args.set), args)
    except (ScenarioError, ValueError) as e:
        return _fail(str(e))
    if args.out:
        out = Path(args.out)
    else:  # the name is the user's: one folder under runs/, never a path
        folder, changes = safe_folder_name(f"{s.name}-{s.simulation.backend}")
        out = Path("runs") / folder
        if changes:
            print(f"drake-pinch: the scenario name '{printable(s.name)}' holds "
                  f"{', '.join(changes)}; writing to '{printable(out)}' (--out picks a folder)",
                  file=sys.stderr)
    why = output_folder(out, "--out")
    if why:
        return _fail(why)
    print(f"drake-pinch: {printable(s.name)} ({s.object.shape}, {s.simulation.backend}), "
          f"{s.simulation.duration:g} s simulated", file=sys.stderr)
    try:
        result = simulate(s, html=args.html, observer=metrics.Settler.for_run(s))
    except ScenarioError as e:
        return _fail(str(e))
    try:
        summary = metrics.save(result, out)
        png = quicklook(result, out / "quicklook.png", summary)
    except OSError as e:  # the run is lost, the previous result (written atomically) intact
        return _fail(f"could not save: {e.strerror or e} (in {out}; a previous result there is "
                     "unchanged)", EXIT_RUN_FAILED)
    print(metrics.format_report(summary))
    print(printable(f"wrote {out / 'result.npz'}, {out / 'summary.json'}, {png}"))
    if args.html:
        print(f"wrote {printable(args.html)} (standalone Meshcat recording: open it in a "
              "browser)")
    if result.status != "ok":
        return _fail(f"run stopped: {result.status_message} (data up to then kept in {out})",
                     EXIT_RUN_FAILED)
    if args.check and summary["verdict"] != "reached":
        return _fail(f"--check: the equilibrium is not reached and settled "
                     f"({summary['verdict']}; see the verdict line above)", EXIT_NOT_SETTLED)
    return EXIT_OK


def cmd_view(args) -> int:
    from .scenario import ScenarioError, load_scenario

    try:
        s = _apply_overrides(load_scenario(args.scenario, force=True, overrides=args.set), args)
    except (ScenarioError, ValueError) as e:
        return _fail(str(e))
    try:
        from .view import run_view
        from .visualize import start_meshcat

        try:
            meshcat = start_meshcat(args.port)
        except RuntimeError as e:  # the port was taken between the check and now
            return _fail(f"Meshcat cannot start on port {args.port}: "
                         f"{str(e).strip().splitlines()[0]}")
        print(f"drake-pinch view: {printable(s.name)} ({s.object.shape}, "
              f"{s.simulation.backend}) at "
              f"{meshcat.web_url()}", flush=True)
        outcome = run_view(s, meshcat, max_time=args.max_time,
                           realtime_rate=args.realtime_rate)
    except ScenarioError as e:
        return _fail(str(e))
    except KeyboardInterrupt:
        return EXIT_OK
    print(f"drake-pinch view: {outcome.reason} at t = {outcome.sim_time:.2f} s",
          file=sys.stderr)
    return EXIT_RUN_FAILED if outcome.reason == "diverged" else EXIT_OK


def cmd_summary(args) -> int:
    from .metrics import format_report, load_summary

    try:
        summary = load_summary(args.dir)
    except (OSError, ValueError) as e:  # ResultFileError is a ValueError naming the file
        return _fail(f"cannot read a result from '{args.dir}': {e}")
    print(json.dumps(summary, indent=2) if args.json else format_report(summary))
    return EXIT_OK


def cmd_reproduce(args) -> int:
    import os

    from .reproduce.section6 import BACKENDS, reproduce

    backends = list(BACKENDS) if args.backend == "both" else [args.backend]
    jobs = args.jobs or max(1, os.cpu_count() or 1)
    out = Path(args.out)
    why = output_folder(out, "--out")
    if why:
        return _fail(why)
    _stop_signals_interrupt()
    try:
        if args.section == 7:  # Section 7's 3-D hand (drake_pinch.reproduce.section7)
            from .reproduce.section7 import reproduce_section7

            statuses = reproduce_section7(out, jobs, only=args.only)
        else:
            statuses = reproduce(out, backends, jobs, html=args.html, only=args.only)
    except ValueError as e:
        return _fail(str(e))
    except RuntimeError as e:  # sweep.RunLost: a worker process died under its case
        from .sweep import RunLost

        if not isinstance(e, RunLost):
            raise
        return _fail(str(e), EXIT_RUN_FAILED)
    bad = {k: v for k, v in statuses.items() if v != "ok"}
    print(f"wrote the figures, summary.md and summary.csv to {printable(out)}")
    if bad:
        return _fail("cases that did not end ok: " + ", ".join(f"{k} ({v})"
                                                                for k, v in bad.items()),
                     EXIT_RUN_FAILED)
    return EXIT_OK


def _description() -> str:
    """The package's one-line description (drake_pinch/__init__.py), on Drake."""
    from . import __doc__ as package_doc

    line = package_doc.splitlines()[0].split(": ", 1)[-1].rstrip(".")
    return f"{line[0].upper()}{line[1:]}, on Drake."


def cmd_sweep(args) -> int:
    import os

    from .sweep import (
        NO_WORKERS_TIMEOUT_S,
        EngineError,
        OutInUse,
        RunLost,
        SpecError,
        load_spec,
        study_spec,
        sweep,
    )

    if bool(args.spec) == bool(args.study):
        return _fail("give a SPEC file or --study NAME (one of them)")
    if args.jobs is not None and args.jobs < 1:
        return _fail(f"--jobs must be >= 1, got {args.jobs}")
    if args.scheduler and args.engine != "dask":
        return _fail("--scheduler needs --engine dask")
    try:
        spec = study_spec(args.study) if args.study else load_spec(args.spec,
                                                                      force=args.force)
    except SpecError as e:
        return _fail(str(e))
    out = Path(args.out) if args.out else Path("runs") / f"sweep-{spec.name}"
    why = long_name(out, "--out")
    if why:
        return _fail(why)
    jobs = args.jobs or max(1, os.cpu_count() or 1)
    _stop_signals_interrupt()
    try:
        outcome = sweep(spec, out, engine=args.engine, jobs=jobs, scheduler=args.scheduler,
                        resume=args.resume, keep_runs=args.keep_runs,
                        worker_timeout=NO_WORKERS_TIMEOUT_S if args.worker_timeout is None
                        else args.worker_timeout)
    except (SpecError, EngineError, OutInUse) as e:
        return _fail(str(e))
    except RunLost as e:
        return _fail(str(e), EXIT_RUN_FAILED)
    except OSError as e:
        return _fail(f"--out '{out}' cannot be used as an output folder: {e}")
    except KeyboardInterrupt:
        return _fail(f"interrupted: the finished runs are in {out / 'results.csv'}; rerun "
                     "with --resume to continue", EXIT_RUN_FAILED)
    print(f"{outcome.ran} runs in {outcome.wall_s:.1f} s ({outcome.failed} not ok), "
          f"{outcome.skipped} already done; table: {outcome.table}")
    if spec.study:
        from .studies import draw_study

        for path in draw_study(spec.study, out, spec.base):
            print(f"wrote {path}")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    from .backends import backend_names

    common = _Parser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show Python tracebacks on errors")
    p = _Parser(
        prog="drake-pinch", parents=[common],
        description=_description())
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", parents=[common],
                        help="simulate one scenario and report the equilibrium")
    r.add_argument("scenario", help="a preset name (see 'drake-pinch list') or a YAML file")
    r.add_argument("--set", metavar="YAML", help=SET_HELP)
    r.add_argument("--gamma-deg", type=float, help="constant gamma_s in degrees")
    r.add_argument("--transition", action="store_true",
                   help="the paper's gamma_s transition: 90 deg, then (pi/2) e^(-10 (t-2)) "
                        "from t = 2 s")
    r.add_argument("--duration", type=float, help="simulated time in seconds")
    r.add_argument("--backend", choices=backend_names(), help="plant backend")
    r.add_argument("--time-step", type=float, help="discrete plant time step in seconds")
    r.add_argument("--out", help="output folder (default runs/<scenario>-<backend>)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--force", action="store_true",
                   help="run even when the scenario exceeds the cost bounds (plant steps, "
                        "logged samples, tip mesh size; see drake_pinch.scenario)")
    r.add_argument("--html", metavar="FILE", type=html_file,
                   help="also record the run in Meshcat (on localhost) and write it to FILE as "
                        "a standalone HTML page that plays from disk")
    r.add_argument("--check", action="store_true",
                   help="exit 4 unless the report's verdict is that the equilibrium is reached "
                        "and settled (exit codes: 0 ok, 1 internal error, 2 bad input, 3 the "
                        "run stopped early, 4 with --check: not reached or not settled)")
    r.set_defaults(func=cmd_run)

    v = sub.add_parser("view", parents=[common],
                        help="watch and steer a scenario live in Meshcat (localhost)")
    v.add_argument("scenario", help="a preset name (see 'drake-pinch list') or a YAML file")
    v.add_argument("--set", metavar="YAML", help=SET_HELP)
    v.add_argument("--backend", choices=backend_names(), help="plant backend")
    v.add_argument("--time-step", type=float, help="discrete plant time step in seconds")
    v.add_argument("--gamma-deg", type=float,
                   help="start the gamma_s slider here (degrees; default the scenario's "
                        "gamma_s at t = 0)")
    v.add_argument("--port", type=port,
                   help="Meshcat port on localhost (default the first free one from 7000)")
    v.add_argument("--realtime-rate", type=realtime_rate, default=1.0,
                   help="target simulated seconds per wall-clock second, > 0 (0: as fast as "
                        "possible; default 1)")
    v.add_argument("--max-time", type=nonnegative_seconds,
                   help="stop after this many simulated seconds (default: run until Stop "
                        "or Ctrl-C)")
    v.set_defaults(func=cmd_view, transition=False, duration=None, no_progress=True)

    rp = sub.add_parser("reproduce", parents=[common],
                        help="run every Section 6 case and draw Figs. 2-16")
    from .reproduce.section6 import BACKENDS

    # BACKENDS lists the planar plants of Section 6, the paper's own model last.
    rp.add_argument("--backend", choices=(*BACKENDS, "both"), default=BACKENDS[-1],
                    help=f"plant backend(s) (default {BACKENDS[-1]}, the paper's model)")
    rp.add_argument("--out", default="runs/reproduce", help="output folder")
    rp.add_argument("--jobs", type=positive_int,
                    help="parallel processes, >= 1 (default: all cores)")
    rp.add_argument("--only", nargs="+", metavar="CASE",
                    help="only these cases, by whole name: shape-gamma<deg>-backend or "
                         f"shape-transition-backend (e.g. halfdisk-gamma0-{BACKENDS[-1]}); "
                         "with --section 7 the names of its summary.md (e.g. cube-0, "
                         "sphere-45to90, cube-0-joint1_at_joint)")
    rp.add_argument("--html", action="store_true", help="also write a Meshcat recording per case")
    rp.add_argument("--section", type=int, choices=(6, 7), default=6,
                    help="6: the simulations (Figs. 2-16, default); 7: the experiments' hand "
                         "in 3-D (Figs. 19-26 and the ablation; --backend, --html unused)")
    rp.set_defaults(func=cmd_reproduce)

    sw = sub.add_parser(
        "sweep", parents=[common], help="run a scenario over axes of any field, into one table",
        description="Runs a scenario over axes of any field into OUT/results.csv. The SPEC "
                    "format, a runnable example, the bounds, the lock on OUT and what --resume "
                    "runs again: docs/sweeps.md. Exit codes: 0 every run has its row, 2 bad "
                    "input (nothing ran), 3 stopped by the machine, the cluster or a signal "
                    "(rerun with --resume).")
    sw.add_argument("spec", nargs="?",
                    help="a sweep SPEC (YAML; the format: docs/sweeps.md)")
    sw.add_argument("--study", help="a study shipped with the package: roa, robustness, gains")
    sw.add_argument("--engine", choices=("local", "dask"), default="local",
                    help="local process pool (default) or Dask distributed")
    sw.add_argument("--scheduler", metavar="ADDRESS",
                    help="a running Dask scheduler (tcp://host:port); without it --engine dask "
                         "starts a LocalCluster of --jobs workers")
    sw.add_argument("--jobs", type=int, help="workers (default: all cores)")
    sw.add_argument("--out", help="output folder (default runs/sweep-<name>)")
    sw.add_argument("--resume", action="store_true",
                    help="continue the table in --out: skip every run already in it")
    sw.add_argument("--keep-runs", action="store_true",
                    help="also save each run's result.npz + summary.json under OUT/runs/")
    sw.add_argument("--force", action="store_true",
                    help="run even when the SPEC makes more runs than the limit (10^5) or a "
                         "run exceeds the cost bounds of 'run' (see docs/sweeps.md)")
    sw.add_argument("--worker-timeout", type=nonnegative_seconds, default=None,
                    metavar="S", help="--engine dask: stop (exit 3, for --resume) after S "
                    "seconds with runs left and no worker (default 120)")
    sw.set_defaults(func=cmd_sweep)

    ls = sub.add_parser("list", parents=[common],
                        help="list the preset scenarios")
    ls.set_defaults(func=cmd_list)

    sm = sub.add_parser("summary", parents=[common],
                        help="print the report of a saved run")
    sm.add_argument("dir", help="a folder written by 'drake-pinch run'")
    sm.add_argument("--json", action="store_true", help="print summary.json")
    sm.set_defaults(func=cmd_summary)
    _add_hardware_parsers(sub, common)
    return p


# -- the controller on a hand over LCM (drake_pinch.hardware, docs/hardware.md) -----------------

def _hardware_setup(args, what: str):
    """(scenario, Timing, out folder) for hardware/control/hil, or an exit code."""
    from .hardware import HardwareError, Timing, check_lcm_url
    from .hardware.hil import control_period
    from .scenario import ScenarioError, load_scenario, scenario_variant

    try:
        s = load_scenario(args.scenario, force=True, overrides=args.set)
        changes = {}
        if args.duration is not None:
            changes["simulation.duration"] = args.duration
        if getattr(args, "backend", None) is not None:
            changes["simulation.backend"] = args.backend
        s = scenario_variant(s, changes, force=getattr(args, "force", False))
        timing = Timing(args.mode, control_period(s, args.period), s.digital.compute_delay,
                        args.timeout, args.wait).check()
        if args.lcm is not None:  # before anything is built: fail fast
            check_lcm_url(args.lcm)
    except (ScenarioError, ValueError, HardwareError) as e:
        return _fail(str(e))
    out = Path(args.out) if args.out else Path("runs") / \
        f"{safe_folder_name(f'{s.name}-{what}')[0]}"
    why = output_folder(out, "--out")
    if why:
        return _fail(why)
    return s, timing, out


def cmd_hardware(args) -> int:
    from . import metrics
    from .hardware import HardwareError
    from .hardware.standin import run_hand
    from .result import write_atomic

    setup = _hardware_setup(args, "hand")
    if isinstance(setup, int):
        return setup
    s, timing, out = setup
    print(f"drake-pinch hardware: {printable(s.name)} ({s.simulation.backend}) on "
          f"{printable(args.lcm)}, {timing.mode}, T = {timing.period * 1e3:g} ms, "
          f"{s.simulation.duration:g} s", file=sys.stderr, flush=True)
    try:
        run = run_hand(s, args.lcm, timing, progress=not args.no_progress,
                       damping=args.damping)
    except HardwareError as e:
        return _fail(str(e), e.code)
    metrics.save(run.result, out)
    write_atomic(out / "hardware.json", (json.dumps(run.stats, indent=2) + "\n").encode())
    print(metrics.format_report(metrics.summarize(run.result)))
    if run.stats.get("watchdog"):
        print(f"drake-pinch hardware: {run.stats['watchdog']}", file=sys.stderr)
    print(printable(f"wrote {out / 'result.npz'}, {out / 'summary.json'}, "
                    f"{out / 'hardware.json'}"))
    if run.code:
        return _fail(f"hand stopped: {run.result.status_message} (data up to then kept in "
                     f"{out})", run.code)
    return EXIT_OK


def cmd_control(args) -> int:
    from .hardware import HardwareError
    from .hardware.control import format_control_report, run_control, save_control

    setup = _hardware_setup(args, "control")
    if isinstance(setup, int):
        return setup
    s, timing, out = setup
    try:
        log, report, code = run_control(s, args.lcm, timing, damping=args.damping)
    except HardwareError as e:
        return _fail(str(e), e.code)
    paths = save_control(log, report, out)
    print(format_control_report(report))
    print(printable(f"wrote {paths[0]}, {paths[1]}"))
    if code:
        return _fail(report["message"], code)
    return EXIT_OK


def cmd_hil(args) -> int:
    from .hardware import HardwareError
    from .hardware.hil import format_hil, run_hil

    setup = _hardware_setup(args, "hil")
    if isinstance(setup, int):
        return setup
    s, timing, out = setup
    try:
        comparison = run_hil(s, timing, out, url=args.lcm, damping=args.damping,
                             echo=lambda m: print(m, file=sys.stderr))
    except HardwareError as e:
        return _fail(str(e), e.code)
    print(format_hil(comparison))
    print(printable(f"wrote {out / 'hil.json'}"))
    return EXIT_OK


def _add_hardware_parsers(sub, common) -> None:
    from .backends import backend_names

    link = _Parser(add_help=False)
    link.add_argument("scenario", help="a preset name (see 'drake-pinch list') or a YAML file")
    link.add_argument("--set", metavar="YAML", help=SET_HELP)
    link.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                      help="lockstep: the hand advances one period per command (simulated "
                           "time); realtime: wall-clock pacing (default lockstep)")
    link.add_argument("--period", type=float,
                      help="control period in s (default the scenario's digital.sample_period, "
                           "else 0.001)")
    link.add_argument("--duration", type=float, help="seconds of the hand's time")
    link.add_argument("--timeout", type=float,
                      help="wall s without a message once running: the hand's watchdog, the "
                           "controller's silent-hand limit (default 2 in lockstep, 0.1 in "
                           "realtime)")
    link.add_argument("--damping", choices=("hand", "controller"),
                      help="who applies -k_v qdot: the hand's drivers (the command is eq. 11 "
                           "without it), or the controller in its torque (default: as the "
                           "scenario's plant does)")
    link.add_argument("--wait", type=float, default=30.0,
                      help="wall s to wait for the other side's first message (default 30)")
    link.add_argument("--out", help="output folder (default runs/<scenario>-<command>)")
    link.add_argument("--backend", choices=backend_names(),
                      help="the scenario's plant backend (the controller reads only its damping)")

    hw = sub.add_parser("hardware", parents=[common, link],
                        help="a stand-in hand on LCM: the scenario's plant publishing joint "
                             "status and applying torque commands")
    hw.add_argument("--lcm", required=True, metavar="URL",
                    help="LCM URL: udpm://239.255.76.67:7667?ttl=0, tcpq://HOST:PORT")
    hw.add_argument("--no-progress", action="store_true", help="no progress bar")
    hw.set_defaults(func=cmd_hardware)

    ct = sub.add_parser("control", parents=[common, link],
                        help="the PinchController on LCM, driving a hand (or 'hardware')")
    ct.add_argument("--lcm", required=True, metavar="URL", help="LCM URL of the hand")
    ct.set_defaults(func=cmd_control)

    hl = sub.add_parser("hil", parents=[common, link],
                        help="hand and controller as two processes over LCM, compared with "
                             "the scenario in one diagram")
    hl.add_argument("--lcm", metavar="URL",
                    help="LCM URL (default udpm://239.255.76.67:PORT?ttl=0, a free PORT)")
    hl.set_defaults(func=cmd_hil)


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help, or a bad option (one line printed by _Parser.error)
        return e.code if isinstance(e.code, int) else EXIT_BAD_INPUT
    try:
        return args.func(args)
    except KeyboardInterrupt:
        return _fail("interrupted", EXIT_RUN_FAILED)
    except BrokenPipeError:  # output piped into `head` and the like
        return EXIT_OK
    except Exception as e:  # last resort: one readable line, not a traceback
        if getattr(args, "debug", False):
            raise
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        return _fail(f"{type(e).__name__}: {first} (rerun with --debug for the traceback)",
                     EXIT_INTERNAL)


if __name__ == "__main__":
    sys.exit(main())
