"""The decorators of every compiled kernel of the fast simulator, defined once, and the freshness
stamp of their on-disk cache.

numba keys a cached kernel on the stamp of its own source file only, so a kernel that inlines or
calls one of another module (``step`` calls ``phase``, which inlines ``dynamics``...) would keep
its stale machine code after an edit of that module. Here every kernel of this package is keyed on
the stamps of all the package's files: an edit of any of them recompiles them all, as it did when
the simulator was one file. (Without numba's file-backed locators, should a numba release drop
them, the kernels are still cached, per file.)
"""

from __future__ import annotations

import os
from pathlib import Path

from numba import njit
from numba.core import caching

_HERE = Path(__file__).resolve().parent


class _PackageStamp:
    """Mixin for numba's file-backed cache locators: the stamp of the whole package, for its files
    only (other functions fall through to numba's own locators)."""

    def get_source_stamp(self):
        return tuple(sorted((p.name, st.st_mtime, st.st_size)
                            for p in _HERE.glob("*.py") for st in (os.stat(p),)))

    @classmethod
    def from_function(cls, py_func, py_file):
        if Path(py_file).resolve().parent != _HERE:
            return None
        return super().from_function(py_func, py_file)


def _install_package_stamp() -> None:
    """Put a package-stamped variant of each file-backed locator just before it (the same order of
    preference: ``NUMBA_CACHE_DIR``, then ``__pycache__``, then the user-wide cache)."""
    classes = getattr(caching.CacheImpl, "_locator_classes", None)
    base = getattr(caching, "_SourceFileBackedLocatorMixin", None)
    if not isinstance(classes, list) or base is None:
        return
    for i in range(len(classes) - 1, -1, -1):
        cls = classes[i]
        if issubclass(cls, base) and not issubclass(cls, _PackageStamp):
            classes.insert(i, type(f"Package{cls.__name__}", (_PackageStamp, cls), {}))


_install_package_stamp()

#: every kernel: cached, and numpy's float semantics (no ZeroDivisionError checks, which block
#: LLVM's optimisation of the branches in the inner loop)
_jit = njit(cache=True, error_model="numpy")
#: the small kernels of the right-hand side are inlined at numba-IR level (calls of jitted functions
#: with many array arguments cost more than the arithmetic)
_jit_inline = njit(cache=True, error_model="numpy", inline="always")
