"""The scenario fields the paper's own plant reads (backends/rolling.py): the tip law of
eq. (7), and its cost, whose steps are error-controlled rather than simulation.plant.time_step."""

from __future__ import annotations

from ..validation import positive
from . import BackendConfig

#: This plant's step is error-controlled, not time_step: its stiff joint damping keeps the
#: step below ~1 ms, so duration / 1 ms is a lower bound on its steps.
STEP_BOUND = 1e-3


class RollingConfig(BackendConfig):
    """tips.stiffness (k) and tips.damping (ξ) of f = k Δx² + ξ Δẋ."""

    discrete = False

    @classmethod
    def check(cls, scenario) -> None:
        for name in ("stiffness", "damping"):
            positive(getattr(scenario.tips, name), f"tips.{name}")

    @classmethod
    def plant_steps(cls, scenario) -> tuple[float, str]:
        return (scenario.simulation.duration / STEP_BOUND,
                f"simulation.duration / {STEP_BOUND:g} s (the rolling backend's step)")
