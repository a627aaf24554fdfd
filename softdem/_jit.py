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
# OpenMP's wait policy is left to the user (OMP_WAIT_POLICY): no default suits both kinds of
# machine.  A step has two parallel launches.  On an idle machine the waiting thread must spin:
# paper bed, dt = 1e-5, two threads, 4 alternated rounds: 5.8-6.4e6 particle-steps/s ACTIVE
# (libgomp's default, spin then sleep: 5.6-6.3e6), 1.5-2.6e6 PASSIVE (waking a sleeping
# thread of this VM costs ~0.2 ms), one thread 4.3-4.6e6.  With another job on the 2 cores
# a spinning thread keeps its partner off the busy core: 0.7-1.4e5 default, 1.7-2.7e6
# PASSIVE, one thread 1.9-2.8e6.  ``Simulation`` warns when it sees such a load.
