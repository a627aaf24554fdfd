r"""The Hertz-Mindlin no-slip contact law with tangential history (one evaluator), SI units.

Tsuji et al., Powder Technol. 71, 239 (1992); Di Renzo & Di Maio, Chem. Eng. Sci. 59, 525 (2004);
LIGGGHTS' ``hertz`` with ``tangential history``; the law of Liu, Wang & Zhang, Acta Phys. Sin.
63, 044502 (2014), section 2.1, whose printed R*, G*, S_n and S_t are misprints of these:

.. math::

    R^* = \frac{R_i R_j}{R_i + R_j},\quad m^* = \frac{m_i m_j}{m_i + m_j},\quad
    E^* = \Big[\frac{1-\nu_i^2}{E_i} + \frac{1-\nu_j^2}{E_j}\Big]^{-1},\quad
    G^* = \Big[\frac{2-\nu_i}{G_i} + \frac{2-\nu_j}{G_j}\Big]^{-1}
    S_n = 2 E^* \sqrt{R^* \alpha},\quad S_t = 8 G^* \sqrt{R^* \alpha}\;[N/m],\quad
    \beta = \frac{\ln e}{\sqrt{\ln^2 e + \pi^2}},\quad c_{n,t} = 2\sqrt{5/6}\,|\beta|\sqrt{S_{n,t} m^*}
    F_n = \tfrac{4}{3} E^* \sqrt{R^*}\,\alpha^{3/2} - c_n v_n,\qquad
    \delta_t \leftarrow \mathrm{rot}(\delta_t) + \Delta t\, v_t^{(n+1/2)},\qquad
    F_t = -S_t \delta_t - c_t v_t,\quad |F_t| \le \mu \max(F_n, 0)

alpha [m] the overlap, n the unit normal from j to i, v_n = v . n (< 0 approaching), v_t the contact
point's tangential relative velocity; "paper" damping is that paper's eq. 10, c_t = c_n. rot keeps
|delta_t| and turns it into the current tangent plane.  Sliding (|-S_t delta_t - c_t v_t| > mu F_n):
the total tangential force is scaled to mu F_n along its own direction, the spring holds all of
it (delta_t = -F_t / S_t), no damping acts; no friction under a tensile F_n.  Floor and lid:
R_j, m_j -> infinity (R* = R_i, m* = m_i), the floor's material and velocity.

*Normal force* (elastic energy (8/15) E* sqrt(R*) alpha^{5/2}). Unclamped (default), F_n turns
slightly tensile as a damped contact ends, and the dimensionless motion a'' = -a^{3/2} - sqrt(5)
|beta| a^{1/4} a' returns exactly the nominal e for any speed and size (Antypov & Elliott, EPL 94,
50004 (2011)). Clamped (``Options.normal_clamp``): max(F_n, 0), restitution 0.2527, 0.3608, 0.5503,
0.9020 at e = 0.1, 0.25, 0.5, 0.9 (``model_restitution``).

*Energy.* Returned per contact and step: the forces whose work is dissipation (normal damping;
tangential damping, or the whole F_t when sliding), booked exactly by the integrator
(``softdem._kernel``), and the discrete tangential loss q_t [J]: in a sliding step minus the change
of (1/2) S_t |delta_t|^2; minus the stiffness-change gain (1/2) (S_{k+1} - S_k) rot(delta_k) .
delta_{k+1} (the no-slip model is not conservative); and the ends of each sticking run of Verlet's
spring-energy error r_k = H_{k-1} - H_k, H_k = (dt/2) rot(F_k) . v_{k+1/2}, which telescopes inside
a run: +H when a contact starts to stick, -H when it starts to slide (flag "stuck at the previous
step" in the history). Along a damped normal contact the trapezoid rule leaks (dt^2/12) int 2 c S_n
alpha'^2 / m* dt of the Hertz work (F'' alpha'^3 = d/dt[F' alpha'^2 + F^2/m*] + 2 c S_n alpha'^2 /
m*); an unbooked force -(omega dt)^2 / 6 times the damping force (omega^2 = S_n / m*) returns it.
"""
from __future__ import annotations

