"""One place for softdem's numba flags (STYLE: PySDM's ``conf.py``).

``cache=True`` so that a second run starts without compiling.  ``fastmath`` is off:
the ledger's residual and the bit-identical resume depend on IEEE arithmetic, and the
kernels are memory- rather than flop-bound, so it buys little.  ``error_model='numpy'``
removes the Python-style zero-division checks from the inner loops (a division by zero
gives inf/nan, which the non-finite watchdog turns into a named exception).
"""
import numba

FLAGS = dict(cache=True, fastmath=False, error_model="numpy", nogil=True)

njit = numba.njit(**FLAGS)
"""Decorator for serial kernels and helpers."""

njit_inline = numba.njit(inline="always", **FLAGS)
"""Decorator for small helpers of the inner loops, inlined into their callers' IR."""

njit_parallel = numba.njit(parallel=True, **FLAGS)
"""Decorator for the (single) parallel driver; its loops are ``prange`` over chunks."""

prange = numba.prange

# Threading layer: on these shared machines numba's default choice (TBB) loses most of the
# second thread to scheduling (measured: 2.1e6 particle-steps/s on two threads against
# 8.1e6 with OpenMP, 4.5e6 with workqueue).  Prefer OpenMP unless the user chose a layer.
# This is process-wide and must happen before the first parallel launch.
import os as _os
if "NUMBA_THREADING_LAYER" not in _os.environ and "NUMBA_THREADING_LAYER_PRIORITY" not in _os.environ:
    numba.config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]
# OpenMP's idle threads sleep instead of spinning (unless the user set a policy).  A step has
# two parallel launches; with spinning idle threads every launch waits for a thread that the
# spinning itself keeps off a busy core.  Measured with another job on this 2-core machine
# (paper bed, dt = 1e-5, two threads): 0.7-1.4e5 particle-steps/s with the default policy,
# 1.7-2.7e6 passive (one thread alone: 1.9-2.8e6); an empty parallel launch 1.3 ms against
# 13 us.  Read by the OpenMP runtime when it starts, i.e. at the first parallel launch.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
