"""The event loop: one compiled kernel over plain arrays.

Delayed states (DynamO's choice): sphere i stores its position and velocity at its own time
``TP[i]`` and is brought to the present only when it takes part in an event. An event then costs
O(neighbours + log N), where synchronising every sphere at every event would add N updates.
A probe (``Simulation.sample``) computes present positions on the side and writes
nothing, so sampling cannot change the trajectory, and ``advance_to(t)`` simply stops before the
first event after t (sample and checkpoint times are virtual events that touch no sphere).

Free flight under gravity is exact: r(t) = r0 + v0 tau - g tau^2/2 z. A sphere *riding* the
floor has z = s(t) + R, v_z = s'(t) and moves freely in x and y. Event kinds (``EventKind``):
pair collision (relative motion linear, or conservative advancement when a riding sphere takes
part), floor contact (``floor_events.floor_contact_time``), lid contact, cell crossing (linear in
x, y; quadratic in z), take-off (riding ends where s'' = -g), recheck (re-predict, no change).

Cells have width >= the largest diameter; the bottom z cell is at least 2A + R_max high, so only
its spheres can touch the floor and a riding sphere never crosses a z boundary; edge cells of
open axes reach to infinity. On periodic axes a partner in a neighbouring cell across the edge
is taken at its image (shift of one box length), so a box of 1 or 2 cells still finds every
image; at execution the minimum image is used (unique since periodic lengths > 2 d_max).

Resting contact. The TC rule (a collision within t_c of a sphere's previous one is elastic)
applies to pair, floor and lid collisions. A floor impact whose rebound in the floor frame is
below the sticking threshold while the floor pushes (s'' >= -g) makes the sphere ride (this
overrides the TC rule: an elastic rebound at a vanishing speed would chatter without end); it
takes off exactly where s'' = -g. A free sphere that hits a riding one from above (n_z > 0) meets
a sphere held by the floor: the floor keeps the riding sphere's vertical velocity, and the
collision acts with the effective mass 1/m = 1/m_free + (1 - n_z^2)/m_riding
(``rules.collide_held``, normal impulse only), the floor's impulse booked as floor work.
Known limit: spheres pressed against riding ones by others can still chatter towards an
accumulation point; the event-storm watchdog then stops the run with ``EventStorm``.

The kernel returns an integer status (``Status``) and fills ``diag``; ``Simulation`` raises the
named exception. Nothing is allocated in the loop; the loop's arrays are borrowed
(``_jit.borrow``) so that passing them between compiled functions costs no atomic reference
counting.
"""
from __future__ import annotations

import math
from enum import IntEnum

import numpy as np

from ._jit import njit, select
from .calendar import tree_min, tree_update
from .floor_events import (floor_acc, floor_contact_time, floor_pos, floor_vel, lid_contact_time,
                           takeoff_time)
from .rules import collide_pair, collide_wall, restitution


class EventKind(IntEnum):
    NONE = 0
    PAIR = 1
    FLOOR = 2
    LID = 3
    CELL = 4
    TAKEOFF = 5
    RECHECK = 6


class Status(IntEnum):
    OK = 0
    STORM = 1
    OVERLAP = 2
    NONFINITE = 3


# The loop's parameters and books are plain arrays read by the slot names below (an
# array-of-fields convention: one compiled signature whatever the scene).
# fp, float parameters: F_G gravity [m/s^2]; the floor s(t) = F_A sin(F_W t + F_PHI) [m, rad/s,
# rad], its restitution F_EW, friction F_MUW and tangential restitution F_BW (< 0: smooth);
# F_TC the TC rule's time [s]; F_VSTICK the sticking threshold [m/s]; the spheres' friction
# F_MU and tangential restitution F_BETA; the restitution law's F_LP0, F_LP1 (constant: e, -;
# velocity-dependent: e0, v0 [m/s]); F_STORM the event-storm bound [events per sphere per s],
# F_STIME its time [s]; F_OVTOL the overlap tolerance (fraction of the contact distance).
F_G, F_A, F_W, F_PHI, F_EW, F_MUW, F_BW, F_TC, F_VSTICK, F_MU, F_BETA, F_LP0, F_LP1, \
    F_STORM, F_OVTOL, F_STIME = range(16)
