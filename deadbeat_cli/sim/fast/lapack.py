"""``np.linalg.solve`` of the kernels' small dense systems (the foot-strike's, a push's), by the LAPACK
routine numba's own calls, without numba's wrapper around it.

numba's ``np.linalg.solve`` calls scipy's ``dgesv`` (``scipy.linalg.cython_lapack``) on a column-major
copy of the matrix and a copy of the right-hand side; compiling the wrapper, its shape checks and
their formatted error messages costs some 5 s of a first run's compile, the solve itself nothing.
:func:`_solve` calls the same routine on the same copies: the same solution bit for bit, and the same
errors (a non-finite input, a singular matrix).

The routine is bound by a symbol name (``llvmlite``'s symbol table, as ``sim.mujoco`` binds
``mj_step``), so the kernels that call it are cached like the others.
"""

from __future__ import annotations

import math

import llvmlite.binding as llvm
import numpy as np
from numba import types
from numba.extending import get_cython_function_address

from ._jit import _jit

llvm.add_symbol("deadbeat_cli_dgesv", get_cython_function_address("scipy.linalg.cython_lapack", "dgesv"))
_I = types.CPointer(types.int32)
_D = types.CPointer(types.float64)
#: ``dgesv(n, nrhs, a, lda, ipiv, b, ldb, info)``, every argument by pointer (LAPACK's 32-bit ints)
_dgesv = types.ExternalFunction("deadbeat_cli_dgesv", types.void(_I, _I, _D, _I, _I, _D, _I, _I))


@_jit
def _solve(A, b):
    """The solution x of ``A x = b`` (``A`` (n, n), ``b`` (n,)), as ``np.linalg.solve``."""
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            if not math.isfinite(A[i, j]):
                raise np.linalg.LinAlgError("Array must not contain infs or NaNs.")
    for i in range(n):
        if not math.isfinite(b[i]):
            raise np.linalg.LinAlgError("Array must not contain infs or NaNs.")
    a = np.empty((n, n))  # A in column-major order
    for i in range(n):
        for j in range(n):
            a[j, i] = A[i, j]
    x = b.copy()
    ipiv = np.empty(n, dtype=np.int32)
    iw = np.empty(5, dtype=np.int32)  # n, nrhs, lda, ldb, info
    iw[0] = n
    iw[1] = 1
    iw[2] = n
    iw[3] = n
    iw[4] = 0
    _dgesv(iw[0:1].ctypes, iw[1:2].ctypes, a.ctypes, iw[2:3].ctypes, ipiv.ctypes, x.ctypes, iw[3:4].ctypes,
           iw[4:5].ctypes)
    # (a and ipiv read after the call: numba frees an array after its last use)
    if iw[4] > 0 or a.shape[0] != n or ipiv.shape[0] != n:
        raise np.linalg.LinAlgError("Matrix is singular to machine precision.")
    return x
