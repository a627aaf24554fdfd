"""The compiled stepping loop of softdem (private: plain arrays and scalars only).

One step of velocity Verlet, kick-drift-force-kick, as LAMMPS / LIGGGHTS ``nve/sphere``:

    v_h   = v_k + (dt/2) a_k,        x_{k+1} = x_k + dt v_h,
    a_{k+1} = a(x_{k+1}, v_h),       v_{k+1} = v_h + (dt/2) a_{k+1},

and the same for the spins when some friction is nonzero.  The velocity-dependent forces
(damping; the tangential increment dt v_t) use v_h: first order in the damping force, but
stable up to omega dt < 2 (sqrt(1 + zeta^2) - zeta) (``contact.damped_step_limit``; a predicted
v_{k+1} would halve that limit); the default step obeys the co-rotating tangential modes that
reach it first (``contact.damping_time_step``).

Ledger: the kinetic energy a force F_k applied at step k adds is exactly dt F_k . v_k (its two
half kicks), so the work of every dissipative force is booked as dt F_k . v_{k+1} after the
second kick (per particle) and the floor work as dt F_floor . s'(t_k); the ledger adds the end
corrections dt/2 (P_0 - P_last) when read, and the discrete bookings of
``contact.hertz_mindlin`` as they occur.  What remains in the residual is the integrator's
error on the elastic energy (``softdem.Ledger``).

Blocks: the force pass gathers the live contacts' inputs into a block, runs the block's contact
law as one vector loop (``_law_block``), adds its forces in entry order (``_scatter_block``) and
then finishes and drifts the rows whose contacts are all added (``_close_rows``): every
floating-point operation on a particle is in the order of one contact at a time.

Parallelism: the force loop runs over ``chunks`` (row ranges of equal estimated work,
``neighbours.rebuild``), each with its own force buffer and ledger partials summed in a fixed
order: no race, and the arithmetic depends on the chunks only.  A step is two passes: the
forces (each chunk finishing the particles only it adds to), then the thin layer above each
chunk boundary (``_pass``).  ``par``: SERIAL; LAUNCHES, a parallel region per pass; REGION,
one OpenMP region per call whose threads meet at spin barriers (``_barrier``), thread 0 doing
the serial parts; a region whose threads do not all start leaves untouched and the call
continues with LAUNCHES (``out[O_FALLBACK] = 1``).  All three give the same arithmetic.

Statuses: 0 done, 1 overlap beyond the bound, 2 non-finite value, 3 neighbour list full
(``out[O_NEED]`` holds the needed size; the state is at a step boundary and untouched), 4 a
thread of a parallel region stalled at a barrier.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._barrier import NBAR, SPUN, rendezvous, wait
from ._jit import njit, njit_inline, njit_parallel, prange
from .contact import R_EULER_FLOOR, hertz_mindlin
from .neighbours import _min_image, rebuild, X, V, W, F, T, R_, M_, IM_, II_, OWN_

OK, OVERLAP, NONFINITE, OVERFLOW, STALL = 0, 1, 2, 3, 4
# par: how the chunks run
SERIAL, LAUNCHES, REGION = 0, 1, 2
# out: the call's report: steps done, (unused), the capacity the list needs, the overlap's
# particle a and partner b (-1 floor, -2 lid; or the non-finite particle), the overlap [radius],
# the region's fallback flag, the pauses spent at its barriers
O_DONE, O_NEED, O_A, O_B, O_OVERLAP, O_FALLBACK, O_PAUSES = 0, 2, 3, 4, 5, 6, 7
# si: the shared integers of a long parallel region
S_STATUS, S_STOP, S_FALLBACK = 0, 1, 2



class Params(NamedTuple):
    """The run's constants, read by name in the kernels (SI units).

    ``pp_*`` (pairs) and ``pf_*`` (floor and lid contacts) are ``contact.pair_constants``:
    2E*, 8G* [Pa], the damping coefficients (c = coef sqrt(S m*); ``ct`` < 0: c_t = c_n) and
    mu.  The floor is at A sin(omega t + phase), t = t0 + k dt at step k; ``nbin``: bins of the
    dissipation by height (0: not booked); ``nsbin``: bins of the collisional stress and heat
    flux by height (0: not booked; ``_book_stress``); ``rules`` the ``contact.ContactRules``
    flags."""
    dt: float
    gravity: float
    skin: float
    overlap_bound: float
    pp_e2: float
    pp_g8: float
    pp_cn: float
    pp_ct: float
    pp_mu: float
    pf_e2: float
    pf_g8: float
    pf_cn: float
    pf_ct: float
    pf_mu: float
    floor_amplitude: float
    floor_omega: float
    floor_phase: float
    lid: float
    t0: float
    has_floor: bool
    has_lid: bool
    rotation: bool
    clamp: bool
    nbin: int
    nsbin: int
    rules: int


def make_params(dt, gravity, skin, overlap_bound, pp, pf, floor=None, lid=None, t0=0.0,
                rotation=False, clamp=False, nbin=0, nsbin=0, rules=0):
    """Params with every field of its declared type (one compiled signature); ``pp``, ``pf``
    the tuples of ``contact.pair_constants``, ``floor`` a ``softdem.Floor`` or None, ``lid``
    its height [m] or None."""
    A, om, ph = (0.0, 0.0, 0.0) if floor is None else (floor.amplitude, floor.omega, floor.phase)
    return Params(float(dt), float(gravity), float(skin), float(overlap_bound),
                  *(float(v) for v in pp), *(float(v) for v in pf), float(A), float(om),
                  float(ph), 0.0 if lid is None else float(lid), float(t0), floor is not None,
                  lid is not None, bool(rotation), bool(clamp), int(nbin), int(nsbin),
                  int(rules))

NB = 15         # force buffer: force, torque, damping normal force, booked tangential force, its torque
# acc layout (per chunk, per step)
A_FLOOR, A_PPN, A_PPT, A_PFN, A_PFT, A_QPPT, A_QPFT, A_FFLOOR, A_FLID = range(9)
NACC = 9
NPOW = 5        # the first five are powers


class StepArrays(NamedTuple):
    """The arrays of a run that ``advance`` and ``advance_region`` step (all owned by the
    ``Simulation``; row a is particle a in cell order, ``ids[a]`` its id in the State).

    pa (N, NPA): x, v, w, force, torque (``neighbours.X, V, W, F, T``); pc (N, NPC): radius,
    mass, 1/m, 1/I, the 'own' flag; ph (N, NPH): floor and lid tangential history and flags;
    ids (N,); xref (N, 3) the positions at the last rebuild.  The neighbour list (CSR): start
    (N + 1,), nbr, hist (entries, NH), esrr = sqrt(R*), esmm = sqrt(m*) per entry, and the
    rebuild's scratch n_start, n_nbr, n_hist, perm, inv, cell, cstart, tmp.  The chunks:
    bounds, pbounds (chunks + 1,) row ranges of the force pass and of the second pass; fb
    (chunks, N, NB) force buffers; pfb (N, 6) wall forces; acc (chunks, NACC), acc2
    (2 chunks, 4) ledger partials; dh (chunks, max(1, nbin) + 3 nsbin) the dissipation by
    height, then the stress rows zz, xx, heat (``_book_stress``); diag, bad the
    overlap and non-finite reports; dmax (2 chunks,) squared displacements since the rebuild.
    The box: box (3,) lengths, periodic (3,), ncell (3,) cells per axis; edges the dissipation
    bins' nbin + 1 edges (one 0 when nbin = 0), then the stress bins' nsbin + 1.  counters [steps, rebuilds, mid-step flag]; led (NPOW,) the ledger's power
    integrals; plast (NACC,) the last step's powers; out (8,) the call's report (steps done,
    needed capacity, overlap pair and size, fallback flag, barrier pauses)."""
    pa: np.ndarray
    pc: np.ndarray
    ph: np.ndarray
    ids: np.ndarray
    xref: np.ndarray
    start: np.ndarray
    nbr: np.ndarray
    hist: np.ndarray
    esrr: np.ndarray
    esmm: np.ndarray
    n_start: np.ndarray
    n_nbr: np.ndarray
    n_hist: np.ndarray
    perm: np.ndarray
    inv: np.ndarray
    cell: np.ndarray
    cstart: np.ndarray
    tmp: np.ndarray
    bounds: np.ndarray
    pbounds: np.ndarray
    fb: np.ndarray
    pfb: np.ndarray
    acc: np.ndarray
    acc2: np.ndarray
    dh: np.ndarray
    diag: np.ndarray
    bad: np.ndarray
    dmax: np.ndarray
    box: np.ndarray
    periodic: np.ndarray
    ncell: np.ndarray
    edges: np.ndarray
    counters: np.ndarray
    led: np.ndarray
    plast: np.ndarray
    out: np.ndarray


@njit_inline
def _n_cross(nx, ny, nz, fx, fy, fz):
    """n x f: a tangential force f at the contact point exerts -R (n x f) on a sphere of radius
    R on either side (the scalars stay in registers: no array crosses the call)."""
    return ny * fz - nz * fy, nz * fx - nx * fz, nx * fy - ny * fx


@njit_inline
def _torque_pair(fbc, a, b, q, ra, rb, cx, cy, cz):
    """A tangential force f at the contact point, n from b to a, c = n x f: the torque
    -R (n x f) on both spheres, added to columns q..q+2 of rows a and b (the same on either
    side: f acts on a, -f at the opposite branch vector on b)."""
    fbc[a, q] -= ra * cx
    fbc[a, q + 1] -= ra * cy
    fbc[a, q + 2] -= ra * cz
    fbc[b, q] -= rb * cx
    fbc[b, q + 1] -= rb * cy
    fbc[b, q + 2] -= rb * cz


@njit
def _bin(edges, z):
    if z < edges[0] or z >= edges[edges.shape[0] - 1]:
        return -1
    return np.searchsorted(edges, z, side="right") - 1


@njit
def _book_stress(dh, c, col, nsbin, sedges, za, dx, dy, dz, fx, fy, fz, sx, sy, sz, dt):
    """One contact's step into the stress columns of dh[c] (from ``col``: rows zz, xx, heat of
    nsbin bins each): r_z F_z dt, (r_x F_x + r_y F_y) dt / 2 and r_z F . (v_i + v_j) dt / 2,
    r = x_i - x_j (minimum image), F the force on i, s = v_i + v_j, spread over the segment
    from z_j = z_i - r_z to z_i by the fraction of its z-extent in each bin (method of planes,
    Irving & Kirkwood, J. Chem. Phys. 18, 817 (1950); Todd, Evans & Daivis, Phys. Rev. E 52,
    1627 (1995)); a level segment goes wholly to its bin."""
    wzz = dz * fz * dt
    wxx = 0.5 * (dx * fx + dy * fy) * dt
    whz = 0.5 * dz * (fx * sx + fy * sy + fz * sz) * dt
    zb = za - dz
    lo = min(za, zb)
    hi = max(za, zb)
    if hi == lo:
        ib = _bin(sedges, lo)
        if ib >= 0:
            dh[c, col + ib] += wzz
            dh[c, col + nsbin + ib] += wxx
            dh[c, col + 2 * nsbin + ib] += whz
        return
    if hi <= sedges[0] or lo >= sedges[nsbin]:
        return
    inv = 1.0 / (hi - lo)
    ib = _bin(sedges, lo) if lo >= sedges[0] else 0
    while ib < nsbin and sedges[ib] < hi:
        f = (min(hi, sedges[ib + 1]) - max(lo, sedges[ib])) * inv
        dh[c, col + ib] += f * wzz
        dh[c, col + nsbin + ib] += f * wxx
        dh[c, col + 2 * nsbin + ib] += f * whz
        ib += 1


# The force pass gathers each live contact's inputs into a block of up to BLK contacts (one
# field after another, BST apart: compile-time offsets, so that LLVM proves the fields apart
# and vectorizes the law, ``_law_block``), evaluates the block's contact law in one vector
# loop, and adds its forces to the buffers in entry order (``_scatter_block``): the same
# arithmetic in the same order as one contact at a time, so the trajectory is bit for bit the
# same.  One contact at a time, the law's five square roots and four divisions run in
# sequence behind the slide test's jump; in the vector loop they overlap.
BLK = 128
# the field stride, padded: fields 1 KiB apart fall in the same few L1 sets and alias in the
# 4 KiB store-forwarding check
BST = BLK + 8
NBF = 43            # fields
# the fields' offsets in the block, unsigned (with a signed index numba emits the
# negative-index wraparound for every access the entry loop makes)
(B_DX, B_DY, B_DZ, B_RS, B_VX, B_VY, B_VZ, B_SX, B_SY, B_SZ, B_H0, B_H1, B_H2, B_SP, B_STK,
 B_SRR, B_SMM,                                   # inputs, from the entry loop
 B_AL, B_NX, B_NY, B_NZ, B_UX, B_UY, B_UZ, B_FX, B_FY, B_FZ, B_FD, B_BX, B_BY, B_BZ, B_CX,
 B_CY, B_CZ, B_EX, B_EY, B_EZ, B_G0, B_G1, B_G2, B_ST, B_QT, B_FL,  # outputs of the law
 ) = (np.uint64(q * BST) for q in range(NBF))
# the contacts' indices (bi): entry k, particles a and b
I_A, I_B = np.uint64(BST), np.uint64(2 * BST)
# the row sums of _close_rows (sums)
(S_PW, S_QPF, S_FFL, S_FLD, S_EPPN, S_EPPT, S_EPFN, S_EPFT, S_DM, S_BD) = range(10)
NSUM = 10


@njit
def _law_block(blk, n, rot, e2, g8, cn, ct, mu, clamp, dtinc, gdt, rules):
    """The contact law of the block's first n contacts (``contact.hertz_mindlin``), inputs
    and outputs in the fields of ``blk`` (B_*), under the ``contact.ContactRules`` flags
    ``rules``."""
    if rules == 0:
        # softdem's rules as a constant: the rules' branches fold away in the vector loop
        # (if-converted, each would cost its selects on every contact)
        _law_rows(blk, n, rot, e2, g8, cn, ct, mu, clamp, dtinc, gdt, 0)
    else:
        _law_rows(blk, n, rot, e2, g8, cn, ct, mu, clamp, dtinc, gdt, rules)


@njit_inline
def _law_rows(blk, n, rot, e2, g8, cn, ct, mu, clamp, dtinc, gdt, rules):
    """_law_block's loop: one loop without stores between fields that could overlap, which
    LLVM vectorizes (if-converting the law's branches: both outcomes computed, the same
    bits)."""
    for jj in range(n):
        j = np.uint64(jj)
        dx = blk[B_DX + j]
        dy = blk[B_DY + j]
        dz = blk[B_DZ + j]
        d2 = dx * dx + dy * dy + dz * dz
        d = math.sqrt(d2)
        inv = 1.0 / d
        nx = dx * inv
        ny = dy * inv
        nz = dz * inv
        alpha = blk[B_RS + j] - d
        # relative velocity of the contact point (half-step velocities):
        # v_i - v_j - (R_i w_i + R_j w_j) x n
        vhx = blk[B_VX + j]
        vhy = blk[B_VY + j]
        vhz = blk[B_VZ + j]
        if rot:
            sx = blk[B_SX + j]
            sy = blk[B_SY + j]
            sz = blk[B_SZ + j]
            vhx -= sy * nz - sz * ny
            vhy -= sz * nx - sx * nz
            vhz -= sx * ny - sy * nx
        (fn, ftx, fty, ftz, h0, h1, h2, st, fel, p_n, p_t, q_t, bx, by, bz, stk) = hertz_mindlin(
            alpha, nx, ny, nz, vhx, vhy, vhz, vhx, vhy, vhz,
            blk[B_H0 + j], blk[B_H1 + j], blk[B_H2 + j], blk[B_SP + j],
            blk[B_SRR + j], blk[B_SMM + j], e2, g8, cn, ct, mu, clamp, dtinc,
            blk[B_STK + j], gdt, rules)
        blk[B_AL + j] = alpha
        blk[B_NX + j] = nx
        blk[B_NY + j] = ny
        blk[B_NZ + j] = nz
        blk[B_UX + j] = vhx
        blk[B_UY + j] = vhy
        blk[B_UZ + j] = vhz
        blk[B_FX + j] = fn * nx + ftx
        blk[B_FY + j] = fn * ny + fty
        blk[B_FZ + j] = fn * nz + ftz
        blk[B_FD + j] = fn - fel
        blk[B_BX + j] = bx
        blk[B_BY + j] = by
        blk[B_BZ + j] = bz
        cx, cy, cz = _n_cross(nx, ny, nz, ftx, fty, ftz)
        blk[B_CX + j] = cx
        blk[B_CY + j] = cy
        blk[B_CZ + j] = cz
        ex, ey, ez = _n_cross(nx, ny, nz, bx, by, bz)
        blk[B_EX + j] = ex
        blk[B_EY + j] = ey
        blk[B_EZ + j] = ez
        blk[B_G0 + j] = h0
        blk[B_G1 + j] = h1
        blk[B_G2 + j] = h2
        blk[B_ST + j] = st
        blk[B_QT + j] = q_t
        blk[B_FL + j] = stk


@njit
def _scatter_block(blk, bi, n, c, fbc, hist, pa, pc, rot, diag, ob, nbin, edges, dh, dtinc):
    """Add the block's first n contacts (evaluated by ``_law_block``) to the force buffer
    fbc, in entry order; store their histories; check their overlaps; book their dissipation
    by height when asked.  Returns the sum of their discrete tangential amounts q_t."""
    qpp = 0.0
    for jj in range(n):
        j = np.uint64(jj)
        k = np.uint64(bi[j])
        a = np.uint64(bi[I_A + j])
        b = np.uint64(bi[I_B + j])
        ra = pc[a, R_]
        rb = pc[b, R_]
        alpha = blk[B_AL + j]
        if alpha > ob * min(ra, rb):
            if diag[c, 0] == 0.0 or alpha / min(ra, rb) > diag[c, 3]:
                diag[c, 0] = 1.0
                diag[c, 1] = a
                diag[c, 2] = b
                diag[c, 3] = alpha / min(ra, rb)
        nx = blk[B_NX + j]
        ny = blk[B_NY + j]
        nz = blk[B_NZ + j]
        fx = blk[B_FX + j]
        fy = blk[B_FY + j]
        fz = blk[B_FZ + j]
        fbc[a, 0] += fx
        fbc[a, 1] += fy
        fbc[a, 2] += fz
        fbc[b, 0] -= fx
        fbc[b, 1] -= fy
        fbc[b, 2] -= fz
        fd = blk[B_FD + j]
        fbc[a, 6] += fd * nx
        fbc[a, 7] += fd * ny
        fbc[a, 8] += fd * nz
        fbc[b, 6] -= fd * nx
        fbc[b, 7] -= fd * ny
        fbc[b, 8] -= fd * nz
        bx = blk[B_BX + j]
        by = blk[B_BY + j]
        bz = blk[B_BZ + j]
        q_t = blk[B_QT + j]
        if rot:
            fbc[a, 9] += bx
            fbc[a, 10] += by
            fbc[a, 11] += bz
            fbc[b, 9] -= bx
            fbc[b, 10] -= by
            fbc[b, 11] -= bz
            # the torques of the booked force and of the tangential force
            _torque_pair(fbc, a, b, 12, ra, rb, blk[B_EX + j], blk[B_EY + j],
                         blk[B_EZ + j])
            hist[k, 0] = blk[B_G0 + j]
            hist[k, 1] = blk[B_G1 + j]
            hist[k, 2] = blk[B_G2 + j]
            hist[k, 3] = blk[B_ST + j]
            hist[k, 4] = blk[B_FL + j]
            _torque_pair(fbc, a, b, 3, ra, rb, blk[B_CX + j], blk[B_CY + j],
                         blk[B_CZ + j])
            qpp += q_t
        if nbin > 0:
            ib = _bin(edges, pa[a, 2] - (ra - 0.5 * alpha) * nz)
            if ib >= 0:
                # the work of the dissipative forces at v_{k+1} ~ v_h + (dt/2) a_k
                # (what the ledger books exactly per particle), plus the spring terms
                hh = 0.5 * dtinc
                ux = blk[B_UX + j] + hh * (pa[a, F] * pc[a, IM_] - pa[b, F] * pc[b, IM_])
                uy = blk[B_UY + j] + hh * (pa[a, F + 1] * pc[a, IM_] - pa[b, F + 1] * pc[b, IM_])
                uz = blk[B_UZ + j] + hh * (pa[a, F + 2] * pc[a, IM_] - pa[b, F + 2] * pc[b, IM_])
                if rot:
                    sx = hh * (ra * pa[a, T] * pc[a, II_] + rb * pa[b, T] * pc[b, II_])
                    sy = hh * (ra * pa[a, T + 1] * pc[a, II_] + rb * pa[b, T + 1] * pc[b, II_])
                    sz = hh * (ra * pa[a, T + 2] * pc[a, II_] + rb * pa[b, T + 2] * pc[b, II_])
                    ux -= sy * nz - sz * ny
                    uy -= sz * nx - sx * nz
                    uz -= sx * ny - sy * nx
                pw_ = -(fd * (ux * nx + uy * ny + uz * nz) + bx * ux + by * uy + bz * uz)
                dh[c, ib] += dtinc * pw_ + q_t
    return qpp


@njit
def _stress_block(blk, bi, n, c, pa, dh, col, nsbin, sedges, dt):
    """Book the stress of the block's first n contacts (``_book_stress``), after
    ``_scatter_block`` and before their rows are closed: pa then holds v_{k+1/2} of both
    spheres (neither is finished before its block is added)."""
    for jj in range(n):
        j = np.uint64(jj)
        a = np.uint64(bi[I_A + j])
        b = np.uint64(bi[I_B + j])
        _book_stress(dh, c, col, nsbin, sedges, pa[a, 2], blk[B_DX + j], blk[B_DY + j],
                     blk[B_DZ + j], blk[B_FX + j], blk[B_FY + j], blk[B_FZ + j],
                     pa[a, V] + pa[b, V], pa[a, V + 1] + pa[b, V + 1], pa[a, V + 2] + pa[b, V + 2],
                     dt)


@njit
def _close_rows(c, r0, r1, forces, finish, kick, drift, cown, sums, pa, pc, ph, bounds, fb,
                pfb, dh, diag, xref, prm, zf, vf, vfh, dtinc, edges):
    """The end of rows r0..r1 of a pass (see _pass): with ``forces`` each particle's wall
    contacts (floor, lid) into fb[c] and pfb; then, where this pass finishes the particle,
    its finish and its drift.  The pass's running sums (S_*) are in ``sums``; returns cown,
    the last chunk whose buffer can hold a part of the particle's force."""
    nch = fb.shape[0]
    fbc = fb[c]
    late = finish and not forces
    rot = prm.rotation
    clamp = prm.clamp
    nbin = prm.nbin
    ob = prm.overlap_bound
    dt = prm.dt
    hdt = 0.5 * dt
    g = prm.gravity
    e2f, g8f, cnf, ctf, muf = prm.pf_e2, prm.pf_g8, prm.pf_cn, prm.pf_ct, prm.pf_mu
    zl = prm.lid
    has_floor = prm.has_floor
    has_lid = prm.has_lid
    has_walls = has_floor or has_lid
    pw = sums[S_PW]
    qpf = sums[S_QPF]
    ffl = sums[S_FFL]
    fld = sums[S_FLD]
    eppn = sums[S_EPPN]
    eppt = sums[S_EPPT]
    epfn = sums[S_EPFN]
    epft = sums[S_EPFT]
    dm = sums[S_DM]
    bd = np.int64(sums[S_BD])
    # unsigned rows: numba emits no negative-index wraparound for them
    for a in range(np.uint64(r0), np.uint64(r1)):
        if forces and has_walls:
            ra = pc[a, R_]
            za = pa[a, 2]
            # pfb[a] is all zero here: it is written only at a wall contact and cleared
            # where that particle is finished (which spares a sweep per particle and step)
            for side in range(2):
                if side == 0:
                    if not has_floor:
                        continue
                    alpha = ra - (za - zf)
                    sg = 1.0
                    o = 0
                    zc = zf
                    # the contact law sees half-step velocities: the floor's at t - dt/2
                    vwall = vfh
                else:
                    if not has_lid:
                        continue
                    alpha = ra - (zl - za)
                    sg = -1.0
                    o = 4
                    zc = zl
                    vwall = 0.0
                if alpha <= 0.0:
                    # as for a pair: a spring has S_t > 0 from its first step
                    if ph[a, o + 3] != 0.0:
                        qq = 0.5 * ph[a, o + 3] * (ph[a, o] ** 2 + ph[a, o + 1] ** 2 + ph[a, o + 2] ** 2)
                        qpf += qq
                        if nbin > 0:
                            ib = _bin(edges, zc)
                            if ib >= 0:
                                dh[c, ib] += qq
                        for q in range(4):
                            ph[a, o + q] = 0.0
                        ph[a, 8 + side] = 0.0
                    continue
                if alpha > ob * ra:
                    if diag[c, 0] == 0.0 or alpha / ra > diag[c, 3]:
                        diag[c, 0] = 1.0
                        diag[c, 1] = a
                        diag[c, 2] = -1.0 - side
                        diag[c, 3] = alpha / ra
                # n = (0, 0, sg); contact point velocity v - R w x n - v_wall
                vhx = pa[a, V]
                vhy = pa[a, V + 1]
                vhz = pa[a, V + 2] - vwall
                if rot:
                    vhx -= sg * ra * pa[a, W + 1]
                    vhy += sg * ra * pa[a, W]
                (fn, ftx, fty, ftz, h0, h1, h2, st, fel, p_n, p_t, q_t, bx, by, bz, stk) = hertz_mindlin(
                    alpha, 0.0, 0.0, sg, vhx, vhy, vhz, vhx, vhy, vhz,
                    ph[a, o], ph[a, o + 1], ph[a, o + 2], ph[a, o + 3],
                    math.sqrt(ra), math.sqrt(pc[a, M_]), e2f, g8f, cnf, ctf, muf, clamp, dtinc,
                    ph[a, 8 + side], dt, prm.rules)
                fz = sg * fn + ftz
                pfb[a, side] += sg * (fn - fel)
                pfb[a, 2] += bx
                pfb[a, 3] += by
                pfb[a, 4] += ra * sg * by
                pfb[a, 5] -= ra * sg * bx
                fbc[a, 0] += ftx
                fbc[a, 1] += fty
                fbc[a, 2] += fz
                if side == 0:
                    pw += fz * vf
                    ffl += fz
                else:
                    fld += fz
                if rot:
                    ph[a, o] = h0
                    ph[a, o + 1] = h1
                    ph[a, o + 2] = h2
                    ph[a, o + 3] = st
                    ph[a, 8 + side] = stk
                    # torque -R (n x F_t), n = (0, 0, sg)
                    fbc[a, 3] += ra * sg * fty
                    fbc[a, 4] -= ra * sg * ftx
                    qpf += q_t
                if nbin > 0:
                    ib = _bin(edges, zc)
                    if ib >= 0:
                        hh = 0.5 * dtinc
                        ux = vhx + hh * pa[a, F] * pc[a, IM_]
                        uy = vhy + hh * pa[a, F + 1] * pc[a, IM_]
                        uz = pa[a, V + 2] + hh * pa[a, F + 2] * pc[a, IM_] - (vf if side == 0 else 0.0)
                        if rot:
                            ux -= sg * ra * hh * pa[a, T + 1] * pc[a, II_]
                            uy += sg * ra * hh * pa[a, T] * pc[a, II_]
                        pw_ = -(sg * (fn - fel) * uz + bx * ux + by * uy)
                        dh[c, ib] += dtinc * pw_ + q_t
        # which pass finishes (and drifts) particle a: see _pass
        if forces:
            mine = c == 0 or pc[a, OWN_] != 0.0
        elif late:
            mine = pc[a, OWN_] == 0.0
        else:
            mine = True
        fin = finish and mine
        if fin:
            while cown + 1 < nch and bounds[cown + 1] <= np.int64(a):
                cown += 1
            # the buffers holding a's force: chunks 0..cown, or (finished in the force pass)
            # its own chunk's alone; the others' rows of a are zero, so skipping them changes
            # no bit
            u0 = cown if forces else 0
            im = pc[a, IM_]
            for q in range(3):
                s = fb[u0, a, q]
                for u in range(u0 + 1, cown + 1):
                    s += fb[u, a, q]
                if q == 2:
                    s -= pc[a, M_] * g
                pa[a, F + q] = s
                h = hdt * s * im
                if kick:
                    pa[a, V + q] += h
                v = pa[a, V + q]
                if not (abs(v) < np.inf):
                    bd = np.int64(a)
                sd = fb[u0, a, 6 + q]
                for u in range(u0 + 1, cown + 1):
                    sd += fb[u, a, 6 + q]
                eppn += sd * v
            vz = pa[a, V + 2]
            # a wall contact of this step (the force pass's test, alpha <= 0 skips, on the
            # same position, so that a NaN position counts as walled there and here): only
            # then does pfb[a] hold anything
            ra = pc[a, R_]
            walled = ((has_floor and not (ra - (pa[a, 2] - zf) <= 0.0))
                      or (has_lid and not (ra - (zl - pa[a, 2]) <= 0.0)))
            if walled:
                epfn += pfb[a, 0] * (vz - vf) + pfb[a, 1] * vz
            if rot:
                ii = pc[a, II_]
                for q in range(3):
                    s = fb[u0, a, 3 + q]
                    for u in range(u0 + 1, cown + 1):
                        s += fb[u, a, 3 + q]
                    pa[a, T + q] = s
                    if kick:
                        pa[a, W + q] += hdt * s * ii
                    w = pa[a, W + q]
                    if not (abs(w) < np.inf):
                        bd = np.int64(a)
                    sb = fb[u0, a, 9 + q]
                    st = fb[u0, a, 12 + q]
                    for u in range(u0 + 1, cown + 1):
                        sb += fb[u, a, 9 + q]
                        st += fb[u, a, 12 + q]
                    eppt += sb * pa[a, V + q] + st * w
                if walled:
                    epft += (pfb[a, 2] * pa[a, V] + pfb[a, 3] * pa[a, V + 1]
                             + pfb[a, 4] * pa[a, W] + pfb[a, 5] * pa[a, W + 1])
            if walled:
                for q in range(6):
                    pfb[a, q] = 0.0
            # every buffer row that holds something of particle a has now been read (a chunk
            # u adds to rows >= bounds[u] only, and u <= cown for those): clear them for the
            # next step's force pass
            for u in range(u0, cown + 1):
                for q in range(NB):
                    fb[u, a, q] = 0.0
        if drift and mine:
            im = pc[a, IM_]
            d2 = 0.0
            for q in range(3):
                h = hdt * pa[a, F + q] * im
                vh = pa[a, V + q] + h
                pa[a, V + q] = vh
                pa[a, X + q] += dt * vh
                e = pa[a, X + q] - xref[a, q]
                d2 += e * e
            if d2 > dm:
                dm = d2
            if rot:
                ii = pc[a, II_]
                for q in range(3):
                    pa[a, W + q] += hdt * pa[a, T + q] * ii
    sums[S_PW] = pw
    sums[S_QPF] = qpf
    sums[S_FFL] = ffl
    sums[S_FLD] = fld
    sums[S_EPPN] = eppn
    sums[S_EPPT] = eppt
    sums[S_EPFN] = epfn
    sums[S_EPFT] = epft
    sums[S_DM] = dm
    sums[S_BD] = bd
    return cown


