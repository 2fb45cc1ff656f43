"""The package's compiled kernels: numba's ``njit`` with an on-disk cache keyed by every kernel's
source.

numba's own cache checks only the source file of the function it loads: a kernel that calls a
compiled function of another module (the rolling plant's derivative calls the finger chain's,
the controller's torque kernel its forward kinematics) would load its old machine code after that
other module changed, and an index naming a module that has since moved fails to unpickle. Here
every ``@njit`` function of drake_pinch caches under ``__pycache__/kernels-<digest>/`` beside its
file, where the digest is a hash of the source of every drake_pinch module that defines kernels:
any change to any kernel, or a module moved, compiles afresh into a new folder, and an old folder
is never read. With ``NUMBA_CACHE_DIR`` set the folders go under it instead.

Without numba the same functions run as Python (``JIT`` is False).
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
#: The text that marks a module as one that defines compiled kernels.
MARK = "@njit"


@functools.lru_cache(maxsize=1)
def kernel_digest(package: Path = PACKAGE) -> str:
    """A hash of the source of every module of ``package`` that defines kernels (16 hex)."""
    h = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        text = path.read_bytes()
        if MARK.encode() in text or path == Path(__file__).resolve():
            h.update(str(path.relative_to(package)).encode() + b"\0" + text + b"\0")
    return h.hexdigest()[:16]


def kernel_cache_folder(py_file: str, package: Path = PACKAGE) -> Path:
    """The folder the kernels of ``py_file`` cache in."""
    from numba.core import config

    sub = f"kernels-{kernel_digest(package)}"
    folder = Path(py_file).resolve().parent
    if config.CACHE_DIR:
        rel = folder.relative_to(package.parent)
        return Path(config.CACHE_DIR) / "drake_pinch" / sub / rel
    return folder / "__pycache__" / sub


try:  # numba compiles the hot paths; without it the same functions run as plain Python.
    import numba

    JIT = True
except ImportError:  # pragma: no cover - numba is a dependency; this keeps a broken install usable
    numba = None
    JIT = False


def _install_locator() -> bool:
    """Put the package's cache locator first in numba's list; False where numba's cache machinery
    is not the one this was written against (numba then caches as it does by default)."""
    try:
        from numba.core import caching

        # Public names in recent numba (CacheImpl, InTreeCacheLocator), underscored in older ones.
        impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
        in_tree = (getattr(caching, "InTreeCacheLocator", None)
                   or caching._InTreeCacheLocator)
        impl._locator_classes  # noqa: B018 - the list the locator joins
    except (ImportError, AttributeError):  # pragma: no cover - a numba without these internals
        return False

    class KernelCacheLocator(in_tree):
        """numba's in-tree locator for drake_pinch's files, in the digest's folder."""

        def __init__(self, py_func, py_file):
            super().__init__(py_func, py_file)
            self._cache_path = str(kernel_cache_folder(py_file))

        def get_cache_path(self):
            return self._cache_path

        @classmethod
        def from_function(cls, py_func, py_file):
            try:
                Path(py_file).resolve().relative_to(PACKAGE)
            except ValueError:
                return None  # not ours: numba's own locators decide
            return super().from_function(py_func, py_file)

    if not any(c.__name__ == KernelCacheLocator.__name__ for c in impl._locator_classes):
        impl._locator_classes.insert(0, KernelCacheLocator)
    return True


LOCATOR = JIT and _install_locator()


def njit(fn):
    """numba.njit with the package's on-disk cache (the first import after a change compiles,
    later ones load); the function itself without numba."""
    if not JIT:
        return fn
    return numba.njit(cache=True, nogil=True)(fn)


__all__ = ["JIT", "LOCATOR", "kernel_digest", "kernel_cache_folder", "njit"]