import enum
import math

import numpy as np

from ._jit import njit_inline

__all__ = ["ContactRules", "pair_constants", "beta", "hertz_contact_time", "hertz_max_overlap",
           "static_overlap", "model_restitution", "compressive_impulse_ratio",
           "damped_step_limit", "damping_time_step"]

SQRT56x2 = 2.0 * math.sqrt(5.0 / 6.0)


class ContactRules(enum.IntFlag):
    """Which of five rules follow LIGGGHTS 3.8 instead of softdem (``Options.contact_rules``).

    Each flag switches one rule, so that the effect of each can be measured alone;
    ``SOFTDEM`` (0, the default) is softdem's law, ``LIGGGHTS`` all five.  Sources in
    LIGGGHTS-PUBLIC 3.8.0: ``src/tangential_model_history.h``,
    ``TangentialModel<TANGENTIAL_HISTORY>::surfacesIntersect`` (rules 1-3),
    ``src/normal_model_hertz.h``, ``NormalModel<HERTZ>::surfacesIntersect`` (rule 4: the force
    is k_n delta_n - gamma_n v_n, nothing more), ``src/mesh_mover_linear.cpp``,
    ``MeshMoverWiggle::initial_integrate`` with ``src/fix_move_mesh.cpp``,
    ``FixMoveMesh::initial_integrate`` (rule 5).

    SPRING_CAP
        The Coulomb test on the spring alone, k_t |delta_t| > mu |F_n|: sliding cuts the
        spring back to mu |F_n| with no damping; sticking adds the damping uncapped, so the
        total may exceed mu |F_n|.  softdem caps the total (spring + damping) at mu F_n, as
        Coulomb's law bounds the force transmitted by the contact (with the spring-only test
        the sliding impulse exceeds Coulomb's by up to 45% at e = 0.25, measured on oblique
        impacts).
    TENSION_FRICTION
        The bound mu |F_n|: friction acts while the unclamped damped normal force is tensile
        at the end of a contact.  softdem: mu max(F_n, 0) (no adhesion here, so a tensile F_n,
        a damping artefact, carries no friction).
    PROJECTED_HISTORY
        delta_t += v_t dt, then projected onto the current tangent plane (it shrinks as the
        normal turns).  softdem turns delta_t into the plane keeping its length, then adds
        v_t dt (Luding, Granular Matter 10, 235 (2008), section 2.3: a rigid rotation of the
        contact must not unload the spring); the energy a projection removes is booked as
        tangential dissipation in both.
    NO_LEAK_COMPENSATION
        No force beyond the Hertz spring and the damping.  softdem adds -(omega dt)^2 / 6
        times the damping force, which returns the energy velocity Verlet leaks along a
        damped contact (see "Energy" above), so that the ledger closes to O(dt^3).
    EULER_FLOOR
        The floor moved by v dt per step with v = A omega cos(omega t_k + phase) at the
        step's end time t_k, from s(t_0) when the Simulation is built: z_k = s(t_0) +
        A omega dt sum_{m=1..k} cos(omega t_m + phase) = s(t_k + dt/2) - s(t_0 + dt/2) +
        s(t_0) to O(dt^2): a phase lead of half a step and a mean level s(t_0 + dt/2) - s(t_0)
        below s (A omega dt / 2 from phase 0); the contact sees v.  softdem: the prescribed s(t)
        exactly, the contact seeing s'(t - dt/2) with the half-step velocities.
    """

    SOFTDEM = 0
    SPRING_CAP = 1
    TENSION_FRICTION = 2
    PROJECTED_HISTORY = 4
    NO_LEAK_COMPENSATION = 8
    EULER_FLOOR = 16
    LIGGGHTS = 31


# the flags as plain ints for the compiled law
R_SPRING_CAP, R_TENSION, R_PROJECT, R_NO_LEAK, R_EULER_FLOOR = 1, 2, 4, 8, 16