@njit
def _pass(c, lo, hi, forces, finish, arrays, prm, zf, vf, vfh, dtinc, kick, drift):
    """One pass over the rows lo..hi of the run ``arrays`` (``StepArrays``).

    With ``forces``: the contact forces of these rows (chunk c: the rows bounds[c]..
    bounds[c + 1]) into fb[c], ledger partials into acc[c].  With ``finish``: each particle's
    step is finished once its force is complete (the buffers of chunks 0..cown hold all of
    it): sum them (fixed order), add gravity, second half kick; the exact work of the
    dissipative forces, dt F . v_{k+1}, into acc2[slot] (pp normal, pp tangential, pf normal,
    pf tangential), a non-finite particle index into bad[slot].  With ``drift`` (after the
    finish, or alone for the first step of a call): the next step's first half kick and
    drift, and the largest squared displacement since the last rebuild into dmax[slot].
    The slot is c in a pass with forces and nch + c in one without, so that the two passes of
    a step report separately.

    With forces, a chunk finishes and drifts each of its own particles once the block of
    contacts holding its row's last one has been added (``_close_rows``, after each full
    block and at the end): in the half list row a is the last row of the chunk to add to
    particle a, and rows after it read only particles b > a.  That is all of a's force, and
    nobody reads a again in the pass, if no row of an earlier chunk lists a (then no earlier
    chunk adds to or reads it, and later chunks' rows read only particles above their own
    start): the 'own' flag ``pc[a, OWN_]`` of ``neighbours.rebuild``, and every particle of
    chunk 0.  The others, a layer just above each chunk boundary, are finished by the second
    pass (``late``: finish without forces, over the ranges of ``split_late``, which share
    that layer among the chunks) once all the forces are in.  On one chunk the second pass
    is empty.  Which pass and which chunk finish a particle does not change its arithmetic
    (only how the ledger's partial sums are grouped)."""
    pa, pc, ph, start, nbr, hist = (arrays.pa, arrays.pc, arrays.ph, arrays.start,
                                    arrays.nbr, arrays.hist)
    esrr, esmm, bounds, fb, pfb = arrays.esrr, arrays.esmm, arrays.bounds, arrays.fb, arrays.pfb
    acc, acc2, dh, diag, bad = arrays.acc, arrays.acc2, arrays.dh, arrays.diag, arrays.bad
    dmax, xref, box, periodic, edges = (arrays.dmax, arrays.xref, arrays.box, arrays.periodic,
                                        arrays.edges)
    nch = fb.shape[0]
    fbc = fb[c]
    slot = c if forces else nch + c
    # the dissipation bins' edges, then the stress bins' (see StepArrays)
    dedges = edges[:prm.nbin + 1]
    sedges = edges[prm.nbin + 1:]
    nsbin = prm.nsbin
    sums = np.zeros(NSUM)
    sums[S_BD] = bad[slot]
    cown = 0
    while cown + 1 < nch and bounds[cown + 1] <= lo:
        cown += 1
    fin = lo
    qpp = 0.0
    if forces:
        # the buffers are all zero here: each particle's rows are cleared where it is
        # finished (_close_rows), which spares a sweep over the whole buffer per pass
        for q in range(acc.shape[1]):
            acc[c, q] = 0.0
        lx, ly, lz = box[0], box[1], box[2]
        hx, hy, hz = 0.5 * lx, 0.5 * ly, 0.5 * lz
        px, py, pz = periodic[0], periodic[1], periodic[2]
        rot = prm.rotation
        clamp = prm.clamp
        nbin = prm.nbin
        ob = prm.overlap_bound
        gdt = prm.dt
        e2, g8, cn, ct, mu = prm.pp_e2, prm.pp_g8, prm.pp_cn, prm.pp_ct, prm.pp_mu
        blk = np.empty(NBF * BST)
        bi = np.empty(3 * BST, np.int64)
        nb = 0
        for a in range(lo, hi):
            xa, ya, za = pa[a, 0], pa[a, 1], pa[a, 2]
            ra = pc[a, R_]
            # unsigned entry and particle indices: numba emits no negative-index wraparound
            # for them (3 instructions per array access of the entry loop)
            for k in range(np.uint64(start[a]), np.uint64(start[a + 1])):
                b = np.uint64(nbr[k])
                dx = xa - pa[b, 0]
                dy = ya - pa[b, 1]
                dz = za - pa[b, 2]
                dx, dy, dz = _min_image(dx, dy, dz, px, py, pz, hx, hy, hz, lx, ly, lz)
                rb = pc[b, R_]
                rs = ra + rb
                d2 = dx * dx + dy * dy + dz * dz
                if d2 >= rs * rs:
                    # a contact's spring has S_t > 0 from its first step (alpha > 0): S_t alone
                    # tells a lost contact from an entry that never touched
                    if hist[k, 3] != 0.0:
                        # contact lost: the energy left in the tangential spring is dissipated
                        qq = 0.5 * hist[k, 3] * (hist[k, 0] ** 2 + hist[k, 1] ** 2 + hist[k, 2] ** 2)
                        qpp += qq
                        if nbin > 0:
                            ib = _bin(dedges, za - ra * dz / math.sqrt(d2))
                            if ib >= 0:
                                dh[c, ib] += qq
                        hist[k, 0] = 0.0
                        hist[k, 1] = 0.0
                        hist[k, 2] = 0.0
                        hist[k, 3] = 0.0
                        hist[k, 4] = 0.0
                    continue
                # a live contact: its inputs into the block
                j = np.uint64(nb)
                blk[B_DX + j] = dx
                blk[B_DY + j] = dy
                blk[B_DZ + j] = dz
                blk[B_RS + j] = rs
                blk[B_VX + j] = pa[a, V] - pa[b, V]
                blk[B_VY + j] = pa[a, V + 1] - pa[b, V + 1]
                blk[B_VZ + j] = pa[a, V + 2] - pa[b, V + 2]
                if rot:
                    blk[B_SX + j] = ra * pa[a, W] + rb * pa[b, W]
                    blk[B_SY + j] = ra * pa[a, W + 1] + rb * pa[b, W + 1]
                    blk[B_SZ + j] = ra * pa[a, W + 2] + rb * pa[b, W + 2]
                blk[B_H0 + j] = hist[k, 0]
                blk[B_H1 + j] = hist[k, 1]
                blk[B_H2 + j] = hist[k, 2]
                blk[B_SP + j] = hist[k, 3]
                blk[B_STK + j] = hist[k, 4]
                blk[B_SRR + j] = esrr[k]
                blk[B_SMM + j] = esmm[k]
                bi[j] = k
                bi[I_A + j] = a
                bi[I_B + j] = b
                nb += 1
                if nb == BLK:
                    _law_block(blk, nb, rot, e2, g8, cn, ct, mu, clamp, dtinc, gdt, prm.rules)
                    qpp += _scatter_block(blk, bi, nb, c, fbc, hist, pa, pc, rot, diag, ob,
                                          nbin, dedges, dh, dtinc)
                    if nsbin > 0 and dtinc > 0.0:
                        _stress_block(blk, bi, nb, c, pa, dh, max(1, nbin), nsbin, sedges,
                                      dtinc)
                    nb = 0
                    # rows fin..a - 1 are complete
                    cown = _close_rows(c, fin, a, forces, finish, kick, drift, cown, sums, pa,
                                       pc, ph, bounds, fb, pfb, dh, diag, xref, prm, zf,
                                       vf, vfh, dtinc, dedges)
                    fin = a
        _law_block(blk, nb, rot, e2, g8, cn, ct, mu, clamp, dtinc, gdt, prm.rules)
        qpp += _scatter_block(blk, bi, nb, c, fbc, hist, pa, pc, rot, diag, ob, nbin, dedges,
                              dh, dtinc)
        if nsbin > 0 and dtinc > 0.0:
            _stress_block(blk, bi, nb, c, pa, dh, max(1, nbin), nsbin, sedges, dtinc)
    _close_rows(c, fin, hi, forces, finish, kick, drift, cown, sums, pa, pc, ph, bounds, fb,
                pfb, dh, diag, xref, prm, zf, vf, vfh, dtinc, dedges)
    if forces:
        acc[c, A_QPPT] = qpp
        acc[c, A_FLOOR] = sums[S_PW]
        acc[c, A_QPFT] = sums[S_QPF]
        acc[c, A_FFLOOR] = sums[S_FFL]
        acc[c, A_FLID] = sums[S_FLD]
    if finish or drift:
        dmax[slot] = sums[S_DM]
    if finish:
        bad[slot] = np.int64(sums[S_BD])
        acc2[slot, 0] = sums[S_EPPN]
        acc2[slot, 1] = sums[S_EPPT]
        acc2[slot, 2] = sums[S_EPFN]
        acc2[slot, 3] = sums[S_EPFT]


