"""The modules that serve every plant name none of them: a plant is its backend file plus a
registry line (drake_pinch.backends)."""

import inspect
import io
import re
import tokenize

import pytest

from drake_pinch import (
    cli,
    cli_options,
    drive,
    fields,
    hold,
    metrics,
    result,
    scenario,
    settle,
    sim,
    typed_yaml,
    validation,
    view,
    visualize,
)
from drake_pinch.backends import backend_names
from drake_pinch.figures import quicklook
from drake_pinch.figures import section6 as figures_section6
from drake_pinch.figures import section7 as figures_section7
from drake_pinch.hardware import standin
from drake_pinch.reproduce import section6 as reproduce_section6
from drake_pinch.reproduce import section7 as reproduce_section7
from drake_pinch.studies import figures as studies_figures


def _pieces(module):
    """(identifiers, code strings, prose) of the module: docstrings and comments are prose."""
    source = inspect.getsource(module)
    names, strings, prose = [], [], []
    previous = tokenize.NEWLINE
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.NAME:
            names.append(tok.string)
        elif tok.type == tokenize.COMMENT:
            prose.append(tok.string)
        elif tok.type == tokenize.STRING:
            # A string that is a statement on its own (after a newline/indent) is a docstring.
            docstring = previous in (tokenize.NEWLINE, tokenize.NL, tokenize.INDENT,
                                     tokenize.DEDENT)
            (prose if docstring else strings).append(tok.string)
        if tok.type not in (tokenize.COMMENT, tokenize.NL):
            previous = tok.type
    return names, strings, prose


MODULES = [sim, cli, cli_options, drive, view, visualize, result, metrics, settle, hold,
           reproduce_section6, reproduce_section7, figures_section6, figures_section7, quicklook,
           studies_figures, standin, scenario, fields, typed_yaml, validation]


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.__name__)
def test_no_backend_name_in_module(module):
    names, strings, prose = _pieces(module)
    for name in backend_names():
        word = re.compile(rf"\b{re.escape(name)}\b", re.IGNORECASE)
        assert not [n for n in names if name in n.lower()], (module.__name__, name)
        assert not [s for s in strings if word.search(s)], (module.__name__, name)
        # Prose may use the words ("rolling soft tips", "hydroelastic meshes") but must not
        # point at the backend ("the rolling backend", "backend 'rolling'").
        backend = re.compile(rf"\b{re.escape(name)}\W+backend|backend\W+{re.escape(name)}\b",
                             re.IGNORECASE)
        assert not [p for p in prose if backend.search(p)], (module.__name__, name)


def test_the_check_catches_a_backend_name():
    import types

    fake = types.ModuleType("fake")
    src = 'def f(s):\n    """Doc."""\n    return s.simulation.backend == "rolling"\n'
    exec(compile(src, "fake", "exec"), fake.__dict__)
    inspect_getsource = inspect.getsource
    try:
        inspect.getsource = lambda m: src
        with pytest.raises(AssertionError):
            test_no_backend_name_in_module(fake)
    finally:
        inspect.getsource = inspect_getsource
