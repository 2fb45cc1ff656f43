"""The runner: tasks (drake_pinch.sweep.task.Task) in, one row each out, on a local process
pool or a Dask cluster; the one parallel machinery of the project (sweeps, ``reproduce``,
Section 7's cases).

A worker builds its own diagram from the task's YAML text (:func:`execute`), so nothing of
pydrake is pickled. Runs that raise on their own input, diverge or lose the grasp are rows
with their status and message; they never stop the caller. A run the machine or the cluster
failed (no space, a killed worker, a lost scheduler) is no row: :class:`RunLost`.
"""

from __future__ import annotations

import contextlib
import errno
import math
import os
import socket
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from ..progress import Progress
from .task import Task

CLUSTER_HINT = "pip install 'drake_pinch[cluster]'"


class EngineError(RuntimeError):
    """The engine cannot start: a missing extra or an unreachable scheduler (exit 2)."""


class RunLost(RuntimeError):
    """The run stopped because of the machine or the cluster, not because of a run's input:
    a row that could not be written, a run that failed for want of disk or memory, a killed
    worker process, a lost scheduler (exit 3). Every row already in a sweep's table is whole;
    ``--resume`` runs the rest."""


# ----------------------------------------------------------------------------------------------
# The worker: one task in, one row out

METRICS = (
    "index", "hash", "seed", "status", "message", "status_time_s", "sim_time_s",
    "equilibrium_ok", "res_parallel_deg", "res_fc_N", "res_eq27_deg", "res_eq23_deg",
    "res_eq24_m2", "res_qdot_rad_s", "settling_time_s", "rest_time_s",
    "max_force_angle_deg", "max_force_angle_after_10ms_deg", "friction_cone_deg",
    "fc1_N", "fc2_N", "dx1_m", "dx2_m", "alpha_deg", "phi0_deg", "rel_orientation_deg",
    "gamma_s_deg", "beta1_deg", "beta2_deg", "eq27_error_deg", "wall_time_s", "cpu_time_s",
)
TIMING = ("wall_time_s", "cpu_time_s")  # the only columns that differ between repeats
STATUS_ERROR = "error"
#: A run that failed because of the machine, not its input (no space, no memory, a file that
#: could not be written): never a row; the sweep stops (exit 3) and --resume runs it again.
STATUS_MACHINE = "machine"
#: The errno values of such failures.
MACHINE_ERRNOS = frozenset(getattr(errno, n) for n in (
    "ENOSPC", "EDQUOT", "EROFS", "EIO", "ENOMEM", "EMFILE", "ENFILE", "EACCES", "EPERM")
    if hasattr(errno, n))


def machine_failure(e: BaseException) -> bool:
    """True for an exception that says the machine failed the run (disk, memory, permission),
    not the run's physics or input."""
    return isinstance(e, MemoryError) or (isinstance(e, OSError)
                                          and e.errno in MACHINE_ERRNOS)


def _signed_max(vals):
    vals = [v for v in vals if v is not None]
    return max(vals, key=abs) if vals else None


def _residuals(report: dict) -> dict:
    """The equilibrium report's residuals grouped into fixed columns (signed, largest |·|)."""

    def pick(pred):
        return _signed_max([v["residual"] for k, v in report.items() if pred(k)])

    return {
        "res_parallel_deg": pick(lambda k: "parallel" in k),
        "res_fc_N": pick(lambda k: k.startswith("f_c")),
        "res_eq27_deg": pick(lambda k: "(27)" in k),
        "res_eq23_deg": pick(lambda k: "(23)" in k),
        "res_eq24_m2": pick(lambda k: "(24)" in k),
        "res_qdot_rad_s": pick(lambda k: "qdot" in k),
    }


def rest_time(result) -> float | None:
    """First time after which the joints stay at rest and both contact forces stay at f_d
    (the speed and force tolerances of the equilibrium report): a static grasp, whatever the
    angle relations; None when the run does not end so."""
    from ..metrics import series, tolerances

    ser = series(result)
    tol = tolerances(result)
    fd = result.f_d[:, None]  # the logged f_d
    with np.errstate(invalid="ignore"):
        ok = (np.all(np.abs(ser.f_c - fd) <= tol["force_N"], axis=1)
              & (np.max(np.abs(ser.qdot), axis=1) <= tol["speed"])
              & (np.linalg.norm(ser.v_obj, axis=1) <= tol["speed"]))
    if len(ok) == 0 or not ok[-1]:
        return None
    bad = np.nonzero(~ok)[0]
    return float(ser.t[bad[-1] + 1]) if len(bad) else float(ser.t[0])