@njit
def _collect(acc, acc2, plast):
    """One step's ledger powers (fixed-order sums over chunks) into plast."""
    nch = acc.shape[0]
    for q in range(acc.shape[1]):
        s = acc[0, q]
        for u in range(1, nch):
            s += acc[u, q]
        plast[q] = s
    # exact work of the dissipative forces (minus sign: work done on the particles); acc2
    # has a slot per chunk and pass (see _pass)
    for q in range(4):
        s = acc2[0, q]
        for u in range(1, acc2.shape[0]):
            s += acc2[u, q]
        plast[A_PPN + q] = -s


@njit
def _book(acc, acc2, led, plast, dt):
    """Add one step's powers (times dt) and discrete amounts to the ledger."""
    _collect(acc, acc2, plast)
    for q in range(NPOW):
        led[q] += dt * plast[q]
    led[A_PPT] += plast[A_QPPT]
    led[A_PFT] += plast[A_QPFT]


@njit
def _floor_at(prm, t):
    """The floor's position and velocity at the step-grid time t: s(t), s'(t); with the
    ``EULER_FLOOR`` rule the sum of the steps' v dt from s(t0) (``contact.ContactRules``),
    sum_{m=1..k} cos(th0 + m h) = (sin(th0 + (k + 1/2) h) - sin(th0 + h/2)) / (2 sin(h/2))."""
    if not prm.has_floor:
        return 0.0, 0.0
    A, om, ph = prm.floor_amplitude, prm.floor_omega, prm.floor_phase
    if prm.rules & R_EULER_FLOOR:
        k = round((t - prm.t0) / prm.dt)
        th0 = om * prm.t0 + ph
        h = om * prm.dt
        z = A * math.sin(th0)
        sh = math.sin(0.5 * h)
        if sh != 0.0:
            z += A * om * prm.dt * (math.sin(th0 + (k + 0.5) * h) - math.sin(th0 + 0.5 * h)) / (2.0 * sh)
        return z, A * om * math.cos(th0 + k * h)
    return A * math.sin(om * t + ph), A * om * math.cos(om * t + ph)


