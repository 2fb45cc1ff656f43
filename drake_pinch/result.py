"""A run's time series and metadata, saved as ``result.npz`` + ``summary.json``."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed

from .scenario import Scenario, parse_scenario

STATUSES = ("ok", "grasp_lost", "diverged", "interrupted")


@dataclass
class Result:
    """Time series on a common clock (log_period) and what happened.

    Arrays: t (N,), finger_state (N, 12), object_state (N, 6), torque (N, 6) (the full
    eq. 11), gamma (N,) rad, contacts (N, 14) (backends.CONTACT_FIELDS per tip), energy (N, k)
    (rolling backend only; empty otherwise).
    """

    scenario: Scenario
    t: np.ndarray
    finger_state: np.ndarray
    object_state: np.ndarray
    torque: np.ndarray
    gamma: np.ndarray
    contacts: np.ndarray
    energy: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    status: str = "ok"
    status_time: float | None = None
    status_message: str = ""
    wall_time_s: float = 0.0
    initial_forces: list[float] = field(default_factory=list)
    summary: dict = field(default_factory=dict)
    # Extra logged series of the backend (Backend.add_observers), e.g. the prototype's 3-D
    # ports {name: (N, k) array}; not saved.
    extras: dict = field(default_factory=dict)

    @property
    def backend(self) -> str:
        return self.scenario.simulation.backend

    def save(self, out_dir: str | Path) -> Path:
        """Writes result.npz and summary.json into out_dir (created); returns the folder."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(
            out / "result.npz", t=self.t, finger_state=self.finger_state,
            object_state=self.object_state, torque=self.torque, gamma=self.gamma,
            contacts=self.contacts, energy=self.energy,
            scenario_yaml=np.array(yaml_dump_typed(self.scenario)),
            meta=np.array(json.dumps({
                "status": self.status, "status_time": self.status_time,
                "status_message": self.status_message, "wall_time_s": self.wall_time_s,
                "initial_forces": self.initial_forces})))
        (out / "summary.json").write_text(
            json.dumps(_finite(self.summary), indent=2, allow_nan=False) + "\n")
        return out

    @staticmethod
    def load(out_dir: str | Path) -> Result:
        out = Path(out_dir)
        with np.load(out / "result.npz", allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            scenario = parse_scenario(str(z["scenario_yaml"]), f"{out}/result.npz")
            r = Result(scenario=scenario, t=z["t"], finger_state=z["finger_state"],
                       object_state=z["object_state"], torque=z["torque"], gamma=z["gamma"],
                       contacts=z["contacts"], energy=z["energy"], **meta)
        summary = out / "summary.json"
        if summary.is_file():
            r.summary = json.loads(summary.read_text())
        else:  # recompute what the time series hold
            from .metrics import summarize

            r.summary = _finite(summarize(r))
        return r


def _finite(obj):
    """The summary with NaN/inf as None (JSON null), so strict JSON parsers read it."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj
