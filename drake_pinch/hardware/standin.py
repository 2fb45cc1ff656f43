"""``drake-pinch hardware``: a scenario's plant as a hand on LCM (docs/hardware.md).

The plant is the scenario's Backend in a Drake diagram of its own (no controller in it): its
torque input reads a ConstantVectorSource whose value is the latest command; the γ_s and f_d
sources feed the backend's observers and the log (the hand does not use them). The run's
checks are the simulation's own (sim.py: NaN, a tip off its face for GAP_GRACE_S).

Each control period T at t_k = kT the hand publishes its status; then

- lockstep: it waits for the command answering t_k, advances to t_k + compute_delay with the
  previous command, applies the new one and advances to t_{k+1}: the same read-compute-write
  cycle as the digital loop in one diagram (drake_pinch.digital with sample_period = T).
- realtime: it advances to t_{k+1} with the command it has, paced by the wall clock (t = 0 is
  when the first command came); a command that has arrived by the period's boundary (the wall
  time of t_{k+1}, or the end of the plant's step when the plant is behind: the schedule then
  slips; a step longer than T is a plant overrun) applies from t_{k+1}; one that has not
  is a deadline miss (the previous command is held). Latency is the wall time from publishing
  a status to the hand reading its answer (which it does between plant steps).

The watchdog: once running, when no command arrives for ``timeout`` wall seconds, the torque is
set to zero and stays zero (latched); in lockstep the run ends there (time only moves with
commands), in realtime the plant goes on without torque to the end. Both are reported (status
"interrupted", exit 3).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import DiagramBuilder, TriggerType
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, TrajectorySource

from ..backends import Sources, make_backend
from ..digital import EncoderSampler, add_driver_damping
from ..gamma import gamma_trajectory
from ..result import Result
from ..scenario import Scenario
from ..sim import (
    PinchDiagram,
    StopRequest,
    _Monitor,
    _signals_interrupt,
    advance_to,
    make_simulator,
    result_from_logs,
)
from .interface import (
    COMMAND_CHANNEL,
    EXIT_RUN_FAILED,
    NUM_JOINTS,
    STATUS_CHANNEL,
    HardwareError,
    Timing,
    check_damping,
    decode_command,
    encode_status,
    percentiles,
    utime_of,
)

#: Wall seconds between re-publications of a status that has no answer yet (lockstep, and
#: before the first command): a lost datagram costs this much, not the run.
RESEND_S = 0.02


@dataclass
class HandRun:
    """What a stand-in run gives: its Result and the link's statistics (hardware.json)."""

    result: Result
    stats: dict = field(default_factory=dict)
    code: int = 0


def build_hand(s: Scenario, damping: str = "controller", period: float = 1e-3
               ) -> tuple[PinchDiagram, object]:
    """The plant of `s` with its torque input on a settable source (plus the drivers'
    damping, digital.add_driver_damping, for damping "hand" on a plant without its own);
    returns (the PinchDiagram, with controller None, the command source)."""
    builder = DiagramBuilder()
    backend = make_backend(s)
    ports = backend.add_to(builder)
    command = builder.AddSystem(ConstantVectorSource(np.zeros(NUM_JOINTS)))
    command.set_name("torque_command")
    applied = command.get_output_port()
    if damping == "hand" and not backend.implicit_damping:
        applied = add_driver_damping(builder, ports.finger_state, applied, s.controller.k_v)
    builder.Connect(applied, ports.torque_input)
    # The status's sample: taken at t_k under the same event rules as the diagram's encoders
    # (drake_pinch.digital: after a discrete plant's step at t_k), no quantisation.
    status = builder.AddSystem(EncoderSampler(period))
    status.set_name("status_sampler")
    builder.Connect(ports.finger_state, status.get_input_port())
    gamma = builder.AddSystem(
        TrajectorySource(gamma_trajectory(s.controller.gamma, s.simulation.duration,
                                          ahead=s.simulation.settle.horizon)))
    gamma.set_name("gamma_s")
    fd = builder.AddSystem(ConstantVectorSource([s.controller.f_d]))
    fd.set_name("f_d")
    sources = Sources(gamma.get_output_port(), fd.get_output_port())
    observed = backend.add_observers(builder, sources)
    period = backend.log_period(s.simulation.log_period)
    trigger = ({TriggerType.kForced},) if backend.logs_at_steps else (period,)
    loggers = {name: LogVectorOutput(port, builder, *trigger) for name, port in (
        ("finger_state", ports.finger_state), ("object_state", ports.object_state),
        ("torque", command.get_output_port()), ("gamma", sources.gamma_s),
        ("f_d", sources.f_d), ("contacts", ports.contacts), *observed.items())}
    pd = PinchDiagram(None, backend, None, gamma, loggers, gamma_port=sources.gamma_s,
                      fd_port=sources.f_d, sources=sources)
    pd.diagram = builder.Build()
    pd.diagram.set_name(f"drake_pinch hand[{s.name}, {backend.name}]")
    pd.status_sampler = status
    return pd, command