def row_from_result(result) -> dict:
    """The table's metric columns of one finished run, from metrics.summarize(result)."""
    from ..metrics import summarize

    sm = summarize(result)
    f = sm["final"]
    beta = f.get("beta_deg") or [None, None]
    rel, gam = f.get("relative_orientation_deg"), f.get("gamma_s_deg")
    err = None if rel is None or gam is None else rel - gam
    ok = result.status == "ok"
    row = {
        "status": sm["status"], "message": sm["status_message"] or "",
        "status_time_s": sm["status_time"], "sim_time_s": sm["duration"],
        "equilibrium_ok": bool(sm["equilibrium_ok"]) and ok,
        **_residuals(sm["equilibrium"]),
        "settling_time_s": sm["settling_time"] if ok else None,
        "rest_time_s": rest_time(result) if ok else None,
        "max_force_angle_deg": sm["max_force_angle_deg"],
        "max_force_angle_after_10ms_deg": sm["max_force_angle_after_10ms_deg"],
        "friction_cone_deg": math.degrees(math.atan(result.scenario.tips.friction)),
        "fc1_N": f["contact_force"][0], "fc2_N": f["contact_force"][1],
        "dx1_m": f["deformation"][0], "dx2_m": f["deformation"][1],
        "alpha_deg": f["alpha_deg"], "phi0_deg": f["phi0_deg"],
        "rel_orientation_deg": rel, "gamma_s_deg": gam,
        "beta1_deg": beta[0], "beta2_deg": beta[1],
        # eq. (27): phi2 - phi1 - gamma_s should equal beta_i; the error is what remains.
        "eq27_error_deg": None if err is None or beta[0] is None else
        _signed_max([err - beta[0], err - beta[1]]),
    }
    return row


def execute(task: Task) -> dict:
    """Runs one task in a worker (a pool process or a Dask worker) and returns its row: the
    task's index, hash and seed, then the METRICS columns. Never raises for a run's own
    failure: the row's status is "error" and the message says what happened.
    """
    os.environ.setdefault("MPLBACKEND", "Agg")
    from ..metrics import Settler
    from ..scenario import parse_scenario
    from ..sim import simulate

    t0, c0 = time.perf_counter(), time.process_time()
    base = {"index": task.index, "hash": task.hash, "seed": task.seed}
    try:
        s = parse_scenario(task.scenario_yaml, f"run {task.index}")
        s.simulation.progress = False
        kwargs = {}
        if task.html:
            from ..visualize import start_meshcat

            kwargs = {"meshcat": start_meshcat(),
                      "html": str(Path(task.keep) / "recording.html")}
        result = simulate(s, observer=Settler.for_run(s), **kwargs)
        try:
            row = row_from_result(result)
        except Exception as e:  # e.g. a run that diverged at its first step: keep its status
            first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            row = {"status": result.status if result.status != "ok" else STATUS_ERROR,
                   "message": f"{result.status_message} (no metrics: {first})".strip(),
                   "status_time_s": result.status_time}
        if task.keep:
            from ..metrics import save

            save(result, task.keep)  # result.npz + summary.json
    except Exception as e:  # a row, never an aborted sweep
        first = str(e).strip().splitlines()[0] if str(e).strip() else ""
        row = {"status": STATUS_MACHINE if machine_failure(e) else STATUS_ERROR,
               "message": f"{type(e).__name__}: {first}"}
    # CPU time of this process: the cost of a run, whatever else shares the machine.
    row["wall_time_s"], row["cpu_time_s"] = time.perf_counter() - t0, time.process_time() - c0
    return {**base, **row}


# ----------------------------------------------------------------------------------------------
# Engines


def _worker_init(parent: int) -> None:
    """A pool worker's start. It leaves Ctrl-C to the parent, which stops it (a run interrupted
    in a worker would otherwise come back as a row with status 'interrupted'); SIGTERM, the
    parent's way to stop it, removes its temporary model folders and ends it at once
    (_worker_exit; the runs' own SIGTERM handling is off, sim.END_RUN_ON_SIGNALS); and it dies
    with its parent, also when the parent is killed with SIGKILL (_die_with_parent)."""
    import signal

    from .. import sim

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _worker_exit)
    sim.END_RUN_ON_SIGNALS = False
    _die_with_parent(parent)


def _worker_exit(signum=15, frame=None) -> None:
    from ..models import remove_model_folders

    with contextlib.suppress(Exception):
        remove_model_folders()
    os._exit(128 + signum)


#: Seconds between a worker's checks that its parent is alive (the watchdog thread).
WATCHDOG_PERIOD_S = 1.0


