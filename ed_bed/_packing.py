"""The Scene, Options and State as the plain arrays of the compiled loop.

Parameters travel in ``fp`` (floats) and ``ip`` (integers) at the slots named in ``engine``
(``F_*``, ``I_*``); the cell grid in ``GF``/``GI``; per-sphere state, the calendar, the ledger
(``LED``, slots ``L_*``) and counters (``CNTR``, slots ``C_*``) in the fields of ``LoopArrays``
(``ARRAYS``, its field names), the one record the loop's entry points take.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from . import engine as E
from ._jit import njit
from .calendar import tree_size
from .config import ConstantRestitution, Options, Scene, State, wrap_into_box
from .rules import LAW_CONSTANT, LAW_VELOCITY


@njit
def sync(t, X, V, TP, RIDE, R, fp, xo, vo):
    for i in range(X.shape[0]):
        x, y, z, vz = E.pos_at(i, t, X, V, TP, RIDE, R, fp)
        xo[i, 0] = x
        xo[i, 1] = y
        xo[i, 2] = z
        vo[i, 0] = V[i, 0]
        vo[i, 1] = V[i, 1]
        vo[i, 2] = vz


def _law_params(scene: Scene):
    law = scene.restitution
    if isinstance(law, ConstantRestitution):
        return LAW_CONSTANT, float(law.e), 0.0
    v0 = law.v0
    if v0 is None:
        if scene.gravity <= 0:
            raise ValueError("Scene.restitution.v0 = None is invalid without gravity; "
                             "allowed: a speed > 0 [m/s]")
        v0 = math.sqrt(scene.gravity * 2.0 * float(np.mean(scene.radius)))
    return LAW_VELOCITY, float(law.e0), float(v0)


def _grid(scene: Scene, options: Options):
    b = scene.box
    n = scene.n
    dmax = 2.0 * float(np.max(scene.radius))
    rmax = 0.5 * dmax
    A = scene.floor.amplitude if scene.floor is not None else 0.0
    nc = [max(1, int(b.lx // dmax)), max(1, int(b.ly // dmax)), 1]
    org = [0.0, 0.0, 0.0]
    if b.periodic[2]:
        nc[2] = max(1, int(b.lz // dmax))
        span_z = b.lz
    else:
        zlo = -A if scene.floor is not None else 0.0
        zhi = scene.lid if scene.lid is not None else b.lz
        hmin = max(dmax, 2.0 * A + rmax) if scene.floor is not None else dmax
        span_z = max(zhi - zlo, hmin)
        nc[2] = max(1, int(span_z // hmin))
        org[2] = zlo
    cap = int(options.capacity) if options.capacity is not None else max(4096, 8 * n)
    while nc[0] * nc[1] * nc[2] > cap:
        k = int(np.argmax(nc))
        nc[k] = max(1, nc[k] // 2)
    spans = [b.lx, b.ly, span_z]
    h = [spans[k] / nc[k] for k in range(3)]
    lid = scene.lid if scene.lid is not None else np.inf
    GF = np.array([b.lx, b.ly, b.lz, h[0], h[1], h[2], org[0], org[1], org[2], lid], float)
    GI = np.array([nc[0], nc[1], nc[2], int(b.periodic[0]), int(b.periodic[1]), int(b.periodic[2])],
                  np.int64)
    return GF, GI


class LoopArrays(NamedTuple):
    """The arrays of one run that ``loop.init_calendar`` and ``loop.run_events`` work on (all
    owned by the ``Simulation``; SI units, sphere i in row i).

    Spheres: X, V, W (N, 3) position [m], velocity [m/s], angular velocity [rad/s] at the
    sphere's own time TP (N,) [s] (delayed states); TL (N,) the time of its last collision (the
    TC rule); RIDE (N,) 1 while it rides the floor; R, M, INER (N,) radius, mass, moment of
    inertia; CNT (N,) its collision count (a prediction is stale once the partner's changed).
    Cells: CC (N, 3) its cell coordinates, CELL (N,) its cell, HEAD (cells,), NXT, PRV (N,) the
    cells' linked lists; GF (10,) box lengths, cell widths, grid origin, lid height and GI (6,)
    cells per axis and periodic flags (``_grid``).  Parameters: fp, ip at the slots ``F_*``,
    ``I_*`` of ``engine``.  The calendar: EVT, EVK, EVP, EVC (N,) each sphere's next event time,
    kind, partner and the partner's count when predicted; TREE, TT (2P,) the tournament tree
    of those times (``calendar``); PT, PP, PC, PK (N,) the best pair prediction kept per sphere.
    Books: LED (NL,) the energy ledger at ``L_*``, CNTR (NC,) counters at ``C_*``; DH (bins,)
    dissipation by height with DE its edges; SH (3, bins) the collisional stress zz, xx and heat
    flux with SE its edges (``_stress``); WC (N,) each sphere's events in the storm window; diag
    (8,) a failure's report; clock (2,) the loop's time and the last event's; TRF, TRI the
    event trace (float and integer columns, ``Options.trace`` rows)."""
    X: np.ndarray
    V: np.ndarray
    W: np.ndarray
    TP: np.ndarray
    TL: np.ndarray
    RIDE: np.ndarray
    R: np.ndarray
    M: np.ndarray
    INER: np.ndarray
    CNT: np.ndarray
    CC: np.ndarray
    CELL: np.ndarray
    HEAD: np.ndarray
    NXT: np.ndarray
    PRV: np.ndarray
    fp: np.ndarray
    ip: np.ndarray
    GF: np.ndarray
    GI: np.ndarray
    EVT: np.ndarray
    EVK: np.ndarray
    EVP: np.ndarray
    EVC: np.ndarray
    TREE: np.ndarray
    TT: np.ndarray
    PT: np.ndarray
    PP: np.ndarray
    PC: np.ndarray
    PK: np.ndarray
    LED: np.ndarray
    CNTR: np.ndarray
    DH: np.ndarray
    DE: np.ndarray
    SH: np.ndarray
    SE: np.ndarray
    WC: np.ndarray
    diag: np.ndarray
    clock: np.ndarray
    TRF: np.ndarray
    TRI: np.ndarray


ARRAYS = LoopArrays._fields


def loop_arrays(a: dict) -> LoopArrays:
    """The record of the arrays ``a`` (a dict keyed by ``ARRAYS``, as ``pack`` returns)."""
    return LoopArrays(**{k: a[k] for k in ARRAYS})


def pack(scene: Scene, state: State, options: Options) -> dict:
    """The loop's arrays for ``state`` of ``scene`` under ``options`` (names in ``ARRAYS``)."""
    n = scene.n
    fl = scene.floor
    g = float(scene.gravity)
    law, lp0, lp1 = _law_params(scene)
    tc = scene.default_tc() if options.tc is None else float(options.tc)
    dm = 2.0 * float(np.mean(scene.radius))
    vstick = options.sticking_threshold
    if vstick is None:
        vstick = max(1e-4 * math.sqrt(g * dm), g * tc) if g > 0 else 0.0
    fp = np.zeros(E.NF)
    fp[E.F_G] = g
    if fl is not None:
        fp[E.F_A] = fl.amplitude
        fp[E.F_W] = fl.omega
        fp[E.F_PHI] = fl.phase
        fp[E.F_EW] = fl.restitution
        fp[E.F_MUW] = fl.friction
        fp[E.F_BW] = fl.tangential_restitution
    else:
        fp[E.F_EW] = 1.0
        fp[E.F_BW] = -1.0
    fp[E.F_TC] = tc
    fp[E.F_VSTICK] = vstick
    fp[E.F_MU] = scene.friction
    fp[E.F_BETA] = scene.tangential_restitution
    fp[E.F_LP0] = lp0
    fp[E.F_LP1] = lp1
    fp[E.F_STORM] = options.storm_bound
    fp[E.F_STIME] = options.storm_time
    fp[E.F_OVTOL] = options.overlap_tolerance
    p = tree_size(n)
    edges = options.dissipation_edges
    nb = 0 if edges is None else len(edges) - 1
    sedges = options.stress_edges
    ip = np.zeros(E.NI, np.int64)
    ip[E.I_N] = n
    ip[E.I_FLOOR] = int(fl is not None)
    ip[E.I_LID] = int(scene.lid is not None)
    ip[E.I_LAW] = law
    ip[E.I_ROUGH] = int(scene.rough)
    ip[E.I_CHECK] = int(options.check_overlap)
    ip[E.I_NBINS] = nb
    ip[E.I_WINDOW] = int(options.storm_window) if options.storm_window else 20 * n + 2000
    ip[E.I_P] = p
    ip[E.I_STOP_PP] = E.NEVER
    ip[E.I_STOP_EV] = E.NEVER
    GF, GI = _grid(scene, options)
    ncell = int(GI[0] * GI[1] * GI[2])
    r = np.array(scene.radius, float)
    m = np.array(scene.mass, float)
    x = np.array(state.x, dtype=np.float64, order="C")
    wrap_into_box(scene.box, x)
    a = dict(
        X=x, V=np.array(state.v, np.float64, order="C"), W=np.array(state.w, np.float64, order="C"),
        TP=np.full(n, float(state.t)), TL=np.full(n, -np.inf),
        RIDE=(np.zeros(n, np.int64) if state.riding is None else np.asarray(state.riding, np.int64)),
        R=r, M=m, INER=0.4 * m * r ** 2, CNT=np.zeros(n, np.int64), CC=np.zeros((n, 3), np.int64),
        CELL=np.zeros(n, np.int64), HEAD=-np.ones(ncell, np.int64), NXT=-np.ones(n, np.int64),
        PRV=-np.ones(n, np.int64), fp=fp, ip=ip, GF=GF, GI=GI, EVT=np.full(n, np.inf),
        EVK=np.zeros(n, np.int64), EVP=-np.ones(n, np.int64), EVC=np.zeros(n, np.int64),
        TREE=-np.ones(2 * p, np.int64), TT=np.full(2 * p, np.inf), PT=np.full(n, np.inf), PP=-np.ones(n, np.int64),
        PC=np.zeros(n, np.int64), PK=np.zeros(n, np.int64), LED=np.zeros(E.NL), CNTR=np.zeros(E.NC, np.int64),
        DH=np.zeros(max(nb, 1)), DE=(np.array(edges, float) if edges is not None else np.zeros(2)),
        SH=np.zeros((3, 0 if sedges is None else len(sedges) - 1)),
        SE=(np.array(sedges, float) if sedges is not None else np.zeros(1)),
        WC=np.zeros(n, np.int64), diag=np.zeros(8),
        TRF=np.zeros((int(options.trace), 5)), TRI=np.zeros((int(options.trace), 4), np.int64), clock=np.array([float(state.t), float(state.t)]),
    )
    if fl is not None:
        # riding spheres sit exactly on the floor
        s, sv = fl.position(state.t), fl.velocity(state.t)
        rid = a["RIDE"] != 0
        a["X"][rid, 2] = s + r[rid]
        a["V"][rid, 2] = sv
    else:
        a["RIDE"][:] = 0
    return a