@njit
def _check_diag(diag, bad, out):
    for c in range(diag.shape[0]):
        if diag[c, 0] != 0.0:
            out[O_A] = diag[c, 1]
            out[O_B] = diag[c, 2]
            out[O_OVERLAP] = diag[c, 3]
            return OVERLAP
    for c in range(bad.shape[0]):
        if bad[c] >= 0:
            out[O_A] = bad[c]
            return NONFINITE
    return OK


@njit
def _need_rebuild(dmax, skin):
    m = 0.0
    for c in range(dmax.shape[0]):
        m = max(m, dmax[c])
    return m > (0.5 * skin) ** 2


@njit
def _rebuild_if_due(arrays, prm):
    """Rebuild the list when a particle may have crossed half the skin, and the second
    pass's ranges with it (``split_late``); returns 0, or the capacity the list needs (then
    nothing is counted and dmax is kept)."""
    a = arrays
    if _need_rebuild(a.dmax, prm.skin):
        need = rebuild(a.pa, a.pc, a.ph, a.ids, a.xref, a.box, a.periodic, a.ncell, prm.skin,
                       a.start, a.nbr, a.hist, a.esrr, a.esmm, a.n_start, a.n_nbr, a.n_hist,
                       a.perm, a.inv, a.cell, a.cstart, a.tmp, a.bounds)
        if need > 0:
            return need
        split_late(a.bounds, a.pc, a.pbounds)
        a.counters[1] += 1
        for c in range(a.dmax.shape[0]):
            a.dmax[c] = 0.0
    return 0


