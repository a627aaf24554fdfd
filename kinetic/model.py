"""The dimensionless kinetic model of one bed: local closures, right-hand side, boundary
conditions and initial guesses (the formulation is described in :mod:`kinetic.solver`)."""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq
from scipy.special import expit

from .closures import (Closure, FloorFluxModel, _phase_average, eta_from_pressure,
                       floor_anisotropy_from_nu)
from . import garzo_dufty as _gd
from .inputs import Bed

_SQRT_PI = math.sqrt(math.pi)
_K0 = 75.0 / (64.0 * _SQRT_PI)  # kappa0 / sqrt(T) in the model's units

# ------------------------------------------------------------------ the model


def _flux_scale(kt, T, h):
    """``k T^(3/2) / h``, the factor from the reduced flux to J (dimensionless), and where it
    vanishes.  Where T^(3/2) underflows (a frozen plug, T below ~1e-205 of the units) the flux
    is 0 to the floats' range, also where the conductivity overflowed with g0 (Carnahan-Starling's
    at eta -> 1) or the reduced flux of the frozen part is not a number: 0, not inf x 0."""
    t15 = np.asarray(T, dtype=float) ** 1.5
    frozen = ~(t15 > 0.0)
    with np.errstate(invalid="ignore", over="ignore"):
        return np.where(frozen, 0.0, kt * t15 / h), frozen


def _times(v, scale):
    """v x (scale, frozen): 0 where frozen, whatever v is there."""
    s, frozen = scale
    with np.errstate(invalid="ignore"):
        return np.where(frozen, 0.0, v * s)


