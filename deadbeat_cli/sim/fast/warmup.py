"""A first run's compile on two cores: a helper process compiles the compiled simulator's kernels
into numba's on-disk cache from one end while the command compiles them from the other.

numba compiles a kernel on its first call, depth first: a command's first step compiles
``batch._steps`` and inside it the phase loop's kernels (``phase._run_phase``: the integrator, the
right-hand side, the events), then a push's, then the foot-strike's (``step._strike``), then the
step's own; the scenarios' dense trajectories (``batch._dense_kernel``) come last. The helper
compiles the same kernels with the signatures the command calls them with (``kernels.json``,
recorded from a cold ``deadbeat run``: ``python bench/compile.py --record``) in the
opposite order (:data:`ORDER`). numba looks in its cache before it compiles a kernel and writes an
entry by temporary file and rename, so each process loads what the other has finished and the two
meet in the middle; a kernel both reach at once is compiled twice, never wrongly. The machine code
is numba's either way: nothing computed changes (``tests/sim/test_warmup.py``).

The helper starts only where it can help: the simulator ``fast``, the kernels not yet in the cache,
at least two cores, ``DEADBEAT_PRECOMPILE`` not ``0``; it is stopped when the command ends.
Measured in ``docs/performance.md`` (``bench/compile.py``).
"""

from __future__ import annotations

import contextlib
import importlib
import json
import os
import pkgutil
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

from numba.core import types

_HERE = Path(__file__).resolve().parent
#: the recorded signatures: {"module.kernel": [signature, ...]} (``bench/compile.py --record``)
KERNELS_FILE = _HERE / "kernels.json"
#: the helper's order: the kernels a first step compiles last, the foot-strike's and a push's, then
#: the events' back to the integrator's, then the dense trajectories'
ORDER = ("step._phase_b_end", "step._phase_b_vector", "step._strike", "pushes._push",
         "events._polish", "events._root_interp", "events._g_interp", "events._events_at",
         "integrator._err_norm", "integrator._rk_step", "batch._dense_kernel")
#: the kernel a cold cache lacks first (the batch driver every step goes through)
_PROBE = "batch._steps"
ENV = "DEADBEAT_PRECOMPILE"
#: this module, by name (also when it runs as ``python -m``)
_MODULE = f"{__package__}.warmup"
_ARRAY = re.compile(r"^(\w+)\[(\d)d,([CFA])(,ro)?\]$")


def encode(t: types.Type) -> str:
    """A numba argument type as text: ``float64``, ``bool``, ``float64[2d,C]``, ``int64[1d,C,ro]``."""
    if isinstance(t, types.Array):
        return f"{t.dtype}[{t.ndim}d,{t.layout}{'' if t.mutable else ',ro'}]"
    if isinstance(t, (types.Float, types.Integer, types.Boolean)):
        return str(t)
    raise TypeError(f"no text form for the kernel argument type {t!r}")


def _scalar(name: str) -> types.Type:
    return types.boolean if name == "bool" else getattr(types, name)


def decode(s: str) -> types.Type:
    """The inverse of :func:`encode`."""
    m = _ARRAY.match(s)
    if m:
        return types.Array(_scalar(m[1]), int(m[2]), m[3], readonly=bool(m[4]))
    return _scalar(s)


def dispatchers() -> dict[str, object]:
    """Every compiled kernel of ``sim.fast``, by ``module.name``."""
    from numba.core.registry import CPUDispatcher

    out = {}
    for info in pkgutil.iter_modules([str(_HERE)]):
        if info.name == "warmup":
            continue
        mod = importlib.import_module(f"{__package__}.{info.name}")
        for name, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == mod.__name__:
                out[f"{info.name}.{name}"] = obj
    return out


def recorded(path: Path = KERNELS_FILE) -> dict[str, list[tuple[types.Type, ...]]]:
    """The signatures of ``kernels.json``, as numba types."""
    raw = json.loads(path.read_text())
    return {k: [tuple(decode(a) for a in sig) for sig in sigs] for k, sigs in raw.items()}


def in_cache(dispatcher, sig: tuple[types.Type, ...]) -> bool:
    """Whether numba's on-disk cache holds ``dispatcher`` at ``sig`` for today's source (its index;
    numba empties it when the source's stamp changes)."""
    index = dispatcher._cache._cache_file._load_index()
    return any(key[0] == sig for key in index)


def compile_kernels(names: tuple[str, ...] = ORDER) -> None:
    """Compile (or load from the cache) ``names`` at their recorded signatures, in that order."""
    sigs, kernels = recorded(), dispatchers()
    for name in names:
        for sig in sigs[name]:
            kernels[name].compile(sig)


def _wanted() -> bool:
    if os.environ.get(ENV, "1") == "0":
        return False
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    if cores < 2:
        return False
    try:
        return not in_cache(dispatchers()[_PROBE], recorded()[_PROBE][0])
    except Exception:  # noqa: BLE001 (numba's private cache API moved: no helper, nothing lost)
        return False


@contextlib.contextmanager
def compiling_helper(simulator: str) -> Iterator[subprocess.Popen | None]:
    """While the body runs, a helper process compiles the kernels (module docstring) if the
    simulator is ``fast`` and the cache is cold; it is stopped when the body ends."""
    proc = None
    if simulator == "fast" and _wanted():
        proc = subprocess.Popen([sys.executable, "-m", _MODULE], stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        yield proc
    finally:
        if proc is not None and proc.poll() is None:
            proc.terminate()
            proc.wait()


if __name__ == "__main__":
    compile_kernels(tuple(sys.argv[1:]) or ORDER)
