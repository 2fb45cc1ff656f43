"""The LCM interface between the controller and a hand: channels, messages, URL check, timing.

Messages are Drake's own ``lcmt_iiwa_status`` and ``lcmt_iiwa_command`` (shipped with the
``drake`` module, any number of joints), used torque-only with the six driven joints in the
order of the port contract (docs/design.md): [q11, q12, q13, q21, q22, q23].

- ``STATUS_CHANNEL`` (hand → controller), ``lcmt_iiwa_status``: ``utime`` the hand's time in
  µs (simulated time in lockstep, time since start in realtime); ``joint_position_measured``
  (rad), ``joint_velocity_estimated`` (rad/s), ``joint_torque_commanded`` (N m, the command
  being applied), ``joint_torque_measured`` (N m, what the hand applies: the command, zero
  after the watchdog tripped, plus the hand's own damping where it has one),
  ``joint_torque_external`` (zeros: not measured); ``joint_position_commanded`` is the
  measured angles (torque-only: no position command exists), and so is ``joint_position_ipo``
  except in the first status, where it holds the angles at start-up, before the plant's first
  step (the controller's velocity filter starts from them, as the diagram's encoders do).
- ``COMMAND_CHANNEL`` (controller → hand), ``lcmt_iiwa_command``: ``utime`` the ``utime`` of the
  status the command answers; ``num_joints`` 0 (no position command); ``joint_torque`` the six
  joint torques (N m).

A URL is checked before anything opens (DrakeLcm itself prints a line and carries on as a
silent no-op on a bad one): ``memq://`` (in one process), ``udpm://GROUP:PORT?ttl=0``
(multicast; ttl=0 keeps it on this host), ``tcpq://HOST:PORT`` (needs an LCM TCP relay
listening there).
"""

from __future__ import annotations

import ipaddress
import socket
import struct
import urllib.parse
from dataclasses import dataclass

import numpy as np

STATUS_CHANNEL = "PINCH_STATUS"
COMMAND_CHANNEL = "PINCH_COMMAND"
NUM_JOINTS = 6
EXIT_BAD_INPUT, EXIT_RUN_FAILED = 2, 3
#: Drake's default URL (multicast on the LCM group); `hil` picks a free port of its own.
DEFAULT_GROUP = "239.255.76.67"
MODES = ("lockstep", "realtime")


#: The default watchdog / silence limit (wall s): a lockstep plant may be much slower than real
#: time, and an in-process controller on a loaded machine was seen silent for more than 2 s
#: (10 s); in realtime 0.5 s.
TIMEOUT_S = {"lockstep": 10.0, "realtime": 0.5}
DAMPING = ("hand", "controller")


def default_damping(s) -> str:
    """Who applies -k_v q̇ by default: the hand where the scenario's plant integrates it
    itself (Backend.implicit_damping), else the controller (in its torque, eq. 11)."""
    from ..backends import make_backend

    return "hand" if make_backend(s).implicit_damping else "controller"


def check_damping(s, damping: str | None) -> str:
    """`damping` (default_damping when None), checked against the scenario's plant."""
    from ..backends import make_backend

    damping = default_damping(s) if damping is None else damping
    if damping not in DAMPING:
        raise HardwareError(f"--damping must be one of {', '.join(DAMPING)}, got {damping!r}")
    if damping == "controller" and make_backend(s).implicit_damping:
        raise HardwareError(f"--damping controller: the {s.simulation.backend} plant of this "
                            "scenario damps its joints itself (implicit damping); use hand")
    return damping


class HardwareError(RuntimeError):
    """A fault of the link or its input, with the exit code to end the command with."""

    def __init__(self, message: str, code: int = EXIT_BAD_INPUT):
        super().__init__(message)
        self.code = code


