"""MuJoCo's own ``mj_step`` called from compiled code (:data:`mj_step`, bound by symbol name to the
``libmujoco`` the bindings ship), so a whole step runs without Python per timestep; the controller
the loop runs on it (references and eqs. 6-7 at the state it reads) is ``sim.fast.torque``'s.
"""

from __future__ import annotations

import glob
import os

import llvmlite.binding as llvm
import mujoco
from numba import types

from ..fast.torque import _apply, _measure, computed_torque


def _load_libmujoco() -> str:
    """Make ``libmujoco``'s symbols visible to compiled code (before any kernel is compiled or
    loaded from the cache); returns the library's path."""
    libs = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*"))
                  + glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco*.dylib")))
    if not libs:
        raise ImportError("the mujoco package ships no libmujoco shared library here")
    llvm.load_library_permanently(libs[0])
    return libs[0]


LIBMUJOCO = _load_libmujoco()
#: ``void mj_step(const mjModel* m, mjData* d)``, the pointers as integers (``MjModel._address``)
mj_step = types.ExternalFunction("mj_step", types.void(types.uintp, types.uintp))


__all__ = ["computed_torque", "mj_step", "LIBMUJOCO", "_apply", "_measure"]