@njit
def _floor_step(prm, counters, dt):
    """Floor position and velocity at the step's end, and its velocity at the half step."""
    t = prm.t0 + counters[0] * dt
    zf, vf = _floor_at(prm, t)
    if prm.rules & R_EULER_FLOOR:
        # the mesh's velocity of the step is what the contact sees
        return zf, vf, vf
    zfh, vfh = _floor_at(prm, t - 0.5 * dt)
    return zf, vf, vfh


@njit
def _end_step(done, more, arrays, dt):
    """Book the step, advance the counters and check it; returns (status, stop)."""
    a = arrays
    _book(a.acc, a.acc2, a.led, a.plast, dt)
    if more:
        a.counters[0] += 1
    else:
        a.counters[2] = 0
    st = _check_diag(a.diag, a.bad, a.out)
    if st != OK or not more:
        a.out[O_DONE] = done
        return st, True
    return OK, False


@njit
def split_late(bounds, pc, pbounds):
    """pbounds: the ranges of the second pass of a step (see _pass), one per chunk: the rows
    from chunk 1's start to the last particle that the force pass leaves unfinished (own
    flag 0), cut so that each range holds an equal share of those particles.  Every thread
    thus finishes part of the late layer (with a range per chunk's own rows, thread 0 would
    idle through the pass).  A function of the own flags, set with them at each rebuild
    (``_rebuild_if_due``); empty with one chunk."""
    nch = pbounds.shape[0] - 1
    n = pc.shape[0]
    lo = bounds[1] if nch > 1 else n
    count = 0
    last = lo
    for a in range(lo, n):
        if pc[a, OWN_] == 0.0:
            count += 1
            last = a + 1
    pbounds[0] = lo
    c = 1
    k = 0
    for a in range(lo, last):
        if pc[a, OWN_] == 0.0:
            while c < nch and k * nch >= c * count:
                pbounds[c] = a
                c += 1
            k += 1
    while c <= nch:
        pbounds[c] = last
        c += 1


