"""The decorators of every compiled kernel of the fast simulator, defined once, and the freshness
stamp of their on-disk cache.

numba keys a cached kernel on the stamp of its own source file only, so a kernel that inlines or
calls one of another module (``step`` calls ``phase``, which inlines ``dynamics``...; MuJoCo's
``loop.step_kernel`` inlines ``hardware.sense``) would keep its stale machine code after an edit of
that module. Here every kernel of this package and of ``sim/mujoco`` is keyed on the stamps of all
their files: an edit of any of them recompiles them all, as it did when the simulator was one
file. (Without numba's file-backed locators, should a numba release drop
them, the kernels are still cached, per file.)

Compile time (a fresh clone's first run compiles every kernel; ``bench/compile.py`` measures it):
numba compiles each kernel with the code of all it calls linked in, optimised and emitted again,
and inlines ``_jit_inline`` kernels at numba-IR level, re-typing and copying their IR at every call
site and once more per level of nesting. Hence the shape of the package: one compiled driver for
every kind of batch (``batch._steps``), the step's thin wrappers inlined into it, IR inlining only in
the hot loops (the integrator's stages, the phase loop's event checks) and compiled-once calls for
the evaluations once a phase or an event (``dynamics._eval``, ``tracking._controlled_at``, ...),
one specialisation per kernel (no read-only arrays or literal constants as arguments), LAPACK
without numba's ``np.linalg`` wrapper (``lapack``), and the garbage collector off while
numba compiles (:class:`_CollectorOff`).
"""

from __future__ import annotations

import gc
import os
from pathlib import Path

from numba import njit
from numba.core import caching

try:
    from numba.core import event
except ImportError:  # pragma: no cover (numba's event API, since 0.53)
    event = None

_HERE = Path(__file__).resolve().parent
#: the packages whose kernels share the stamp: this one and the MuJoCo loop's, which inlines and
#: calls this one's kernels (``sim/mujoco``: the controller, the hardware layer, the loop)
_STAMPED = (_HERE, _HERE.parent / "mujoco")


class _PackageStamp:
    """Mixin for numba's file-backed cache locators: the stamp of the compiled packages'
    (:data:`_STAMPED`) files together, for their kernels only (other functions fall through to
    numba's own locators)."""

    def get_source_stamp(self):
        return tuple(sorted((f"{d.name}/{p.name}", st.st_mtime, st.st_size)
                            for d in _STAMPED for p in d.glob("*.py") for st in (os.stat(p),)))

    @classmethod
    def from_function(cls, py_func, py_file):
        if Path(py_file).resolve().parent not in _STAMPED:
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


class _CollectorOff(event.Listener if event is not None else object):
    """While numba compiles, Python's garbage collector is off; it is back on when the outermost
    compile ends.

    numba's IR inlining deep-copies the inlined functions' IR (millions of short-lived objects), and
    at the default thresholds the collector keeps traversing them, and every live object of a
    process with the pipeline's modules loaded, in about twenty full collections: some 6 s of a
    first run's compile. Measured on a first ``deadbeat gait`` (three pairs, whole processes): 22.2 s
    with the older generations visited 10x less often, 20.8 s with the collector off, for about
    90 MB more memory at the peak (the cycles numba leaves are collected once it is back on)."""

    def __init__(self) -> None:
        self.depth = 0
        self.was_enabled = True

    def on_start(self, _event: object) -> None:
        if self.depth == 0:
            self.was_enabled = gc.isenabled()
            gc.disable()
        self.depth += 1

    def on_end(self, _event: object) -> None:
        self.depth -= 1
        if self.depth == 0 and self.was_enabled:
            gc.enable()


if event is not None:  # (without numba's event API the collector keeps its pace)
    event.register("numba:compile", _CollectorOff())

#: every kernel: cached, and numpy's float semantics (no ZeroDivisionError checks, which block
#: LLVM's optimisation of the branches in the inner loop)
_jit = njit(cache=True, error_model="numpy")
#: inlined at numba-IR level into every caller: the small kernels of the right-hand side in the hot
#: loops (calls of jitted functions with many array arguments cost more than the arithmetic; LLVM's
#: inlining of them leaves a few percent of the step's time in reference counting) and the step's
#: thin wrappers (each compiled kernel would optimise and emit the whole step again)
_jit_inline = njit(cache=True, error_model="numpy", inline="always")
#: compiled once and inlined by LLVM into every caller: the re-planned reference of sections
#: (``tracking._replanned``), a branch of the right-hand side the steps without sections never take
_jit_force = njit(cache=True, error_model="numpy", forceinline=True)
