"""A run's time series and metadata, saved as ``result.npz``.

Data only: nothing here computes or stores a summary. The summary and its JSON form
(``summary.json``) are drake_pinch.metrics's: ``metrics.summarize(result)``, ``metrics.save(result,
folder)`` (both files), ``metrics.load_summary(folder)``.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed

from .scenario import Scenario, parse_scenario

STATUSES = ("ok", "grasp_lost", "diverged", "interrupted")
RESULT_FILE = "result.npz"
_CHUNK = 1 << 20  # bytes per os.write


def write_atomic(path: str | Path, data: bytes) -> None:
    """Replaces `path` by `data` so that a reader, or a kill at any moment, sees the old file or
    the new one whole: the bytes go to a temporary file in the same folder (os.write, fsync),
    which os.replace then renames over `path`; the folder is fsync'ed so the rename lasts."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        try:
            os.fchmod(fd, 0o666 & ~_umask())  # mkstemp's 0600: the mode open() would give
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view[:_CHUNK]):]
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_folder(path.parent)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def file_sha256(path: str | Path) -> str:
    """The sha256 (hex) of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _fsync_folder(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # a platform without directory descriptors
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@dataclass
class Result:
    """Time series on a common clock (log_period) and what happened.

    Arrays: t (N,), finger_state (N, 12), object_state (N, 6), torque (N, 6) (the full
    eq. 11), gamma (N,) rad and f_d (N,) N (the controller's set-points as its source ports gave
    them: the scenario's schedule and f_d, or a run's own sources), contacts (N, 14)
    (backends.CONTACT_FIELDS per tip), energy (N, k) (the Lyapunov monitor's, where the plant
    has one; empty otherwise).

    gamma_ahead: |γ_s(t_end + simulation.settle.horizon) - γ_s(t_end)| (rad) at the last
    sample t_end, as the run's γ_s source gives it (backends.Sources.gamma_ahead): the settle
    rule's "the command does not move" (drake_pinch.settle).

    A result.npz saved before f_d and gamma_ahead were logged loads with them taken from its
    scenario (controller.f_d and the γ_s schedule: the only sources such a run had).
    """

    scenario: Scenario
    t: np.ndarray
    finger_state: np.ndarray
    object_state: np.ndarray
    torque: np.ndarray
    gamma: np.ndarray
    contacts: np.ndarray
    f_d: np.ndarray
    gamma_ahead: float = 0.0
    energy: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    status: str = "ok"
    status_time: float | None = None
    status_message: str = ""
    wall_time_s: float = 0.0
    initial_forces: list[float] = field(default_factory=list)
    # Extra logged series of the backend (Backend.add_observers), e.g. the prototype's 3-D
    # ports {name: (N, k) array}; saved as result.npz arrays "extra_<name>".
    extras: dict = field(default_factory=dict)

    @property
    def backend(self) -> str:
        return self.scenario.simulation.backend

    def save(self, out_dir: str | Path) -> Path:
        """Writes result.npz into out_dir (created) atomically (write_atomic); returns the
        folder. (metrics.save writes summary.json beside it.)"""
        self.save_npz(out_dir)
        return Path(out_dir)

    def save_npz(self, out_dir: str | Path) -> str:
        """Writes result.npz into out_dir (created) atomically; returns the sha256 (hex) of the
        bytes written, which metrics.save records in summary.json to pair the two files."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        buffer = io.BytesIO()
        np.savez_compressed(
            buffer, t=self.t, finger_state=self.finger_state,
            object_state=self.object_state, torque=self.torque, gamma=self.gamma,
            contacts=self.contacts, f_d=self.f_d, energy=self.energy,
            **{f"extra_{k}": v for k, v in self.extras.items()},
            scenario_yaml=np.array(yaml_dump_typed(self.scenario)),
            meta=np.array(json.dumps({
                "status": self.status, "status_time": self.status_time,
                "status_message": self.status_message, "wall_time_s": self.wall_time_s,
                "initial_forces": self.initial_forces, "gamma_ahead": self.gamma_ahead})))
        data = buffer.getvalue()
        write_atomic(out / RESULT_FILE, data)
        return hashlib.sha256(data).hexdigest()

    @staticmethod
    def load(out_dir: str | Path) -> Result:
        """Reads a folder written by save.

        Raises:
            ResultFileError: naming the file, when it is corrupt, truncated or wrong-shaped.
        """
        out = Path(out_dir)
        npz = out / RESULT_FILE
        try:
            with np.load(npz, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
        except FileNotFoundError:
            raise
        except Exception as e:  # BadZipFile, zlib.error, EOFError, ValueError: truncated
            raise ResultFileError(npz, f"not a readable npz archive ({_first(e)})") from None
        meta, scenario_yaml = _check_loaded(npz, arrays)
        try:
            # force: a run saved with --force loads again
            scenario = parse_scenario(scenario_yaml, f"{npz}", force=True)
        except ValueError as e:
            raise ResultFileError(npz, f"its scenario is invalid: {e}") from None
        extras = {k[len("extra_"):]: v for k, v in arrays.items() if k.startswith("extra_")}
        if "f_d" not in arrays:  # saved before f_d was logged: the scenario's constant f_d
            arrays["f_d"] = np.full(len(arrays["t"]), float(scenario.controller.f_d))
        if "gamma_ahead" not in meta:  # saved before it was: the scenario's schedule's
            from .gamma import gamma_at

            g = scenario.controller.gamma
            t_end = float(arrays["t"][-1]) if len(arrays["t"]) else 0.0
            meta["gamma_ahead"] = abs(gamma_at(g, t_end + scenario.simulation.settle.horizon)
                                      - gamma_at(g, t_end))
        return Result(scenario=scenario, **{k: arrays[k] for k in (*_ARRAYS, "f_d")}, **meta,
                      extras=extras)

class ResultFileError(ValueError):
    """A saved result that cannot be read: the message names the file and what is wrong."""

    def __init__(self, path, problem: str):
        super().__init__(f"{path}: {problem}")
        self.path = Path(path)


#: The arrays of result.npz: (name, number of columns or None for 1-D, None for any).
_ARRAYS = {"t": None, "finger_state": 12, "object_state": 6, "torque": 6, "gamma": None,
           "contacts": "any", "energy": "any"}
_META = ("status", "status_time", "status_message", "wall_time_s", "initial_forces")
#: Arrays and metadata keys that files saved before they existed lack (Result.load fills them).
_NEWER_ARRAYS = {"f_d": None}
_NEWER_META = ("gamma_ahead",)


def _first(e: Exception) -> str:
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__


def _check_loaded(npz: Path, arrays: dict) -> tuple[dict, str]:
    """Checks what Result.load read from result.npz: every array present, numeric, with the
    shape save writes (one row per sample of t), and the metadata a JSON object with the
    expected keys. Returns (meta, scenario YAML); raises ResultFileError naming the file."""
    missing = [k for k in (*_ARRAYS, "meta", "scenario_yaml") if k not in arrays]
    if missing:
        raise ResultFileError(npz, f"lacks the arrays {', '.join(missing)}")
    t = arrays["t"]
    n = len(t) if t.ndim == 1 else -1
    for name, cols in (*_ARRAYS.items(), *_NEWER_ARRAYS.items()):
        if name not in arrays:
            continue  # a newer array (checked present above for the others)
        a = arrays[name]
        if a.dtype.kind not in "fiu":
            raise ResultFileError(npz, f"array '{name}' is not numeric ({a.dtype})")
        if name == "energy" and a.size == 0:
            continue  # a plant without a Lyapunov monitor logs no energy
        ok = (a.ndim == 1 and a.shape[0] == n) if cols is None else (
            a.ndim == 2 and a.shape[0] == n and (cols == "any" or a.shape[1] == cols))
        if not ok:
            want = "(N,)" if cols is None else f"(N, {'k' if cols == 'any' else cols})"
            raise ResultFileError(npz, f"array '{name}' has shape {a.shape}, expected {want} "
                                  f"with N = len(t)")
    try:
        meta = json.loads(str(arrays["meta"]))
    except ValueError as e:
        raise ResultFileError(npz, f"'meta' is not valid JSON ({_first(e)})") from None
    if not isinstance(meta, dict) or not set(_META) <= set(meta) <= {*_META, *_NEWER_META}:
        raise ResultFileError(npz, f"'meta' must be a JSON object with the keys "
                              f"{', '.join(_META)} (and {', '.join(_NEWER_META)})")
    ahead = meta.get("gamma_ahead", 0.0)
    if isinstance(ahead, bool) or not isinstance(ahead, (int, float)):
        raise ResultFileError(npz, f"'meta' gamma_ahead {ahead!r} is not a number (rad)")
    if meta["status"] not in STATUSES:
        raise ResultFileError(npz, f"'meta' status {meta['status']!r} is not one of "
                              f"{', '.join(STATUSES)}")
    return meta, str(arrays["scenario_yaml"])

