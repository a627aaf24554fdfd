"""The one event loop (``run_events``) and its initialisation (``init_calendar``).

Each popped event is checked (stale pair: the partner's collision counter changed since the
prediction), executed (the spheres involved are brought to the event time, the rule applied,
energy booked in ``LED`` by kind and in ``DH`` by the height of the contact point, a pair's
stress and heat flux in ``SH`` when on, ``_stress``), and the
spheres involved are re-predicted. A cell crossing, a wall (floor, lid) collision and a
take-off each have their executor (``_execute_crossing``, ``_execute_wall``), and walls and
take-offs one booking function (``_book``); the pair collision stays written in the loop, as
its executor measured slower at N = 10000. The loop stops before the first event later than
``t_end`` (``clock[0] = t_end``), right after the event that brings the pair-collision or the
event counter to its stop target ``ip[I_STOP_PP]``, ``ip[I_STOP_EV]`` (``clock[0]`` = that
event's time), when no event is left (the clock stays), or on a failure with a non-zero ``Status`` and ``diag`` filled:

- STORM: diag = [t, z_mean_hot, n_hot, rate, z_min_hot, z_max_hot, hottest sphere, its events]
- OVERLAP: diag = [t, i, j, overlap]
- NONFINITE: diag = [t, i]

Event-storm watchdog: every ``ip[I_WINDOW]`` events the rate (events per sphere per simulated
second since the window opened) is compared with ``fp[F_STORM]``. Below it, a new window opens.
Above it, the window is extended, and the run stops once the window spans ``fp[F_STIME]`` of
simulated time (a sustained storm) or 50 windows of events (time at a standstill: inelastic
collapse without the TC rule has an infinite rate), so a short burst (a packed bed released
at rest) passes and the loop can never hang.
"""
from __future__ import annotations

import math

import numpy as np

from ._jit import borrow, njit
from ._packing import LoopArrays
from .calendar import tree_build, tree_min
from .engine import (C_TRACE, C_TRACE_LOST, C_CELL, C_EVENTS, C_FLOOR, C_LID, C_PP, C_RECHECK, C_RIDE, C_STALE, C_TAKEOFF,
                     C_TC, C_WIN, F_A, F_BETA, F_BW, F_EW, F_G, F_LP0, F_LP1, F_MU, F_MUW, F_OVTOL,
                     F_PHI, F_STIME, F_STORM, F_TC, F_VSTICK, F_W, I_CHECK, I_LAW, I_N, I_NBINS, I_P,
                     I_ROUGH, I_STOP_EV, I_STOP_PP, I_WINDOW, K_CELL, K_FLOOR, K_LID, K_PAIR, K_RECHECK, K_TAKEOFF,
                     L_FLOOR, L_LID, L_PFN, L_PFT, L_PPN, L_PPT, L_VIR, _book_height, _overlap_check,
                     advance, cell_coord, link, min_image, pos_at, predict, unlink)
from .floor_events import floor_acc, floor_pos, floor_vel
from ._stress import book_stress
from .rules import collide_held, collide_pair, collide_wall, restitution


@njit
def init_calendar(t, arrays):
    """Assign cells, predict every sphere's first event at time t, build the tree
    (``arrays``: a ``_packing.LoopArrays``)."""
    (X, V, TP, RIDE, R, CNT, CC, CELL, HEAD, NXT, PRV, fp, ip, GF, GI, EVT, EVK, EVP, EVC, TREE,
     TT, PT, PP, PC, PK, CNTR) = (
        arrays.X, arrays.V, arrays.TP, arrays.RIDE, arrays.R, arrays.CNT, arrays.CC, arrays.CELL,
        arrays.HEAD, arrays.NXT, arrays.PRV, arrays.fp, arrays.ip, arrays.GF, arrays.GI,
        arrays.EVT, arrays.EVK, arrays.EVP, arrays.EVC, arrays.TREE, arrays.TT, arrays.PT,
        arrays.PP, arrays.PC, arrays.PK, arrays.CNTR)
    n = ip[I_N]
    HEAD[:] = -1
    for i in range(n):
        for k in range(3):
            CC[i, k] = cell_coord(X[i, k], k, GF, GI)
        link(i, CC, CELL, HEAD, NXT, PRV, GI)
    for i in range(n):
        EVT[i] = np.inf
    tree_build(TREE, TT, EVT, n, ip[I_P])
    for i in range(n):
        predict(i, t, -1, 0, arrays)