class StandIn:
    """The hand: build it, then :meth:`run` it on an open DrakeLcm."""

    plant_kind = "diagram"  # hardware.json's "plant": the scenario's Drake diagram

    def __init__(self, scenario: Scenario, timing: Timing, progress: bool = False,
                 damping: str | None = None):
        self.s, self.timing = scenario, timing.check()
        damping = check_damping(scenario, damping)
        self.pd, self.command = build_hand(scenario, damping, timing.period)
        self.simulator, self.context, self.init = make_simulator(self.pd, scenario)
        self.monitor = _Monitor(self.pd, scenario, progress)
        self.simulator.set_monitor(self.monitor)
        self._source_context = self.command.GetMyMutableContextFromRoot(self.context)
        fs = self.pd.ports.finger_state
        self._fs_context = fs.get_system().GetMyContextFromRoot(self.context)
        self.damping = self.s.controller.k_v if damping == "hand" else 0.0
        self._link()

    def _link(self) -> None:
        """The link's state before a run: no command yet, no status sent, the watchdog armed."""
        self.inbox: list[tuple[float, bytes]] = []
        self._status = b""
        self.u = np.zeros(NUM_JOINTS)
        self.tripped_at: float | None = None

    # -- plant ------------------------------------------------------------------------------
    def state(self) -> np.ndarray:
        return np.array(self.pd.ports.finger_state.Eval(self._fs_context), float)

    def apply(self, u: np.ndarray) -> None:
        self.u = np.array(u, float)
        self.command.get_mutable_source_value(self._source_context).set_value(self.u)

    def advance(self, t: float) -> bool:
        """Advances to t; False when the run's checks stopped it (or a signal came)."""
        if t > self.context.get_time():
            try:
                advance_to(self.simulator, self.pd, t)
            except RuntimeError as e:
                first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
                m = self.monitor
                if m.status == "ok":
                    m.status, m.status_time = "diverged", self.context.get_time()
                    m.message = f"the simulation failed at t = {m.status_time:.4f} s: {first}"
        return self.monitor.status == "ok" and self.monitor.stop.signum is None

    def sampled(self) -> np.ndarray:
        """The status sampler's [q, q̇]: the last sample (at the last multiple of T that the
        simulator has processed)."""
        sampler = self.pd.status_sampler
        return np.array(sampler.GetMyContextFromRoot(self.context)
                        .get_discrete_state_vector().value(), float)

    def publish(self, lcm, t: float, x: np.ndarray | None = None, start_q=None) -> None:
        """Publishes the status of t: `x` (default the plant's state now) and the torque."""
        x = self.state() if x is None else x
        applied = self.u - self.damping * x[NUM_JOINTS:]
        self._status = encode_status(t, x, self.u, applied, start_q)
        lcm.Publish(STATUS_CHANNEL, self._status)

    # -- link -------------------------------------------------------------------------------
    def _on_command(self, data: bytes) -> None:
        self.inbox.append((time.perf_counter(), data))

    def _commands(self) -> list[tuple[float, int, np.ndarray]]:
        """The commands received since the last call: (wall time, utime, torque)."""
        got, self.inbox = self.inbox, []
        return [(w, *decode_command(d)) for w, d in got]

    def _await(self, lcm, t: float, limit: float):
        """Waits (re-publishing the status of t) for the command answering t; returns
        (wall time, torque), or None after `limit` wall seconds."""
        want = utime_of(t)
        start = last_sent = time.perf_counter()
        while True:
            for w, utime, tau in self._commands():
                if utime == want:
                    return w, tau
            now = time.perf_counter()
            if now - start > limit:
                return None
            if self.monitor.stop.signum is not None:
                return None
            if now - last_sent > RESEND_S:
                lcm.Publish(STATUS_CHANNEL, self._status)
                last_sent = now
            lcm.HandleSubscriptions(1)

    def run(self, lcm) -> HandRun:
        s, T = self.s, self.timing.period
        n = int(round(s.simulation.duration / T))
        lcm.Subscribe(COMMAND_CHANNEL, self._on_command)
        self._start()
        stats = {"mode": self.timing.mode, "period_s": T, "periods": 0, "watchdog": None}
        wall0 = time.perf_counter()
        code = 0
        with _signals_interrupt(self.monitor.stop):
            try:
                if self.timing.mode == "lockstep":
                    self._lockstep(lcm, n, stats)
                else:
                    self.publish(lcm, 0.0)
                    first = self._await(lcm, 0.0, self.timing.wait)
                    if first is None:
                        self._no_controller()
                    else:
                        self._realtime(lcm, n, first, stats)
            except HardwareError as e:
                code = e.code
                self.apply(np.zeros(NUM_JOINTS))
                m = self.monitor
                m.status, m.status_time = "interrupted", self._now()
                m.message = str(e)
        m = self.monitor
        if m.stop.signum is not None and m.status == "ok":
            m.status, m.status_time = "interrupted", self._now()
            m.message = f"interrupted by a signal at t = {m.status_time:.4f} s"
        if self.tripped_at is not None:
            code = code or EXIT_RUN_FAILED
            if m.status == "ok":
                m.status, m.status_time = "interrupted", self.tripped_at
                m.message = stats["watchdog"]
        if m.status != "ok":
            code = code or EXIT_RUN_FAILED
        result = self._result(status=m.status, status_time=m.status_time,
                              status_message=m.message, wall_time_s=time.perf_counter() - wall0)
        stats["plant"] = self.plant_kind
        stats["sim_time_s"] = float(self._now())
        stats["wall_s"] = float(time.perf_counter() - wall0)
        return HandRun(result, stats, code)

    def _now(self) -> float:
        return self.context.get_time()

    def _start(self) -> None:
        self.simulator.Initialize()
        self._warm_up()

    def _result(self, **fields) -> Result:
        result = result_from_logs(self.pd, self.context, self.s, self.init, **fields)
        if self.damping:  # the hand's own damping: what it applied is command - k_v q̇
            result.torque = result.torque - self.damping * result.finger_state[:, NUM_JOINTS:]
        return result

    def _warm_up(self) -> None:
        """Evaluates the plant's outputs and derivatives once before the loop (compiled
        kernels compile on their first call: seconds that must not fall into a period)."""
        c, h = self.context, self.pd.ports
        for port in (h.finger_state, h.object_state, h.contacts):
            port.Eval(port.get_system().GetMyContextFromRoot(c))
        if c.num_continuous_states():
            self.pd.diagram.EvalTimeDerivatives(c)

    def _trip(self, lcm, stats: dict) -> None:
        """The watchdog: zero torque, latched, announced in one more status."""
        t = self._now()
        self.tripped_at = t
        self.apply(np.zeros(NUM_JOINTS))
        self.publish(lcm, t)
        stats["watchdog"] = (f"watchdog: no command on {COMMAND_CHANNEL} for "
                             f"{self.timing.timeout:g} s (wall) at t = {t:.4f} s; torque set to "
                             "zero")
        stats["watchdog_t"] = t

    def _no_controller(self) -> None:
        if self.monitor.stop.signum is None:
            raise HardwareError(f"no command on {COMMAND_CHANNEL} within {self.timing.wait:g} "
                                "s: is the controller running on the same --lcm URL?",
                                EXIT_RUN_FAILED)

    def _lockstep(self, lcm, n: int, stats: dict) -> None:
        """Period k: advance to t_k + δ with the previous command (the plant's step and the
        status sample at t_k happen first, as in one diagram), publish the sample of t_k, apply
        its answer from t_k + δ."""
        T, delay = self.timing.period, self.timing.compute_delay
        latency = []
        start_q = self.sampled()[:NUM_JOINTS]  # the sampler's reading at initialisation
        for k in range(n):
            t = k * T
            if not self.advance(t + delay):
                return
            sent = time.perf_counter()
            self.publish(lcm, t, self.sampled(), start_q if k == 0 else None)
            reply = self._await(lcm, t, self.timing.wait if k == 0 else self.timing.timeout)
            if reply is None:
                if k == 0:
                    self._no_controller()
                elif self.monitor.stop.signum is None:
                    self._trip(lcm, stats)
                return
            if k > 0:
                latency.append(reply[0] - sent)
            self.apply(reply[1])
            stats["periods"] = k + 1
        self.advance(n * T)
        stats["round_trip_ms"] = percentiles(latency, 1e3)

    def _realtime(self, lcm, n: int, first, stats: dict) -> None:
        T = self.timing.period
        self.apply(first[1])
        start = time.perf_counter()  # wall time of t = 0
        published = {0: start}
        last_command = last_publish = start
        latency, intervals, misses, late, overruns = [], [], 0, 0, 0
        answered = {0}
        behind = 0
        for k in range(n):
            began = time.perf_counter()
            if not self.advance((k + 1) * T):
                return
            stats["periods"] = k + 1
            now = time.perf_counter()
            scheduled = start + (k + 1) * T
            if now - began > T:
                overruns += 1  # the plant's step took longer than the period itself
            if now > scheduled:
                behind += 1  # the schedule has slipped (after overruns, until it catches up)
            due = max(scheduled, now)
            # Commands until the period's boundary: its wall time, or now if the plant is late.
            latest = None
            while True:
                lcm.HandleSubscriptions(0)
                for w, utime, tau in self._commands():
                    last_command = w
                    k_of = int(round(utime * 1e-6 / T))
                    if k_of in published and k_of not in answered:
                        answered.add(k_of)
                        latency.append(w - published[k_of])
                        if k_of < k:
                            late += 1
                    if latest is None or utime >= latest[0]:
                        latest = (utime, tau)
                now = time.perf_counter()
                if now >= due:
                    break
                time.sleep(min(due - now, 2e-4))
            if k not in answered:
                misses += 1
            if self.tripped_at is None:
                if latest is not None:
                    self.apply(latest[1])
                elif now - last_command > self.timing.timeout:
                    self._trip(lcm, stats)
            if k + 1 < n:
                self.publish(lcm, (k + 1) * T)
                now = time.perf_counter()
                published[k + 1] = now
                intervals.append(now - last_publish)
                last_publish = now
        stats.update({
            "deadline_misses": misses, "late_commands": late, "plant_overruns": overruns,
            "deadline_met_fraction": 1.0 - misses / max(n, 1),
            "realtime_fraction": 1.0 - overruns / max(n, 1), "periods_behind": behind,
            "latency_ms": percentiles(latency, 1e3),
            "publish_interval_ms": percentiles(intervals, 1e3),
            "jitter_ms": percentiles(np.abs(np.asarray(intervals) - T), 1e3)})