NF = 16
# ip, integer parameters: I_N spheres; I_FLOOR, I_LID present (0/1); I_LAW the restitution law
# (rules.LAW_*); I_ROUGH rough spheres (0/1); I_CHECK the overlap check on (0/1); I_NBINS
# dissipation bins; I_WINDOW events per storm window; I_P the calendar tree's leaves;
# I_STOP_PP, I_STOP_EV: the loop returns once the pair-collision / event counter reaches them
I_N, I_FLOOR, I_LID, I_LAW, I_ROUGH, I_CHECK, I_NBINS, I_WINDOW, I_P, I_STOP_PP, I_STOP_EV = range(11)
NI = 11
NEVER = 2 ** 62  # a stop target never reached
# geometry: GF = [Lx, Ly, Lz, hx, hy, hz, ox, oy, oz, lid] (box, cell widths, grid origin, lid
# height [m]), GI = [ncx, ncy, ncz, px, py, pz] (cells per axis, periodic flags)
# ledger LED [J]: work of the floor and the lid, losses of pair normal / tangential and of
# wall normal / tangential impulses, and the collision virial sum |r_ij| J_n [J s]
L_FLOOR, L_LID, L_PPN, L_PPT, L_PFN, L_PFT, L_VIR = range(7)
NL = 7
# counters CNTR: events, pair / floor / lid collisions, cell crossings, take-offs, rides,
# stale predictions, TC-elastic collisions, rechecks, events in the storm window, trace rows
# written and lost, conservative-advancement steps (pairs with a riding sphere)
C_EVENTS, C_PP, C_FLOOR, C_LID, C_CELL, C_TAKEOFF, C_RIDE, C_STALE, C_TC, C_RECHECK, C_WIN, \
    C_TRACE, C_TRACE_LOST, C_ADVANCE = range(14)
NC = 14

K_NONE, K_PAIR, K_FLOOR, K_LID, K_CELL, K_TAKEOFF, K_RECHECK = 0, 1, 2, 3, 4, 5, 6


@njit
def pos_at(i, t, X, V, TP, RIDE, R, fp):
    """Position and velocity of sphere i at time t, computed on the side (nothing written)."""
    tau = t - TP[i]
    x = X[i, 0] + V[i, 0] * tau
    y = X[i, 1] + V[i, 1] * tau
    if RIDE[i]:
        z = floor_pos(t, fp[F_A], fp[F_W], fp[F_PHI]) + R[i]
        vz = floor_vel(t, fp[F_A], fp[F_W], fp[F_PHI])
    else:
        g = fp[F_G]
        z = X[i, 2] + tau * (V[i, 2] - 0.5 * g * tau)
        vz = V[i, 2] - g * tau
    return x, y, z, vz


@njit(inline="always")
def advance(i, t, X, V, TP, RIDE, R, M, fp, LED):
    """Bring sphere i to time t in place; a riding sphere's energy change is the floor's work."""
    x, y, z, vz = pos_at(i, t, X, V, TP, RIDE, R, fp)
    if RIDE[i]:
        g = fp[F_G]
        LED[L_FLOOR] += M[i] * (0.5 * (vz * vz - V[i, 2] * V[i, 2]) + g * (z - X[i, 2]))
    X[i, 0] = x
    X[i, 1] = y
    X[i, 2] = z
    V[i, 2] = vz
    TP[i] = t


@njit(inline="always")
def cell_bounds(c, k, GF, GI):
    """Lower and upper boundary of cell c along axis k (infinite at the edges of open axes)."""
    nc = GI[k]
    per = GI[3 + k]
    lo = GF[6 + k] + c * GF[3 + k]
    hi = GF[6 + k] + (c + 1) * GF[3 + k]
    if per:
        if c == nc - 1:
            hi = GF[k]
        if c == 0:
            lo = 0.0
    else:
        if c == 0:
            lo = -np.inf
        if c == nc - 1:
            hi = np.inf
    return lo, hi