@dataclass
class Timing:
    """How the hand and the controller take turns.

    Attributes:
        mode: "lockstep" (the hand advances one period per command; times are simulated) or
            "realtime" (the hand paces itself on the wall clock; commands that arrive apply at
            the next period boundary).
        period: the control period T (s); the status is published every period.
        compute_delay: in lockstep, the command answering the status of t_k is applied from
            t_k + compute_delay (the digital loop's read-compute-write, docs/design.md); the
            previous one until then.
        timeout: the watchdog (hand side) and the silence limit (controller side), wall-clock
            seconds without a message once the loop runs.
        wait: wall-clock seconds to wait for the other side's first message.
    """

    mode: str = "lockstep"
    period: float = 1e-3
    compute_delay: float = 1e-4
    timeout: float | None = None  # default TIMEOUT_S[mode]
    wait: float = 30.0

    def check(self) -> Timing:
        if self.timeout is None and self.mode in TIMEOUT_S:
            self.timeout = TIMEOUT_S[self.mode]
        if self.mode not in MODES:
            raise HardwareError(f"--mode must be one of {', '.join(MODES)}, got {self.mode!r}")
        if not (np.isfinite(self.period) and self.period > 0):
            raise HardwareError(f"--period must be > 0 s, got {self.period}")
        if self.mode == "lockstep" and not self.compute_delay > 0:
            raise HardwareError("lockstep needs digital.compute_delay > 0 (the command applies "
                                "that long after its status's sample)")
        if not (0 <= self.compute_delay < self.period):
            raise HardwareError(f"the compute delay must be in [0, period) = [0, {self.period:g})"
                                f" s, got {self.compute_delay:g}")
        for name in ("timeout", "wait"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise HardwareError(f"--{name} must be > 0 s, got {v}")
        return self


def utime_of(t: float) -> int:
    return int(round(t * 1e6))


def check_lcm_url(url: str) -> str:
    """The URL if DrakeLcm can open it and it can carry messages here; else HardwareError
    (exit 2) naming what is wrong. A udpm group is probed with a socket (join and send); a
    tcpq relay by connecting to it."""
    if not isinstance(url, str) or "://" not in url:
        raise HardwareError(f"--lcm {url!r} is not an LCM URL; allowed: memq://, "
                            "udpm://GROUP:PORT?ttl=0, tcpq://HOST:PORT")
    parts = urllib.parse.urlsplit(url)
    if parts.scheme == "memq":
        return url
    if parts.scheme not in ("udpm", "tcpq"):
        raise HardwareError(f"--lcm {url!r}: unknown provider {parts.scheme!r}; allowed: "
                            "memq, udpm, tcpq")
    try:
        host, port = parts.hostname, parts.port
    except ValueError as e:
        raise HardwareError(f"--lcm {url!r}: bad port ({e})") from None
    if not host or port is None or not 1 <= port <= 65535:
        raise HardwareError(f"--lcm {url!r}: give HOST:PORT with a port in 1-65535")
    if parts.scheme == "tcpq":
        try:
            with socket.create_connection((host, port), timeout=1.0):
                pass
        except OSError as e:
            raise HardwareError(f"--lcm {url!r}: no LCM TCP relay answers at {host}:{port} "
                                f"({e.strerror or e})") from None
        return url
    try:
        group = ipaddress.IPv4Address(host)
    except ValueError:
        raise HardwareError(f"--lcm {url!r}: {host!r} is not an IPv4 multicast address") \
            from None
    if not group.is_multicast:
        raise HardwareError(f"--lcm {url!r}: {host} is not a multicast address "
                            "(224.0.0.0-239.255.255.255)")
    query = urllib.parse.parse_qs(parts.query)
    unknown = set(query) - {"ttl", "recv_buf_size"}
    if unknown:
        raise HardwareError(f"--lcm {url!r}: unknown option(s) {', '.join(sorted(unknown))}; "
                            "allowed: ttl, recv_buf_size")
    ttl = query.get("ttl", ["0"])[0]
    if not ttl.isdigit() or int(ttl) > 255:
        raise HardwareError(f"--lcm {url!r}: ttl must be a whole number in 0-255, got {ttl!r}")
    _probe_multicast(url, str(group), port, int(ttl))
    return url


def _probe_multicast(url: str, group: str, port: int, ttl: int) -> None:
    """Joins `group` and sends one datagram to it, as LCM's udpm provider will."""
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, ttl)
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                            struct.pack("4s4s", socket.inet_aton(group),
                                        socket.inet_aton("0.0.0.0")))
            sock.sendto(b"", (group, port))
    except OSError as e:
        raise HardwareError(
            f"--lcm {url!r}: multicast to {group} does not work on this host "
            f"({e.strerror or e}); on one host, as root: 'ip link set lo multicast on' and "
            "'ip route add 224.0.0.0/4 dev lo'; or memq:// in one process") from None


