"""Builds the pinch diagram and runs it: ``build_diagram(scenario)`` and ``simulate(scenario)``."""

from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus, OutputPort, System, TriggerType
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, TrajectorySource

from .backends import CONTACT_SIZE, Backend, PlantPorts, Sources, make_backend
from .controller import PinchController
from .digital import add_digital_loop, add_driver_damping
from .fingers.kinematics import finger_models
from .gamma import gamma_trajectory
from .initial import InitialState, solve_initial_state
from .result import Result
from .scenario import Scenario

_RESULT_FIELDS = ("finger_state", "object_state", "torque", "gamma", "f_d", "contacts", "energy")
GAP_GRACE_S = 0.02  # a tip may leave its face this long before the grasp counts as lost


@dataclass
class PinchDiagram:
    """What build_diagram built.

    Attributes:
        diagram: the Diagram.
        backend: the plant's Backend (drake_pinch.backends), holding its ports and knowledge.
        controller: the PinchController.
        gamma_source: the default γ_s TrajectorySource, or None when a source was given.
        loggers: {name: VectorLogSink}, the Result fields (those not a field of Result come
            back in Result.extras: an `extend` hook may add its own).
        meshcat, visualization: given Meshcat and what visualize.add_visualization added.
        gamma_port, fd_port: the output ports feeding the controller's gamma_s and f_d.
        sources: the same two as backends.Sources (what the backend's observers, the
            integrator policy and the settle rule read: Sources.gamma_ahead).
        step_hook: what make_simulator installs where the backend logs at step ends
            (backend.logs_at_steps, e.g. integration_scheme "fast"): a _StepHook, else None.
    """

    diagram: object
    backend: Backend
    controller: PinchController
    gamma_source: object
    loggers: dict = field(default_factory=dict)
    meshcat: object = None
    visualization: object = None  # visualize.Visualization when built with a Meshcat
    gamma_port: object = None
    fd_port: object = None
    step_hook: object = None
    sources: Sources | None = None

    @property
    def ports(self) -> PlantPorts:
        return self.backend.ports


def build_diagram(scenario: Scenario, meshcat=None, gamma_source=None, fd_source=None,
                  log: bool = True, extend=None, hand_damping: bool = False) -> PinchDiagram:
    """The fingers, the object, the controller, the γ_s source and loggers.

    Args:
        scenario: a validated Scenario.
        meshcat: a pydrake Meshcat to visualise in (optional).
        gamma_source: a source System (added to the diagram; its output port 0 gives γ_s in
            rad), or a function builder -> output port; default a TrajectorySource of the
            scenario's schedule.
        fd_source: the same for f_d (N); default the scenario's constant f_d.
        log: add VectorLogSink loggers.
        extend: called as extend(builder, pd) just before Build, with the PinchDiagram so far
            (pd.diagram is None then; pd.ports, pd.controller, pd.loggers, pd.gamma_port and
            pd.fd_port are set): add your own systems (a disturbance, a logger, ...) and
            connect them to those ports; a VectorLogSink put in pd.loggers[name] (with log)
            comes back in Result.extras[name]. What it returns is ignored.
        hand_damping: the hand's drivers apply -k_v q̇ on the true joint velocity
            (digital.add_driver_damping; the plant's own where it has implicit damping) and the
            controller feeds torque_without_damping: the twin of `drake-pinch hardware
            --damping hand` (docs/hardware.md).
    """
    s = scenario
    builder = DiagramBuilder()
    backend = make_backend(s)
    ports = backend.add_to(builder)
    controller = builder.AddSystem(PinchController(finger_models(s), s.tips.radius,
                                                   s.controller.k_v))
    controller.set_name("pinch_controller")
    torque = controller.GetOutputPort("torque")
    applied = controller.GetOutputPort("torque_without_damping") \
        if backend.implicit_damping or hand_damping else torque
    measured, applied = add_digital_loop(builder, s, ports.finger_state, applied)
    if hand_damping and not backend.implicit_damping:
        applied = add_driver_damping(builder, ports.finger_state, applied, s.controller.k_v)
    builder.Connect(measured, controller.GetInputPort("finger_state"))
    builder.Connect(applied, ports.torque_input)
    source = None
    gamma_source = _source_port(builder, gamma_source)
    fd_source = _source_port(builder, fd_source)
    if gamma_source is None:
        source = builder.AddSystem(
            TrajectorySource(gamma_trajectory(s.controller.gamma, s.simulation.duration,
                                              ahead=s.simulation.settle.horizon)))
        source.set_name("gamma_s")
        gamma_source = source.get_output_port()
    if fd_source is None:
        fd = builder.AddSystem(ConstantVectorSource([s.controller.f_d]))
        fd.set_name("f_d")
        fd_source = fd.get_output_port()
    builder.Connect(gamma_source, controller.GetInputPort("gamma_s"))
    builder.Connect(fd_source, controller.GetInputPort("f_d"))
    sources = Sources(gamma_s=gamma_source, f_d=fd_source)
    observed = backend.add_observers(builder, sources)
    loggers = {}
    if log:
        period = backend.log_period(s.simulation.log_period)
        # Logged at step ends by the _StepHook (no periodic event capping the step), or every
        # period.
        trigger = ({TriggerType.kForced},) if backend.logs_at_steps else (period,)
        for name, port in (("finger_state", ports.finger_state),
                           ("object_state", ports.object_state),
                           ("torque", torque), ("gamma", gamma_source), ("f_d", fd_source),
                           ("contacts", ports.contacts), *observed.items()):
            loggers[name] = LogVectorOutput(port, builder, *trigger)
    visualization = None
    if meshcat is not None:
        from .visualize import add_visualization

        visualization = add_visualization(builder, ports, s, meshcat)
    pd = PinchDiagram(None, backend, controller, source, loggers, meshcat, visualization,
                      gamma_port=gamma_source, fd_port=fd_source, sources=sources)
    if extend is not None:
        extend(builder, pd)
    pd.diagram = builder.Build()
    pd.diagram.set_name(f"drake_pinch[{s.name}, {backend.name}]")
    return pd


