"""drake_pinch: stable pinching with rolling soft tips (Psomopoulou et al., Robotica 2018).

The API a Drake user needs (``import drake_pinch as dp``):

Scenarios (every number a run depends on; drake_pinch.scenario):
    load_scenario(name_or_yaml) -> Scenario      a preset ("paper-parallel", ...) or a file
    scenario_variant(base, {path: value}, **kw)  a validated copy with fields changed, e.g.
                                                 scenario_variant(s, controller__f_d=3.0)
    PAPER_TRANSITION                             the paper's γ_s transition (a Gamma)
    Scenario, ScenarioError

Diagrams and runs (drake_pinch.sim):
    build_diagram(s, meshcat=None, gamma_source=None, fd_source=None, log=True, extend=None)
        -> PinchDiagram (.diagram, .ports, .controller, .loggers, .backend)
    make_simulator(pd, s) -> (Simulator, root context, InitialState), in the initial state
    simulate(s, meshcat=None, html=None, extend=None, gamma_source=None, fd_source=None,
             observer=None) -> Result (time series, status, summary): build_diagram's
        extensions with every check, status, progress and html kept; observer: e.g.
        Settler.for_run(s), the stop once settled
    result_from_logs(pd, root_context, s) -> Result of what the loggers hold
    Result, PinchController, Settler (drake_pinch.metrics)

Plants (drake_pinch.backends): backend_names(), make_backend(s), register_backend(name,
"module:Class"), Backend (the base class of a plant), PlantPorts (the ports a plant exports).

Importing drake_pinch loads no pydrake: each name is imported on first use.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

# name -> module that defines it (imported lazily by __getattr__)
_API = {
    "load_scenario": "scenario",
    "scenario_variant": "scenario",
    "set_field": "scenario",
    "Scenario": "scenario",
    "ScenarioError": "scenario",
    "PAPER_TRANSITION": "gamma",
    "build_diagram": "sim",
    "make_simulator": "sim",
    "simulate": "sim",
    "result_from_logs": "sim",
    "PinchDiagram": "sim",
    "Result": "result",
    "PinchController": "controller",
    "Settler": "metrics",
    "RunObserver": "sim",
    "backend_names": "backends",
    "make_backend": "backends",
    "register_backend": "backends",
    "Backend": "backends",
    "PlantPorts": "backends",
}

__all__ = sorted(_API)


def __getattr__(name: str):
    if name in _API:
        value = getattr(importlib.import_module(f".{_API[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'drake_pinch' has no attribute '{name}'")


def __dir__():
    return sorted(set(globals()) | set(_API))