@njit
def _storm_diag(t, dt, X, V, TP, RIDE, R, WC, fp, n, bound, diag):
    nhot = 0
    zs = 0.0
    zmin = np.inf
    zmax = -np.inf
    top = 0
    for i in range(n):
        if WC[i] > top:
            top = WC[i]
            diag[6] = i
        if WC[i] > bound * dt:
            x, y, z, vz = pos_at(i, t, X, V, TP, RIDE, R, fp)
            nhot += 1
            zs += z
            zmin = min(zmin, z)
            zmax = max(zmax, z)
    if nhot == 0:
        i = int(diag[6])
        x, y, z, vz = pos_at(i, t, X, V, TP, RIDE, R, fp)
        nhot = 1
        zs = z
        zmin = z
        zmax = z
    diag[1] = zs / nhot
    diag[2] = nhot
    diag[4] = zmin
    diag[5] = zmax
    diag[7] = top


@njit
def _trace(kind, i, j, t, X, V, RIDE, TRF, TRI, CNTR):
    """Record an executed event in the fixed-capacity trace; count what does not fit."""
    k = CNTR[C_TRACE]
    if k < TRF.shape[0]:
        TRF[k, 0] = t
        TRF[k, 1] = X[i, 2]
        TRF[k, 2] = V[i, 0]
        TRF[k, 3] = V[i, 1]
        TRF[k, 4] = V[i, 2]
        TRI[k, 0] = kind
        TRI[k, 1] = i
        TRI[k, 2] = j
        TRI[k, 3] = RIDE[i]
        CNTR[C_TRACE] = k + 1
    else:
        CNTR[C_TRACE_LOST] += 1


@njit(inline="always")
def _book(kind, i, j, t, dn, dtg, zc, slot_n, slot_t, counter, X, V, RIDE, CNT, LED, CNTR, DE,
          DH, nb, tracing, TRF, TRI):
    """Book an executed collision or take-off: the normal and tangential dissipation dn, dtg [J]
    in the ledger slots slot_n, slot_t and in the height bin of the contact point zc, one
    velocity change for i (and j >= 0), one on the event counter, the trace."""
    LED[slot_n] += dn
    LED[slot_t] += dtg
    if nb > 0:
        _book_height(zc, DE, DH, dn + dtg, nb)
    CNT[i] += 1
    if j >= 0:
        CNT[j] += 1
    CNTR[counter] += 1
    if tracing:
        _trace(kind, i, j, t, X, V, RIDE, TRF, TRI, CNTR)


@njit(inline="always")
def _execute_crossing(i, X, CC, CELL, HEAD, NXT, PRV, EVP, GF, GI):
    """Move i into the neighbouring cell named by its event code (2 axis + up), wrapping its
    position on a periodic axis. Returns (axis, up) for the re-prediction of the new layer."""
    k = EVP[i] // 2
    up = EVP[i] % 2
    c = CC[i, k] + (1 if up else -1)
    if GI[3 + k]:
        if c >= GI[k]:
            c = 0
            X[i, k] -= GF[k]
        elif c < 0:
            c = GI[k] - 1
            X[i, k] += GF[k]
    unlink(i, CELL, HEAD, NXT, PRV)
    CC[i, k] = c
    link(i, CC, CELL, HEAD, NXT, PRV, GI)
    return k, up


@njit(inline="always")
def _execute_wall(kind, i, t, X, V, W, TL, RIDE, R, M, INER, fp, LED, CNTR, tc, rough):
    """Collide i with the floor or the lid at time t: the TC rule, the riding state (a rebound
    slower than the sticking threshold while the floor pushes), the wall rule
    (``rules.collide_wall``) in the wall's frame; books the floor's work. Returns
    (dn, dtg, zc) for ``_book``."""
    g = fp[F_G]
    A = fp[F_A]
    w = fp[F_W]
    phi = fp[F_PHI]
    if kind == K_FLOOR:
        vw = floor_vel(t, A, w, phi)
        nzw = 1.0
    else:
        vw = 0.0
        nzw = -1.0
    u = (V[i, 2] - vw) * nzw  # < 0 approaching
    ew = fp[F_EW]
    elastic = tc > 0.0 and t - TL[i] < tc
    if elastic:  # TC rule: i collided less than tc ago
        ew = 1.0
    # riding: a rebound too slow to matter while the floor pushes; it overrides the TC
    # rule (an elastic rebound at a vanishing speed would chatter without end)
    ride = (kind == K_FLOOR and g > 0.0 and -ew * u < fp[F_VSTICK]
            and floor_acc(t, A, w, phi) >= -g)
    if elastic and not ride:
        CNTR[C_TC] += 1
    elif ride:
        elastic = False
    vz_before = V[i, 2]
    jz, dn, dtg = collide_wall(i, nzw, vw, V, W, M, INER, R, 0.0 if ride else ew,
                               fp[F_MUW], fp[F_BW], rough and not elastic)
    TL[i] = t
    if ride:
        V[i, 2] = vw
        jz = M[i] * (vw - vz_before)
        dn = 0.5 * M[i] * u * u
        zf = floor_pos(t, A, w, phi) + R[i]
        LED[L_FLOOR] += M[i] * g * (zf - X[i, 2])
        X[i, 2] = zf
        RIDE[i] = 1
        CNTR[C_RIDE] += 1
    if kind == K_FLOOR:
        LED[L_FLOOR] += jz * vw
        return dn, dtg, X[i, 2] - R[i]
    return dn, dtg, X[i, 2] + R[i]