class _Model:
    """Dimensionless right-hand side, boundary conditions and profile of one bed.

    Unknowns (dimensionless: lengths in d, energies in m g d, pressures in m g / d^2, fluxes
    in m g^(3/2) d^(-3/2)): ``u = logit(eta / eta_max)``, ``v = J h / (k T)`` and
    ``zeta = z / d`` (``h = dzeta/ds``).  Why these:

    - the volume fraction as unknown makes the equation of state explicit,
      ``T = pi d^3 P / (6 eta Z(eta))``: no inversion inside the solver loop; the logit
      resolves both the dilute top (``eta -> 0``) and a jammed plug (``eta -> eta_max``);
    - ``v``, the reduced heat flux (the logarithmic temperature gradient ``w = -d ln T/ds``
      when ``mu = 0``), stays of order one where T collapses by twenty orders of magnitude in
      a plug (J itself would fall below any absolute tolerance there);
    - the powers of T cancel analytically in ``gamma h^2 / (k T)``, so nothing under- or
      overflows.

    The density-gradient term keeps the system first order: at fixed ``s`` (fixed ``P``) the
    equation of state ties ``d ln n`` to ``d ln T``, ``d ln eta/ds = eps u'`` with
    ``u' = (w - 1)/D``, ``D = d ln(eta Z)/du``, ``eps = 1 - eta/eta_max``; so
    ``J = (k T w - mu n eps u')/h`` and ``v = w - c (w - 1)`` with ``c = (mu n/(k T)) eps/D``,
    solved for ``w = (v - c)/(1 - c)`` (``1 - c`` is the conductivity at constant pressure over
    ``k``, positive for the Garzo-Dufty coefficients: ``c <= 0.85`` for every ``e`` and
    ``eta``).  The equations:
    ``du/ds = (w - 1)/D``; ``dv/ds = -gamma h^2/(k T) + v (3/2 w - 1 - eps u' (1 + d ln k~/d ln
    eta))`` (from ``dJ/ds = -gamma h``, ``k = k~(eta) sqrt(T)``);
    ``dzeta/ds = h = (pi/6) N_A d^2 e^(-s) / eta``.  Boundary conditions: ``zeta(0) = 0``,
    ``v(0) = J_floor h / (k T)`` at the floor, ``v(S) = 0`` at the cut.
    """

    def __init__(self, bed: Bed, cl: Closure, depth: float | None = None,
                 drive_scale: float = 1.0):
        self.bed, self.cl = bed, cl
        self.Nh = bed.depth if depth is None else float(depth)
        self.e, self.e_w = bed.e, bed.e_w
        self.V2h = drive_scale ** 2 * bed.V2 / (bed.g * bed.d)  # <V^2> / (g d)
        self.Awh = math.sqrt(2.0 * self.V2h)  # A omega / sqrt(g d)
        emax = cl.eta_max
        self.emax = emax if math.isfinite(emax) else 1.0
        self.zc = cl._zcoef(bed.e)
        self.z0 = cl._z0(bed.e)  # 1, or 1 + a with the normal-stress excess
        self.gcoef = cl._gamma_coef(bed.e)
        self.kA0, self.kA1, self.kA2 = (_K0 * c for c in cl._kappa_coefs(bed.e))
        self.mu_coefs = cl._mu_coefs(bed.e)
        self.top_ratio = cl.knudsen_limit_ratio(bed.e)  # mu n/(k T) in the collisionless top

    ncomp = 3  # unknowns (u, v, zeta)
    floor_mesh_share = 1.0 / 3.0  # geometric nodes at the floor in the initial mesh, per node
    scaled = (1,)  # rows the solver sees divided by wref (the fluxes)

    def local_y(self, s, y):
        """:meth:`local` from the unknowns ``y`` (rows as in :meth:`rhs`)."""
        return self.local(s, y[0])

    def vertical_temperature_ratio(self, s, y):
        """``T_z / T`` on the mesh: the bulk's ``1 + a`` (1 without the normal stress)."""
        return np.full(np.shape(s), self.z0)

    def floor_flux_y(self, ya, e_w=None):
        """Dimensionless floor flux from the floor values ``ya`` of the unknowns."""
        return self.floor_flux(float(self.local_y(np.zeros(1), ya[:, None])[2][0]), e_w)

    def floor_anisotropy_y(self, ya):
        """``T_z / T`` the floor flux is evaluated at, from the floor values ``ya``."""
        return self.floor_anisotropy(float(self.local_y(np.zeros(1), ya[:, None])[2][0]))

    # -- local closures from (s, u)
    def local(self, s, u):
        return self._local_at(self._u_parts(s, u), self.z0)

    def _u_parts(self, s, u):
        """The parts of :meth:`local` that depend on (s, u) only, not on the kinetic ``z0``."""
        eps = expit(-u)
        eta = self.emax * expit(u)  # (not emax (1 - eps): keeps eta ~ 1e-300 at the top)
        g, dlg = self.cl._g0_and_slope(eta, eps)
        G = eta * g
        L = eta * dlg
        h = (math.pi / 6.0) * self.Nh * np.exp(-s) / eta  # dzeta/ds
        ig = 1.0 / g
        kt = self.kA2 * eta * G + self.kA1 * eta + self.kA0 * ig  # k / sqrt(T)
        lk = (self.kA2 * eta * G * (2.0 + L) + self.kA1 * eta - self.kA0 * L * ig) / kt
        # gamma h^2 / (k T), with the powers of T cancelled (no under/overflow)
        ghk = (self.gcoef * 6.0 / math.pi) * eta * G * h * h / kt
        if self.mu_coefs is not None:
            # mu n/(k T) = pre [(1 + L)(B + C) + R] (garzo_dufty.mu_star), kept in factors:
            # in a jammed plug G, L and D/eps reach 1e130 and more, and their product would
            # overflow although mu n/(k T) / (D/eps) stays of order one
            P, Q, R, S, b, nu = self.mu_coefs
            iL = 1.0 / (1.0 + L)
            pre = (_K0 / nu) * ((1.0 + b * G) / kt) * ig
            mus = (pre * ((P + Q * G) + S * G * (0.5 + 0.5 * iL)), pre * R, iL)
        else:
            mus = None
        return eta, eps, g, G, L, h, kt, lk, ghk, mus

    def _local_at(self, parts, z0):
        """:meth:`local` from :meth:`_u_parts` and the kinetic part ``z0`` of ``Z``."""
        eta, eps, g, G, L, h, kt, lk, ghk, mus = parts
        zcG = self._collisional_stress(G, z0)
        Z = z0 + zcG
        cz = zcG / Z
        Dn = 1.0 + cz * (1.0 + L)  # D / eps
        D = eps * Dn  # d ln(eta Z)/du > 0
        T = h / Z
        # mu n / (k T) times d ln eta / d ln T at fixed s (eps cancelled: no 0/0 where it
        # underflows in a plug): the share of the heat flux that the density gradient
        # carries, v = w - cm (w - 1)
        if mus is not None:
            pbc, pr, iL = mus
            cm = pbc / (iL + cz) + pr / Dn  # 1/(iL + cz) = (1 + L)/Dn
            if not np.isfinite(cm).all():
                # g0 itself overflowed (eps = 0): the limit G, L -> inf of the same ratio
                P, Q, R, S, b, nu = self.mu_coefs
                cm = np.where(np.isfinite(cm), cm, (_K0 / nu) * (Q + 0.5 * S) * b
                              / (self.kA2 + 1e-300))
            if self.cl.knudsen:
                # 1/Kn = barometric height / mean free path = sqrt(2) pi n g0 T = 6 sqrt(2) G T;
                # in the two-temperature gas n falls over T_z/(m g), so T_z = X T there
                ikn = (6.0 * math.sqrt(2.0)) * G * (T * z0 if self.cl.anisotropy else T)
                wgt = (ikn / (1.0 + ikn) if self.cl.knudsen_weight == "bosanquet"
                       else -np.expm1(-ikn))
                cm = cm * wgt
                if self.top_ratio:
                    cm = cm + (1.0 - wgt) * self.top_ratio / Dn
        else:
            cm = np.zeros_like(eta)
        return eta, eps, T, h, kt, ghk, D, lk, cm

    def _collisional_stress(self, G, X):
        """Collisional part of ``P_zz / (n T)`` for a Gaussian with ``T_z = X T``:
        ``2(1 + e) G (3 + 2X)/5`` (:func:`garzo_dufty.collisional_anisotropy`; the published
        isotropic ``2(1 + e) G`` at X = 1)."""
        return self.zc * G * _gd.collisional_anisotropy(X)

    def dissipation(self, s, u):
        """Dimensionless gamma (units m g^(3/2) d^(-5/2))."""
        eta, eps, T, h, kt, ghk, D, lk, cm = self.local(s, u)
        return ghk * kt * T / (h * h)

    wref = 1.0  # the solver sees w / wref, so that its tolerance is relative in w
    rhs_jac = None  # solve_bvp estimates the Jacobian by forward differences

    @staticmethod
    def w_of_v(v, cm):
        """-d ln T/ds from the reduced flux v: v = w - cm (w - 1)."""
        return (v - cm) / (1.0 - cm)

    _memo = None  # (s, u, local(s, u)) of the last rhs call

    def _local_memo(self, s, u):
        """local(s, u), reused when rhs is called again at the same (s, u): solve_bvp's
        finite-difference Jacobian perturbs v and zeta, which local does not see."""
        m = self._memo
        if (m is not None and m[0].shape == s.shape and np.array_equal(m[1], u)
                and np.array_equal(m[0], s)):
            return m[2]
        out = self.local(s, u)
        self._memo = (s.copy(), u.copy(), out)
        return out

    def rhs(self, s, y):
        u, v = y[0], y[1] * self.wref
        eta, eps, T, h, kt, ghk, D, lk, cm = self._local_memo(s, u)
        w = self.w_of_v(v, cm)
        du = (w - 1.0) / D
        # v = J h / (k T): dv/ds = -gamma h^2/(k T) + v d ln(h / (k T))/ds
        dv = -ghk + v * (1.5 * w - 1.0 - eps * du * (1.0 + lk))
        return np.vstack((du, dv / self.wref, h))

    def floor_anisotropy(self, T0, e_w=None):
        """T_z / T at the floor: the bulk's 1 + a (normal stress) times the Knudsen layer's
        r (anisotropic floor model), each 1 when not modelled."""
        if self.cl.floor_flux is not FloorFluxModel.ANISOTROPIC:
            return self.z0
        ew = self.e_w if e_w is None else e_w
        nu0 = self.Awh / math.sqrt(self.z0 * T0)
        return (self.z0 * floor_anisotropy_from_nu(nu0, ew) if math.isfinite(nu0)
                else float("nan"))

    _floor_memo = (None, None, None)  # (T0, e_w, flux) of the last call

    def floor_flux(self, T0, e_w=None):
        """Dimensionless floor flux at the floor temperature T0 (units m g d).  The last
        value is kept: solve_bvp's finite-difference boundary Jacobian perturbs five of the
        six boundary values without changing T0."""
        ew = self.e_w if e_w is None else e_w
        T0 = float(T0)
        if self._floor_memo[0] == T0 and self._floor_memo[1] == ew:
            return self._floor_memo[2]
        val = self._floor_flux(T0, ew)
        self._floor_memo = (T0, ew, val)
        return val

    def _floor_flux(self, T0, ew):
        if not (math.isfinite(T0) and T0 > 0.0):
            return float("nan")  # an iterate outside the physical range; the solver fails
        if self.cl.floor_flux in (FloorFluxModel.EXACT, FloorFluxModel.ANISOTROPIC):
            Tz = T0 * self.floor_anisotropy(T0, ew)
            sig = math.sqrt(Tz)
            return self.Nh * sig * float(_phase_average(self.Awh / sig, ew))
        sig = math.sqrt(T0)
        return (self.Nh / (math.sqrt(2.0 * math.pi) * sig)
                * (2.0 * (1.0 + ew) * self.V2h - (1.0 - ew * ew) * (T0 + 1.5 * self.V2h)))

    _bc_memo = (None, None)  # (u0, floor value of v) of the last bc call

    def bc(self, ya, yb):
        u0 = float(ya[0])
        if self._bc_memo[0] != u0:  # the boundary Jacobian perturbs u0 once in six
            eta, eps, T, h, kt, ghk, D, lk, cm = self.local(np.zeros(1), ya[:1])
            T0 = T[0]  # numpy float: T0 ** 1.5 overflows to inf (a failed iterate), no raise
            self._bc_memo = (u0, self.floor_flux(T0) * h[0] / (kt[0] * T0 ** 1.5))
        return np.array([ya[1] - self._bc_memo[1] / self.wref, yb[1], ya[2]])

    def flux(self, s, y):
        """Dimensionless J on the mesh."""
        eta, eps, T, h, kt, *_ = self.local(s, y[0])
        return _times(y[1], _flux_scale(kt, T, h))

    def flux_parts(self, s, y):
        """Dimensionless (q, q_T, q_n): q = -kappa dT/dz - mu dn/dz and its two terms."""
        eta, eps, T, h, kt, ghk, D, lk, cm = self.local(s, y[0])
        scale = _flux_scale(kt, T, h)
        q = _times(y[1], scale)
        qT = _times(self.w_of_v(y[1], cm), scale)
        return q, qT, q - qT

    # -- the isothermal initial guess
    def u_isothermal(self, s, T):
        eta = eta_from_pressure(self.Nh * np.exp(-s), np.broadcast_to(T, s.shape), 1.0,
                                self.e, self.cl)
        eta = np.clip(eta, 1e-300, self.emax * (1.0 - 1e-15))
        return np.log(eta / self.emax) - np.log1p(-eta / self.emax)

    def from_T(self, s, T):
        """Guess (u, w, zeta) from a temperature profile T(s): J from the dissipation."""
        u = self.u_isothermal(s, T)
        eta, eps, Tl, h, kt, ghk, D, lk, cm = self.local(s, u)
        gh = ghk * kt * Tl ** 1.5 / h
        cum = np.concatenate(([0.0], np.cumsum(0.5 * (gh[1:] + gh[:-1]) * np.diff(s))))
        J = cum[-1] - cum
        z = np.concatenate(([0.0], np.cumsum(0.5 * (h[1:] + h[:-1]) * np.diff(s))))
        return np.vstack((u, J * h / (kt * Tl ** 1.5), z))

    def guess(self, s):
        """Isothermal profile whose total dissipation balances the floor input."""

        def mismatch(lt):
            T = math.exp(lt)
            u = self.u_isothermal(s, np.full_like(s, T))
            eta, eps, Tl, h, kt, ghk, D, lk, cm = self.local(s, u)
            diss = float(np.trapezoid(ghk * kt * Tl ** 1.5 / h, s))
            jb = self.floor_flux(T)
            if jb <= 0:
                return 50.0  # floor absorbing: T too high
            return math.log(jb) - math.log(max(diss, 1e-300))

        if self.gcoef == 0.0:  # e = 1: only the floor exchanges energy, J_floor(T) = 0
            mismatch = lambda lt: self.floor_flux(math.exp(lt))  # noqa: E731
        try:
            lt = brentq(mismatch, math.log(1e-10), math.log(1e10), xtol=1e-4)
        except ValueError:
            lt = math.log(max(self.V2h, 1e-6))
        return self.from_T(s, np.full_like(s, math.exp(lt)))

    def isothermal_floor_packing(self):
        """Floor volume fraction of an ideal-gas bed at the isothermal T that balances floor
        input and dissipation: over the barometric profile n = (N/T) exp(-z/T) (model
        units) the dissipation gcoef (pi/6) n^2 T^(3/2) integrates to
        gcoef (pi/12) N^2 sqrt(T) (g0 = 1); the root in ln T by Brent's method."""
        def mismatch(lt):
            T = math.exp(lt)
            jb = self.floor_flux(T)
            diss = (math.pi / 12.0) * self.gcoef * self.Nh * self.Nh * math.sqrt(T)
            if not jb > 0:
                return 50.0
            return math.log(jb) - math.log(max(diss, 1e-300))

        try:
            lt = brentq(mismatch, math.log(1e-12), math.log(1e12), xtol=1e-6)
        except ValueError:
            return 0.0  # no balance (e = 1): nothing to say here
        return (math.pi / 6.0) * self.Nh / math.exp(lt)

    def w_local(self, s, u):
        """Quasi-steady w: the root of the w equation with dw/ds = 0,
        (1.5 - c) w^2 - (1 - c) w - gamma h^2/(k T) = 0, c = eps (1 + lk) / D: the local
        decay rate of T in a deep, conduction-dissipation balanced bed."""
        eta, eps, T, h, kt, ghk, D, lk, cm = self.local(s, u)
        c = eps * (1.0 + lk) / D
        a = np.maximum(1.5 - c, 0.05)
        b = 1.0 - c
        return (b + np.sqrt(b * b + 4.0 * a * ghk)) / (2.0 * a)

    def guess_quasi_steady(self, s):
        """Plug-type guess: T decays at the local quasi-steady rate from a floor temperature
        that satisfies the floor condition (u integrated from the floor with solve_ivp)."""
        def floor_mismatch(u0):
            ua = np.array([u0])
            eta, eps, T, h, kt, ghk, D, lk, cm = self.local(np.zeros(1), ua)
            wb = self.floor_flux(float(T[0])) * h[0] / (kt[0] * T[0] ** 1.5)
            if not math.isfinite(wb):
                return 700.0  # T0 beyond the float range: eta far too low
            return math.log(max(wb, 1e-300)) - math.log(float(self.w_local(np.zeros(1), ua)[0]))

        try:
            u0 = brentq(floor_mismatch, -30.0, 60.0, xtol=1e-8)
        except ValueError:
            return None

        # Picard iteration of du/ds = (w_local - 1)/D on the mesh (cumulative trapezoid),
        # vectorised; a guess needs no more than a few digits
        u = np.full_like(s, u0)
        ds = np.diff(s)
        for _ in range(60):
            D = self.local(s, u)[6]
            rate = (self.w_local(s, u) - 1.0) / D
            un = u0 + np.concatenate(([0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * ds)))
            un = np.clip(un, -700.0, 700.0)
            if np.max(np.abs(un - u)) < 1e-3 * (1.0 + np.max(np.abs(un))):
                u = un
                break
            u = un
        if not np.all(np.isfinite(u)):
            return None
        w = self.w_local(s, u)
        w[-1] = 0.0
        h = self.local(s, u)[3]
        z = np.concatenate(([0.0], np.cumsum(0.5 * (h[1:] + h[:-1]) * np.diff(s))))
        return np.vstack((u, w, z))

    def map_guess(self, other: "_Model", s, y):
        """A solution y of ``other`` (another depth or drive) as a guess for this model:
        keep T(s) and w(s), recompute u and zeta."""
        T = other.local_y(s, y)[2]
        u = self.u_isothermal(s, T)
        h = self.local(s, u)[3]
        z = np.concatenate(([0.0], np.cumsum(0.5 * (h[1:] + h[:-1]) * np.diff(s))))
        return np.vstack((u, y[1], z))


