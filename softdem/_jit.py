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

njit_parallel = numba.njit(parallel=True, **FLAGS)
"""Decorator for the (single) parallel driver; its loops are ``prange`` over chunks."""

prange = numba.prange
