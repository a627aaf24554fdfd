"""The one place that sets numba flags for ``ed_bed``.

``fastmath=False``: event order depends on exact IEEE comparisons and on ``inf`` meaning
"no event"; fast-math would let the compiler assume no infinities and reorder sums.
``cache=True``: a second process starts without recompiling. ``error_model="numpy"``:
a division by zero gives ``inf`` (used as "never") instead of raising inside a kernel.
Set ``NUMBA_DISABLE_JIT=1`` to run every kernel as plain Python (coverage, debugging).
"""
from __future__ import annotations

import numba

FLAGS = dict(fastmath=False, cache=True, nogil=True, error_model="numpy")


def njit(*args, **kwargs):
    """``numba.njit`` with the engine's flags (keyword arguments override)."""
    opts = dict(FLAGS)
    opts.update(kwargs)
    if args and callable(args[0]) and len(args) == 1:
        return numba.njit(**opts)(args[0])
    return numba.njit(*args, **opts)
