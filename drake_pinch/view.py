"""``drake-pinch view``: the pinch in Meshcat at real-time rate, steered from the browser.

The Meshcat page gets two sliders and two buttons:

- ``γ_s (deg)`` (-90...90) and ``f_d (N)`` (0.5...8) feed the controller's gamma_s and f_d inputs
  (and a backend's observers) through :class:`SliderSource` systems; they start at the
  scenario's γ_s(0) and f_d. The scenario's γ_s schedule is not used: the slider is the schedule.
- ``Stop`` ends the view; ``Reset`` puts the fingers and the object back in the scenario's initial
  state (sim.initial_state, solved once) at t = 0, keeping the slider values.

:func:`run_view` is the loop; a test drives it for a bounded time with `max_time` and `on_step`.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import LeafSystem

from .scenario import Scenario

GAMMA_SLIDER = "γ_s (deg)"
FD_SLIDER = "f_d (N)"
STOP_BUTTON = "Stop"
RESET_BUTTON = "Reset"
GAMMA_RANGE_DEG = (-90.0, 90.0)
FD_RANGE_N = (0.5, 8.0)


class SliderSource(LeafSystem):
    """A Meshcat slider's value times `scale`, as the 1-vector output port "value".

    The value is read whenever the port is evaluated (it depends on time, so once per step at
    least): moving the slider takes effect at the next step.
    """

    def __init__(self, meshcat, slider: str, scale: float = 1.0):
        super().__init__()
        self._meshcat, self._slider, self._scale = meshcat, slider, float(scale)
        self.DeclareVectorOutputPort("value", 1, self._calc)
        self.set_name(f"slider[{slider}]")

    def _calc(self, context, output) -> None:
        output.SetAtIndex(0, self._scale * self._meshcat.GetSliderValue(self._slider))


def initial_gamma_deg(s: Scenario) -> float:
    g = s.controller.gamma
    return g.gamma_deg if g.kind == "constant" else g.from_deg


def add_controls(meshcat, s: Scenario) -> None:
    """Adds (or re-adds) the γ_s and f_d sliders and the Stop and Reset buttons."""
    remove_controls(meshcat)
    meshcat.AddSlider(GAMMA_SLIDER, *GAMMA_RANGE_DEG, 1.0,
                      float(np.clip(initial_gamma_deg(s), *GAMMA_RANGE_DEG)))
    meshcat.AddSlider(FD_SLIDER, *FD_RANGE_N, 0.1, float(np.clip(s.controller.f_d, *FD_RANGE_N)))
    meshcat.AddButton(STOP_BUTTON)
    meshcat.AddButton(RESET_BUTTON)


def remove_controls(meshcat) -> None:
    for name in (GAMMA_SLIDER, FD_SLIDER):
        meshcat.DeleteSlider(name, strict=False)
    for name in (STOP_BUTTON, RESET_BUTTON):
        meshcat.DeleteButton(name, strict=False)


@dataclass
class ViewOutcome:
    """How run_view ended.

    Attributes:
        reason: "stopped" (the Stop button), "max_time", "on_step" (the callback asked),
            "interrupted" (Ctrl-C) or "diverged" (only with max_time; otherwise the view waits
            for Reset).
        sim_time: the simulated time at the end, s.
        resets: how many times Reset was applied.
        diagram: the PinchDiagram (drake_pinch.sim) that ran.
        simulator: its Simulator (the context is simulator.get_context()).
    """

    reason: str
    sim_time: float
    resets: int
    diagram: object
    simulator: Simulator


def run_view(scenario: Scenario, meshcat, max_time: float | None = None,
             on_step: Callable | None = None, realtime_rate: float = 1.0,
             chunk: float = 0.05, keep_controls: bool = False, log=sys.stderr) -> ViewOutcome:
    """Builds the diagram with Meshcat and the slider sources, and runs it until stopped.

    Args:
        scenario: a validated Scenario (its backend and time step are used; duration is not).
        meshcat: the Meshcat (see visualize.start_meshcat).
        max_time: stop at this simulated time (s); None runs until Stop or Ctrl-C.
        on_step: called as on_step(pd, context) after every `chunk` of simulated time; a true
            return value ends the view (reason "on_step").
        realtime_rate: the simulator's target real-time rate (0: as fast as possible).
        chunk: simulated seconds between polls of the buttons.
        keep_controls: leave the sliders and buttons in Meshcat when the view ends.
        log: where status lines go (None: nowhere).
    """
    from .sim import StopRequest, _signals_interrupt, build_diagram, make_simulator

    s = scenario

    def say(text: str) -> None:
        if log is not None:
            print(f"drake-pinch view: {text}", file=log, flush=True)

    add_controls(meshcat, s)
    try:
        pd = build_diagram(
            s, meshcat=meshcat, log=False,
            gamma_source=SliderSource(meshcat, GAMMA_SLIDER, np.pi / 180.0),
            fd_source=SliderSource(meshcat, FD_SLIDER))
        simulator, context, init = make_simulator(pd, s, realtime_rate)

        def reset() -> None:
            context.SetTime(0.0)
            pd.backend.set_state(context, init.q, np.zeros(6), init.object_pose, np.zeros(3))
            simulator.Initialize()

        reset()
        say(f"running at {realtime_rate:g}x real time: steer with the '{GAMMA_SLIDER}' and "
            f"'{FD_SLIDER}' sliders (Open Controls); Reset restarts, Stop or Ctrl-C ends")
        stops = meshcat.GetButtonClicks(STOP_BUTTON)
        resets_seen = meshcat.GetButtonClicks(RESET_BUTTON)
        resets, failed, reason = 0, False, None
        # Ctrl-C, SIGTERM and SIGHUP only set `stop` (sim._signals_interrupt), checked between
        # chunks: an interrupt raised inside a LeafSystem callback can come back from AdvanceTo
        # as another error, which the loop takes for a failed simulation and waits on (a second
        # Ctrl-C raises at once).
        stop = StopRequest()
        try:
            with _signals_interrupt(stop):
                while reason is None:
                    if stop.signum is not None:
                        reason = "interrupted"
                        break
                    if meshcat.GetButtonClicks(STOP_BUTTON) > stops:
                        reason = "stopped"
                        break
                    clicks = meshcat.GetButtonClicks(RESET_BUTTON)
                    if clicks > resets_seen:
                        resets_seen = clicks
                        resets += 1
                        failed = False
                        reset()
                        say("reset to the initial state")
                    t = context.get_time()
                    if max_time is not None and t >= max_time - 1e-12:
                        reason = "max_time"
                        break
                    if failed:
                        if max_time is not None:
                            reason = "diverged"
                            break
                        time.sleep(0.05)  # wait for Reset or Stop
                        continue
                    target = t + chunk if max_time is None else min(t + chunk, max_time)
                    try:
                        simulator.AdvanceTo(target)
                        x = pd.ports.finger_state.Eval(
                            pd.ports.finger_state.get_system().GetMyContextFromRoot(context))
                        if not np.all(np.isfinite(x)):
                            raise RuntimeError("the state became NaN/inf")
                    except RuntimeError as e:
                        first = str(e).strip().splitlines()[0] if str(e).strip() else "failed"
                        say(f"the simulation stopped at t = {context.get_time():.3f} s: {first}. "
                            "Press Reset to start again, or Stop.")
                        failed = True
                        continue
                    if on_step is not None and on_step(pd, context):
                        reason = "on_step"
        except KeyboardInterrupt:
            reason = "interrupted"
        return ViewOutcome(reason, context.get_time(), resets, pd, simulator)
    finally:
        if not keep_controls:
            remove_controls(meshcat)


def relative_orientation(x: np.ndarray) -> float:
    """φ2 - φ1 (rad) from a finger_state vector (φ_i = sum of finger i's joint angles)."""
    return float(np.sum(x[3:6]) - np.sum(x[0:3]))


__all__ = ["run_view", "SliderSource", "ViewOutcome", "add_controls", "remove_controls",
           "relative_orientation", "GAMMA_SLIDER", "FD_SLIDER", "STOP_BUTTON", "RESET_BUTTON"]