@njit
def cell_coord(x, k, GF, GI):
    c = int(math.floor((x - GF[6 + k]) / GF[3 + k]))
    nc = GI[k]
    if c < 0:
        c = 0 if not GI[3 + k] else (c % nc)
    if c >= nc:
        c = nc - 1 if not GI[3 + k] else (c % nc)
    return c


@njit
def link(i, CC, CELL, HEAD, NXT, PRV, GI):
    f = (CC[i, 0] * GI[1] + CC[i, 1]) * GI[2] + CC[i, 2]
    CELL[i] = f
    h = HEAD[f]
    NXT[i] = h
    PRV[i] = -1
    if h >= 0:
        PRV[h] = i
    HEAD[f] = i


@njit
def unlink(i, CELL, HEAD, NXT, PRV):
    p = PRV[i]
    q = NXT[i]
    if p >= 0:
        NXT[p] = q
    else:
        HEAD[CELL[i]] = q
    if q >= 0:
        PRV[q] = p


@njit(inline="always")
def wrap_cell(c, nc, per, length):
    """Neighbour cell index c on an axis of nc cells: (index in the grid, image shift, whether
    it exists). On a periodic axis an index past an edge is wrapped and the partner taken at its
    image (shift of one box length)."""
    s = 0.0
    ok = True
    if per:
        if c < 0:
            c += nc
            s = -length
        elif c >= nc:
            c -= nc
            s = length
    elif c < 0 or c >= nc:
        ok = False
    return c, s, ok


@njit(inline="always")
def min_image(d, k, GF, GI):
    """Separation d along axis k at its minimum image (unchanged on an open axis)."""
    if GI[3 + k]:
        d -= GF[k] * np.round(d / GF[k])
    return d


@njit(inline="always")
def pair_time_linear(dx, dy, dz, ux, uy, uz, sig):
    """Time until |dr + du tau| = sig, approaching; inf if never. 0 if touching and approaching.

    The root c / (-b + sqrt(b^2 - u^2 c)) (no cancellation) is computed for every pair and
    kept, by selects and not by jumps (``_jit.select``), where the pair approaches (b < 0) and
    meets (discriminant >= 0); a touching approaching pair (c <= 0) gives 0."""
    b = dx * ux + dy * uy + dz * uz
    c = dx * dx + dy * dy + dz * dz - sig * sig
    u2 = ux * ux + uy * uy + uz * uz
    disc = b * b - u2 * c
    dt = c / (-b + math.sqrt(select(disc > 0.0, disc, 0.0)))
    dt = select(dt > 0.0, dt, 0.0)
    return select((b < 0.0) & (disc >= 0.0), dt, np.inf)