@njit
def run_events(t_end, arrays):
    """Process the events of the run ``arrays`` (a ``_packing.LoopArrays``) up to t_end [s];
    returns a ``Status`` code (0: reached t_end)."""
    # borrowed views: no reference counting in the calls below (see _jit.borrow)
    clock = borrow(arrays.clock)
    X = borrow(arrays.X)
    V = borrow(arrays.V)
    W = borrow(arrays.W)
    TP = borrow(arrays.TP)
    TL = borrow(arrays.TL)
    RIDE = borrow(arrays.RIDE)
    R = borrow(arrays.R)
    M = borrow(arrays.M)
    INER = borrow(arrays.INER)
    CNT = borrow(arrays.CNT)
    CC = borrow(arrays.CC)
    CELL = borrow(arrays.CELL)
    HEAD = borrow(arrays.HEAD)
    NXT = borrow(arrays.NXT)
    PRV = borrow(arrays.PRV)
    fp = borrow(arrays.fp)
    ip = borrow(arrays.ip)
    GF = borrow(arrays.GF)
    GI = borrow(arrays.GI)
    EVT = borrow(arrays.EVT)
    EVK = borrow(arrays.EVK)
    EVP = borrow(arrays.EVP)
    EVC = borrow(arrays.EVC)
    TREE = borrow(arrays.TREE)
    TT = borrow(arrays.TT)
    PT = borrow(arrays.PT)
    PP = borrow(arrays.PP)
    PC = borrow(arrays.PC)
    PK = borrow(arrays.PK)
    LED = borrow(arrays.LED)
    CNTR = borrow(arrays.CNTR)
    DH = borrow(arrays.DH)
    DE = borrow(arrays.DE)
    SH = borrow(arrays.SH)
    SE = borrow(arrays.SE)
    WC = borrow(arrays.WC)
    diag = borrow(arrays.diag)
    TRF = borrow(arrays.TRF)
    TRI = borrow(arrays.TRI)
    # the borrowed views as one record, for the inlined predictions
    views = LoopArrays(X, V, W, TP, TL, RIDE, R, M, INER, CNT, CC, CELL, HEAD, NXT, PRV, fp, ip, GF,
                      GI, EVT, EVK, EVP, EVC, TREE, TT, PT, PP, PC, PK, LED, CNTR, DH, DE, SH, SE,
                      WC, diag, clock, TRF, TRI)
    n = ip[I_N]
    p = ip[I_P]
    tc = fp[F_TC]
    rough = ip[I_ROUGH] != 0
    nb = ip[I_NBINS]
    ns = SH.shape[1]  # stress bins; 0: off
    window = ip[I_WINDOW]
    bound = fp[F_STORM]
    check = ip[I_CHECK] != 0
    tracing = TRF.shape[0] > 0
    while True:
        i = tree_min(TREE)
        t = EVT[i]
        if not (t <= t_end and t < np.inf):
            if t_end < np.inf:
                clock[0] = t_end
            return 0  # else no event is left: the clock stays at the last one
        clock[0] = t
        kind = EVK[i]
        # --- watchdog
        CNTR[C_EVENTS] += 1
        CNTR[C_WIN] += 1
        WC[i] += 1
        if CNTR[C_WIN] % window == 0:
            dtw = t - clock[1]
            rate = CNTR[C_WIN] / (n * dtw) if dtw > 0.0 else np.inf
            if rate <= bound:
                CNTR[C_WIN] = 0
                clock[1] = t
                WC[:] = 0
            elif dtw >= fp[F_STIME] or CNTR[C_WIN] >= 50 * window:
                # above the bound for storm_time of simulated time, or for 50 windows of events
                # at a standstill (an accumulation point): stop
                diag[0] = t
                diag[3] = rate
                _storm_diag(t, dtw, X, V, TP, RIDE, R, WC, fp, n, bound, diag)
                return 1
            # else: a burst; keep counting over a longer window
        axis = -1  # a cell crossing's axis: predict scans the new layer only
        up = 0
        second = -1  # the partner of an executed pair collision, re-predicted too
        advance(i, t, X, V, TP, RIDE, R, M, fp, LED)  # every kind of event brings i to t
        if kind == K_PAIR and CNT[EVP[i]] != EVC[i]:
            CNTR[C_STALE] += 1
        elif kind == K_PAIR:
            j = EVP[i]
            advance(j, t, X, V, TP, RIDE, R, M, fp, LED)
            dx = X[i, 0] - X[j, 0]
            dy = X[i, 1] - X[j, 1]
            dz = X[i, 2] - X[j, 2]
            dx = min_image(dx, 0, GF, GI)
            dy = min_image(dy, 1, GF, GI)
            dz = min_image(dz, 2, GF, GI)
            d = math.sqrt(dx * dx + dy * dy + dz * dz)
            nx = dx / d
            ny = dy / d
            nz = dz / d
            elastic = tc > 0.0 and (t - TL[i] < tc or t - TL[j] < tc)
            if elastic:
                e = 1.0
                CNTR[C_TC] += 1
            else:
                vn = abs((V[i, 0] - V[j, 0]) * nx + (V[i, 1] - V[j, 1]) * ny + (V[i, 2] - V[j, 2]) * nz)
                e = restitution(ip[I_LAW], fp[F_LP0], fp[F_LP1], vn)
            held = -1
            if RIDE[i] != RIDE[j]:
                # a riding sphere pushed into the floor is held there by it (see module doc)
                if RIDE[j] and nz > 0.0:
                    held = j
                elif RIDE[i] and nz < 0.0:
                    held = i
            if held >= 0:
                dn, jn = collide_held(i, j, held, nx, ny, nz, V, M, e)
                dtg = 0.0
                jx = jy = jz = 0.0  # the impulse is jn n (book_stress)
                # the floor's upward impulse on the held sphere, jn |n_z|, at the floor's velocity
                LED[L_FLOOR] += jn * abs(nz) * floor_vel(t, fp[F_A], fp[F_W], fp[F_PHI])
            else:
                RIDE[i] = 0
                RIDE[j] = 0
                dn, dtg, jn, jx, jy, jz = collide_pair(i, j, nx, ny, nz, V, W, M, INER, R, e, fp[F_MU],
                                                       fp[F_BETA], rough and not elastic)
            LED[L_PPN] += dn
            LED[L_VIR] += d * jn
            LED[L_PPT] += dtg
            if nb > 0:
                _book_height(X[i, 2] - R[i] * nz, DE, DH, dn + dtg, nb)
            if ns > 0:
                book_stress(i, j, held, dx, dy, dz, d, jn, jx, jy, jz, X, V, M, GF, GI, SE, SH, ns)
            TL[i] = t
            TL[j] = t
            CNT[i] += 1
            CNT[j] += 1
            CNTR[C_PP] += 1
            if tracing:
                _trace(K_PAIR, i, j, t, X, V, RIDE, TRF, TRI, CNTR)
            if not (math.isfinite(V[i, 0] + V[i, 1] + V[i, 2] + V[j, 0] + V[j, 1] + V[j, 2])):
                diag[0] = t
                diag[1] = i
                return 3
            second = j
        elif kind == K_CELL:
            axis, up = _execute_crossing(i, X, CC, CELL, HEAD, NXT, PRV, EVP, GF, GI)
            CNTR[C_CELL] += 1
        elif kind == K_FLOOR or kind == K_LID:
            dn, dtg, zc = _execute_wall(kind, i, t, X, V, W, TL, RIDE, R, M, INER, fp, LED, CNTR,
                                        tc, rough)
            _book(kind, i, -1, t, dn, dtg, zc, L_PFN, L_PFT, C_FLOOR if kind == K_FLOOR else C_LID,
                  X, V, RIDE, CNT, LED, CNTR, DE, DH, nb, tracing, TRF, TRI)
            if not math.isfinite(V[i, 2]):
                diag[0] = t
                diag[1] = i
                return 3
        elif kind == K_TAKEOFF:
            RIDE[i] = 0
            _book(K_TAKEOFF, i, -1, t, 0.0, 0.0, -np.inf, L_PFN, L_PFT, C_TAKEOFF, X, V, RIDE, CNT,
                  LED, CNTR, DE, DH, nb, tracing, TRF, TRI)
        else:  # K_RECHECK or K_NONE with a finite time
            CNTR[C_RECHECK] += 1
        # re-predict the spheres the event changed; one call site, so that ``predict`` is inlined
        # once (see its docstring)
        for q in range(2):
            who = i if q == 0 else second
            if who < 0:
                break
            predict(who, t, axis if q == 0 else -1, up, views)
        if check and second >= 0:
            for q in (i, second):
                ov = _overlap_check(q, t, X, V, TP, RIDE, R, CC, HEAD, NXT, fp, GF, GI, diag)
                if ov > fp[F_OVTOL]:
                    diag[0] = t
                    diag[3] = ov
                    return 2
        if CNTR[C_PP] >= ip[I_STOP_PP] or CNTR[C_EVENTS] >= ip[I_STOP_EV]:
            return 0  # a stop target: clock[0] is this event's time
