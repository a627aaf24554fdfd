r"""Navier-Stokes transport of smooth inelastic hard spheres (3-D), Enskog level.

Reduced coefficients (dimensionless, functions of the restitution ``e`` and of the volume
fraction ``phi`` through ``G = phi chi``, ``chi = g0(phi)``), in the units of the elastic
dilute gas:

- shear viscosity ``eta0 = (5 / (16 d^2)) sqrt(m T / pi)``, collision frequency
  ``nu0 = n T / eta0 = (16/5) n d^2 sqrt(pi T / m)``;
- thermal conductivity ``kappa0 = (15/4) eta0 / m = (75/64) d^-2 sqrt(T / (pi m))`` (for
  ``J = -kappa dT/dz`` with ``T`` in joules);
- ``mu`` of the density-gradient heat flux in units of ``T kappa0 / n``, so that
  ``q = -kappa0 (kappa* dT/dz + (T/n) mu* dn/dz)``.

Sources.  Pressure and the collisional-transfer parts are those of Garzo & Dufty, Phys.
Rev. E 59, 5895 (1999) (GD99).  The kinetic parts of ``kappa`` and ``mu`` are in the
*modified* first Sonine approximation (the homogeneous-cooling-state distribution as the
weight of the Sonine expansion) of Garzo, Santos & Montanero, Physica A 376, 94 (2007)
(GSM07, arXiv cond-mat/0604079), whose Enskog extension (its closing section) is printed for
the dry granular gas as the zero-gas-coupling limit of Garzo, Tenneti, Subramaniam & Hrenya,
J. Fluid Mech. 712, 129 (2012) (GTSH12) eqs. (7.13)-(7.22).  The fourth cumulant ``a2`` of
the homogeneous cooling state is the first-Sonine value of van Noije & Ernst, Granular
Matter 1, 57 (1998) (also GD99).  The standard first Sonine ``nu_kappa`` (GD99) is kept for
comparison (``modified=False``).

In the 1-D bed only four quantities enter: ``p``, the cooling rate, ``kappa`` and ``mu``.
``kappa*`` has the exact three-term structure ``A0/chi + A1 phi + A2 phi^2 chi`` with
coefficients depending on ``e`` only (:func:`kappa_coefficients`), which the solver uses
(the eq. 19 Enskog conductivity of the elastic gas has the same form with ``A0 = 1``,
``A1 = 24/5``, ``A2 = 144/25 + 512/(25 pi)``).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["a2_sonine", "zeta_star", "nu_kappa_star", "kappa_coefficients", "kappa_star",
           "mu_coefficients", "mu_star", "nu_eta_star", "normal_stress_coefficient",
           "effective_restitution_rough", "effective_restitution_walton", "pressure_factor", "effective_restitution",
           "collisional_anisotropy"]


def a2_sonine(e):
    r"""Fourth cumulant (kurtosis) ``a2`` of the homogeneous cooling state [-].

    First Sonine approximation, 3-D:

    .. math:: a_2 = \frac{16 (1-e)(1-2e^2)}{81 - 17 e + 30 e^2 (1-e)}

    van Noije & Ernst, Granular Matter 1, 57 (1998), with ``d = 3`` (GD99 writes it as
    ``c* = 2 a2``; MFiX's GD_1999 closure uses the same ``c*``).  Zero at ``e = 1`` and at
    ``e = 1/sqrt(2)``.
    """
    e = np.asarray(e, dtype=float)
    return 16.0 * (1.0 - e) * (1.0 - 2.0 * e * e) / (81.0 - 17.0 * e + 30.0 * e * e * (1.0 - e))


def zeta_star(e):
    r"""Reduced cooling rate per unit ``chi``, ``zeta* / chi = zeta0 / (chi nu0)`` [-]:

    .. math:: \zeta^* = \frac{5}{12}\chi (1 - e^2)\left(1 + \frac{3}{16} a_2\right)

    GD99, the local cooling rate ``zeta^(0)`` (with ``c* = 2 a2``); GTSH12 in the dry limit.  The
    dissipation rate of the energy balance is ``gamma = (3/2) n T zeta0``
    ``= (12/sqrt(pi)) (1 - e^2)(1 + 3 a2/16) G n T^(3/2) / (sqrt(m) d)``: Lun et al.'s form
    times ``1 + 3 a2/16``.
    """
    e = np.asarray(e, dtype=float)
    return (5.0 / 12.0) * (1.0 - e * e) * (1.0 + 3.0 * a2_sonine(e) / 16.0)


def nu_kappa_star(e, modified=True):
    r"""Collision frequency of the heat flux per unit ``chi``, ``nu_kappa* / chi`` [-].

    Modified first Sonine approximation (GSM07, ``d = 3``: the ``a2`` coefficient
    ``(296 + 217 d - 3 (160 + 11 d) e) / 256``; GTSH12 eq. (7.16)):

    .. math:: \nu_\kappa^* = \frac{1+e}{3}\chi\left[1 + \frac{33}{16}(1-e)
       + \frac{947 - 579 e}{256} a_2\right];

    standard first Sonine (GD99; Brey, Dufty, Kim & Santos, PRE 58, 4638 (1998), BDKS98):
    the ``a2`` coefficient is ``(19 - 3 e)/512`` instead.  Both give 2/3 at ``e = 1``.
    """
    e = np.asarray(e, dtype=float)
    a2 = a2_sonine(e)
    c = (947.0 - 579.0 * e) / 256.0 if modified else (19.0 - 3.0 * e) / 512.0
    return (1.0 + e) / 3.0 * (1.0 + (33.0 / 16.0) * (1.0 - e) + c * a2)


def _kinetic_kappa_parts(e, modified=True, steady=False):
    """(c0, c1, Delta) of kappa_k* = (2/3)(c0 + c1 G) / (chi Delta)."""
    e = np.asarray(e, dtype=float)
    a2 = a2_sonine(e)
    c0 = 1.0 + 2.0 * a2
    c1 = 0.6 * (1.0 + e) ** 2 * (2.0 * e - 1.0 + a2 * (1.0 + e))
    delta = nu_kappa_star(e, modified) - (0.0 if steady else 2.0 * zeta_star(e))
    return c0, c1, delta


def kappa_coefficients(e, dilute=False, modified=True, steady=False):
    r"""Coefficients ``(A0, A1, A2)`` of ``kappa* = A0/chi + A1 phi + A2 phi^2 chi`` [-].

    From the kinetic part (GTSH12 eq. (7.14), dry; the modified Sonine form of GSM07's
    Enskog extension)

    .. math:: \kappa_k^* = \frac{2}{3}\,\frac{1 + 2a_2 + \frac35 G (1+e)^2
       \left(2e - 1 + a_2(1+e)\right)}{\nu_\kappa^* - 2\zeta^*},

    and the total (GD99's collisional transfer; GTSH12 eq. (7.17))

    .. math:: \kappa^* = \kappa_k^*\left(1 + \tfrac65 (1+e) G\right)
       + \frac{256}{25\pi}\,\phi G (1+e)\left(1 + \tfrac{7}{16} a_2\right).

    ``dilute=True``: the Boltzmann limit ``phi -> 0`` (``A1 = A2 = 0``,
    ``A0 = (2/3)(1 + 2 a2)/(nu_kappa* - 2 zeta*)``, BDKS98's form, GSM07's ``nu_kappa*``).
    At ``e = 1`` this is the elastic first-Sonine Enskog conductivity
    ``(1/chi)(1 + 12 G/5)^2 + (512/(25 pi)) phi G`` (Chapman & Cowling).

    ``steady=True``: the first-order solution about a reference state that does not cool,
    ``d^(0) T/dt = 0`` (in a steady bed the cooling is balanced by the divergence of the heat
    flux, so it is of second order in the gradients, ``zeta ~ Kn^2``): the cooling terms
    leave the denominators, ``nu_kappa* - 2 zeta*`` becomes ``nu_kappa*``; ``a2`` is kept.
    The same ordering gives the transport of the heated granular gas (Garzo & Montanero,
    Physica A 313, 336 (2002)).
    """
    c0, c1, delta = _kinetic_kappa_parts(e, modified, steady)
    e = np.asarray(e, dtype=float)
    A0 = (2.0 / 3.0) * c0 / delta
    if dilute:
        return A0, 0.0 * A0, 0.0 * A0
    b = 1.2 * (1.0 + e)
    c2 = 256.0 / (25.0 * math.pi) * (1.0 + e) * (1.0 + 7.0 * a2_sonine(e) / 16.0)
    A1 = (2.0 / 3.0) * (c0 * b + c1) / delta
    A2 = (2.0 / 3.0) * c1 * b / delta + c2
    return A0, A1, A2


def kappa_star(phi, chi, e, dilute=False, modified=True, steady=False):
    """Reduced thermal conductivity ``kappa / kappa0`` [-] (see :func:`kappa_coefficients`)."""
    phi = np.asarray(phi, dtype=float)
    chi = np.asarray(chi, dtype=float)
    A0, A1, A2 = kappa_coefficients(e, dilute, modified, steady)
    return A0 / chi + A1 * phi + A2 * phi * phi * chi


def mu_coefficients(e, dilute=False, modified=True, steady=False):
    """Constants ``(P, Q, R, S, b, nu)`` of :func:`mu_star` at restitution ``e``:
    ``mu* = [(P + Q G)(1 + L) + R + S G (1 + L/2)] (1 + b G) / (chi nu)``,
    ``L = phi d ln chi / d phi``.  ``dilute``: ``Q = S = b = 0``.  ``steady``: the reference
    state does not cool (:func:`kappa_coefficients`), ``zeta* -> 0`` in the first-order
    equation: ``P = Q = 0`` and ``nu = nu_kappa*``."""
    e = float(e)
    a2 = float(a2_sonine(e))
    c0, c1, delta = (float(v) for v in _kinetic_kappa_parts(e, modified, steady))
    zh = 0.0 if steady else float(zeta_star(e))
    nu = float(nu_kappa_star(e, modified)) - 1.5 * zh
    P = (2.0 / 3.0) * c0 / delta * zh
    R = (2.0 / 3.0) * a2
    if dilute:
        return P, 0.0, R, 0.0, 0.0, nu
    Q = (2.0 / 3.0) * c1 / delta * zh
    S = 0.8 * (1.0 + e) * (e * (e - 1.0) + a2 / 6.0 * (16.0 - 3.0 * e + 3.0 * e * e))
    return P, Q, R, S, 1.2 * (1.0 + e), nu


def mu_star(phi, chi, phi_dlnchi, e, dilute=False, modified=True, coefs=None, steady=False):
    r"""Reduced coefficient ``mu* = n mu / (T kappa0)`` of ``q = -kappa dT/dz - mu dn/dz`` [-].

    Kinetic part (GTSH12 eq. (7.20) in the dry limit; the modified Sonine form of GSM07's
    Enskog extension; GD99's standard-Sonine ``mu_k`` has the same structure):

    .. math:: \mu_k^* = \frac{\kappa_k^*\zeta^*\left(1 + \phi\,\partial_\phi\ln\chi\right)
       + \frac23 a_2 + \frac45 G (1+e)\left(1 + \frac{\phi}{2}\partial_\phi\ln\chi\right)
       \left(e(e-1) + \frac{a_2}{6}(16 - 3e + 3e^2)\right)}{\nu_\kappa^* - \frac32\zeta^*},

    total ``mu* = mu_k* (1 + (6/5)(1+e) G)`` (GD99; GTSH12 eq. (7.22)).
    ``phi_dlnchi`` is ``phi d ln chi / d phi``.  ``dilute=True``: the Boltzmann limit
    ``mu* = (kappa* zeta* + (2/3) a2) / (nu_kappa* - (3/2) zeta*)`` (BDKS98's form), which
    vanishes at ``e = 1`` (``chi`` and ``phi_dlnchi`` are then not used).  ``coefs``: the
    tuple of :func:`mu_coefficients` at this ``e``, if already at hand.  ``steady``: about a
    reference state that does not cool (:func:`kappa_coefficients`); dilute, ``mu* =
    (2/3) a2 / nu_kappa*``, so that ``mu n / (kappa T) = a2 / (1 + 2 a2)``, the value of the
    steady heat-flux moment balance with hydrostatics (the gravity terms cancel but for the
    excess fourth moment ``a2``).
    """
    phi = np.asarray(phi, dtype=float)
    P, Q, R, S, b, nu = (mu_coefficients(e, dilute, modified, steady) if coefs is None
                         else coefs)
    if dilute:
        return (P + R) / nu + 0.0 * phi
    chi = np.asarray(chi, dtype=float)
    G = phi * chi
    L = np.asarray(phi_dlnchi, dtype=float)
    return ((P + Q * G) * (1.0 + L) + R + S * G * (1.0 + 0.5 * L)) * (1.0 + b * G) / (chi * nu)


def nu_eta_star(e):
    r"""Collision frequency of the shear stress per unit ``chi``, ``nu_eta* / chi`` [-],
    modified first Sonine approximation (GTSH12 eqs. (7.6)-(7.8), dry; GSM07):

    .. math:: \nu_\eta^* = \chi\,\frac{(3-e)(1+e)}{4}\left(1 + \frac{7}{16} a_2\right).
    """
    e = np.asarray(e, dtype=float)
    return 0.25 * (3.0 - e) * (1.0 + e) * (1.0 + 7.0 * a2_sonine(e) / 16.0)


def normal_stress_coefficient(e):
    r"""Vertical normal-stress excess of the static bed, ``(P_zz - p)/(n T)`` [-].

    Derived here from the ``zz`` moment of the kinetic equation in a static column
    (no flow, so gravity does not enter it): ``dQ_zzz/dz = -nu_eta (P_zz - p) - zeta p``,
    closed with Grad's 13-moment third moment ``Q_zzz = (6/5) q`` (H. Grad, Commun. Pure
    Appl. Math. 2, 331 (1949)) and the energy balance ``dq/dz = -(3/2) zeta p``:

    .. math:: \frac{P_{zz} - p}{p} = \frac45\,\frac{\zeta^*}{\nu_\eta^*}
       \;\Big(= \frac{4}{3}\,\frac{1-e}{3-e}\ \text{at}\ a_2 = 0\Big),

    a Burnett-order effect of the inelastic cooling balanced by conduction (0.033, 0.12,
    0.27 at ``e`` = 0.95, 0.8, 0.5).  Only the kinetic stress ``n T`` is counted.  So the
    vertical temperature of the bulk is ``T_z = (1 + a) T``.
    """
    return 0.8 * zeta_star(e) / nu_eta_star(e)


def collisional_anisotropy(X):
    r"""Factor ``(3 + 2X)/5`` [-] of the collisional vertical stress of a Gaussian with
    ``T_z = X T``: ``P^c_zz = 2(1+e) phi chi n T (3 + 2X)/5`` (Grad-Enskog,
    ``P^c = b rho chi [p + (2/5) Pi]``; Jenkins & Richman, Arch. Ration. Mech. Anal. 87, 355,
    1985); 1 for the isotropic gas."""
    return 0.6 + 0.4 * X


def pressure_factor(phi, chi, e):
    r"""Compressibility ``p / (n T) = 1 + 2 (1 + e) phi chi`` [-] (GD99; GTSH12 eq. (6.14))."""
    return 1.0 + 2.0 * (1.0 + float(e)) * np.asarray(phi, dtype=float) * np.asarray(chi)


def effective_restitution(e, mu_f):
    r"""Effective normal restitution of frictional spheres [-]:

    .. math:: e_\mathrm{eff} = e - \tfrac32\,\mu_f\, e^{-3\mu_f}

    Chialvo & Sundaresan, Phys. Fluids 25, 070603 (2013): their fit of the
    kinetic theory of Jenkins & Zhang, Phys. Fluids 14, 1228 (2002), for frictional nearly
    elastic spheres (Coulomb friction ``mu_f``, the rotational energy in balance), with
    which the smooth-sphere theory is used unchanged.  Maximal reduction 0.18 at
    ``mu_f = 1/3``; 0.091 at ``mu_f = 0.9``.  Clipped at 0.
    """
    mu_f = float(mu_f)
    return max(0.0, float(e) - 1.5 * mu_f * math.exp(-3.0 * mu_f))


def effective_restitution_rough(e, beta, q=0.4):
    r"""Effective normal restitution of rough spheres with tangential restitution ``beta``
    [-], the rotational energy in balance:

    .. math:: 1 - e_\mathrm{eff}^2 = 1 - e^2 + 4\left[\eta(1-\eta)
       - \frac{\eta^3}{q - \eta}\right],\qquad \eta = \frac{q (1+\beta)}{2 (1+q)}

    from the mean-field energy balance of rough spheres of Huthmann & Zippelius, Phys. Rev.
    E 56, R6275 (1997) and Luding, Huthmann, McNamara & Zippelius, Phys. Rev. E 58, 3416
    (1998) (``dT_tr/dt = G[-A T_tr^(3/2) + B T_tr^(1/2) T_rot]``,
    ``dT_rot/dt = 2 G[B T_tr^(3/2) - C T_tr^(1/2) T_rot]``, ``A = (1-e^2)/4 + eta(1-eta)``,
    ``B = eta^2/q``, ``C = (eta/q)(1 - eta/q)``) with ``T_rot`` at its steady ratio
    ``B/C`` to ``T_tr`` (translation driven, rotation fed only by collisions).
    ``q = 4 I/(m d^2)`` (2/5 for solid spheres).  ``beta = -1``: smooth (``e``);
    ``beta = +1``: perfectly rough, no tangential loss (``e``).  Coulomb friction ``mu``
    enters through Walton's rule ``beta = min(beta0, -1 + mu (1+e)(1+1/q) cot(gamma))``;
    this form assumes all impacts stick, which for ``mu = 0.9``, ``e = 0.9`` leaves only
    impacts beyond ``gamma ~ 75-80 deg`` sliding (about 5% of them).
    """
    e, beta, q = float(e), float(beta), float(q)
    loss = 1.0 - e * e + 4.0 * _tangential_loss(beta, q)
    return math.sqrt(max(0.0, 1.0 - loss))


def _tangential_loss(beta, q):
    """eta (1 - eta) - eta^3 / (q - eta), eta = q (1 + beta) / (2 (1 + q)) (see below)."""
    eta = q * (1.0 + beta) / (2.0 * (1.0 + q))
    return eta * (1.0 - eta) - eta ** 3 / (q - eta)


_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)


def effective_restitution_walton(e, mu_f, beta0, q=0.4):
    r"""Effective normal restitution of rough spheres with Walton's tangential law [-]:

    .. math:: \beta(\gamma) = \min\left(\beta_0,\ -1 + \mu_f (1+e)\left(1 + \frac1q\right)
       \cot\gamma\right)

    (Walton, in *Particulate two-phase flow*, ed. Roco (1993); sticking impacts reverse the
    contact's tangential velocity with ``beta0``, sliding ones, beyond the Coulomb cone, keep
    ``-1 + ...``), averaged over the impact angle ``gamma`` with the weight of the rate of
    impacts, ``2 sin(gamma) cos(gamma)``, and of the tangential energy, ``sin^2(gamma)``:

    .. math:: 1 - e_\mathrm{eff}^2 = 1 - e^2 + 8\left\langle F(\beta(\gamma))
       \sin^2\gamma\right\rangle,\quad F(\beta) = \eta(1-\eta) - \frac{\eta^3}{q-\eta},

    the loss of :func:`effective_restitution_rough` (to which it reduces for a constant
    ``beta``, since ``2 <sin^2> = 1``).  The angle is that of the translational relative
    velocity (the spins' share of the contact velocity is left to the mean-field balance).
    ``mu_f = 0``: smooth spheres; ``mu_f = inf``: every impact sticks.  64-point
    Gauss-Legendre in ``gamma``.
    """
    e, mu_f, beta0, q = float(e), float(mu_f), float(beta0), float(q)
    gam = 0.25 * np.pi * (_GL_X + 1.0)
    w = 0.25 * np.pi * _GL_W * 2.0 * np.sin(gam) * np.cos(gam)
    if math.isinf(mu_f):
        beta = np.full_like(gam, beta0)
    else:
        beta = np.minimum(beta0, -1.0 + mu_f * (1.0 + e) * (1.0 + 1.0 / q) / np.tan(gam))
    loss = 1.0 - e * e + 8.0 * float(np.sum(w * _tangential_loss(beta, q) * np.sin(gam) ** 2))
    return math.sqrt(max(0.0, 1.0 - loss))

