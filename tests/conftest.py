"""Shared fixtures. Simulations are cached per session: a Result is reused by every test that
asks for the same case (Python LeafSystems are not garbage-collected in pydrake 1.51, and a 5 s
hydroelastic run costs seconds)."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")

import pytest  # noqa: E402

from drake_pinch.scenario import load_scenario  # noqa: E402
from drake_pinch.sim import simulate  # noqa: E402

_CACHE = {}


def run_case(preset, gamma_deg=None, transition=False, backend="hydroelastic", duration=5.0):
    key = (preset, gamma_deg, transition, backend, duration)
    if key not in _CACHE:
        s = load_scenario(preset)
        g = s.controller.gamma
        if transition:
            g.kind, g.from_deg, g.to_deg, g.t0, g.rate = "transition", 90.0, 0.0, 2.0, 10.0
        elif gamma_deg is not None:
            g.kind, g.gamma_deg = "constant", gamma_deg
        s.simulation.backend = backend
        s.simulation.duration = duration
        s.simulation.progress = False
        _CACHE[key] = simulate(s)
    return _CACHE[key]


@pytest.fixture(scope="session")
def case():
    return run_case
