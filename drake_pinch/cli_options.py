"""The command line's option checks, all before anything runs: argparse calls the first ones as
``type=`` and turns their ArgumentTypeError into one line and exit 2 (drake_pinch.cli); the
folder checks return why an output folder cannot be used, or None."""

from __future__ import annotations

import argparse
import math
import os
import socket
import tempfile
from pathlib import Path


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {value}")
    return value


def _nonnegative(text: str, message: str) -> float:
    """float(text) when it is finite and >= 0, else ArgumentTypeError(f"{message} {text!r}")."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"{message} {text!r}")
    return value


def realtime_rate(text: str) -> float:
    """> 0, or 0 for 'as fast as possible' (Drake's Simulator: a target rate of 0 means no
    pacing), finite."""
    return _nonnegative(text, "must be a finite number > 0 (simulated seconds per wall-clock "
                              "second), or 0 for as fast as possible; got")


def nonnegative_seconds(text: str) -> float:
    """A finite number of seconds >= 0."""
    return _nonnegative(text, "must be a finite number of seconds >= 0, got")


def port(text: str) -> int:
    """A TCP port in 1-65535 that can be opened on localhost now (Meshcat opens it later)."""
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a port number in 1-65535, got {text!r}") \
            from None
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"must be a port number in 1-65535, got {port}")
    if port < 1024:  # Drake's Meshcat refuses them, whoever runs it
        raise argparse.ArgumentTypeError(
            f"port {port} is privileged (below 1024) and Meshcat does not open such ports; "
            "use 1024-65535, or leave --port out for the first free one from 7000")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # TIME_WAIT is free
        try:
            probe.bind(("127.0.0.1", port))
        except PermissionError:
            raise argparse.ArgumentTypeError(
                f"port {port} cannot be opened on localhost: permission denied (ports below "
                "1024 need administrator rights); leave --port out for the first free one "
                "from 7000") from None
        except OSError as e:
            raise argparse.ArgumentTypeError(
                f"port {port} cannot be opened on localhost: {e.strerror} (in use by another "
                "program?); leave --port out for the first free one from 7000") from None
    return port


def probe_folder(folder: Path, what: str) -> str | None:
    """Creates, writes and deletes a probe file in `folder`; returns why that failed, or
    None. Root-proof: it tries, rather than reading permission bits."""
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".drake-pinch-probe-") as fh:
            fh.write(b"probe")
            fh.flush()
    except OSError as e:
        return f"{what} '{folder}' is not writable: {e.strerror or e}"
    return None


def html_file(text: str) -> str:
    """A file that can be written: not a folder, in a folder that exists and is writable."""
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"'{text}' is a folder; give the name of a file")
    folder = path.parent
    if not folder.is_dir():
        raise argparse.ArgumentTypeError(f"the folder of '{text}' does not exist")
    if path.exists() and not os.access(path, os.W_OK):
        raise argparse.ArgumentTypeError(f"'{text}' is not writable")
    why = probe_folder(folder, "the folder")
    if why:
        raise argparse.ArgumentTypeError(f"'{text}': {why}")
    return text


def long_name(out: Path, option: str) -> str | None:
    """Why `out` cannot be a path on this file system (a part longer than NAME_MAX), or None."""
    try:
        name_max = os.pathconf(".", "PC_NAME_MAX")
    except (OSError, ValueError):
        name_max = 255
    long = [p for p in out.parts if len(os.fsencode(p)) > name_max]
    if long:
        return (f"{option}: the name '{long[0][:40]}...' is {len(os.fsencode(long[0]))} bytes "
                f"long; this file system allows at most {name_max}")
    return None


def output_folder(out: Path, option: str) -> str | None:
    """Makes `out` (parents too) and probes that files can be written there; returns why
    not, or None. Called before a run, so that a bad --out does not waste it."""
    why = long_name(out, option)
    if why:
        return why
    try:
        exists_not_dir = out.exists() and not out.is_dir()
    except OSError as e:
        return f"{option} '{out}' cannot be used as an output folder: {e.strerror}"
    if exists_not_dir:
        return f"{option} '{out}' is a file, not a folder"
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        return f"{option} '{out}' cannot be used as an output folder: {e.strerror}"
    return probe_folder(out, option)