@njit
def pair_time_riding(i, j, sx, sy, sz, t, tmax, X, V, TP, RIDE, R, fp, CNTR):
    """Contact time of a pair of which one sphere rides the floor (non-linear relative motion),
    by conservative advancement: a step never longer than a lower bound of the time to contact,
    from |d'| <= |du| + a_max tau (a_max = g + A w^2) or from the second-order bound
    d'' <= a_max + |du(tau)|^2 / d, so no contact is stepped over.
    Near contact (gap < 1e-12 sigma, approaching) the root is bracketed and bisected; the upper
    end is returned. Returns (time, recheck): after 500 steps without reaching contact the caller
    re-predicts at ``recheck``."""
    sig = R[i] + R[j]
    amax = fp[F_G] + fp[F_A] * fp[F_W] * fp[F_W]
    tau = t
    for it in range(500):
        CNTR[C_ADVANCE] += 1
        xi, yi, zi, vzi = pos_at(i, tau, X, V, TP, RIDE, R, fp)
        xj, yj, zj, vzj = pos_at(j, tau, X, V, TP, RIDE, R, fp)
        dx = xi - xj - sx
        dy = yi - yj - sy
        dz = zi - zj - sz
        ux = V[i, 0] - V[j, 0]
        uy = V[i, 1] - V[j, 1]
        uz = vzi - vzj
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        h = d - sig
        b = dx * ux + dy * uy + dz * uz
        if h <= 1e-12 * sig:
            if b < 0.0:
                if h <= 0.0:
                    return tau, np.inf
                # bracket [tau, hi] and bisect
                lo = tau
                vn = -b / d
                hi = tau + 4.0 * h / vn
                for k in range(60):
                    xi, yi, zi, vzi = pos_at(i, hi, X, V, TP, RIDE, R, fp)
                    xj, yj, zj, vzj = pos_at(j, hi, X, V, TP, RIDE, R, fp)
                    ex = xi - xj - sx
                    ey = yi - yj - sy
                    ez = zi - zj - sz
                    if ex * ex + ey * ey + ez * ez <= sig * sig:
                        break
                    lo = hi
                    hi = hi + 4.0 * h / vn * (2.0 ** k)
                for k in range(200):
                    mid = 0.5 * (lo + hi)
                    if mid <= lo or mid >= hi:
                        break
                    xi, yi, zi, vzi = pos_at(i, mid, X, V, TP, RIDE, R, fp)
                    xj, yj, zj, vzj = pos_at(j, mid, X, V, TP, RIDE, R, fp)
                    ex = xi - xj - sx
                    ey = yi - yj - sy
                    ez = zi - zj - sz
                    if ex * ex + ey * ey + ez * ez <= sig * sig:
                        hi = mid
                    else:
                        lo = mid
                return hi, np.inf
            if h < 0.0:
                h = 0.0  # separating from a touch
        u = math.sqrt(ux * ux + uy * uy + uz * uz)
        # first order: |d'| <= u + a_max tau
        step = 2.0 * h / (u + math.sqrt(u * u + 2.0 * amax * h))
        # second order: d'' <= a_max + |u(tau)|^2 / d <= a_max + 4 u^2 / sig while tau <= u / a_max
        if u > 0.0:
            a2 = amax + 4.0 * u * u / sig
            dd = b / d
            s2 = (dd + math.sqrt(dd * dd + 2.0 * a2 * h)) / a2
            cap = u / amax if amax > 0.0 else np.inf
            if s2 > cap:
                s2 = cap
            if s2 > step:
                step = s2
        tau = tau + step
        if tau > tmax:
            return np.inf, np.inf
    return np.inf, tau


@njit(inline="always")
def crossing_time(i, X, V, RIDE, CC, fp, GF, GI):
    """Time until sphere i leaves its cell, and the code 2 axis + (1 if upwards)."""
    best = np.inf
    code = -1
    g = fp[F_G]
    for k in range(3):
        if k == 2 and RIDE[i]:
            continue  # the bottom cell holds the whole reach of a riding sphere
        lo, hi = cell_bounds(CC[i, k], k, GF, GI)
        if k < 2 or g == 0.0:
            v = V[i, k]
            if v > 0.0 and hi < np.inf:
                dt = (hi - X[i, k]) / v
                if dt < 0.0:
                    dt = 0.0
                if dt < best:
                    best = dt
                    code = 2 * k + 1
            elif v < 0.0 and lo > -np.inf:
                dt = (lo - X[i, k]) / v
                if dt < 0.0:
                    dt = 0.0
                if dt < best:
                    best = dt
                    code = 2 * k
        else:
            z = X[i, 2]
            vz = V[i, 2]
            if hi < np.inf and vz > 0.0:
                c = hi - z
                if c < 0.0:
                    c = 0.0
                disc = vz * vz - 2.0 * g * c
                if disc >= 0.0:
                    dt = 2.0 * c / (vz + math.sqrt(disc))
                    if dt < best:
                        best = dt
                        code = 5
            if lo > -np.inf:
                c = z - lo
                if c < 0.0:
                    c = 0.0
                dt = (vz + math.sqrt(vz * vz + 2.0 * g * c)) / g
                if dt < best:
                    best = dt
                    code = 4
    return best, code