def beta(e):
    """beta = ln e / sqrt(ln^2 e + pi^2) (eq. 9); -1 at e = 0, 0 at e = 1."""
    if e <= 0.0:
        return -1.0
    if e >= 1.0:
        return 0.0
    le = math.log(e)
    return le / math.sqrt(le * le + math.pi ** 2)


def effective_moduli(mi, mj):
    """(E*, G*) [Pa] of two materials (mj=None: the same material twice)."""
    mj = mi if mj is None else mj
    E = 1.0 / ((1 - mi.poisson_ratio ** 2) / mi.youngs_modulus + (1 - mj.poisson_ratio ** 2) / mj.youngs_modulus)
    G = 1.0 / ((2 - mi.poisson_ratio) / mi.shear_modulus + (2 - mj.poisson_ratio) / mj.shear_modulus)
    return E, G


def pair_constants(mi, mj, restitution, friction, damping="standard"):
    """Constants of the evaluator: (2E*, 8G*, c_n coefficient, c_t coefficient, mu).

    The damping coefficients are c = coef sqrt(S m*); ``c_t coefficient`` < 0 signals the
    paper's c_t = c_n.
    """
    E, G = effective_moduli(mi, mj)
    cn = SQRT56x2 * abs(beta(restitution))
    ct = cn if damping == "standard" else -1.0
    return 2.0 * E, 8.0 * G, cn, ct, float(friction)