def _die_with_parent(parent: int) -> None:
    """Linux's parent-death signal (prctl PR_SET_PDEATHSIG: SIGTERM, so _worker_exit cleans
    up), and a watchdog thread that polls the parent's pid, for other systems and for a
    main thread that does not get to run the signal handler. The signal fires when the
    parent's thread that started the worker ends: the pools here are driven from the main
    thread (ProcessPoolExecutor starts spawn workers in the thread that submits)."""
    import signal
    import threading

    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass

    def watch():
        while os.getppid() == parent:
            time.sleep(WATCHDOG_PERIOD_S)
        _worker_exit()

    if os.getppid() != parent:  # the parent died before the signal was armed
        _worker_exit()
    threading.Thread(target=watch, name="drake-pinch-watchdog", daemon=True).start()


RUNS_PER_POOL = 50  # per worker: a fresh pool after that many runs (see _local_results)


def _local_results(tasks: list[Task], jobs: int) -> Iterator[dict]:
    """A spawn-context process pool of `jobs` workers. pydrake 1.51 does not free Python
    LeafSystems, so a worker's memory grows with each run: the tasks go in batches of
    RUNS_PER_POOL per worker, each on a fresh pool. (ProcessPoolExecutor's own
    max_tasks_per_child hangs on Python 3.11 once every worker has retired at the same time:
    no replacement is started.)"""
    size = RUNS_PER_POOL * jobs
    for k in range(0, len(tasks), size):
        yield from _pool_results(tasks[k:k + size], jobs)


def _pool_results(tasks: list[Task], jobs: int) -> Iterator[dict]:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    pool = ProcessPoolExecutor(max_workers=min(jobs, len(tasks)),
                               mp_context=mp.get_context("spawn"), initializer=_worker_init,
                               initargs=(os.getpid(),))
    finished = False
    try:
        pending = {pool.submit(execute, t): t for t in tasks}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                task = pending.pop(fut)
                try:
                    yield fut.result()
                except BrokenProcessPool:
                    raise RunLost(
                        f"a worker process died (run {task.index} or one beside it was "
                        "killed); the finished runs are in the table: rerun with --resume"
                    ) from None
        finished = True
    finally:
        if not finished:  # Ctrl-C or an error here: stop the runs under way, now
            for p in list((getattr(pool, "_processes", None) or {}).values()):
                p.terminate()
        pool.shutdown(wait=finished, cancel_futures=True)