@njit
def scan_pairs(i, t, o0, o1, o2, lone, tmax, X, V, TP, RIDE, R, CNT, CC, HEAD, NXT, fp, GF, GI,
               CNTR):
    """Earliest pair event of sphere i (at time t) with the spheres of the neighbouring cells.

    Offsets -1..1 on every axis, except on axis ``lone`` (0..2) where only offset o_lone is
    scanned (the new layer after a cell crossing); lone = -1 scans all 27 cells.
    Returns (absolute time, partner, partner's counter, kind, whether a riding pair was seen).
    """
    best = np.inf
    partner = -1
    pcnt = 0
    kind = K_NONE
    nonlin = False
    g = fp[F_G]
    riding = RIDE[i]
    ncx = GI[0]
    ncy = GI[1]
    ncz = GI[2]
    for ox in range(-1, 2):
        if lone == 0 and ox != o0:
            continue
        cx, sx, ok = wrap_cell(CC[i, 0] + ox, ncx, GI[3], GF[0])
        if not ok:
            continue
        for oy in range(-1, 2):
            if lone == 1 and oy != o1:
                continue
            cy, sy, ok = wrap_cell(CC[i, 1] + oy, ncy, GI[4], GF[1])
            if not ok:
                continue
            for oz in range(-1, 2):
                if lone == 2 and oz != o2:
                    continue
                cz, sz, ok = wrap_cell(CC[i, 2] + oz, ncz, GI[5], GF[2])
                if not ok:
                    continue
                j = HEAD[(cx * ncy + cy) * ncz + cz]
                while j >= 0:
                    if j != i:
                        if riding or RIDE[j]:
                            if riding and RIDE[j]:
                                tau = t - TP[j]
                                dx = X[i, 0] - (X[j, 0] + V[j, 0] * tau) - sx
                                dy = X[i, 1] - (X[j, 1] + V[j, 1] * tau) - sy
                                dz = R[i] - R[j] - sz
                                tc = t + pair_time_linear(dx, dy, dz, V[i, 0] - V[j, 0],
                                                          V[i, 1] - V[j, 1], 0.0, R[i] + R[j])
                                trc = np.inf
                            else:
                                nonlin = True
                                hor = best if best < tmax else tmax
                                tc, trc = pair_time_riding(i, j, sx, sy, sz, t, hor,
                                                           X, V, TP, RIDE, R, fp, CNTR)
                            if trc < best:
                                best = trc
                                kind = K_RECHECK
                                partner = -1
                            if tc < best:
                                best = tc
                                kind = K_PAIR
                                partner = j
                                pcnt = CNT[j]
                        else:
                            tau = t - TP[j]
                            dx = X[i, 0] - (X[j, 0] + V[j, 0] * tau) - sx
                            dy = X[i, 1] - (X[j, 1] + V[j, 1] * tau) - sy
                            dz = X[i, 2] - (X[j, 2] + tau * (V[j, 2] - 0.5 * g * tau)) - sz
                            dt = pair_time_linear(dx, dy, dz, V[i, 0] - V[j, 0], V[i, 1] - V[j, 1],
                                                  V[i, 2] - (V[j, 2] - g * tau), R[i] + R[j])
                            if t + dt < best:
                                best = t + dt
                                kind = K_PAIR
                                partner = j
                                pcnt = CNT[j]
                    j = NXT[j]
    return best, partner, pcnt, kind, nonlin


