"""``drake-pinch sweep``: many runs of one base scenario over axes of any scenario field, on a
local process pool or a Dask cluster, into one table (``results.csv``).

The SPEC format, its bounds, the table, the lock and the exit codes: docs/sweeps.md (with a
runnable example); the cluster: docs/cluster.md. Three rooms and what they run:

- :mod:`.spec`: the SPEC read, checked and expanded, one Task per run (``load_spec``,
  ``study_spec``);
- :mod:`.task`: :class:`Task`, what one run is (its scenario as YAML text, its input hash, where
  its Result is kept), shared by sweeps, ``reproduce`` and Section 7;
- :mod:`.runner`: the engines (local pool, Dask) that turn tasks into rows (``run_tasks``);
- :mod:`.table`: ``results.csv`` (whole rows, resume) and the folder's lock.

:func:`sweep` puts them together: every run of a SPEC not yet in OUT/results.csv, a row per
finished run. A run that fails on its own input or physics is a row; a run the machine or the
cluster failed is no row: the sweep stops with RunLost and ``resume`` runs it again.
"""

from __future__ import annotations

import sys
import time
import types
from dataclasses import dataclass, replace
from pathlib import Path

from ..progress import Progress
from . import runner, spec, table, task
from .runner import (
    CLUSTER_HINT,
    CONNECT_TIMEOUT_S,
    MACHINE_ERRNOS,
    METRICS,
    NO_WORKERS_TIMEOUT_S,
    RUNS_PER_POOL,
    STATUS_ERROR,
    STATUS_MACHINE,
    TIMING,
    WATCHDOG_PERIOD_S,
    EngineError,
    RunLost,
    close_dask,
    dask_client,
    execute,
    machine_failure,
    require_dask,
    rest_time,
    results,
    row_from_result,
    run_tasks,
)
from .spec import (
    GRID_KINDS,
    JOINT_KINDS,
    MAX_SWEEP_RUNS,
    RANDOM_KINDS,
    SPEC_KEYS,
    STUDY_FIELDS,
    Point,
    Spec,
    SpecError,
    get_field,
    load_spec,
    parse_path,
    random_convex_polygon,
    set_field,
    study_names,
    study_spec,
)
from .table import LOCK_FILE, OutInUse, OutLock, Table, read_table
from .task import Task, input_hash, scenario_yaml

__all__ = [
    "CLUSTER_HINT", "CONNECT_TIMEOUT_S", "GRID_KINDS", "JOINT_KINDS", "LOCK_FILE",
    "MACHINE_ERRNOS", "MAX_SWEEP_RUNS", "METRICS", "NO_WORKERS_TIMEOUT_S", "RANDOM_KINDS",
    "RUNS_PER_POOL", "SPEC_KEYS", "STATUS_ERROR", "STATUS_MACHINE", "STUDY_FIELDS", "TIMING",
    "WATCHDOG_PERIOD_S", "EngineError", "OutInUse", "OutLock", "Point", "RunLost", "Spec",
    "SpecError", "SweepOutcome", "Table", "Task", "close_dask", "dask_client", "execute",
    "get_field", "input_hash", "load_spec", "machine_failure", "parse_path",
    "random_convex_polygon", "read_table", "require_dask", "rest_time", "results",
    "row_from_result", "run_tasks", "scenario_yaml", "set_field", "study_names", "study_spec",
    "sweep",
]


@dataclass
class SweepOutcome:
    total: int
    skipped: int
    ran: int
    failed: int
    wall_s: float
    table: Path


def sweep(spec: Spec, out: Path, engine: str = "local", jobs: int = 1,
          scheduler: str | None = None, resume: bool = False, keep_runs: bool = False,
          log=None, worker_timeout: float = NO_WORKERS_TIMEOUT_S) -> SweepOutcome:
    """Runs every run of `spec` not yet in OUT/results.csv, appending rows as they finish.

    The engine is started (a scheduler reached) before anything is written; OUT is then
    locked for the sweep's life (OutLock). Raises EngineError or OutInUse (bad input: nothing
    ran) and RunLost (the machine or the cluster failed: the rows written are whole, the
    missing runs are for --resume); a run that fails on its own physics or input is a row.
    """
    log = log or sys.stderr
    client = cluster = None
    if engine == "dask":
        client, cluster = dask_client(jobs, scheduler)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with OutLock(out) as lock:
            if lock.stale:
                print(f"drake-pinch sweep: {out} was locked by {lock.stale}, which ended "
                      "without releasing it; taking the lock over", file=log, flush=True)
            return _sweep_locked(spec, out, engine, jobs, scheduler, resume, keep_runs, log,
                                 client, worker_timeout)
    finally:
        if client is not None:
            close_dask(client, cluster)


def _sweep_locked(spec, out, engine, jobs, scheduler, resume, keep_runs, log, client,
                  worker_timeout) -> SweepOutcome:
    from ..result import write_atomic

    table = Table(out / "results.csv", ["index", *spec.paths, *METRICS[1:]], resume)
    try:
        write_atomic(out / "spec.yaml", spec.source.encode())
    except OSError as e:
        raise RunLost(f"could not write {out / 'spec.yaml'}: {e.strerror}") from None
    todo = [r for r in spec.runs if r.hash not in table.done]
    skipped = len(spec.runs) - len(todo)
    dup = f" ({spec.duplicates} duplicates dropped)" if spec.duplicates else ""
    print(f"drake-pinch sweep '{spec.name}': {len(spec.runs)} runs{dup}, all validated; "
          f"{skipped} already in {table.path}, {len(todo)} to run on {engine} "
          f"({scheduler or f'{jobs} worker(s)'})", file=log, flush=True)
    if keep_runs:
        todo = [replace(r, keep=str(out / "runs" / f"{r.index:05d}-{r.hash[:12]}"))
                for r in todo]
    by_hash = {r.hash: r for r in todo}
    progress = Progress(len(spec.runs), "  ", "runs", stream=log, initial=skipped)
    t0 = time.perf_counter()
    failed = 0

    def on_row(row):
        nonlocal failed
        if row["status"] == "interrupted":  # not a result: --resume runs it again
            return
        if row["status"] == STATUS_MACHINE:  # the machine failed it: stop, keep it for resume
            raise RunLost(f"run {row['index']} failed because of the machine, not its input "
                          f"({row.get('message', '')}); the finished runs are in "
                          f"{table.path}: fix that and rerun with --resume")
        failed += row["status"] != "ok"
        table.append({**row, **by_hash[row["hash"]].values})

    try:
        run_tasks(todo, engine, jobs, scheduler, on_row, progress, client, worker_timeout)
    finally:
        progress.close()
    missing = sum(r.hash not in table.done for r in todo)
    if missing:  # never an exit 0 with rows missing
        raise RunLost(f"{missing} of {len(todo)} runs did not finish; the finished runs are in "
                      f"{table.path}: rerun with --resume")
    return SweepOutcome(len(spec.runs), skipped, len(todo), failed,
                        time.perf_counter() - t0, table.path)


class _Package(types.ModuleType):
    """Setting one of the names above on the package (``drake_pinch.sweep.RUNS_PER_POOL = 1``,
    as a test's monkeypatch does) sets it in each room that holds it, where it is read."""

    def __setattr__(self, name, value):
        for room in _ROOMS_OF.get(name, ()):
            setattr(room, name, value)
        super().__setattr__(name, value)


_ROOMS_OF = {name: [room for room in (runner, spec, table, task)
                    if vars(room).get(name, _Package) is globals()[name]]
             for name in __all__}
sys.modules[__name__].__class__ = _Package