@njit_inline
def hertz_mindlin(alpha, nx, ny, nz, vhx, vhy, vhz, vpx, vpy, vpz, h0, h1, h2, sprev,
                  srr, smm, e2, g8, cn, ct, mu, clamp, dt, stuck, gdt, rules):
    """One contact, one step.

    alpha [m] overlap (> 0); n unit normal (from j to i); vh, vp the contact point's
    relative velocity (i relative to j) at the half step and predicted at the full step
    [m/s]; h0..h2, sprev the stored delta_t [m] and S_t [N/m]; srr = sqrt(R*) [m^1/2],
    smm = sqrt(m*) [kg^1/2]; e2 = 2E*, g8 = 8G* [Pa]; cn, ct damping coefficients (ct < 0:
    c_t = c_n); mu friction; clamp (bool) normal force clamped at zero; dt [s] the
    displacement increment's step (0: no increment); stuck the contact's flag (nonzero: it
    stuck at the previous step); gdt [s] the time step (ledger terms); rules the
    ``ContactRules`` flags as an int (rules 1-4 act here).

    Returns (fn, ftx, fty, ftz, h0, h1, h2, st, fel, p_n, p_t, q_t, bx, by, bz): normal
    force [N] on i along n (positive repulsive), tangential force on i [N], the new history,
    the elastic normal force [N], the normal and tangential power dissipated at the
    predicted velocity [W] (damping; sliding work), the discrete tangential energy
    dissipated [J] (spring energy lost by sliding, minus the stiffness-change gain), and the
    "booked" tangential force b [N] whose work is dissipation (the damping force when
    sticking, the whole tangential force when sliding), and the new flag (1 stuck, 0 slid).
    The normal force whose work is dissipation is (fn - fel) n.
    """
    sa = math.sqrt(alpha)
    sra = srr * sa
    sn = e2 * sra
    fel = (2.0 / 3.0) * sn * alpha
    vn = vpx * nx + vpy * ny + vpz * nz
    qa = math.sqrt(sa * srr) * smm          # sqrt(sqrt(R* alpha) m*), shared by c_n, c_t
    cdn = cn * math.sqrt(e2) * qa
    # Verlet's error on the Hertz energy along a damped contact does not telescope: it
    # leaks (dt^2/6) (S_n/m*) c_n v_n^2 per unit time (see "Energy" above); an unbooked
    # force of that power, -(omega dt)^2/6 times the damping force, cancels it (capped where
    # omega dt > 0.77, far above any usable step, so that it can never undo the damping)
    if not rules & R_NO_LEAK:
        kap = gdt * gdt * sn / (6.0 * smm * smm)
        fel += (kap if kap < 0.1 else 0.1) * cdn * vn
    fn = fel - cdn * vn
    if clamp and fn < 0.0:
        fn = 0.0
    p_n = -(fn - fel) * vn
    if mu <= 0.0:
        return fn, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, fel, p_n, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    st = g8 * sra
    # rotate the stored displacement into the current tangent plane, keeping its length
    dd_old = h0 * h0 + h1 * h1 + h2 * h2
    q_t = 0.0
    if dd_old > 0.0:
        dn = h0 * nx + h1 * ny + h2 * nz
        h0 -= dn * nx
        h1 -= dn * ny
        h2 -= dn * nz
        dd = h0 * h0 + h1 * h1 + h2 * h2
        if dd > 0.0 and not rules & R_PROJECT:
            s = math.sqrt(dd_old / dd)
            h0 *= s
            h1 *= s
            h2 *= s
            dd = dd_old
        # a degenerate rotation (delta along n), or a projection, loses spring energy
        q_t = 0.5 * sprev * (dd_old - dd)
    else:
        dd = 0.0
    o0 = h0      # delta_k, in the current tangent plane
    o1 = h1
    o2 = h2
    # half-step tangential velocity -> displacement increment
    vhn = vhx * nx + vhy * ny + vhz * nz
    h0 += dt * (vhx - vhn * nx)
    h1 += dt * (vhy - vhn * ny)
    h2 += dt * (vhz - vhn * nz)
    vtx = vpx - vn * nx
    vty = vpy - vn * ny
    vtz = vpz - vn * nz
    fsx = -st * h0
    fsy = -st * h1
    fsz = -st * h2
    cdt = cdn if ct < 0.0 else ct * math.sqrt(g8) * qa
    bx = -cdt * vtx
    by = -cdt * vty
    bz = -cdt * vtz
    ftx = fsx + bx
    fty = fsy + by
    ftz = fsz + bz
    ft2 = ftx * ftx + fty * fty + ftz * ftz
    if rules & R_TENSION:
        fmax = mu * abs(fn)
    else:
        fmax = mu * fn if fn > 0.0 else 0.0
    if rules & R_SPRING_CAP:
        ft2 = fsx * fsx + fsy * fsy + fsz * fsz
    if ft2 > fmax * fmax:
        # Coulomb sliding: the total tangential force (spring + damping) is capped at
        # mu F_n along its own direction, the spring holds all of it, no damping (capping
        # the spring alone would let spring plus damping exceed mu F_n early in an impact,
        # when F_n grows faster than the spring)
        if rules & R_SPRING_CAP:
            ftx = fsx
            fty = fsy
            ftz = fsz
        s = fmax / math.sqrt(ft2)
        ftx *= s
        fty *= s
        ftz *= s
        if st > 0.0:
            g0 = -ftx / st
            g1 = -fty / st
            g2 = -ftz / st
        else:
            g0 = 0.0
            g1 = 0.0
            g2 = 0.0
        h0 = g0
        h1 = g1
        h2 = g2
        # sliding loss = the work the tangential force extracts (booked exactly by the
        # integrator through b = F_t) minus what the spring keeps (below)
        p_t = -(ftx * vtx + fty * vty + ftz * vtz)
        bx = ftx
        by = fty
        bz = ftz
    else:
        p_t = cdt * (vtx * vtx + vty * vty + vtz * vtz)
    # spring energy 1/2 S |delta|^2 from (sprev, delta_k) to (st, delta_k+1), split into the
    # stiffness-change part, which the model creates without work (booked as negative
    # dissipation), and the displacement part, which in a sliding step is what the spring
    # keeps of the work the tangential force extracted.  The stiffness part is taken as
    # (1/2) dS delta_k . delta_k+1: with it a sticking step's books close exactly up to the
    # telescoping H below (the trapezoid (1/4) dS (|delta_k|^2 + |delta_k+1|^2) would leave
    # (1/4) dS dt^2 |v_t|^2 per step unbooked)
    dn2 = h0 * h0 + h1 * h1 + h2 * h2
    q_stiff = 0.5 * (st - sprev) * (o0 * h0 + o1 * h1 + o2 * h2)
    q_t -= q_stiff
    # H = (dt/2) rot(F^s_k) . v_h: Verlet's spring-energy error telescopes along a sticking
    # run as H_{k-1} - H_k; a run's ends are booked (see "Energy" above)
    hv = -0.5 * gdt * sprev * (o0 * vhx + o1 * vhy + o2 * vhz)
    if ft2 > fmax * fmax:
        q_t -= 0.5 * (st * dn2 - sprev * dd) - q_stiff
        if stuck != 0.0:
            q_t -= hv        # stick -> slide: the run's last -H
        flag = 0.0
    else:
        if stuck == 0.0:
            q_t += hv        # slide -> stick: the run's first +H
        flag = 1.0
    return fn, ftx, fty, ftz, h0, h1, h2, st, fel, p_n, p_t, q_t, bx, by, bz, flag