@njit(inline="always")
def scan_free(i, t, o0, o1, o2, lone, X, V, TP, RIDE, R, CNT, CC, HEAD, NXT, fp, GF, GI):
    """``scan_pairs`` for a free sphere among free ones (linear relative motion only): the fast
    path. Returns (time, partner, partner's counter, kind, riding_seen); when a riding neighbour
    is met it stops with riding_seen = True and the caller runs ``scan_pairs``."""
    best = np.inf
    partner = -1
    pcnt = 0
    g = fp[F_G]
    ncx = GI[0]
    ncy = GI[1]
    ncz = GI[2]
    xi0 = X[i, 0]
    xi1 = X[i, 1]
    xi2 = X[i, 2]
    vi0 = V[i, 0]
    vi1 = V[i, 1]
    vi2 = V[i, 2]
    ri = R[i]
    ax0 = -1 if lone != 0 else o0
    ax1 = 2 if lone != 0 else o0 + 1
    ay0 = -1 if lone != 1 else o1
    ay1 = 2 if lone != 1 else o1 + 1
    az0 = -1 if lone != 2 else o2
    az1 = 2 if lone != 2 else o2 + 1
    for ox in range(ax0, ax1):
        cx, sx, ok = wrap_cell(CC[i, 0] + ox, ncx, GI[3], GF[0])
        if not ok:
            continue
        for oy in range(ay0, ay1):
            cy, sy, ok = wrap_cell(CC[i, 1] + oy, ncy, GI[4], GF[1])
            if not ok:
                continue
            base = (cx * ncy + cy) * ncz
            for oz in range(az0, az1):
                cz, sz, ok = wrap_cell(CC[i, 2] + oz, ncz, GI[5], GF[2])
                if not ok:
                    continue
                j = HEAD[base + cz]
                while j >= 0:
                    if j != i:
                        if RIDE[j]:
                            return np.inf, -1, 0, K_NONE, True
                        tau = t - TP[j]
                        dx = xi0 - (X[j, 0] + V[j, 0] * tau) - sx
                        dy = xi1 - (X[j, 1] + V[j, 1] * tau) - sy
                        dz = xi2 - (X[j, 2] + tau * (V[j, 2] - 0.5 * g * tau)) - sz
                        tj = t + pair_time_linear(dx, dy, dz, vi0 - V[j, 0], vi1 - V[j, 1],
                                                  vi2 - (V[j, 2] - g * tau), ri + R[j])
                        # selects, not jumps: a new best is rare but unpredictable
                        better = tj < best
                        partner = select(better, j, partner)
                        best = select(better, tj, best)
                    j = NXT[j]
    if partner >= 0:
        pcnt = CNT[partner]
    return best, partner, pcnt, (K_PAIR if partner >= 0 else K_NONE), False


@njit(inline="always")
def _finish(i, t, best, kind, partner, pcnt, X, V, RIDE, R, CC, fp, ip, GF, GI,
            EVT, EVK, EVP, EVC, TREE, TT):
    """Add the floor, take-off and lid events to the best so far (absolute time) and schedule."""
    g = fp[F_G]
    if ip[I_FLOOR] and CC[i, 2] == 0:
        if RIDE[i]:
            tt = takeoff_time(t, g, fp[F_A], fp[F_W], fp[F_PHI])
            if tt < best:
                best = tt
                kind = K_TAKEOFF
                partner = -1
        else:
            tf, trc = floor_contact_time(t, X[i, 2], V[i, 2], R[i], g, fp[F_A], fp[F_W], fp[F_PHI],
                                         best)
            if tf < np.inf:
                best = tf
                kind = K_FLOOR
                partner = -1
            elif trc < best:
                best = trc
                kind = K_RECHECK
                partner = -1
    if ip[I_LID] and CC[i, 2] == GI[2] - 1 and not RIDE[i]:
        tl = t + lid_contact_time(X[i, 2], V[i, 2], R[i], g, GF[9])
        if tl < best:
            best = tl
            kind = K_LID
            partner = -1
    EVT[i] = best
    EVK[i] = kind
    EVP[i] = partner
    EVC[i] = pcnt
    tree_update(TREE, TT, best, i, ip[I_P])