def open_lcm(url: str):
    """A pydrake DrakeLcm on a checked URL."""
    from pydrake.lcm import DrakeLcm

    return DrakeLcm(check_lcm_url(url))


# -- messages ------------------------------------------------------------------------------------

def encode_status(t: float, x: np.ndarray, commanded: np.ndarray, applied: np.ndarray,
                  start_q: np.ndarray | None = None) -> bytes:
    """The status message; `start_q` (the angles at start-up, before the plant's first step)
    goes into joint_position_ipo of the first status (else the measured angles)."""
    from drake import lcmt_iiwa_status

    m = lcmt_iiwa_status()
    m.utime = utime_of(t)
    m.num_joints = NUM_JOINTS
    q = [float(v) for v in x[:NUM_JOINTS]]
    m.joint_position_measured = q
    m.joint_position_commanded = q
    m.joint_position_ipo = q if start_q is None else [float(v) for v in start_q]
    m.joint_velocity_estimated = [float(v) for v in x[NUM_JOINTS:2 * NUM_JOINTS]]
    m.joint_torque_commanded = [float(v) for v in commanded]
    m.joint_torque_measured = [float(v) for v in applied]
    m.joint_torque_external = [0.0] * NUM_JOINTS
    return m.encode()


def decode_status(data: bytes, with_start: bool = False) -> tuple:
    """(utime, x = [q, q̇] (12), applied torque (6)) and, `with_start`, the start-up angles
    (joint_position_ipo, 6); HardwareError (exit 2) on a message that is not an
    lcmt_iiwa_status of six joints."""
    from drake import lcmt_iiwa_status

    try:
        m = lcmt_iiwa_status.decode(data)
    except (ValueError, struct.error):  # a wrong fingerprint, or a truncated message
        raise HardwareError(f"a message on {STATUS_CHANNEL} is not an lcmt_iiwa_status") \
            from None
    if m.num_joints != NUM_JOINTS:
        raise HardwareError(f"the hand reports {m.num_joints} joints on {STATUS_CHANNEL}; the "
                            f"scenario's fingers have {NUM_JOINTS} driven joints")
    x = np.array([*m.joint_position_measured, *m.joint_velocity_estimated], float)
    out = (m.utime, x, np.array(m.joint_torque_measured, float))
    return (*out, np.array(m.joint_position_ipo, float)) if with_start else out


def encode_command(utime: int, torque: np.ndarray) -> bytes:
    from drake import lcmt_iiwa_command

    m = lcmt_iiwa_command()
    m.utime = int(utime)
    m.num_joints = 0
    m.joint_position = []
    m.num_torques = NUM_JOINTS
    m.joint_torque = [float(v) for v in torque]
    return m.encode()


def decode_command(data: bytes) -> tuple[int, np.ndarray]:
    """(utime, torque (6)); HardwareError (exit 2) on a message that is not a six-torque
    lcmt_iiwa_command."""
    from drake import lcmt_iiwa_command

    try:
        m = lcmt_iiwa_command.decode(data)
    except (ValueError, struct.error):
        raise HardwareError(f"a message on {COMMAND_CHANNEL} is not an lcmt_iiwa_command") \
            from None
    if m.num_torques != NUM_JOINTS:
        raise HardwareError(f"a command on {COMMAND_CHANNEL} has {m.num_torques} torques; the "
                            f"hand has {NUM_JOINTS} driven joints")
    tau = np.array(m.joint_torque, float)
    if not np.all(np.isfinite(tau)):
        raise HardwareError(f"a command on {COMMAND_CHANNEL} holds NaN/inf torques")
    return m.utime, tau


def percentiles(values, scale: float = 1.0) -> dict:
    """{n, p50, p90, p99, max} of `values` × scale (None when empty)."""
    v = np.asarray(values, float) * scale
    if v.size == 0:
        return {"n": 0, "p50": None, "p90": None, "p99": None, "max": None}
    p = np.percentile(v, [50, 90, 99])
    return {"n": int(v.size), "p50": float(p[0]), "p90": float(p[1]), "p99": float(p[2]),
            "max": float(v.max())}
