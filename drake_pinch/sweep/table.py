"""The sweep's table, ``results.csv``: whole rows appended one at a time, read back for
``--resume``; and the lock that makes one sweep at a time its only writer (OutLock).

Rows are appended as runs finish (one write and fsync per row, taken back if it fails);
``resume`` skips every hash already in the table and drops a last line cut short by a kill.

The table is CSV only. Parquet (pyarrow, a ~40 MB wheel) was left out: a Parquet file is
written whole, so it cannot take the one-fsync'ed-row-per-finished-run appends that make a
killed sweep lose nothing, and a sweep's table (10⁴ rows × ~40 columns is a few MB) reads in
well under a second as CSV. ``pandas.read_csv(p).to_parquet(q)`` converts one when wanted.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import re
import socket
import time
from pathlib import Path

from .runner import RunLost
from .spec import SpecError


class OutInUse(ValueError):
    """--out is locked by another sweep (exit 2); the message names the holder."""


LOCK_FILE = ".sweep.lock"


def _holder_alive(text: str) -> bool | None:
    """Whether the process a lock file names still runs: None when it is on another host
    (or the file names none)."""
    m = re.match(r"pid (\d+) on (\S+)", text)
    if not m or m.group(2) != socket.gethostname():
        return None
    try:
        os.kill(int(m.group(1)), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class OutLock:
    """An exclusive lock on a sweep's folder (``OUT/.sweep.lock``, ``flock``), held for the
    sweep's life: one writer per table. The kernel releases it when the holder exits in any
    way (SIGKILL included), so a lock left by a dead process never blocks; its file then still
    names that process, and taking it over says so. The file records ``pid N on HOST since
    TIME`` of the holder, which a second sweep names when it is refused."""

    def __init__(self, folder: Path):
        import fcntl

        self.path = Path(folder) / LOCK_FILE
        self.stale = ""
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode(errors="replace").strip() or "a process"
            os.close(fd)
            if _holder_alive(holder) is False:
                holder += (", which has ended: a process it started still holds the lock; end "
                           "that process")
            raise OutInUse(f"--out '{folder}' is in use by another sweep ({holder}); wait for "
                           "it to end or choose another --out") from None
        except OSError as e:
            os.close(fd)
            raise OutInUse(f"--out '{folder}' cannot be locked for this sweep: "
                           f"{e.strerror}") from None
        try:
            previous = os.pread(fd, 200, 0).decode(errors="replace").strip()
            if previous:  # the lock was free, so its holder ended without releasing it
                self.stale = previous
            text = (f"pid {os.getpid()} on {socket.gethostname()} since "
                    f"{time.strftime('%Y-%m-%dT%H:%M:%S%z')}\n").encode()
            os.ftruncate(fd, 0)
            os.pwrite(fd, text, 0)
        except OSError as e:
            os.close(fd)
            raise RunLost(f"could not write the lock file {self.path}: {e.strerror}") from None
        self.fd = fd

    def release(self) -> None:
        if self.fd is None:
            return
        with contextlib.suppress(OSError):
            os.ftruncate(self.fd, 0)  # a clean end: the file names nobody
        os.close(self.fd)  # releases the flock
        self.fd = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


class Table:
    """results.csv: header once, then one complete line per finished run, each written with
    a single os.write on an O_APPEND descriptor and fsync'ed. A write that fails (no space,
    no permission) is taken back (the file truncated to its size before it) and raises
    RunLost naming the cause: every line in the table is a whole row."""

    def __init__(self, path: Path, columns: list[str], resume: bool):
        self.path, self.columns = Path(path), list(columns)
        self.done: set[str] = set()
        self.rows_before = 0
        self.rows = 0
        if self.path.exists() and self.path.stat().st_size > 0:
            if not resume:
                raise SpecError(f"{self.path} already exists: pass --resume to continue that "
                                "sweep, or choose another --out")
            self._recover()
        else:
            self._append(self._line(self.columns))

    def _recover(self) -> None:
        data = self.path.read_bytes()
        cut = data.rfind(b"\n") + 1
        if cut < len(data):  # a last line cut short by a kill: drop it
            try:
                with open(self.path, "r+b") as fh:
                    fh.truncate(cut)
                    fh.flush()
                    os.fsync(fh.fileno())
            except OSError as e:
                raise RunLost(f"could not repair {self.path} (a last line cut short): "
                              f"{e.strerror}") from None
            data = data[:cut]
        lines = list(csv.reader(io.StringIO(data.decode())))
        if lines and lines[0] != self.columns and sorted(lines[0]) == sorted(self.columns):
            self.columns = lines[0]  # the same axes in another order: keep the table's
        if not lines or lines[0] != self.columns:
            raise SpecError(f"{self.path} holds another sweep's table (its columns differ from "
                            "this SPEC's); choose another --out")
        h = self.columns.index("hash")
        for k, row in enumerate(lines[1:], 2):
            if len(row) != len(self.columns):
                raise SpecError(f"{self.path} line {k} has {len(row)} fields, not "
                                f"{len(self.columns)}: the table is damaged")
            self.done.add(row[h])
        self.rows_before = self.rows = len(lines) - 1

    @staticmethod
    def _line(values) -> str:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(values)
        return buf.getvalue()

    def _append(self, text: str) -> None:
        data = text.encode()
        try:
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        except OSError as e:
            raise RunLost(f"could not write to {self.path}: {e.strerror}; the rows already "
                          "in it are whole: fix that and rerun with --resume") from None
        try:
            size = os.fstat(fd).st_size
            try:
                rest = data
                while rest:
                    rest = rest[os.write(fd, rest):]
                os.fsync(fd)
            except OSError as e:
                with contextlib.suppress(OSError):  # take the partial line back
                    os.ftruncate(fd, size)
                    os.fsync(fd)
                raise RunLost(f"could not write a row to {self.path}: {e.strerror}; the "
                              f"{self.rows} rows before it are whole: free the space (or fix "
                              "the permission) and rerun with --resume") from None
        finally:
            os.close(fd)

    def append(self, row: dict) -> None:
        self._append(self._line([_cell(row.get(c)) for c in self.columns]))
        self.done.add(row["hash"])
        self.rows += 1


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(v)
    if isinstance(v, (list, tuple, dict)):
        return json.dumps(v, separators=(",", ":"))
    return " ".join(str(v).split())  # one line per row, whatever the message holds


def read_table(path: str | Path) -> list[dict]:
    """results.csv as dicts with numbers, booleans and JSON lists parsed back."""

    def parse(v: str):
        if v == "":
            return None
        if v in ("true", "false"):
            return v == "true"
        if v[0] in "[{":
            try:
                return json.loads(v)
            except ValueError:
                return v
        try:
            return float(v) if any(c in v for c in ".eEn") else int(v)
        except ValueError:
            return v

    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return [{k: (v if k in ("hash", "seed", "message", "status") else parse(v))
             for k, v in r.items()} for r in rows]