# ---------------------------------------------------------------- the damping's step bound
REF_CONTACTS = 3        # contacts of the reference mode (see damping_time_step)
REF_OVERLAP = 0.01      # its overlap, fraction of the radius


def damped_step_limit(omega, zeta):
    r"""Largest stable step [s] of the kernel's scheme for x'' + 2 zeta omega x' + omega^2 x = 0.

    The damping force sees the half-step velocity (``softdem._kernel``), so one step maps
    (x_{k+1}, dt v_{k+1/2}) by [[1 - h^2, 1 - C], [-h^2, 1 - C]] with h = omega dt and
    C = 2 zeta h: trace 2 - h^2 - C, determinant 1 - C.  Jury's conditions give C < 2 and

    .. math::  \omega\,\Delta t < 2\,(\sqrt{1 + \zeta^2} - \zeta)

    (2 undamped; about 1 / zeta for zeta >> 1).  Near the bound the discrete oscillation is
    barely damped, the contact's energy error is no longer O(dt^2) and the ledger residual
    jumps (with friction the Coulomb cap keeps it bounded: it chatters instead of blowing up).
    """
    return 2.0 * (math.sqrt(1.0 + zeta * zeta) - zeta) / omega


def damping_time_step(scene, damping="standard", contacts=REF_CONTACTS, overlap=REF_OVERLAP):
    r"""The explicit stability bound [s] of the contacts' damped oscillations (a reference mode).

    With friction the stiffest damped mode is tangential and rotational: the contact point
    of two spheres of mass m (I = 2 m R^2 / 5) answers a tangential force with the mobility
    2 (1/m + R^2/I) = 7/m, 3.5 times that of their centres (1/m*), while c_t is built with m*
    (``pair_constants``).  So the mode's damping ratio is sqrt(5/6) |beta| sqrt(3.5 k) for
    k contacts per sphere acting together (co-rotating neighbours), not sqrt(5/6) |beta|:
    1.41 at e = 0.01, 0.77 at e = 0.25 for k = 1, and more with k.  The reference mode has
    ``contacts`` contacts of overlap ``overlap`` x R on the smallest sphere:

    .. math::  \omega_t^2 = \frac{7k}{m} S_t(\alpha),\qquad
               \zeta_t = \frac{c_t}{2}\sqrt{\frac{7k}{m S_t}},\qquad
               \omega_n^2 = \frac{2k}{m} S_n(\alpha),\qquad
               \zeta_n = \frac{c_n}{2}\sqrt{\frac{2k}{m S_n}}

    (the floor contact: k = 1, mobilities 3.5/m and 1/m, with R* = R, m* = m), and the bound
    is the smallest ``damped_step_limit`` of these modes.  Divided by the Rayleigh time it
    depends on nu, e and (alpha/R)^(1/4) only.  The defaults (k = 3, alpha = 0.01 R) are those of
    a thrown frictional bed at e = 0.01, whose ledger residual falls at second order below this
    bound and not above it.  Bounds in Rayleigh times (nu = 0.25, any E, G):

    ====== ======= ======= ======= ======= =======
    e      0.0     0.01    0.1     0.25    0.5
    ====== ======= ======= ======= ======= =======
    bound  0.107   0.128   0.172   0.236   0.356
    ====== ======= ======= ======= ======= =======
    """
    r = np.asarray(scene.radius, dtype=float)
    i = int(np.argmin(r))
    R = float(r[i])
    m = float(np.asarray(scene.mass, dtype=float)[i])
    a = overlap * R
    k = float(contacts)
    mat = scene.material
    best = math.inf
    cases = [(mat, None, mat.restitution, mat.friction, 0.5, 2.0 * k / m, 7.0 * k / m)]
    if scene.floor is not None or scene.lid is not None:
        fm = scene.floor_material
        cases.append((mat, fm, fm.restitution, fm.friction, 1.0, 1.0 / m, 3.5 / m))
    for mi, mj, e, mu, f, mob_n, mob_t in cases:
        E, G = effective_moduli(mi, mj)
        rs, ms = f * R, f * m            # R*, m* (f = 1/2: equal spheres; 1: the floor)
        coef = SQRT56x2 * abs(beta(e))
        sn = 2.0 * E * math.sqrt(rs * a)
        cdn = coef * math.sqrt(sn * ms)
        wn = math.sqrt(sn * mob_n)
        best = min(best, damped_step_limit(wn, 0.5 * cdn * mob_n / wn))
        if mu > 0.0:
            st = 8.0 * G * math.sqrt(rs * a)
            cdt = cdn if damping == "paper" else coef * math.sqrt(st * ms)
            wt = math.sqrt(st * mob_t)
            best = min(best, damped_step_limit(wt, 0.5 * cdt * mob_t / wt))
    return best