@njit
def _flags(nch):
    """True and False as run-time booleans for _pass's flags: constant ones would make numba
    compile a specialization of _pass per combination, each a cold compile of its own)."""
    return nch > 0, nch < 0


# The chunk loop, serial and parallel: the same code but for range / prange (numba
# compiles a prange as a range when parallel=False, but one dispatcher cannot cache both
# variants).  Only this loop is compiled with parallel=True: the step loop around it is
# one serial driver for both (parfor analysis of a whole driver is slow to compile).  A
# prange index is unsigned: it is passed to _pass as int64, or numba compiles a second
# specialization of _pass for it.

@njit
def _chunks_serial(ranges, forces, finish, arrays, prm, zf, vf, vfh, dtinc, kick, drift):
    for c in range(arrays.fb.shape[0]):
        _pass(c, ranges[c], ranges[c + 1], forces, finish, arrays, prm, zf, vf, vfh, dtinc,
              kick, drift)


@njit_parallel
def _chunks_parallel(ranges, forces, finish, arrays, prm, zf, vf, vfh, dtinc, kick, drift):
    for c in prange(arrays.fb.shape[0]):
        _pass(np.int64(c), ranges[c], ranges[c + 1], forces, finish, arrays, prm, zf, vf, vfh,
              dtinc, kick, drift)