def _source_port(builder: DiagramBuilder, source):
    """An output port of `builder` from a System (added here), a builder -> port function or
    None. (A port of a system outside `builder` cannot be connected.)"""
    if source is None or isinstance(source, OutputPort):
        return source
    if isinstance(source, System):
        return builder.AddSystem(source).get_output_port(0)
    return source(builder)


def initial_state(pd: PinchDiagram, context, s: Scenario) -> InitialState:
    """Solves the initial pose on this diagram's own contact model and sets it in `context`."""
    backend = pd.backend
    init = solve_initial_state(
        s, lambda q, xo: backend.static_normal_forces(context, q, xo),
        backend.nominal_depth(s.initial.force))
    backend.set_state(context, init.q, np.zeros(6), init.object_pose, np.zeros(3))
    return init


def make_simulator(pd: PinchDiagram, s: Scenario, realtime_rate: float = 0.0):
    """A Simulator of the diagram, started in the scenario's initial state, with the backend's
    integrator. Returns (simulator, its context, the InitialState)."""
    simulator = Simulator(pd.diagram)
    context = simulator.get_mutable_context()
    init = initial_state(pd, context, s)
    pd.backend.configure_simulator(simulator)
    pd.step_hook = None
    if pd.backend.logs_at_steps:
        pd.step_hook = _StepHook(pd, pd.backend.log_period(s.simulation.log_period))
        simulator.set_monitor(pd.step_hook)
    simulator.set_target_realtime_rate(realtime_rate)
    return simulator, context, init


def advance_to(simulator, pd: PinchDiagram, t_end: float):
    """simulator.AdvanceTo(t_end), switching the integrator where the backend asks
    (backend.scheme_switch: integration_scheme "fast"; otherwise exactly AdvanceTo). Returns at
    t_end or when the monitor stopped the run; a run logged at step ends gets its last sample
    at the time it ended. Returns the last SimulatorStatus."""
    hook = pd.step_hook
    while True:
        status = simulator.AdvanceTo(t_end)
        if hook is None or not hook.switch_pending:
            break
        hook.switch_pending = False
        hook.switch.apply(simulator)
    if hook is not None:
        hook.log(simulator.get_context(), final=True)
    return status


def run_counts(simulator, pd: PinchDiagram) -> tuple[int, int]:
    """(derivative evaluations, steps) of the run so far, over every integrator it used."""
    hook = pd.step_hook
    if hook is not None and hook.switch is not None:
        return hook.switch.counts(simulator)
    it = simulator.get_integrator()
    return it.get_num_derivative_evaluations(), it.get_num_steps_taken()