# ---------------------------------------------------------------- reference formulas
def hertz_contact_time(mstar, rstar, estar, v):
    """Hertz contact duration 2.868 (m*^2 / (R* E*^2 v))^(1/5) [s] (elastic, head-on)."""
    return 2.868265 * (mstar ** 2 / (rstar * estar ** 2 * v)) ** 0.2


def hertz_max_overlap(mstar, rstar, estar, v):
    """Largest overlap (15 m* v^2 / (16 E* sqrt(R*)))^(2/5) [m] of an elastic impact."""
    return (15.0 * mstar * v ** 2 / (16.0 * estar * math.sqrt(rstar))) ** 0.4


def static_overlap(weight, rstar, estar):
    """Overlap under a static load: (W / ((4/3) E* sqrt(R*)))^(2/3) [m]."""
    return (weight / (4.0 / 3.0 * estar * math.sqrt(rstar))) ** (2.0 / 3.0)


def _dimensionless_impact(e, clamped):
    from scipy.integrate import solve_ivp
    g = math.sqrt(5.0) * abs(beta(e))

    def rhs(t, y):
        a = max(y[0], 0.0)
        f = a ** 1.5 + g * a ** 0.25 * y[1]
        if clamped:
            f = max(f, 0.0)
        return [y[1], -f, max(f, 0.0)]

    def end(t, y):
        a = max(y[0], 0.0)
        return a ** 1.5 + g * a ** 0.25 * y[1] if clamped else y[0]
    end.terminal, end.direction = True, -1
    a0 = 1e-9
    s = solve_ivp(rhs, [a0, 100.0], [a0, 1.0, 0.0], events=end, rtol=1e-12, atol=1e-15,
                  method="DOP853")
    return s.y_events[0][0]


def model_restitution(e, clamped=False):
    """The restitution this contact law actually produces for nominal ``e`` (independent of
    speed, size and stiffness), from the dimensionless normal motion solved to 1e-12:
    e itself when unclamped; larger when clamped (see the module docstring)."""
    return float(-_dimensionless_impact(e, clamped)[1])


def compressive_impulse_ratio(e):
    """(Compressive normal impulse) / ((1 + e) m* v_n) of an unclamped impact (>= 1)."""
    return float(_dimensionless_impact(e, False)[2] / (1.0 + e))