class KernelStandIn(StandIn):
    """The hand on the rolling model's compiled kernels (hardware.kernel_plant): a period's
    cost is fixed and ~20x below the diagram's, so the hand keeps a 1 kHz real-time period."""

    plant_kind = "kernels"

    def __init__(self, scenario: Scenario, timing: Timing, progress: bool = False,
                 damping: str | None = None):
        from .kernel_plant import KernelPlant

        self.s, self.timing = scenario, timing.check()
        damping = check_damping(scenario, damping)
        self.damping = self.s.controller.k_v if damping == "hand" else 0.0
        self.plant = KernelPlant(scenario, timing.period, self.damping)
        self.init = self.plant.init
        self.monitor = _Status()
        self._link()

    def state(self) -> np.ndarray:
        return self.plant.state()

    def apply(self, u: np.ndarray) -> None:
        self.u = np.array(u, float)
        self.plant.apply(self.u)

    def advance(self, t: float) -> bool:
        ended = self.plant.advance_to(t)
        m = self.monitor
        if ended is not None and m.status == "ok":
            m.status, m.status_time, m.message = ended
        return m.status == "ok" and m.stop.signum is None

    def sampled(self) -> np.ndarray:
        return self.plant.boundary_state.copy()

    def _now(self) -> float:
        return self.plant.time

    def _start(self) -> None:
        self.plant.warm_up()

    def _result(self, **fields) -> Result:
        t, rows = self.plant.logs()
        return Result(scenario=self.s, t=t, **rows,
                      initial_forces=[float(f) for f in self.init.forces], **fields)


class _Status:
    """The run's status and signal flag where no Drake monitor runs (KernelStandIn)."""

    def __init__(self):
        self.status, self.status_time, self.message = "ok", None, ""
        self.stop = StopRequest()


def hand_class(s: Scenario) -> type[StandIn]:
    """KernelStandIn where the scenario's backend runs on compiled kernels outside Drake
    (Backend.compiled_kernels: the rolling model under integration_scheme lsoda), else the
    diagram's StandIn."""
    return KernelStandIn if make_backend(s).compiled_kernels() else StandIn


def run_hand(s: Scenario, url: str, timing: Timing, progress: bool = False,
             damping: str | None = None) -> HandRun:
    """Builds the hand for `s` and runs it on LCM at `url` (checked first)."""
    from .interface import open_lcm

    lcm = open_lcm(url) if isinstance(url, str) else url  # or an open DrakeLcm
    return hand_class(s)(s, timing, progress, damping).run(lcm)