class _AnisotropicModel(_Model):
    r"""The bed with two temperatures, ``T_z`` (vertical) and ``T_x = T_y``, ``T = (T_z +
    2 T_x)/3`` (closure option ``anisotropy``).  Unknowns ``(u, v, zeta, X, M)``: the three
    of :class:`_Model`, the anisotropy ``X = T_z / T`` and the reduced traceless third
    moment ``M = m3 h / (k T)``, ``m3 = Q_zzz - (6/5) q`` (``Q_zzz = m <c_z^3>`` n, the
    vertical flux of ``m c_z^2``).

    The moment equations of the steady column (no mean flow), the kinetic moments closed
    by a Gaussian with the two temperatures (Grad, Commun. Pure Appl. Math. 2, 331 (1949),
    anisotropic form); the Boltzmann-level (dilute) laws are derived, their dense (Enskog)
    parts are taken by analogy:

    - hydrostatics balances the vertical stress
      ``P_zz = n T [X + 2(1 + e) eta g0 (3 + 2X)/5]``: kinetic part ``n T_z``, collisional
      part the Enskog transfer of a Gaussian of temperature tensor ``Theta``,
      ``P^c_ij = (1+e)/4 d^3 g0 n^2 Int dk k_i k_j (k.Theta.k)
      = (1+e)(pi/15) d^3 g0 n^2 (delta_ij tr Theta + 2 Theta_ij)`` (``Theta`` in energy
      units, the integral over the unit sphere), whose ``zz`` part is
      the isotropic ``2(1+e) eta g0 n T`` times ``(3T + 2T_z)/(5T)`` (the Grad-Enskog
      ``P^c = b rho g0 [p + (2/5) Pi]``, cf. Jenkins & Richman, Arch. Ration. Mech. Anal. 87,
      355 (1985));
    - the ``c_z^3`` and ``c_x^2 c_z`` moments of the Boltzmann gas: with
      ``d(n T_z)/dz = -n m g`` the gravity terms cancel and the fluxes are driven by
      gradients of the temperatures alone,
      ``(n T_z/m) d(3 T_z + 2 T_x)/dz / 2 = -nu_q q`` and
      ``(6/5)(n T_z/m) d(T_z - T_x)/dz = -nu_m m3``: so the heat flux is taken as
      ``q = -kappa_k X d[(3 + 2X) T/5]/dz - kappa_c dT/dz - mu dn/dz``, ``kappa_k =
      kappa0 (A0/g0 + A1 eta)`` the terms of garzo_dufty's ``kappa`` in ``1/g0`` and
      ``eta``, ``kappa_c`` its term in ``eta^2 g0`` (the isotropic case ``X = 1`` is the
      published law; at Enskog level the factor ``X (3 + 2X)/5`` on all of ``kappa_k``,
      and the omitted ``-dP^c_zz/dz`` terms of these moments, are an analogy, not
      derived), and ``m3 = -(9/5)(n T X/(m nu_m)) d[(X - 1) T]/dz`` times the Enskog
      factor below (the linear, gravity-free form is the third moment of Struchtrup &
      Torrilhon's regularised 13-moment equations, Phys. Fluids 15, 2668 (2003)), with
      ``nu_m = (3/2) nu_eta``, the ratio of the relaxation rates of the traceless third
      moment and the shear stress for Maxwell molecules (Truesdell & Muncaster,
      "Fundamentals of Maxwell's kinetic theory", 1980), a choice from theory.  In a dense
      gas collisional transfer carries this flux too; it is taken enhanced as the heat
      flux is, by ``kappa / kappa_kin`` (``kappa_kin = kappa0 A0/g0`` the purely kinetic
      conductivity).  This factor is a choice, not derived, and it was chosen after a first
      comparison with event-driven hard spheres: some enhancement is forced (by kinetic
      transport alone the anisotropy made at a dense floor cannot leave it, ``X`` exceeds
      3, ``T_x < 0``), but its form is free and it decides the two-layer temperatures;
    - the traceless ``zz`` moment: ``d((8/15) q + m3)/dz = -nu_eta n T (X - 1)`` with the
      shear-stress collision frequency ``nu_eta = g0 nu_eta*(e) nu0`` of
      :func:`garzo_dufty.nu_eta_star`, ``nu0 = (16/5) n d^2 sqrt(pi T/m)``, and
      ``dq/dz = -gamma``.  Where ``m3``'s gradient is negligible this is the local Grad
      excess ``X = 1 + a`` of :func:`garzo_dufty.normal_stress_coefficient` (Grad's limit
      for ``X`` only: the heat flux there still carries ``X (3 + 2X)/5``).

    Boundary conditions, both derived: the smooth floor changes only ``c_z``, so no flux of
    ``m c_x^2`` crosses it, ``Q_xxz(0) = 0``, hence ``Q_zzz(0) = 2 q(0)`` and
    ``m3(0) = (4/5) q(0)``; at the cut ``m3 = 0`` (no gas above).  The floor flux is the
    exact phase average over a Maxwellian of the floor's own vertical temperature
    ``X(0) T(0)`` (it depends on the vertical velocities only, and on the weight ``N m g``
    through the wall's contact theorem: no pair straddles the wall, so the impact rate is
    ``P(0)/sqrt(2 pi m T_z)`` whatever the collisional stress).  In the collisionless top
    ``nu_eta -> 0`` and ``X`` freezes: the isothermal anisotropic atmosphere, an exact
    collisionless steady state.  ``w = -d ln T/ds`` solves the linear relation of ``v`` to
    ``(w, dX/ds)``; ``dX/ds = (X - 1) w - beta M``.
    """

    ncomp = 5
    scaled = (1, 4)
    # the floor's Knudsen layer of X is thin: nodes there from the start save solve_bvp
    # refinement sweeps
    floor_mesh_share = 4.0 / 3.0

    def __init__(self, bed, cl, depth=None, drive_scale=1.0):
        super().__init__(bed, cl, depth, drive_scale)
        ee = cl.effective_e(bed.e)
        nue = float(_gd.nu_eta_star(ee))
        # dX/ds = (X - 1) w - beta M from the m3 law: beta = (5/9) nu_m k_kin / (n T X)
        # in model units (M is reduced with k, the law carries k/k_kin), and with
        # nu_m = (3/2) g0 nu_eta* nu0, k_kin/sqrt(T) = kA0/g0 the powers of eta, T, g0 cancel
        self.beta_c = (8.0 * _SQRT_PI / 3.0) * nue * self.kA0
        self.relax_c = 576.0 / (5.0 * math.pi * _SQRT_PI) * nue
        self.X_bulk = self.z0  # the local (Grad) limit, used by the guesses

    def local(self, s, u, X=None):
        return self._local_at(self._u_parts(s, u), self.z0 if X is None else X)

    def _u_parts_memo(self, s, u):
        """_u_parts, the last value kept per mesh size: solve_bvp alternates between the
        nodes and the interval midpoints, one entry for each."""
        memo = self.__dict__.setdefault("_u_memo", {})
        m = memo.get(s.shape)
        if m is not None and np.array_equal(m[1], u) and np.array_equal(m[0], s):
            return m[2]
        out = self._u_parts(s, u)
        memo[s.shape] = (s.copy(), u.copy(), out)
        return out

    def local_y(self, s, y):
        return self.local(s, y[0], y[3])

    def vertical_temperature_ratio(self, s, y):
        return np.asarray(y[3], dtype=float)

    def _terms(self, s, y):
        """local(s, u, X) and the anisotropic coefficients, reused when called again at the
        same (s, u, X) (v, zeta and M do not enter them); the last value kept per mesh size,
        as in :meth:`_u_parts_memo`."""
        u, X = y[0], y[3]
        memo = self.__dict__.setdefault("_terms_memo", {})
        m = memo.get(s.shape)
        if (m is not None and np.array_equal(m[1], u) and np.array_equal(m[2], X)
                and np.array_equal(m[0], s)):
            return m[3]
        out = self._terms_of(s, u, X)
        memo[s.shape] = (s.copy(), u.copy(), X.copy(), out)
        return out

    def _terms_of(self, s, u, X):
        parts = self._u_parts_memo(s, u)  # the Jacobian's X perturbation keeps u
        g = parts[2]
        eta, eps, T, h, kt, ghk, D, lk, cm = self._local_at(parts, X)
        ka = self.kA0 / g + self.kA1 * eta  # kinetic part of k / sqrt(T)
        kx = ka / kt
        # Z / (dZ/dX) at fixed eta, Z = P_zz/(n T) = X + zc G (3 + 2X)/5: d ln T/ds carries
        # -(dZ/dX) X'/Z besides -d ln(eta Z)/ds at fixed X
        Z = h / T / (1.0 + 0.4 * self.zc * parts[3])
        Kw = kx * X * (3.0 + 2.0 * X) / 5.0 + (1.0 - kx)
        Kx = 0.4 * X * kx - cm / Z
        beta = self.beta_c / X
        relax = self.relax_c * eta * eta * g * (X - 1.0) * h * h / kt
        return eta, eps, T, h, kt, ghk, D, lk, cm, Z, Kw, Kx, beta, relax

    def _w_and_dX(self, y, t):
        eta, eps, T, h, kt, ghk, D, lk, cm, Z, Kw, Kx, beta, relax = t
        v, X, M = y[1], y[3], y[4]
        w = (v - cm - Kx * beta * M) / (Kw - Kx * (X - 1.0) - cm)
        return w, (X - 1.0) * w - beta * M

    def rhs(self, s, y):
        y = y.copy()
        y[1] *= self.wref
        y[4] *= self.wref
        t = self._terms(s, y)
        eta, eps, T, h, kt, ghk, D, lk, cm, Z, Kw, Kx, beta, relax = t
        w, dX = self._w_and_dX(y, t)
        du = (w - 1.0 - dX / Z) / D
        common = 1.5 * w - 1.0 - eps * du * (1.0 + lk)
        dv = -ghk + y[1] * common
        dM = (8.0 / 15.0) * ghk - relax + y[4] * common
        return np.vstack((du, dv / self.wref, h, dX, dM / self.wref))

    def rhs_jac(self, s, y):
        """d rhs / d y (solve_bvp's ``fun_jac``): the columns of v and M analytically (the
        right-hand side is bilinear in them at fixed u, X), that of zeta zero, those of u
        and X by forward differences with solve_bvp's own step."""
        f0 = self.rhs(s, y)
        n, m = y.shape
        jac = np.zeros((n, n, m))
        yy = y.copy()
        yy[1] *= self.wref
        yy[4] *= self.wref
        t = self._terms(s, yy)
        eta, eps, T, h, kt, ghk, D, lk, cm, Z, Kw, Kx, beta, relax = t
        v, X, M = yy[1], yy[3], yy[4]
        den = Kw - Kx * (X - 1.0) - cm
        w, dX = self._w_and_dX(yy, t)
        du = (w - 1.0 - dX / Z) / D
        common = 1.5 * w - 1.0 - eps * du * (1.0 + lk)
        for j, dw in ((1, 1.0 / den), (4, -Kx * beta / den)):
            ddX = (X - 1.0) * dw - (beta if j == 4 else 0.0)
            ddu = (dw - ddX / Z) / D
            dc = 1.5 * dw - eps * (1.0 + lk) * ddu
            # rows in the solver's scaling: v and M are seen divided by wref
            jac[0, j] = ddu * self.wref
            jac[3, j] = ddX * self.wref
            jac[1, j] = v * dc + (common if j == 1 else 0.0)
            jac[4, j] = M * dc + (common if j == 4 else 0.0)
        # X before u: the X perturbation reuses the memo of the u-only parts
        for j in (3, 0):
            step = np.sqrt(np.finfo(float).eps) * (1.0 + np.abs(y[j]))
            yp = y.copy()
            yp[j] += step
            jac[:, j] = (self.rhs(s, yp) - f0) / step
        return jac

    def floor_anisotropy(self, T0, e_w=None):
        return self.X_bulk

    def floor_flux_y(self, ya, e_w=None):
        T0 = float(self.local_y(np.zeros(1), ya[:, None])[2][0])
        return self.floor_flux(T0 * float(ya[3]), e_w)

    def floor_anisotropy_y(self, ya):
        return float(ya[3])

    def _floor_flux(self, Tz, ew):
        """Exact flux at the floor's vertical temperature ``Tz`` (the argument here)."""
        if not (math.isfinite(Tz) and Tz > 0.0):
            return float("nan")
        sig = math.sqrt(Tz)
        return self.Nh * sig * float(_phase_average(self.Awh / sig, ew))

    def bc(self, ya, yb):
        key = (float(ya[0]), float(ya[3]))
        if self._bc_memo[0] != key:
            eta, eps, T, h, kt, *_ = self.local(np.zeros(1), ya[:1], ya[3:4])
            T0 = T[0]
            self._bc_memo = (key, self.floor_flux(T0 * ya[3]) * h[0] / (kt[0] * T0 ** 1.5))
        vb = self._bc_memo[1] / self.wref
        return np.array([ya[1] - vb, yb[1], ya[2], ya[4] - 0.8 * ya[1], yb[4]])

    def flux(self, s, y):
        eta, eps, T, h, kt, *_ = self.local_y(s, y)
        return _times(y[1], _flux_scale(kt, T, h))

    def flux_parts(self, s, y):
        t = self._terms(s, y)
        eta, eps, T, h, kt, ghk, D, lk, cm, Z, Kw, Kx, beta, relax = t
        w, dX = self._w_and_dX(y, t)
        scale = _flux_scale(kt, T, h)
        q = _times(y[1], scale)
        qn = _times(-cm * (w - 1.0 - dX / Z), scale)  # -mu dn/dz
        return q, q - qn, qn

    def _extend(self, s, y3):
        """(u, v, zeta) -> (u, v, zeta, X, M) at the local Grad limit: X = 1 + a and the M
        that keeps it there (dX/ds = 0)."""
        X = np.full_like(s, self.X_bulk)
        cm = self.local(s, y3[0], X)[8]
        w = self.w_of_v(y3[1], cm)
        return np.vstack((y3, X, (X - 1.0) * w * X / self.beta_c))

    def guess(self, s):
        return self._extend(s, super().guess(s))

    def guess_quasi_steady(self, s):
        y = super().guess_quasi_steady(s)
        return None if y is None else self._extend(s, y)

    def map_guess(self, other, s, y):
        T = other.local_y(s, y)[2]
        X = y[3] if y.shape[0] == 5 else np.full_like(s, self.X_bulk)
        u = self.u_isothermal(s, T)  # at the bulk's X: a guess
        h = self.local(s, u, X)[3]
        z = np.concatenate(([0.0], np.cumsum(0.5 * (h[1:] + h[:-1]) * np.diff(s))))
        M = y[4] if y.shape[0] == 5 else 0.8 * y[1]
        return np.vstack((u, y[1], z, X, M))


def make_model(bed: Bed, cl: Closure, depth: float | None = None,
               drive_scale: float = 1.0) -> _Model:
    """The model of ``bed`` with closure ``cl``: two temperatures with ``cl.anisotropy``."""
    cls = _AnisotropicModel if cl.anisotropy else _Model
    return cls(bed, cl, depth, drive_scale)