#: Largest simulated time between two checks of the state and the contacts (s), whatever the
#: log period: the monitor checks at the first simulator step at or after each multiple (a
#: discrete plant's step, 4 ms by default, is coarser: it checks every step; so is the implicit
#: step of integration_scheme "fast" once the grasp is slow, up to 0.1 s: the backend's
#: scheme_switch must keep a grasp from being lost between two checks, docs/scenarios.md).
CHECK_PERIOD = 1e-3


class _StepHook:
    """The per-step work of a run logged at step ends (backend.logs_at_steps): publishes the
    loggers at the first step end at or after each multiple of the log period (one sample per
    period, within one step after its multiple, where steps are shorter than the period; one
    per step where they are longer), and asks for the backend's integrator switches
    (backend.scheme_switch) at checks at least CHECK_PERIOD apart: ``switch_pending`` then
    ends AdvanceTo (advance_to applies the switch and goes on). It is the simulator's monitor
    as make_simulator leaves it; simulate's _Monitor calls it."""

    def __init__(self, pd: PinchDiagram, period: float):
        self.loggers = list(pd.loggers.values())
        self.period = period
        self.next_log, self.last_log = 0.0, -math.inf
        self.switch = pd.backend.scheme_switch
        self.switch_pending = False
        self.next_check = 0.0

    def log(self, root_context, final: bool = False) -> None:
        t = root_context.get_time()
        if t <= self.last_log or (t < self.next_log and not final):
            return
        for logger in self.loggers:
            logger.ForcedPublish(logger.GetMyContextFromRoot(root_context))
        self.last_log = t
        self.next_log = (math.floor(t / self.period + 1e-9) + 1) * self.period

    def switch_due(self, root_context, t: float) -> bool:
        """True (and switch_pending set) when the backend asks for an integrator switch."""
        if self.switch is not None and not self.switch_pending and \
                self.switch.due(root_context, t):
            self.switch_pending = True
        return self.switch_pending

    def __call__(self, root_context):
        self.log(root_context)
        t = root_context.get_time()
        if t >= self.next_check:
            self.next_check = t + CHECK_PERIOD * (1 - 1e-6)
            if self.switch_due(root_context, t):
                return EventStatus.ReachedTermination(None, "integrator switch")
        return EventStatus.Succeeded()


class RunObserver(Protocol):
    """What simulate's `observer` is: something that watches a run at times of its choosing
    and may end it (status stays "ok"). metrics.Settler, the stop once settled, is one.

    The run asks ``due(t)`` at each of its checks (at least every CHECK_PERIOD of simulated
    time; True counts as a sample taken) and, where it is, offers ``offer(samples,
    gamma_ahead)`` a Result of those samples alone (the diagram: one at a time, read from its
    ports by current_sample; a backend's own harness may offer a batch) with γ_s's look-ahead
    at each (N,; None: samples.gamma_ahead, that of a single sample); ``offer`` returns the
    index of the sample at which the run ends, or -1. The run then ends there with
    ``message`` as its status message.
    """

    message: str

    def due(self, t: float) -> bool: ...

    def offer(self, samples: Result, gamma_ahead=None) -> int: ...


def current_sample(pd: PinchDiagram, root_context) -> Result:
    """The diagram's current sample as a one-sample Result (what a RunObserver is offered):
    the plant's ports, γ_s and f_d from the controller's sources and γ_s's look-ahead over
    simulation.settle.horizon (Sources.gamma_ahead); the torque is left zero."""
    def read(port):
        return np.array(port.Eval(port.get_system().GetMyContextFromRoot(root_context)),
                        float)[None, :]

    h, s = pd.ports, pd.backend.scenario
    return Result(s, t=np.array([root_context.get_time()]), finger_state=read(h.finger_state),
                  object_state=read(h.object_state), torque=np.zeros((1, 6)),
                  gamma=read(pd.gamma_port)[:, 0], contacts=read(h.contacts),
                  f_d=read(pd.fd_port)[:, 0],
                  gamma_ahead=pd.sources.gamma_ahead(root_context, s.simulation.settle.horizon))