@njit(inline="always")
def predict(i, t, k, up, arrays):
    """Schedule sphere i's next event (i is at time t) in the run ``arrays`` (a
    ``_packing.LoopArrays``). k = -1: full scan of the 27 cells, whose
    best pair event is also kept as i's candidate (PT, PP, PC, PK). k = 0..2: i has just crossed
    into a new cell along axis k (upwards if up).

    After a crossing, if i's candidate from its last full scan is still valid (the partner has
    not changed velocity since; or there was none), every pair event with the cells i still
    neighbours is either that candidate or later than it, so only the new layer of 9 cells is
    scanned. A stale candidate, or one computed with a riding partner (horizon-limited), forces a
    full scan.

    Inlined at its call sites (an out-of-line call would copy the record per prediction)."""
    a = arrays
    X, V, TP, RIDE, R, CNT, CC, HEAD, NXT = a.X, a.V, a.TP, a.RIDE, a.R, a.CNT, a.CC, a.HEAD, a.NXT
    fp, ip, GF, GI, CNTR = a.fp, a.ip, a.GF, a.GI, a.CNTR
    EVT, EVK, EVP, EVC, TREE, TT = a.EVT, a.EVK, a.EVP, a.EVC, a.TREE, a.TT
    PT, PP, PC, PK = a.PT, a.PP, a.PC, a.PK
    pk = PK[i]
    if k >= 0 and (pk < 0 or RIDE[i] or (pk == K_PAIR and CNT[PP[i]] != PC[i])):
        k = -1
    dtc, code = crossing_time(i, X, V, RIDE, CC, fp, GF, GI)
    tcr = t + dtc
    nonlin = True
    if not RIDE[i]:
        o = 1 if up else -1
        tp_, pp, pc, pk, nonlin = scan_free(i, t, o, o, o, k, X, V, TP, RIDE, R, CNT, CC, HEAD,
                                            NXT, fp, GF, GI)
    if nonlin:
        # a riding sphere takes part: the general scan, always over the 27 cells
        k = -1
        tp_, pp, pc, pk, nonlin = scan_pairs(i, t, 0, 0, 0, -1, tcr, X, V, TP, RIDE, R, CNT, CC,
                                             HEAD, NXT, fp, GF, GI, CNTR)
    if k < 0:
        PT[i] = tp_
        PP[i] = pp
        PC[i] = pc
        PK[i] = -1 if nonlin else pk
    elif tp_ < PT[i]:
        PT[i] = tp_
        PP[i] = pp
        PC[i] = pc
        PK[i] = pk
    else:
        tp_ = PT[i]
        pp = PP[i]
        pc = PC[i]
        pk = PK[i]
    if not (tp_ <= tcr):  # the cell crossing comes first
        tp_ = tcr
        pk = K_CELL
        pp = code
        pc = 0
    _finish(i, t, tp_, pk, pp, pc, X, V, RIDE, R, CC, fp, ip, GF, GI, EVT, EVK, EVP, EVC, TREE, TT)


@njit
def _book_height(zc, de, LED_H, amount, nb):
    if nb > 0 and zc >= de[0] and zc < de[nb]:
        k = np.searchsorted(de, zc, side="right") - 1
        if k >= 0 and k < nb:
            LED_H[k] += amount


@njit
def _overlap_check(i, t, X, V, TP, RIDE, R, CC, HEAD, NXT, fp, GF, GI, diag):
    """Largest overlap of sphere i with its neighbours, as a fraction of the contact distance."""
    xi, yi, zi, _ = pos_at(i, t, X, V, TP, RIDE, R, fp)
    worst = 0.0
    for ox in range(-1, 2):
        for oy in range(-1, 2):
            for oz in range(-1, 2):
                cx = CC[i, 0] + ox
                cy = CC[i, 1] + oy
                cz = CC[i, 2] + oz
                ok = True
                for k, c in ((0, cx), (1, cy), (2, cz)):
                    if (c < 0 or c >= GI[k]) and not GI[3 + k]:
                        ok = False
                if not ok:
                    continue
                cx %= GI[0]
                cy %= GI[1]
                cz %= GI[2]
                j = HEAD[(cx * GI[1] + cy) * GI[2] + cz]
                while j >= 0:
                    if j != i:
                        xj, yj, zj, _ = pos_at(j, t, X, V, TP, RIDE, R, fp)
                        d0 = xi - xj
                        d1 = yi - yj
                        d2 = zi - zj
                        d0 = min_image(d0, 0, GF, GI)
                        d1 = min_image(d1, 1, GF, GI)
                        d2 = min_image(d2, 2, GF, GI)
                        s = R[i] + R[j]
                        ov = 1.0 - math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) / s
                        if ov > worst:
                            worst = ov
                            diag[1] = i
                            diag[2] = j
                    j = NXT[j]
    return worst