@njit
def _chunks(par, ranges, forces, finish, arrays, prm, zf, vf, vfh, dtinc, kick, drift):
    """_pass over every chunk (rows ranges[c]..ranges[c + 1]), in parallel if ``par``."""
    if par:
        _chunks_parallel(ranges, forces, finish, arrays, prm, zf, vf, vfh, dtinc, kick, drift)
    else:
        _chunks_serial(ranges, forces, finish, arrays, prm, zf, vf, vfh, dtinc, kick, drift)


@njit
def _thread_steps(c, nsteps, arrays, prm, bar, sf, si):
    """Thread c's share of nsteps steps in one parallel region (chunk c's force and finish
    passes), the same sequence as ``advance``'s loop; thread 0 does the serial parts.
    ``bar`` the barrier's words, ``sf`` the step's floor (z, v, v at the half step) and ``si``
    the region's shared integers (``S_*``), written by thread 0."""
    bounds, pbounds, counters, out = arrays.bounds, arrays.pbounds, arrays.counters, arrays.out
    nth = arrays.fb.shape[0]
    if not rendezvous(bar, nth):
        si[S_FALLBACK] = 1
        return
    dt = prm.dt
    yes, no = _flags(nth)
    done = 0
    while True:
        if c == 0 and si[S_STOP] == 0:
            need = _rebuild_if_due(arrays, prm)
            if need > 0:
                out[O_DONE] = done
                out[O_NEED] = need
                si[S_STATUS] = OVERFLOW
                si[S_STOP] = 1
            else:
                zf, vf, vfh = _floor_step(prm, counters, dt)
                sf[0] = zf
                sf[1] = vf
                sf[2] = vfh
        if not wait(bar, nth):
            si[S_STATUS] = STALL
            return
        if si[S_STOP] != 0:
            return
        zf = sf[0]
        vf = sf[1]
        vfh = sf[2]
        done += 1
        more = done < nsteps
        # the step's two passes through one call site (each call site of _pass is a copy
        # of it to compile)
        for ps in range(2):
            if ps == 0:
                lo, hi, forces = bounds[c], bounds[c + 1], yes
            else:
                lo, hi, forces = pbounds[c], pbounds[c + 1], no
            _pass(c, lo, hi, forces, yes, arrays, prm, zf, vf, vfh, dt, yes, more)
            if not wait(bar, nth):
                si[S_STATUS] = STALL
                return
        if c == 0:
            st, stop = _end_step(done, more, arrays, dt)
            if stop:
                si[S_STATUS] = st
                si[S_STOP] = 1