class _Monitor:
    """Stops a run on NaN or on a lost contact, and reports progress.

    Called after every simulator step (a discrete plant's step, an integrator's step, a log
    time); the checks run at least every CHECK_PERIOD of simulated time, independent of
    simulation.log_period, and a loss is reported at the first check that saw the gap.
    """

    observer = None  # a RunObserver (simulate's), e.g. the stop once settled
    _bar = None  # the progress bar, made at the first print

    def __init__(self, pd: PinchDiagram, s: Scenario, progress: bool):
        self.pd, self.s, self.progress = pd, s, progress
        self.status, self.status_time, self.message = "ok", None, ""
        self.gap_since = None
        self.t_wall0 = time.perf_counter()
        self.last_print = -1.0
        self.next_check = 0.0
        self.stop = StopRequest()  # set by _signals_interrupt's handler
        h = pd.ports
        # The cheapest port that tells whether each tip touches: the backend's "gaps" (Δx per
        # tip) where it has one, else Δx of the full contact sample.
        if h.gaps is not None:
            self._gap_port, self._dx = h.gaps, [0, 1]
        else:
            self._gap_port, self._dx = h.contacts, [CONTACT_SIZE * i + 6 for i in range(2)]

    def __call__(self, root_context):
        hook = self.pd.step_hook
        if hook is not None:
            hook.log(root_context)
        t = root_context.get_time()
        if self.stop.signum is not None:  # SIGTERM/SIGHUP/Ctrl-C seen (_signals_interrupt)
            return EventStatus.ReachedTermination(None, "interrupted")
        if t < self.next_check:
            return EventStatus.Succeeded()
        # (less a hair: a check lands on the log times of a log period <= CHECK_PERIOD, where
        # the loggers have just evaluated the contacts and the check reads them from the cache)
        self.next_check = t + CHECK_PERIOD * (1 - 1e-6)
        stop = self._check_state(root_context, t) or self._check_contacts(root_context, t)
        if stop:
            return stop
        # The run's observer (e.g. the stop once settled, drake_pinch.settle; status stays ok).
        observer = self.observer
        if observer is not None and observer.due(t) and \
                observer.offer(current_sample(self.pd, root_context)) >= 0:
            self.message = observer.message
            return EventStatus.ReachedTermination(None, self.message)
        if hook is not None and hook.switch_due(root_context, t):
            return EventStatus.ReachedTermination(None, "integrator switch")  # advance_to
        if self.progress:
            wall = time.perf_counter() - self.t_wall0
            if wall - self.last_print >= 0.5:
                self.last_print = wall
                with contextlib.suppress(OSError):  # stderr gone (a closed terminal)
                    self._print(t, wall)
        return EventStatus.Succeeded()

    @staticmethod
    def _eval(port, root_context):
        return port.Eval(port.get_system().GetMyContextFromRoot(root_context))

    def _check_state(self, root_context, t):
        """ReachedTermination when the state holds NaN/inf, else None."""
        h = self.pd.ports
        x, xo = self._eval(h.finger_state, root_context), self._eval(h.object_state, root_context)
        if np.all(np.isfinite(x)) and np.all(np.isfinite(xo)):
            return None
        self.status, self.status_time = "diverged", t
        self.message = f"the state became NaN/inf at t = {t:.4f} s"
        return EventStatus.ReachedTermination(None, self.message)

    def _check_contacts(self, root_context, t):
        """ReachedTermination when a tip has been off its face (Δx < 0) for GAP_GRACE_S."""
        dx = self._eval(self._gap_port, root_context)
        gaps = [dx[k] < 0 for k in self._dx]
        if not any(gaps):
            self.gap_since = None
            return None
        self.gap_since = t if self.gap_since is None else self.gap_since
        if t - self.gap_since < GAP_GRACE_S:
            return None
        which = " and ".join(f"tip {i + 1}" for i in range(2) if gaps[i])
        self.status, self.status_time = "grasp_lost", self.gap_since
        self.message = f"{which} lost contact with the object at t = {self.gap_since:.4f} s"
        return EventStatus.ReachedTermination(None, self.message)

    def _print(self, t, wall, end=""):
        from .progress import Progress  # tqdm; no carriage returns off a terminal

        if self._bar is None:
            self._bar = Progress(self.s.simulation.duration, "  ", "s simulated")
        self._bar.update_to(t, f"{t / wall if wall > 0 else 0.0:.2f}x real time")
        if end:
            self._bar.close()


