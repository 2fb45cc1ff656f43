"""drake_pinch.jit: the compiled kernels' disk cache follows every kernel's source."""

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import drake_pinch
from drake_pinch import jit

PACKAGE = Path(drake_pinch.__file__).parent

# The controller's torque kernel (controller.py) at one state, compiled (loaded from the cache
# when one is there) and as Python (calling the chain's compiled forward kinematics of this
# process): equal unless the cache served machine code of an older fingers/chain.py.
PROBE = textwrap.dedent("""
    import json
    import numpy as np
    from drake_pinch.controller import controller_torques
    from drake_pinch.jit import kernel_digest
    x = np.array([0.3, 0.9, 0.6, -0.2, -0.8, -0.5, 0.1, 0.2, 0.3, -0.1, -0.2, -0.3])
    P = np.array([0.0, 0.0, 0.02, 0.0, 0.04, 0.03, 0.02, 0.01])
    compiled, python = np.zeros(6), np.zeros(6)
    controller_torques(x, 0.5, 4.0, P, 0.005, compiled)
    controller_torques.py_func(x, 0.5, 4.0, P, 0.005, python)
    print(json.dumps([kernel_digest(), compiled.tolist(), python.tolist()]))
""")


def _probe(root: Path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = str(root)
    out = subprocess.run([sys.executable, "-c", PROBE], cwd=root, capture_output=True,
                         text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    digest, compiled, python = json.loads(out.stdout.strip().splitlines()[-1])
    return digest, compiled, python


def test_a_kernel_follows_the_module_it_calls(tmp_path):
    """numba's own cache checks only the file of the function it loads: after an edit to
    fingers/chain.py the controller's kernel (controller.py, unchanged) would load the machine code
    compiled against the old chain. Under drake_pinch.jit the edit compiles afresh."""
    root = tmp_path / "tree"
    shutil.copytree(PACKAGE, root / "drake_pinch",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    digest0, compiled0, python0 = _probe(root)
    assert compiled0 == pytest.approx(python0, rel=1e-12, abs=1e-15)
    assert any(abs(v) > 1e-3 for v in compiled0)  # a state where eq. (11) does work
    cached = list((root / "drake_pinch" / "__pycache__").glob(f"kernels-{digest0}/*.nbi"))
    assert cached, "the controller's kernel was not cached in the digest's folder"

    # Lengthen the distal link by half in the chain's forward kinematics (x only): the two tips
    # move by different amounts, so the contact line and eq. (11)'s torques turn.
    chain = root / "drake_pinch" / "fingers" / "chain.py"
    text = chain.read_text()
    old = "px = bx + L1 * c1 + L2 * c2 + L3 * c3\n"
    assert text.count(old) == 1
    chain.write_text(text.replace(old, "px = bx + L1 * c1 + L2 * c2 + 1.5 * L3 * c3\n"))
    digest1, compiled1, python1 = _probe(root)
    assert digest1 != digest0
    assert compiled1 == pytest.approx(python1, rel=1e-12, abs=1e-15)
    assert max(abs(a - b) for a, b in zip(compiled1, compiled0)) > 1e-6  # the edit acts


def test_the_digest_reads_kernel_modules_only(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "a.py").write_text("@njit\ndef f(x):\n    return x\n")
    (pkg / "b.py").write_text("def g(x):\n    return x\n")
    d0 = jit.kernel_digest.__wrapped__(pkg)
    (pkg / "b.py").write_text("def g(x):\n    return 2 * x\n")
    assert jit.kernel_digest.__wrapped__(pkg) == d0  # no kernel there
    (pkg / "a.py").rename(pkg / "sub" / "a.py")
    d1 = jit.kernel_digest.__wrapped__(pkg)
    assert d1 != d0  # a kernel module moved: its old index must not be read
    (pkg / "sub" / "a.py").write_text("@njit\ndef f(x):\n    return -x\n")
    assert jit.kernel_digest.__wrapped__(pkg) != d1
