"""The package's API (drake_pinch/__init__.py): light to import, every name resolves."""

import subprocess
import sys

import drake_pinch


def test_import_loads_no_pydrake():
    code = ("import sys, drake_pinch; assert 'pydrake' not in sys.modules, 'pydrake loaded'; "
            "print(sorted(m for m in sys.modules if m.startswith('drake_pinch')))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "['drake_pinch']"


def test_every_exported_name_resolves():
    from drake_pinch.backends import Backend
    from drake_pinch.scenario import scenario_variant
    from drake_pinch.sim import simulate

    for name in drake_pinch.__all__:
        assert getattr(drake_pinch, name) is not None, name
    assert drake_pinch.simulate is simulate and drake_pinch.Backend is Backend
    assert drake_pinch.scenario_variant is scenario_variant
    assert "rolling" in drake_pinch.backend_names()
    try:
        drake_pinch.no_such_name  # noqa: B018
    except AttributeError as e:
        assert "no_such_name" in str(e)
    else:
        raise AssertionError("an unknown name resolved")