class Terminated(KeyboardInterrupt):
    """A second SIGTERM or SIGHUP during simulate (the first one ends the run at the next
    step, see _signals_interrupt): raised at once, ends the run as Ctrl-C does."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


#: The signals that end a run as Ctrl-C does.
STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n))


#: False in a process whose signals belong to its parent: a sweep's pool worker, which the
#: parent stops with SIGTERM (drake_pinch.sweep sets it in the worker's initializer).
END_RUN_ON_SIGNALS = True


class StopRequest:
    """The first stop signal of a run (its number, None before): the run's monitor ends
    AdvanceTo at the next step when it is set."""

    signum: int | None = None


@contextmanager
def _signals_interrupt(stop: StopRequest):
    """While inside: SIGTERM, SIGHUP and Ctrl-C (SIGINT) set `stop`, and the run's monitor ends
    the run at its next step (status interrupted: the data is kept); the previous handlers
    come back afterwards. A second signal of the same kind raises at once (Terminated or
    KeyboardInterrupt), for a run that does not reach its next step.

    The handler only records the signal because an exception raised by a Python signal handler
    lands in whatever Python code runs then, which in a simulation is mostly a LeafSystem
    callback called from C++: pybind11 can take it there for a failed argument conversion and
    raise a TypeError instead (seen once in tests/test_atomic.py as a TypeError from
    SetFromVector), which is no longer an interruption.

    Only in the main thread (Python runs handlers there only), for a signal whose handler is
    still the default one (an ignored SIGHUP, as under nohup, stays ignored; a caller's own
    handler stays), and where END_RUN_ON_SIGNALS is true.
    """
    if not END_RUN_ON_SIGNALS or threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        if stop.signum != signum:
            stop.signum = stop.signum or signum
            return
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        raise Terminated(signum)

    defaults = {sig: signal.SIG_DFL for sig in STOP_SIGNALS}
    defaults[signal.SIGINT] = signal.default_int_handler
    previous = {sig: signal.signal(sig, handler) for sig, default in defaults.items()
                if signal.getsignal(sig) is default}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def _interrupted_by(signum: int | None) -> str:
    return "by the user" if signum in (None, signal.SIGINT) else \
        f"by {signal.Signals(signum).name}"


def simulate(scenario: Scenario, meshcat=None, progress: bool | None = None,
             realtime_rate: float = 0.0, html=None, stats: dict | None = None,
             hand_damping: bool = False, extend=None, gamma_source=None, fd_source=None,
             observer: RunObserver | None = None) -> Result:
    """Runs the scenario and returns its Result (metrics.summarize(result) reports on it).

    The scenario's backend says what runs it (Backend.runner): the Drake diagram
    (run_diagram) unless the backend has a harness of its own for the scenario (a compiled
    right-hand side under an ODE solver: drake_pinch.backends.lsoda). Either way the Result,
    its statuses and the arguments below mean the same.

    A run that loses a contact or diverges stops early with that status; everything logged up
    to then is kept. So does Ctrl-C, SIGTERM or SIGHUP during the run (status interrupted;
    _signals_interrupt says where). Bad scenarios raise ScenarioError before anything runs.

    Args:
        html: a path: record the run in Meshcat (a localhost one is started when `meshcat` is
            None) and write it there as a standalone HTML page that plays from disk.
        stats: a dict to fill with the integrator's work: "derivatives", "steps" and
            "switches" ((t, scheme taken, derivatives until then) of integration_scheme "fast";
            empty otherwise).
        hand_damping: build_diagram's (the one-diagram twin of a hand that damps).
        extend, gamma_source, fd_source: build_diagram's: your own systems in the diagram and
            your own γ_s (rad) / f_d (N) sources (a System, added to this run's diagram, so a
            new one per run, or a function builder -> output port). The run keeps every check
            (a lost grasp, NaN), its status, progress, html and the Result (γ_s and f_d as
            your sources gave them; loggers `extend` puts in pd.loggers come back in
            Result.extras), and the settle rule, the integrator policy and the report read
            your sources.
        observer: a RunObserver that may end the run (status ok, its message), e.g. the stop
            once settled of simulation.settle: ``observer=metrics.Settler.for_run(scenario)``
            (None when the scenario's simulation.settle is off; the CLI's run, reproduce and
            sweep pass it). Without one the run goes to simulation.duration.

    A run with hand_damping, extend or a source of its own is always the diagram's (a
    backend's own harness hosts none of them; for extend and sources it says so in one line
    on stderr).
    """
    custom = extend is not None or gamma_source is not None or fd_source is not None
    run = None if hand_damping else make_backend(scenario).runner(
        meshcat=meshcat, html=html, realtime_rate=realtime_rate, extended=custom)
    if run is None:
        return run_diagram(scenario, meshcat=meshcat, progress=progress,
                           realtime_rate=realtime_rate, html=html, stats=stats,
                           hand_damping=hand_damping, extend=extend, gamma_source=gamma_source,
                           fd_source=fd_source, observer=observer)
    return run(scenario, meshcat=meshcat, progress=progress, realtime_rate=realtime_rate,
               html=html, stats=stats, observer=observer)


def run_diagram(scenario: Scenario, meshcat=None, progress: bool | None = None,
                realtime_rate: float = 0.0, html=None, stats: dict | None = None,
                hand_damping: bool = False, extend=None, gamma_source=None, fd_source=None,
                observer: RunObserver | None = None) -> Result:
    """simulate's runner for the Drake diagram (build_diagram, make_simulator, the monitor)."""
    s = scenario
    progress = s.simulation.progress if progress is None else progress
    if html is not None and meshcat is None:
        from .visualize import start_meshcat

        meshcat = start_meshcat()
    pd = build_diagram(s, meshcat=meshcat, gamma_source=gamma_source, fd_source=fd_source,
                       extend=extend, hand_damping=hand_damping)
    simulator, context, init = make_simulator(pd, s, realtime_rate)
    monitor = _Monitor(pd, s, progress)
    monitor.observer = observer
    simulator.set_monitor(monitor)
    if html is not None:
        pd.visualization.start_recording()
    simulator.Initialize()
    t0 = time.perf_counter()
    try:
        with _signals_interrupt(monitor.stop):
            advance_to(simulator, pd, s.simulation.duration)
            if monitor.stop.signum is not None:  # the monitor ended the run on the signal
                raise KeyboardInterrupt
    except KeyboardInterrupt as e:
        signum = e.signum if isinstance(e, Terminated) else monitor.stop.signum
        monitor.status, monitor.status_time = "interrupted", context.get_time()
        monitor.message = f"interrupted {_interrupted_by(signum)} at t = {context.get_time():.4f} s"
    except RuntimeError as e:
        if monitor.status == "ok":
            monitor.status, monitor.status_time = "diverged", context.get_time()
            first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            monitor.message = f"the simulation failed at t = {context.get_time():.4f} s: {first}"
    wall = time.perf_counter() - t0
    if pd.step_hook is not None:  # the last sample of a run stopped by an exception
        pd.step_hook.log(context, final=True)
    if stats is not None:
        stats["derivatives"], stats["steps"] = run_counts(simulator, pd)
        switch = pd.backend.scheme_switch
        stats["switches"] = list(switch.switches) if switch is not None else []
    if progress:
        # a closed terminal (SIGHUP) makes stderr fail: the run's data still comes back
        with contextlib.suppress(OSError):
            monitor._print(context.get_time(), wall, end="\n")
    if html is not None:
        pd.visualization.write_html(html)
    result = result_from_logs(pd, context, s, init, status=monitor.status,
                              status_time=monitor.status_time, status_message=monitor.message,
                              wall_time_s=wall)
    return result


def result_from_logs(pd: PinchDiagram, context, scenario: Scenario,
                     init: InitialState | None = None, **fields) -> Result:
    """A Result of what pd's loggers hold in the root `context` (built with log=True).

    Args:
        init: the InitialState (its forces become Result.initial_forces).
        **fields: more Result fields (status, status_time, status_message, wall_time_s).
    """
    logs = {k: v.FindLog(context) for k, v in pd.loggers.items()}
    n = min(log.num_samples() for log in logs.values())
    t = logs["finger_state"].sample_times()[:n]
    data = {k: log.data()[:, :n].T for k, log in logs.items()}
    ahead = pd.sources.gamma_ahead(context, scenario.simulation.settle.horizon,
                                   t=float(t[-1]) if n else 0.0)
    return Result(
        scenario=scenario, t=t, finger_state=data["finger_state"],
        object_state=data["object_state"], torque=data["torque"], gamma=data["gamma"][:, 0],
        f_d=data["f_d"][:, 0], gamma_ahead=ahead,
        contacts=data["contacts"], energy=data.get("energy", np.zeros((0, 0))),
        initial_forces=[] if init is None else [float(f) for f in init.forces],
        extras={k: v for k, v in data.items() if k not in _RESULT_FIELDS}, **fields)