@njit_parallel
def _region(nsteps, arrays, prm, bar, sf, si):
    """One parallel region over the chunks, one per thread (``_thread_steps``)."""
    for c in prange(arrays.fb.shape[0]):
        _thread_steps(np.int64(c), nsteps, arrays, prm, bar, sf, si)


# counters = [steps, rebuilds, mid-step flag]: the flag is 1 when the positions have been
# drifted for step counters[0] but its forces are pending (a rebuild that needed more
# capacity returns there, and the next call resumes at the rebuild).

@njit
def advance(par, nsteps, arrays, prm):
    """Advance nsteps steps, the chunks SERIAL or LAUNCHES (see above), of the run held by
    ``arrays`` (a ``StepArrays``) with the constants ``prm`` (``Params``); returns a status."""
    bounds, pbounds, counters, out = arrays.bounds, arrays.pbounds, arrays.counters, arrays.out
    dt = prm.dt
    nch = arrays.fb.shape[0]
    yes, no = _flags(nch)
    done = 0
    if counters[2] == 0:
        _chunks(par != SERIAL, bounds, no, no, arrays, prm, 0.0, 0.0, 0.0, dt, no, yes)
        counters[0] += 1
        counters[2] = 1
    launch = par != SERIAL
    while True:
        need = _rebuild_if_due(arrays, prm)
        if need > 0:
            out[O_DONE] = done
            out[O_NEED] = need
            return OVERFLOW
        zf, vf, vfh = _floor_step(prm, counters, dt)
        done += 1
        more = done < nsteps
        _chunks(launch, bounds, yes, yes, arrays, prm, zf, vf, vfh, dt, yes, more)
        if nch > 1:
            _chunks(launch, pbounds, no, yes, arrays, prm, zf, vf, vfh, dt, yes, more)
        st, stop = _end_step(done, more, arrays, dt)
        if stop:
            return st


@njit
def advance_region(nsteps, arrays, prm):
    """``advance`` with the chunks as one parallel REGION (one chunk per thread; a separate
    entry, so that a one-thread run does not compile it); returns a status.
    ``out[O_FALLBACK] = 1`` when the region's threads did not all start: then no step was taken
    (``out[O_DONE] = 0``) and the caller goes on with ``advance``; ``out[O_PAUSES]``: the pauses
    spent at the barriers."""
    counters, out = arrays.counters, arrays.out
    dt = prm.dt
    yes, no = _flags(arrays.fb.shape[0])
    out[O_FALLBACK] = 0.0
    if counters[2] == 0:
        _chunks(yes, arrays.bounds, no, no, arrays, prm, 0.0, 0.0, 0.0, dt, no, yes)
        counters[0] += 1
        counters[2] = 1
    bar = np.zeros(NBAR, np.int64)
    sf = np.zeros(3)
    si = np.zeros(3, np.int64)
    _region(nsteps, arrays, prm, bar, sf, si)
    out[O_PAUSES] = bar[SPUN]
    if si[S_FALLBACK] != 0:
        out[O_DONE] = 0.0
        out[O_FALLBACK] = 1.0
        return OK
    return si[S_STATUS]


@njit
def initial_forces(arrays, prm, t):
    """Forces at the current state (no history increment, v_p = v), for the first step."""
    zf, vf = _floor_at(prm, t)
    yes, no = _flags(arrays.fb.shape[0])
    # the two passes of a step without its kicks and drifts (see _pass)
    _chunks(no, arrays.bounds, yes, yes, arrays, prm, zf, vf, vf, 0.0, no, no)
    split_late(arrays.bounds, arrays.pc, arrays.pbounds)
    _chunks(no, arrays.pbounds, no, yes, arrays, prm, zf, vf, vf, 0.0, no, no)
    _collect(arrays.acc, arrays.acc2, arrays.plast)
    return _check_diag(arrays.diag, arrays.bad, arrays.out)
