"""The package's imports flow one way, and importing a module leaves matplotlib alone.

Every `import` and `from ... import` of a drake_pinch module counts as an edge, wherever it
stands: a function-local import only defers a circle to run time, it is still one in the design.
Data flows one way (docs/design.md): the scenario → the model → the plants and the simulation →
the reports → the figures → the runners → the CLI. `LAYERS` names each module's layer; a module
imports only from its own layer or those before it, and no layer holds a circle.
"""

import ast
import subprocess
import sys
from pathlib import Path

import drake_pinch

PACKAGE = Path(drake_pinch.__file__).parent


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _resolve(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    base = base if is_package else base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def import_graph() -> dict[str, set[str]]:
    """{module: the drake_pinch modules it imports}, from every import statement in its AST
    (module level, in functions, under `if`)."""
    modules = _modules()
    graph = {m: set() for m in modules}
    for module, path in modules.items():
        is_package = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(node, module, is_package)
                # `from . import x` may name a submodule x or a name defined in the package.
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                           for a in node.names]
            for t in targets:
                while t and t not in modules:  # `import a.b.c` of a name inside a module
                    t = t.rpartition(".")[0]
                if t and t != module and t.split(".")[0] == "drake_pinch":
                    graph[module].add(t)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Each strongly connected component with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_graph_sees_every_kind_of_import():
    g = import_graph()
    assert "drake_pinch.backends" in g["drake_pinch.metrics"]  # from .backends import ...
    assert "drake_pinch.backends" in g["drake_pinch.backends.rolling"]  # from . import ...
    assert "drake_pinch.profiles" in g["drake_pinch.backends.rolling_model"]  # from ..profiles
    assert "drake_pinch.sim" in g["drake_pinch.cli"]  # inside a function
    assert "drake_pinch.figures.section6" in g["drake_pinch.reproduce.section6"]
    # And the search finds a circle when there is one.
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_circle():
    g = import_graph()
    assert not _cycles(g), _cycles(g)
    # The two circles this design removed: Result computes no summary, figures load nothing.
    assert "drake_pinch.metrics" not in g["drake_pinch.result"]
    assert not [(a, b) for a in g if a.startswith("drake_pinch.figures.") for b in g[a]
                if b.startswith("drake_pinch.reproduce")]


#: The layers, first to last (a module's layer: the longest matching prefix; every module has one).
LAYERS = {
    # the scenario: its schema, typed loading, the setter, the checks, the plant registry
    "scenario": ("text", "jit", "fingers", "fingers.chain", "profiles", "schema", "fields",
                 "typed_yaml", "validation", "scenario", "backends", "backends.hydroelastic_config",
                 "backends.rolling_config", "backends.prototype_config"),
    # the model: the fingers' kinematics, γ_s, the controller, the digital loop, starts, model
    # files, Result, and the rules over samples
    "model": ("fingers.kinematics", "drive", "progress", "cli_options", "gamma", "models",
              "initial", "controller", "digital", "result", "settle", "sweep.task"),
    # the plants and the simulation (the diagram, its harnesses, Meshcat)
    "plants": ("backends.", "sim", "visualize"),
    # the reports on a Result
    "reports": ("metrics", "hold"),
    # figures of results
    "figures": ("figures",),
    # what runs scenarios: sweeps and their studies, the reproductions, the live view, the hand
    "runners": ("sweep", "studies", "reproduce", "view", "hardware"),
    # the command line and the package's front door
    "cli": ("cli", "drake_pinch"),
}


def layer_of(module: str) -> int:
    name = module.removeprefix("drake_pinch.") if module != "drake_pinch" else module
    best, rank = "", None
    for i, prefixes in enumerate(LAYERS.values()):
        for p in prefixes:
            hit = name == p or name.startswith(p if p.endswith(".") else p + ".")
            if hit and len(p) > len(best):
                best, rank = p, i
    assert rank is not None, f"{module} has no layer in test_imports.LAYERS"
    return rank


def test_imports_flow_one_way():
    g = import_graph()
    names = list(LAYERS)
    back = [f"{a} ({names[layer_of(a)]}) imports {b} ({names[layer_of(b)]})"
            for a in sorted(g) for b in sorted(g[a]) if layer_of(b) > layer_of(a)]
    assert not back, "\n".join(back)
    # the diagram does not depend on the reports (a run's observer is passed in)
    assert layer_of("drake_pinch.sim") < layer_of("drake_pinch.metrics")
    # and the check can fail: a plant importing the reports is a backward edge
    assert layer_of("drake_pinch.metrics") > layer_of("drake_pinch.backends.rolling")


def test_importing_modules_sets_no_matplotlib_backend():
    """Every module imports without pyplot and without matplotlib.use: figures are drawn on
    matplotlib.figure.Figure, and the caller keeps its backend."""
    names = sorted(_modules())
    code = (
        "import sys, matplotlib\n"
        "calls = []\n"
        "matplotlib.use = lambda *a, **k: calls.append(a)\n"
        f"for name in {names!r}:\n"
        "    __import__(name)\n"
        "assert not calls, calls\n"
        "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported'\n"
        "print('ok')\n")
    env = {k: v for k, v in __import__("os").environ.items() if k != "MPLBACKEND"}
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       timeout=300)
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stderr[-3000:]
