"""Compiled (numba) kernels of the time step. Nothing here loops in Python.

LLVM's loop vectoriser gives up on loops that touch many arrays unless it may emit
enough run-time alias checks; the element kernel touches 34 arrays, so the budget is
raised here, before any kernel of the package compiles. (Options set after numba's own
LLVM initialisation still apply to every later compilation.)
"""
import llvmlite.binding as _llvm

for _option in ("-runtime-memory-check-threshold=1024", "-vectorize-memory-check-threshold=1024",
                "-memory-check-merge-threshold=1024"):
    _llvm.set_option("gdem_fracture", _option)

# ``noalias``: numba knows a compiler flag that marks every array argument of a function as not
# aliasing the others (C's ``restrict``) but has no decorator option for it; this adds one,
# ``nb.njit(_noalias=True)``. Only for kernels whose written arrays share no memory with any
# other argument: the loop vectoriser then needs no run-time alias checks, and can vectorise
# loops that gather through index arrays (whose bounds it cannot check at run time).
from numba.core import cpu as _cpu
from numba.core.options import TargetOptions as _TargetOptions

if not hasattr(_cpu.CPUTargetOptions, "_noalias"):
    _cpu.CPUTargetOptions._noalias = _TargetOptions.Mapping("noalias")

# Below this many tets a step takes tens of microseconds and a parallel region's launch and
# barrier cost more than the second thread saves; when the machine's other core is busy
# (another run, a test) every barrier can wait a whole scheduler time slice. Small scenes
# therefore run on one thread; GDEM_NUM_THREADS overrides the choice.
PARALLEL_MIN_TETS = 30_000


def threads_for(n_tets: int) -> int:
    """Number of threads to run a scene of ``n_tets`` tets with."""
    import os

    import numba

    given = os.environ.get("GDEM_NUM_THREADS")
    if given:
        return max(1, min(int(given), numba.config.NUMBA_NUM_THREADS))
    return 1 if n_tets < PARALLEL_MIN_TETS else numba.config.NUMBA_NUM_THREADS


def kernel_index(index):
    """An index array as the kernels should gather with it: int32 viewed as uint32 (no copy).

    numba guards every array access through a *signed* index against negative values
    (wraparound, a compare and an add per gathered value, which also keeps LLVM from
    vectorising the gather cleanly); an unsigned index needs no guard. Node and tet indices are
    never negative, so the same bits read as uint32 are the same indices. int64 arrays (meshes
    beyond 2**31 nodes) are returned as they are: numba would turn uint64 mixed with int64 into
    floats."""
    import numpy as np

    return index.view(np.uint32) if index.dtype == np.int32 else index
