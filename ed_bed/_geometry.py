"""Geometry helpers outside the event loop: largest overlap of a configuration (cell grid)."""
from __future__ import annotations

import numpy as np

from ._jit import njit


@njit
def worst_overlap(x, r, lengths, periodic):
    """Largest relative overlap (1 - |r_ij| / (R_i + R_j)) over all pairs, with its pair.

    Minimum image on periodic axes. Cell grid of width >= the largest diameter: O(N).
    Returns (i, j, overlap); overlap <= 0 means none.
    """
    n = x.shape[0]
    if n < 2:
        return -1, -1, -1.0
    dmax = 2.0 * r.max()
    lo = np.empty(3)
    nc = np.empty(3, np.int64)
    w = np.empty(3)
    for k in range(3):
        if periodic[k]:
            lo[k] = 0.0
            span = lengths[k]
        else:
            lo[k] = x[:, k].min()
            span = max(x[:, k].max() - lo[k], dmax)
        nc[k] = max(1, min(int(span / dmax), 64))
        w[k] = span / nc[k]
    ncell = nc[0] * nc[1] * nc[2]
    head = -np.ones(ncell, np.int64)
    nxt = -np.ones(n, np.int64)
    cid = np.empty((n, 3), np.int64)
    for i in range(n):
        for k in range(3):
            c = int((x[i, k] - lo[k]) / w[k])
            if c < 0:
                c = 0 if not periodic[k] else c % nc[k]
            if c >= nc[k]:
                c = nc[k] - 1 if not periodic[k] else c % nc[k]
            cid[i, k] = c
        flat = (cid[i, 0] * nc[1] + cid[i, 1]) * nc[2] + cid[i, 2]
        nxt[i] = head[flat]
        head[flat] = i
    best = -np.inf
    bi = -1
    bj = -1
    for i in range(n):
        for dx in range(-1, 2):
            cx = cid[i, 0] + dx
            if periodic[0]:
                cx %= nc[0]
            elif cx < 0 or cx >= nc[0]:
                continue
            for dy in range(-1, 2):
                cy = cid[i, 1] + dy
                if periodic[1]:
                    cy %= nc[1]
                elif cy < 0 or cy >= nc[1]:
                    continue
                for dz in range(-1, 2):
                    cz = cid[i, 2] + dz
                    if periodic[2]:
                        cz %= nc[2]
                    elif cz < 0 or cz >= nc[2]:
                        continue
                    j = head[(cx * nc[1] + cy) * nc[2] + cz]
                    while j >= 0:
                        if j > i:
                            d2 = 0.0
                            for k in range(3):
                                d = x[j, k] - x[i, k]
                                if periodic[k]:
                                    d -= lengths[k] * np.round(d / lengths[k])
                                d2 += d * d
                            s = r[i] + r[j]
                            ov = 1.0 - np.sqrt(d2) / s
                            if ov > best:
                                best = ov
                                bi = i
                                bj = j
                        j = nxt[j]
    return bi, bj, best