def require_dask() -> None:
    """Raises EngineError (with the pip command) when Dask distributed is not installed."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise EngineError(f"--engine dask needs the cluster extra: {CLUSTER_HINT}") from None


#: Seconds a --scheduler address has to accept a connection and answer Dask's handshake.
CONNECT_TIMEOUT_S = 10.0
#: Seconds a sweep waits with runs left and no worker at the scheduler before it stops
#: (exit 3; `drake-pinch sweep --worker-timeout`).
NO_WORKERS_TIMEOUT_S = 120.0


def _connect(scheduler: str, timeout: float):
    """A Client of the scheduler at `scheduler`, or EngineError within about `timeout` s: an
    address that does not accept a connection, or one whose service does not answer Dask's
    handshake (an HTTP server, a silent listener)."""
    from distributed import Client
    from distributed.comm import get_address_host_port

    try:
        host, port = get_address_host_port(scheduler)
    except (ValueError, TypeError) as e:
        raise EngineError(f"--scheduler '{scheduler}' is not a scheduler address "
                          f"(tcp://HOST:PORT): {e}") from None
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as e:
        why = e.strerror or type(e).__name__.replace("Error", " error").lower()
        raise EngineError(f"the Dask scheduler at {scheduler} does not answer: {why} (waited "
                          f"up to {timeout:g} s)") from None
    import threading

    got: dict = {}

    def attempt():  # Client's own timeout does not cover a service that never replies
        try:
            got["client"] = Client(scheduler, timeout=f"{timeout}s",
                                   set_as_default=False)
        except BaseException as e:  # noqa: BLE001 - reported below as one line
            got["error"] = e

    t = threading.Thread(target=attempt, name="drake-pinch-connect", daemon=True)
    t.start()
    t.join(timeout)
    if "client" in got:
        return got["client"]
    e = got.get("error")
    first = "no reply" if e is None else (str(e).strip().splitlines() or [type(e).__name__])[0]
    raise EngineError(f"{scheduler} accepts connections but is not a Dask scheduler (no Dask "
                      f"handshake within {timeout:g} s: {first[:120]})")


def _quiet_dask() -> None:
    """Dask's own log lines (a lost connection logs a traceback) stay out of the one-line
    outcome of a sweep; its workers started here inherit the setting."""
    import logging

    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "critical")
    names = [n for n in logging.root.manager.loggerDict
             if n.split(".")[0] in ("distributed", "tornado")]
    for name in {"distributed", "distributed.client", "tornado", *names}:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)


def dask_client(jobs: int, scheduler: str | None, timeout: float | None = None):
    """(client, cluster): the scheduler at `scheduler` (reached within `timeout` s, default
    CONNECT_TIMEOUT_S), or a LocalCluster of `jobs` workers (cluster None with a scheduler).
    Raises EngineError, before anything is written."""
    require_dask()
    _quiet_dask()
    if scheduler:
        return _connect(scheduler, CONNECT_TIMEOUT_S if timeout is None else timeout), None
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    return Client(cluster), cluster


def _lost_row(task: Task, message: str) -> dict:
    return {"index": task.index, "hash": task.hash, "seed": task.seed,
            "status": STATUS_ERROR, "message": message}


def _dask_results(tasks: list[Task], client, worker_timeout: float = NO_WORKERS_TIMEOUT_S
                  ) -> Iterator[dict]:
    """Rows from the cluster as they finish. A worker lost under a run is Dask's to retry (the
    scheduler reschedules the run, up to its `allowed-failures`); a run that still cannot
    finish (KilledWorker) is an `error` row. No worker for `worker_timeout` s with runs left,
    or the scheduler lost, raises RunLost: never a silent wait."""
    from distributed import KilledWorker

    futures = client.map(execute, tasks, key=[f"drake-pinch-{t.hash}" for t in tasks],
                         pure=False)
    pending = dict(zip(futures, tasks))
    where = getattr(client, "scheduler", None)
    where = getattr(where, "address", None) or "the scheduler"
    idle_since = None
    try:
        while pending:
            done = [f for f in pending if f.done()]
            for fut in done:
                task = pending.pop(fut)
                if fut.status == "finished":
                    yield fut.result()
                    continue
                e = fut.exception() if fut.status == "error" else None
                if isinstance(e, KilledWorker):
                    yield _lost_row(task, f"KilledWorker: the run ended every worker that "
                                          f"took it (Dask retried it): {e}")
                elif e is not None:
                    first = (str(e).strip().splitlines() or [""])[0]
                    raise RunLost(f"run {task.index} could not run on the cluster: "
                                  f"{type(e).__name__}: {first}; the finished runs are in "
                                  "the table: rerun with --resume")
                else:
                    raise RunLost(f"lost the Dask scheduler at {where} (run {task.index} "
                                  f"was {fut.status}); the finished runs are in the table: "
                                  "rerun with --resume")
            if done:
                continue
            if client.status != "running":
                raise RunLost(f"lost the Dask scheduler at {where} ({len(pending)} runs "
                              "left); the finished runs are in the table: rerun with --resume")
            workers = client.scheduler_info().get("workers", {})
            if workers:
                idle_since = None
            elif idle_since is None:
                idle_since = time.monotonic()
            elif time.monotonic() - idle_since > worker_timeout:
                raise RunLost(f"no Dask worker at {where} for {worker_timeout:g} s with "
                              f"{len(pending)} runs left; the finished runs are in the table: "
                              "start workers and rerun with --resume")
            time.sleep(0.2)
    finally:
        if pending:
            with contextlib.suppress(Exception):
                client.cancel(list(pending))


def results(tasks: list[Task], engine: str = "local", jobs: int = 1,
            scheduler: str | None = None, client=None,
            worker_timeout: float = NO_WORKERS_TIMEOUT_S) -> Iterator[dict]:
    """Rows of `tasks` (see :func:`execute`) in the order they finish. The dask engine uses
    `client` when given (see :func:`dask_client`), else connects (and closes) itself."""
    if not tasks:
        return iter(())
    if engine != "dask":
        return _local_results(tasks, jobs)
    if client is not None:
        return _dask_results(tasks, client, worker_timeout)

    def own():
        c, cluster = dask_client(jobs, scheduler)
        try:
            yield from _dask_results(tasks, c, worker_timeout)
        finally:
            close_dask(c, cluster)

    return own()


def close_dask(client, cluster) -> None:
    """Closes a client and the LocalCluster it runs on (None for a scheduler's), quietly."""
    with contextlib.suppress(Exception):
        client.close(timeout=5)
    if cluster is not None:
        with contextlib.suppress(Exception):
            cluster.close(timeout=10)


def run_tasks(tasks: list[Task], engine: str = "local", jobs: int = 1,
              scheduler: str | None = None, on_row: Callable[[dict], None] | None = None,
              progress: Progress | None = None, client=None,
              worker_timeout: float = NO_WORKERS_TIMEOUT_S) -> list[dict]:
    """The one parallel machinery of the project: runs `tasks` on the engine, calls
    `on_row(row)` as each finishes (in the parent), updates `progress`, returns the rows."""
    rows = []
    for row in results(tasks, engine, jobs, scheduler, client, worker_timeout):
        if on_row is not None:
            on_row(row)
        rows.append(row)
        if progress is not None:
            progress.update(row["status"] != "ok", f"run {row['index']}: {row['status']}")
    return rows

