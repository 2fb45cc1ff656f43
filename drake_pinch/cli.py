"""The ``drake-pinch`` command line: run, list, summary, view (and, where built, reproduce)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT, EXIT_RUN_FAILED = 0, 1, 2, 3


def _fail(message: str, code: int = EXIT_BAD_INPUT) -> int:
    print(f"drake-pinch: error: {message}", file=sys.stderr)
    return code


def _apply_overrides(s, args):
    from .scenario import validate

    if args.gamma_deg is not None and args.transition:
        raise ValueError("--gamma-deg and --transition exclude each other")
    if args.gamma_deg is not None:
        s.controller.gamma.kind = "constant"
        s.controller.gamma.gamma_deg = args.gamma_deg
    if args.transition:
        g = s.controller.gamma
        g.kind, g.from_deg, g.to_deg, g.t0, g.rate = "transition", 90.0, 0.0, 2.0, 10.0
    if args.duration is not None:
        s.simulation.duration = args.duration
    if args.backend is not None:
        s.simulation.backend = args.backend
    if getattr(args, "time_step", None) is not None:
        s.simulation.time_step = args.time_step
    if args.no_progress:
        s.simulation.progress = False
    return validate(s)


def cmd_list(args) -> int:
    from .scenario import load_scenario, preset_names

    for name in preset_names():
        s = load_scenario(name)
        print(f"{name:18s} {s.description}")
    return EXIT_OK


def cmd_run(args) -> int:
    from .metrics import format_report
    from .plots import quicklook
    from .scenario import ScenarioError, load_scenario
    from .sim import simulate

    try:
        s = _apply_overrides(load_scenario(args.scenario), args)
    except (ScenarioError, ValueError) as e:
        return _fail(str(e))
    out = Path(args.out) if args.out else Path("runs") / f"{s.name}-{s.simulation.backend}"
    try:  # before the run, so that a bad --out does not waste it
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        return _fail(f"--out '{out}' cannot be used as an output folder: {e.strerror}")
    print(f"drake-pinch: {s.name} ({s.object.shape}, {s.simulation.backend}), "
          f"{s.simulation.duration:g} s simulated", file=sys.stderr)
    try:
        result = simulate(s, html=args.html)
    except ScenarioError as e:
        return _fail(str(e))
    result.save(out)
    png = quicklook(result, out / "quicklook.png")
    print(format_report(result.summary))
    print(f"wrote {out / 'result.npz'}, {out / 'summary.json'}, {png}")
    if args.html:
        print(f"wrote {args.html} (standalone Meshcat recording: open it in a browser)")
    if result.status != "ok":
        return _fail(f"run stopped: {result.status_message} (data up to then kept in {out})",
                     EXIT_RUN_FAILED)
    return EXIT_OK


def cmd_view(args) -> int:
    from .scenario import ScenarioError, load_scenario

    try:
        s = _apply_overrides(load_scenario(args.scenario), args)
    except (ScenarioError, ValueError) as e:
        return _fail(str(e))
    try:
        from .view import run_view
        from .visualize import start_meshcat

        meshcat = start_meshcat(args.port)
        print(f"drake-pinch view: {s.name} ({s.object.shape}, {s.simulation.backend}) at "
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
    from .metrics import format_report
    from .result import Result

    try:
        r = Result.load(args.dir)
    except (OSError, KeyError, ValueError) as e:
        return _fail(f"cannot read a result from '{args.dir}': {e}")
    print(json.dumps(r.summary, indent=2) if args.json else format_report(r.summary))
    return EXIT_OK


def cmd_reproduce(args) -> int:
    import os

    from .reproduce import BACKENDS, reproduce

    backends = list(BACKENDS) if args.backend == "both" else [args.backend]
    jobs = args.jobs or max(1, os.cpu_count() or 1)
    out = Path(args.out)
    try:
        if args.section == 7:  # the prototype hand (drake_pinch.reproduce7)
            from .reproduce7 import reproduce_section7

            statuses = reproduce_section7(out, jobs)
        else:
            statuses = reproduce(out, backends, jobs, html=args.html, only=args.only)
    except ValueError as e:
        return _fail(str(e))
    bad = {k: v for k, v in statuses.items() if v != "ok"}
    print(f"wrote the figures, summary.md and summary.csv to {out}")
    if bad:
        return _fail("cases that did not end ok: " + ", ".join(f"{k} ({v})"
                                                                for k, v in bad.items()),
                     EXIT_RUN_FAILED)
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    from .backends import backend_names

    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show Python tracebacks on errors")
    p = argparse.ArgumentParser(
        prog="drake-pinch", parents=[common],
        description="Stable pinching with rolling soft tips (Psomopoulou et al., Robotica 2018) "
                    "on Drake.")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", parents=[common],
                        help="simulate one scenario and report the equilibrium")
    r.add_argument("scenario", help="a preset name (see 'drake-pinch list') or a YAML file")
    r.add_argument("--gamma-deg", type=float, help="constant gamma_s in degrees")
    r.add_argument("--transition", action="store_true",
                   help="the paper's gamma_s transition: 90 deg, then (pi/2) e^(-10 (t-2)) "
                        "from t = 2 s")
    r.add_argument("--duration", type=float, help="simulated time in seconds")
    r.add_argument("--backend", choices=backend_names(), help="plant backend")
    r.add_argument("--time-step", type=float, help="discrete plant time step in seconds")
    r.add_argument("--out", help="output folder (default runs/<scenario>-<backend>)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--html", metavar="FILE",
                   help="also record the run in Meshcat (on localhost) and write it to FILE as "
                        "a standalone HTML page that plays from disk")
    r.set_defaults(func=cmd_run)

    v = sub.add_parser("view", parents=[common],
                        help="watch and steer a scenario live in Meshcat (localhost)")
    v.add_argument("scenario", help="a preset name (see 'drake-pinch list') or a YAML file")
    v.add_argument("--backend", choices=backend_names(), help="plant backend")
    v.add_argument("--time-step", type=float, help="discrete plant time step in seconds")
    v.add_argument("--gamma-deg", type=float,
                   help="start the gamma_s slider here (degrees; default the scenario's "
                        "gamma_s at t = 0)")
    v.add_argument("--port", type=int,
                   help="Meshcat port on localhost (default the first free one from 7000)")
    v.add_argument("--realtime-rate", type=float, default=1.0,
                   help="target simulated seconds per wall-clock second (0: as fast as "
                        "possible; default 1)")
    v.add_argument("--max-time", type=float,
                   help="stop after this many simulated seconds (default: run until Stop "
                        "or Ctrl-C)")
    v.set_defaults(func=cmd_view, transition=False, duration=None, no_progress=True)

    rp = sub.add_parser("reproduce", parents=[common],
                        help="run every Section 6 case and draw Figs. 2-16")
    rp.add_argument("--backend", choices=("rolling", "hydroelastic", "both"),  # reproduce.BACKENDS
                    default="rolling", help="plant backend(s) (default rolling, the paper's model)")
    rp.add_argument("--out", default="runs/reproduce", help="output folder")
    rp.add_argument("--jobs", type=int, help="parallel processes (default: all cores)")
    rp.add_argument("--only", nargs="+", help="only the cases whose name contains one of these")
    rp.add_argument("--html", action="store_true", help="also write a Meshcat recording per case")
    rp.add_argument("--section", type=int, choices=(6, 7), default=6,
                    help="6: the simulations (Figs. 2-16, default); 7: the prototype hand in "
                         "3-D (Figs. 19-26 and the ablation; --backend, --only, --html unused)")
    rp.set_defaults(func=cmd_reproduce)

    ls = sub.add_parser("list", parents=[common],
                        help="list the preset scenarios")
    ls.set_defaults(func=cmd_list)

    sm = sub.add_parser("summary", parents=[common],
                        help="print the report of a saved run")
    sm.add_argument("dir", help="a folder written by 'drake-pinch run'")
    sm.add_argument("--json", action="store_true", help="print summary.json")
    sm.set_defaults(func=cmd_summary)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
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
