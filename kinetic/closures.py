"""Constitutive closures of the 1-D kinetic model (seed paper section 2.2, corrected).

Every function here is vectorised over NumPy arrays and works in SI units; the
temperature ``T`` is in joules, ``T = m <|v|^2> / 3`` (paper eq. 16).  Equation numbers
are the paper's (Liu, Wang & Zhang, Acta Phys. Sin. 63, 044502, 2014), corrected where
printed wrongly: eq. 18's sign (``J = -k dT/dz``, J upward), eq. 20's denominator
(``(1 - eta)^3``, Carnahan-Starling), eq. 21's dimensions (``(24/sqrt(pi)) (1 - e) G n
T^(3/2) / (sqrt(m) d)``) and eq. 23, a pressure as printed (see :func:`floor_flux_small`).

A :class:`Closure` is a frozen choice of one model for each of: the radial distribution
at contact ``g0``, the pressure (compressibility ``Z = P / (n T)``), the dissipation, the
heat flux and the floor flux.  The named sets of :data:`CLOSURE_SETS` (``paper``,
``dense``, ``torquato``, ``lun``, ``garzo_dufty``, ``garzo_dufty_knudsen``,
``garzo_dufty_anisotropic``) and the limits of :data:`LIMIT_SETS` (``dilute``,
``boltzmann``) are described, with their sources, in :func:`get_closure`.

Any set can be modified with ``dataclasses.replace``, e.g.
``replace(get_closure("dense"), floor_flux="exact")``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import math

import numpy as np
from scipy.special import expit

from . import garzo_dufty as _gd
from .floor import (_check_ew, _flux_kernel, _phase_average, floor_anisotropy,  # noqa: F401
                    floor_anisotropy_from_nu, floor_flux_anisotropic, floor_flux_exact,
                    floor_flux_small)
from .g0 import (ETA_FREEZE, ETA_MA_AHMADI, ETA_RCP, _dg0_carnahan_starling,  # noqa: F401
                 _ma_ahmadi, _torquato, g0_carnahan_starling, g0_lun_savage, g0_ma_ahmadi,
                 g0_torquato)

__all__ = [
    "G0Model", "PressureModel", "DissipationModel", "FloorFluxModel", "TransportModel",
    "Closure",
    "CLOSURE_SETS", "LIMIT_SETS", "get_closure",
    "g0_carnahan_starling", "g0_lun_savage", "g0_torquato", "g0_ma_ahmadi",
    "pressure", "conductivity", "dissipation",
    "floor_flux_small", "floor_flux_exact", "floor_flux_anisotropic", "floor_anisotropy",
    "knudsen_factor", "eta_from_pressure",
    "ETA_RCP", "ETA_FREEZE",
]


_SQRT_PI = np.sqrt(np.pi)


class G0Model(IntEnum):
    """Radial distribution function at contact."""

    CARNAHAN_STARLING = 0
    LUN_SAVAGE = 1
    TORQUATO = 2
    ONE = 3  # dilute: g0 = 1
    MA_AHMADI = 4  # exact virial series to eta^3, diverging at 0.64356 (Ma & Ahmadi 1986)


class PressureModel(IntEnum):
    """Equation of state ``P = n T Z(eta)``."""

    ELASTIC = 0  # Z = 1 + 4 G  (Carnahan-Starling when g0 is)
    INELASTIC = 1  # Z = 1 + 2 (1 + e) G  (Lun et al. 1984)
    IDEAL = 2  # Z = 1


class DissipationModel(IntEnum):
    """Collisional dissipation rate."""

    PAPER = 0  # (24/sqrt(pi)) (1 - e)  eq. 21, nearly elastic form
    LUN = 1  # (12/sqrt(pi)) (1 - e^2)  Lun et al. 1984
    GARZO_DUFTY = 2  # Lun's form times (1 + 3 a2 / 16), GD99 (fourth cumulant a2)


class TransportModel(IntEnum):
    """Heat-flux constitutive relation ``q = -kappa dT/dz - mu dn/dz``."""

    EQ19 = 0  # paper eq. 19: elastic Enskog kappa, mu = 0
    EQ19_DILUTE = 1  # its Boltzmann limit (75/64) d^-2 sqrt(T/(pi m)), mu = 0
    GARZO_DUFTY = 2  # GD99 Enskog, kinetic parts in GSM07's modified Sonine approximation
    GARZO_DUFTY_DILUTE = 3  # its Boltzmann limit (no collisional transfer)
    GARZO_DUFTY_STEADY = 4  # GARZO_DUFTY about a reference state that does not cool


class FloorFluxModel(IntEnum):
    """Energy flux from the vibrating floor."""

    SMALL_AMPLITUDE = 0  # corrected eq. 23, leading order in A omega / sqrt(T0/m)
    EXACT = 1  # exact phase average over a Maxwellian at rest
    ANISOTROPIC = 2  # exact average over a Maxwellian with T_z = r T0 (Knudsen layer)


KNUDSEN_WEIGHTS = ("exobase", "bosanquet")
KNUDSEN_LIMITS = ("collisionless", "moment_balance")
"""Forms of :func:`knudsen_factor`."""


def _coerce(enum_cls, value, name):
    if isinstance(value, enum_cls):
        return value
    if isinstance(value, str):
        key = value.strip().upper().replace("-", "_").replace(" ", "_")
        aliases = {"CS": "CARNAHAN_STARLING", "SMALL": "SMALL_AMPLITUDE", "DILUTE": "ONE",
                   "GD": "GARZO_DUFTY", "BOLTZMANN": "GARZO_DUFTY_DILUTE"}
        key = aliases.get(key, key)
        try:
            return enum_cls[key]
        except KeyError:
            pass
    try:
        return enum_cls(value)
    except (ValueError, TypeError):
        allowed = ", ".join(m.name.lower() for m in enum_cls)
        raise ValueError(f"{name}={value!r} is not one of: {allowed}") from None


# --------------------------------------------------------------------------- closure set

@dataclass(frozen=True)
class Closure:
    """A frozen choice of closures.  Fields accept the enum members or their names.

    ``eta_c`` is the divergence of the dense ``g0`` models (ignored by Carnahan-Starling,
    which diverges at 1).  ``eta_max`` (derived) is where this set's ``Z`` diverges: the
    largest volume fraction the model can reach.  ``eta_jam`` is the packing above which
    a profile is reported as a plug (the fluid description is meaningless there).
    ``torquato_width``: half-width of the rounding of Torquato's slope kink at 0.49.
    ``transport``: the heat-flux relation (:class:`TransportModel`); ``friction``: the
    Coulomb friction coefficient ``mu_f`` of the spheres, which enters every closure through
    the effective restitution of :func:`kinetic.garzo_dufty.effective_restitution`
    (0: smooth spheres).  ``knudsen``: weight ``mu`` by the exobase factor
    :func:`knudsen_factor` (the density-gradient heat flux vanishes in the collisionless
    top of the bed).  ``normal_stress``: the vertical stress of the static bed carries the
    Burnett-order excess of :func:`garzo_dufty.normal_stress_coefficient`, ``T_z = X T``,
    ``X = 1 + a``, with ``P_zz = n T [X + 2(1+e) eta g0 (3 + 2X)/5]`` (Grad-Enskog; the pressure of these closures is then
    ``P_zz``, the one hydrostatics balances), and the floor sees ``T_z = (1 + a) T``.
    ``knudsen_weight``: the form of that factor, ``"exobase"`` (``1 - exp(-1/Kn)``, the
    default) or ``"bosanquet"`` (``1/(1 + Kn)``), see :func:`knudsen_factor`.
    ``knudsen_limit``: what ``mu`` tends to where that factor vanishes: ``"collisionless"``
    (0, the default) or ``"moment_balance"``, ``mu n / (kappa T) = a2 / (1 + 2 a2)``, the
    steady heat-flux moment balance without collisions (hydrostatics cancels the gravity
    terms but for the excess fourth moment ``a2``; :meth:`knudsen_limit_ratio`).
    ``tangential_restitution``: Walton's ``beta0`` of rough spheres, with ``friction`` their
    Coulomb coefficient, through their effective restitution.  ``anisotropy``: two
    temperatures, ``T_z / T`` solved for (:class:`kinetic.model._AnisotropicModel`); the
    closures' ``Z`` and ``T_z / T`` of :meth:`vertical_anisotropy` are then its local limit
    ``1 + a``, and the floor flux is the exact one at the solved ``T_z`` (so it needs
    ``floor_flux="exact"`` and excludes ``normal_stress``).
    """

    name: str = "custom"
    g0: G0Model = G0Model.CARNAHAN_STARLING
    pressure: PressureModel = PressureModel.ELASTIC
    dissipation: DissipationModel = DissipationModel.PAPER
    floor_flux: FloorFluxModel = FloorFluxModel.SMALL_AMPLITUDE
    eta_c: float = ETA_RCP
    eta_jam: float = ETA_RCP
    torquato_width: float = 0.005
    transport: TransportModel = TransportModel.EQ19
    friction: float = 0.0
    knudsen: bool = False
    normal_stress: bool = False
    tangential_restitution: float | None = None
    anisotropy: bool = False
    knudsen_weight: str = "exobase"
    knudsen_limit: str = "collisionless"
    description: str = field(default="", compare=False)

    def __post_init__(self):
        object.__setattr__(self, "g0", _coerce(G0Model, self.g0, "g0"))
        object.__setattr__(self, "pressure", _coerce(PressureModel, self.pressure, "pressure"))
        object.__setattr__(self, "dissipation",
                           _coerce(DissipationModel, self.dissipation, "dissipation"))
        object.__setattr__(self, "floor_flux",
                           _coerce(FloorFluxModel, self.floor_flux, "floor_flux"))
        object.__setattr__(self, "transport",
                           _coerce(TransportModel, self.transport, "transport"))
        try:
            fr = float(self.friction)
        except (TypeError, ValueError):
            fr = float("nan")
        if not (fr == math.inf or (math.isfinite(fr) and 0.0 <= fr <= 10.0)):
            raise ValueError(f"friction={self.friction!r} must lie in [0, 10] (or be inf: "
                             "every impact sticks)")
        object.__setattr__(self, "friction", fr)
        if self.tangential_restitution is not None:
            try:
                b = float(self.tangential_restitution)
            except (TypeError, ValueError):
                b = float("nan")
            if not (math.isfinite(b) and -1.0 <= b <= 1.0):
                raise ValueError(f"tangential_restitution={self.tangential_restitution!r} "
                                 "must lie in [-1, 1] (or be None)")
            object.__setattr__(self, "tangential_restitution", b)
        elif math.isinf(fr):
            raise ValueError("friction=inf (every impact sticks) needs a "
                             "tangential_restitution (Walton's beta0)")
        for name in ("knudsen", "normal_stress", "anisotropy"):
            val = getattr(self, name)
            if not isinstance(val, (bool, np.bool_)):
                raise ValueError(f"{name}={val!r} must be a bool")
            object.__setattr__(self, name, bool(val))
        if self.knudsen_weight not in KNUDSEN_WEIGHTS:
            raise ValueError(f"knudsen_weight={self.knudsen_weight!r} is not one of: "
                             f"{', '.join(KNUDSEN_WEIGHTS)}")
        if self.knudsen_limit not in KNUDSEN_LIMITS:
            raise ValueError(f"knudsen_limit={self.knudsen_limit!r} is not one of: "
                             f"{', '.join(KNUDSEN_LIMITS)}")
        if self.anisotropy and self.floor_flux is not FloorFluxModel.EXACT:
            raise ValueError(f"floor_flux={self.floor_flux.name.lower()!r} with anisotropy=True: "
                             "the two-temperature model takes the exact flux at its own "
                             "floor T_z; use floor_flux='exact'")
        if self.anisotropy and self.normal_stress:
            raise ValueError("normal_stress=True with anisotropy=True: the two-temperature "
                             "model solves for the normal stress; use one of them")
        if not (ETA_FREEZE < self.eta_c < 1.0):
            raise ValueError(f"eta_c={self.eta_c!r} must lie in ({ETA_FREEZE}, 1)")
        if not (0.0 <= self.torquato_width < 0.1):
            raise ValueError(f"torquato_width={self.torquato_width!r} must lie in [0, 0.1)")
        if not (0.0 < self.eta_jam <= 1.0):
            raise ValueError(f"eta_jam={self.eta_jam!r} must lie in (0, 1]")

    # ---- derived
    @property
    def eta_max(self) -> float:
        """Volume fraction at which ``Z`` diverges [-] (1 for CS, ``eta_c`` for dense g0,
        ``inf`` for the ideal gas)."""
        if self.pressure is PressureModel.IDEAL:
            return np.inf
        if self.g0 in (G0Model.LUN_SAVAGE, G0Model.TORQUATO):
            return self.eta_c
        if self.g0 is G0Model.MA_AHMADI:
            return ETA_MA_AHMADI
        return 1.0

    def to_dict(self) -> dict:
        return {"name": self.name, "g0": self.g0.name.lower(),
                "pressure": self.pressure.name.lower(),
                "dissipation": self.dissipation.name.lower(),
                "floor_flux": self.floor_flux.name.lower(),
                "transport": self.transport.name.lower(), "friction": self.friction,
                "knudsen": self.knudsen, "normal_stress": self.normal_stress,
                "tangential_restitution": self.tangential_restitution,
                "anisotropy": self.anisotropy, "knudsen_weight": self.knudsen_weight,
                "knudsen_limit": self.knudsen_limit,
                "eta_c": self.eta_c, "eta_jam": self.eta_jam}

    # ---- restitution, transport coefficients (dimensionless)
    def effective_e(self, e) -> float:
        """The restitution the closures use [-]: ``e`` itself for smooth spheres; with a
        ``tangential_restitution`` ``beta0`` the rough-sphere one of Walton's law with
        Coulomb ``friction`` (:func:`garzo_dufty.effective_restitution_walton`; ``friction =
        inf``: every impact sticks); with ``friction`` alone the Jenkins-Zhang one
        (:func:`garzo_dufty.effective_restitution`)."""
        if self.friction == 0.0:
            return float(e)
        if self.tangential_restitution is not None:
            return _gd.effective_restitution_walton(e, self.friction, self.tangential_restitution)
        return _gd.effective_restitution(e, self.friction)

    def _kappa_coefs(self, e):
        """(A0, A1, A2) of ``kappa / kappa0 = A0/g0 + A1 eta + A2 eta^2 g0``."""
        t = self.transport
        if t is TransportModel.EQ19:
            return 1.0, 24.0 / 5.0, 144.0 / 25.0 + 512.0 / (25.0 * np.pi)
        if t is TransportModel.EQ19_DILUTE:
            return 1.0, 0.0, 0.0
        return tuple(float(v) for v in _gd.kappa_coefficients(
            self.effective_e(e), dilute=t is TransportModel.GARZO_DUFTY_DILUTE,
            steady=t is TransportModel.GARZO_DUFTY_STEADY))

    def _mu_star(self, eta, g, eta_dlng, e):
        """Reduced ``mu* = n mu / (T kappa0)`` (0 for the eq. 19 sets)."""
        t = self.transport
        if t in (TransportModel.EQ19, TransportModel.EQ19_DILUTE):
            return np.zeros_like(np.asarray(eta, dtype=float))
        return _gd.mu_star(eta, g, eta_dlng, self.effective_e(e),
                           dilute=t is TransportModel.GARZO_DUFTY_DILUTE,
                           steady=t is TransportModel.GARZO_DUFTY_STEADY)

    def _mu_coefs(self, e):
        """:func:`garzo_dufty.mu_coefficients` of this set (None for the eq. 19 sets)."""
        t = self.transport
        if t in (TransportModel.EQ19, TransportModel.EQ19_DILUTE):
            return None
        return _gd.mu_coefficients(self.effective_e(e),
                                   dilute=t is TransportModel.GARZO_DUFTY_DILUTE,
                                   steady=t is TransportModel.GARZO_DUFTY_STEADY)

    def _gamma_coef(self, e):
        """gamma / (G n T^1.5 / (sqrt(m) d)) of the dissipation model [-]."""
        ee = self.effective_e(e)
        if self.dissipation is DissipationModel.PAPER:
            return 24.0 * (1.0 - ee) / _SQRT_PI
        c = 12.0 * (1.0 - ee * ee) / _SQRT_PI
        if self.dissipation is DissipationModel.GARZO_DUFTY:
            c *= 1.0 + 3.0 * float(_gd.a2_sonine(ee)) / 16.0
        return c

    # ---- g0 and its derivative
    def g0_of(self, eta):
        """Contact value ``g0(eta)`` [-] of this set."""
        eta = np.asarray(eta, dtype=float)
        if self.g0 is G0Model.CARNAHAN_STARLING:
            return g0_carnahan_starling(eta)
        if self.g0 is G0Model.LUN_SAVAGE:
            return g0_lun_savage(eta, self.eta_c)
        if self.g0 is G0Model.TORQUATO:
            return g0_torquato(eta, self.eta_c, width=self.torquato_width)
        if self.g0 is G0Model.MA_AHMADI:
            return g0_ma_ahmadi(eta)
        return np.ones_like(eta)

    def _g0_and_slope(self, eta, eps):
        """g0 and d ln g0 / d eta, given ``eps = 1 - eta/eta_max`` computed accurately
        (so that neither overflows before g0 itself does)."""
        if self.g0 is G0Model.CARNAHAN_STARLING:
            return ((2.0 - eta) / (2.0 * eps ** 3),
                    (5.0 - 2.0 * eta) / ((2.0 - eta) * eps))
        if self.g0 is G0Model.LUN_SAVAGE:
            p = 2.5 * self.eta_c
            return eps ** (-p), (p / self.eta_c) / eps
        if self.g0 is G0Model.TORQUATO:
            if np.all(eta < ETA_FREEZE - self.torquato_width):  # the usual case: CS only
                om = 1.0 - eta
                return ((2.0 - eta) / (2.0 * om ** 3),
                        (5.0 - 2.0 * eta) / ((2.0 - eta) * om))
            return _torquato(eta, eps, self.eta_c, ETA_FREEZE, self.torquato_width)
        if self.g0 is G0Model.MA_AHMADI:
            return _ma_ahmadi(eta, eps)
        return np.ones_like(eta), np.zeros_like(eta)

    def _z0(self, e):
        """Kinetic part of ``Z = P_zz/(n T)``: 1, or ``1 + a`` with the normal stress."""
        if self.normal_stress or self.anisotropy:
            return 1.0 + float(_gd.normal_stress_coefficient(self.effective_e(e)))
        return 1.0

    def vertical_anisotropy(self, e):
        """``T_z / T`` of the bulk [-] (1 without ``normal_stress`` or ``anisotropy``; with
        ``anisotropy`` the local limit of the solved profile)."""
        return self._z0(e)

    def _zcoef(self, e):
        if self.pressure is PressureModel.ELASTIC:
            return 4.0
        if self.pressure is PressureModel.INELASTIC:
            return 2.0 * (1.0 + self.effective_e(e))
        return 0.0

    def compressibility(self, eta, e):
        """``Z = P_zz / (n T)`` [-] (eq. 20 corrected: ``1 + 4 G`` elastic, ``1 + 2(1+e) G``
        inelastic, 1 ideal); with the normal stress ``X = 1 + a``, ``X + 2(1+e) G (3+2X)/5``
        (Grad-Enskog: the collisional stress of a Gaussian with ``T_z = X T``)."""
        eta = np.asarray(eta, dtype=float)
        X = self._z0(e)
        return X + self._zcoef(e) * eta * self.g0_of(eta) * _gd.collisional_anisotropy(X)

    # ---- the dimensional closures, bound to this set
    def pressure_of(self, n, T, d, e):
        """Pressure [Pa] from number density ``n`` [m^-3] and ``T`` [J]."""
        n = np.asarray(n, dtype=float)
        eta = np.pi * n * d ** 3 / 6.0
        return n * np.asarray(T, dtype=float) * self.compressibility(eta, e)

    def conductivity_of(self, n, T, d, m, e=1.0):
        """Thermal conductivity ``kappa`` [1/(m s)] (``q = -kappa dT/dz - mu dn/dz``, ``T``
        in J): eq. 19 with this set's g0 (``EQ19``; ``e`` is then not used), its dilute
        limit, or :func:`garzo_dufty.kappa_star` times
        ``kappa0 = (75/64) d^-2 sqrt(T/(pi m))``."""
        n = np.asarray(n, dtype=float)
        eta = np.pi * n * d ** 3 / 6.0
        if self.transport is TransportModel.EQ19:
            return conductivity(n, T, d, m, g0=self.g0_of(eta))
        A0, A1, A2 = self._kappa_coefs(e)
        g = self.g0_of(eta)
        return ((75.0 / 64.0) / d ** 2 * np.sqrt(np.asarray(T, dtype=float) / (np.pi * m))
                * (A0 / g + A1 * eta + A2 * eta * eta * g))

    def mu_of(self, n, T, d, m, e=1.0, g=None):
        """Coefficient ``mu`` [W m^2] of the density-gradient heat flux ``-mu dn/dz``
        [W/m^2]: ``mu = (T kappa0 / n) mu*`` (:func:`garzo_dufty.mu_star`); 0 for the eq. 19
        sets.  With ``knudsen`` and gravity ``g`` [m/s^2] given, times the exobase factor
        :func:`knudsen_factor` (what the solver uses)."""
        n = np.asarray(n, dtype=float)
        T = np.asarray(T, dtype=float)
        eta = np.pi * n * d ** 3 / 6.0
        g0, dlg = self._g0_and_slope(eta, _eps_accurate(self, eta))
        k0 = (75.0 / 64.0) / d ** 2 * np.sqrt(T / (np.pi * m))
        mu = T * k0 / n * self._mu_star(eta, g0, eta * dlg, e)
        if self.knudsen and g is not None:
            # the barometric height of the two-temperature gas is T_z/(m g); here at the
            # local limit T_z = (1 + a) T (the solver uses its solved T_z)
            Tb = T * self._z0(e) if self.anisotropy else T
            w = knudsen_factor(n, Tb, d, m, g, g0, self.knudsen_weight)
            top = self.knudsen_limit_ratio(e) * self.conductivity_of(n, T, d, m, e) * T / n
            mu = mu * w + (1.0 - w) * top
        return mu

    def knudsen_limit_ratio(self, e=1.0) -> float:
        """``mu n / (kappa T)`` [-] in the collisionless top (``knudsen_limit``): 0, or
        ``a2 / (1 + 2 a2)`` from the steady moment balance of the heat flux,
        ``(m/2) d(n <c^2 c_z^2>)/dz + (5/2) n g T = -nu q`` with ``n <c^2 c_z^2> = 5 n
        (T/m)^2 (1 + a2)`` and ``d(n T)/dz = -n m g``, which gives
        ``q = -(5 n T/(2 m nu)) [(1 + 2 a2) dT/dz + a2 (T/n) dn/dz]``; ``a2`` of
        :func:`garzo_dufty.a2_sonine` (uniform)."""
        if self.knudsen_limit == "collisionless":
            return 0.0
        a2 = float(_gd.a2_sonine(self.effective_e(e)))
        return a2 / (1.0 + 2.0 * a2)

    def dissipation_of(self, n, T, d, m, e):
        """Dissipation rate [W/m^3]: eq. 21 (``paper``), Lun et al. (``lun``) or Lun's times
        ``1 + 3 a2/16`` (``garzo_dufty``), at this set's effective restitution."""
        n = np.asarray(n, dtype=float)
        eta = np.pi * n * d ** 3 / 6.0
        return (self._gamma_coef(e) * eta * self.g0_of(eta) * n
                * np.asarray(T, dtype=float) ** 1.5 / (np.sqrt(m) * d))

    def eta_of(self, P, T, d, e):
        """Volume fraction [-] from ``P`` [Pa] and ``T`` [J]: the inversion of eq. 20."""
        return eta_from_pressure(P, T, d, e, self)

    def floor_flux_of(self, P0, T0, m, A, f, e_w=1.0, e=1.0):
        """Floor energy flux [W/m^2] (corrected eq. 23) with this set's model."""
        if self.floor_flux is FloorFluxModel.EXACT:
            return floor_flux_exact(P0, self._z0(e) * np.asarray(T0), m, A, f, e_w)
        if self.floor_flux is FloorFluxModel.ANISOTROPIC:
            return floor_flux_anisotropic(P0, self._z0(e) * np.asarray(T0), m, A, f, e_w)
        return floor_flux_small(P0, T0, m, A, f, e_w)


CLOSURE_SETS: dict[str, Closure] = {
    "paper": Closure("paper", "carnahan_starling", "elastic", "paper", "small_amplitude",
                     description="the paper's choices, corrected: CS g0 and pressure, eq. 19, "
                                 "(1-e) eq. 21, small-amplitude eq. 23"),
    "dense": Closure("dense", "lun_savage", "elastic", "paper", "small_amplitude",
                     description="paper, with the Lun-Savage g0 diverging at eta_c = 0.64"),
    "torquato": Closure("torquato", "torquato", "elastic", "paper", "small_amplitude",
                        description="paper, with Torquato's g0 diverging at eta_c = 0.64"),
    "lun": Closure("lun", "lun_savage", "inelastic", "lun", "exact",
                   description="Lun et al. 1984: Lun-Savage g0, Z = 1 + 2(1+e)G, (1-e^2), "
                               "exact floor flux"),
}

CLOSURE_SETS["garzo_dufty"] = Closure(
    "garzo_dufty", "ma_ahmadi", "inelastic", "garzo_dufty", "exact",
    transport="garzo_dufty",
    description="Garzo-Dufty Enskog NS closures as published (p = nT[1 + 2(1+e) eta g0], "
                "zeta with a2, kappa and mu in the modified Sonine approximation), Ma-Ahmadi "
                "g0 (the virial series to eta^3, diverging at random close packing), exact "
                "floor flux")

CLOSURE_SETS["garzo_dufty_knudsen"] = Closure(
    "garzo_dufty_knudsen", "ma_ahmadi", "inelastic", "garzo_dufty", "exact",
    transport="garzo_dufty", knudsen=True, normal_stress=True,
    description="garzo_dufty with two corrections beyond Navier-Stokes (not in the published "
                "theory, no fitted constant): mu weighted by the exobase factor "
                "1 - exp(-1/Kn), and Grad's normal-stress excess T_z = (1 + a) T, in "
                "P_zz = nT[1 + a + 2(1+e) eta g0 (1 + 2a/5)] and the floor flux")

CLOSURE_SETS["garzo_dufty_anisotropic"] = Closure(
    "garzo_dufty_anisotropic", "ma_ahmadi", "inelastic", "garzo_dufty", "exact",
    transport="garzo_dufty", knudsen=True, anisotropy=True,
    description="garzo_dufty_knudsen with two temperatures T_z, T_x: the Grad-closed moment "
                "equations of the column for T_z/T and the traceless third moment "
                "(hydrostatics with n T_z and the Grad-Enskog collisional stress "
                "2(1+e) eta g0 n T (3+2X)/5, anisotropic kinetic heat flux, collisional "
                "relaxation at nu_eta), the floor's Q_xxz = 0 and the exact floor flux at "
                "the floor's own T_z; no fitted constant, but the Enskog factor kappa/kappa_kin "
                "on the third moment is a choice made after a first comparison with "
                "event-driven data")

LIMIT_SETS: dict[str, Closure] = {
    "dilute": Closure("dilute", "one", "ideal", "lun", "small_amplitude", eta_jam=1.0,
                      transport="eq19_dilute",
                      description="Boltzmann limit of eq. 19 / lun: g0 = 1, P = nT, (1-e^2), "
                                  "kappa = (75/64) d^-2 sqrt(T/(pi m)), small-amplitude floor"),
    "boltzmann": Closure("boltzmann", "one", "ideal", "garzo_dufty", "exact",
                         eta_jam=1.0, transport="garzo_dufty_dilute",
                         description="Boltzmann limit of garzo_dufty: g0 = 1, P = nT, no "
                                     "collisional transfer"),
}
"""Closure sets for limits and checks only (not in :data:`CLOSURE_SETS`): the ideal gas of
``dilute`` has no excluded volume, so in a deep bed it compresses without bound."""


def get_closure(closure) -> Closure:
    """A :class:`Closure` from a set name (``CLOSURE_SETS``, ``LIMIT_SETS``) or a Closure
    itself.  The named sets:

    ``paper``
        the paper's choices, dimensionally corrected: Carnahan-Starling ``g0`` (eq. 19), the
        elastic Carnahan-Starling pressure (eq. 20 with its denominator corrected to ``(1 -
        eta)^3``), Enskog conductivity (eq. 19), dissipation with ``(1 - e)`` (eq. 21),
        small-amplitude floor flux (corrected eq. 23).  Taken literally this predicts a plug
        for the paper's own bed (a frozen plug under a hot floor layer).
    ``dense``
        as ``paper`` but with the Lun-Savage ``g0 = (1 - eta/eta_c)^(-2.5 eta_c)``, ``eta_c
        = 0.64``, which diverges at random close packing.
    ``torquato``
        as ``paper`` but with Torquato's (1995) ``g0``: Carnahan-Starling up to the freezing
        fraction 0.49, then diverging like ``1 / (eta_c - eta)`` at ``eta_c = 0.64``.  Its
        slope jumps at 0.49, which makes the solver's right-hand side discontinuous
        (solve_bvp's residual criterion can then never be met): the set rounds the kink with
        a C^2 blend over 0.49 +- ``torquato_width`` (0.005), a change of g0 of at most 5e-4
        relative.
    ``lun``
        the consistent Lun et al. (1984) set: Lun-Savage ``g0``, inelastic pressure ``Z = 1
        + 2 (1 + e) G``, dissipation with ``(12/sqrt(pi)) (1 - e^2)``, exact phase-averaged
        floor flux.
    ``garzo_dufty``
        the Navier-Stokes closures of smooth inelastic hard spheres at Enskog level, as
        published (:mod:`kinetic.garzo_dufty`): ``p = n T [1 + 2 (1+e) eta g0]`` (Garzo &
        Dufty 1999), the cooling rate with the fourth cumulant ``a2``, ``kappa`` and the
        coefficient ``mu`` of ``q = -kappa dT/dz - mu dn/dz`` in the modified first Sonine
        approximation (Garzo, Santos & Montanero 2007), the Ma-Ahmadi ``g0`` (exact virial
        series to ``eta^3``, diverging at random close packing 0.64356), the exact floor
        flux.
    ``garzo_dufty_knudsen``
        ``garzo_dufty`` with two corrections beyond Navier-Stokes, each derived, none
        fitted: ``mu`` weighted by the exobase factor :func:`knudsen_factor` (the
        collisionless top is an isothermal atmosphere), and the Grad normal-stress excess of
        the static bed, ``T_z = (1 + a) T``
        (:func:`garzo_dufty.normal_stress_coefficient`) in ``P_zz = n T [1 + a + 2(1+e) eta
        g0 (1 + 2a/5)]`` (Grad-Enskog) and in the floor flux.
    ``garzo_dufty_anisotropic``
        ``garzo_dufty`` with the exobase weight of ``mu`` and two temperatures, ``T_z`` and
        ``T_x = T_y``: the anisotropy ``T_z / T`` and the traceless third moment are
        unknowns of the boundary-value problem, from the moment equations of the column
        closed by an anisotropic Gaussian (Grad; the third moment as in the regularised
        13-moment equations), hydrostatics balances ``n T_z`` plus the collisional stress
        of the anisotropic Gaussian, ``2(1 + e) eta g0 n T (3 + 2X)/5`` (Grad-Enskog), the
        kinetic heat flux is driven by ``X d[(3 + 2X) T/5]/dz``, the floor keeps
        horizontal velocities (``Q_xxz = 0``) and its flux is the exact one at the floor's
        own ``T_z`` (:class:`kinetic.model._AnisotropicModel`).  The dense (Enskog) parts of
        the third-moment laws are not derived but taken by analogy: the Enskog factor
        ``kappa / kappa_kin`` on the third moment is a choice, made after a first comparison
        with event-driven hard spheres (some enhancement is forced, its form is not).  In
        the local limit ``X`` is Grad's ``1 + a``, but the set is not garzo_dufty_knudsen
        there: its kinetic conductivity carries ``X (3 + 2X)/5``.
    ``dilute`` (in :data:`LIMIT_SETS`, not in ``CLOSURE_SETS``: for shallow beds only)
        the Boltzmann limit of eq. 19 / ``lun``: ``g0 = 1``, ideal-gas pressure ``P = n T``,
        Lun dissipation ``(1 - e^2)``, conductivity ``(75/64) d^-2 sqrt(T/(pi m))``,
        small-amplitude floor flux.
    ``boltzmann`` (in :data:`LIMIT_SETS`)
        the Boltzmann limit of ``garzo_dufty``: ``g0 = 1``, no collisional transfer.
    """
    if isinstance(closure, Closure):
        return closure
    if isinstance(closure, str):
        key = closure.lower()
        if key in CLOSURE_SETS:
            return CLOSURE_SETS[key]
        if key in LIMIT_SETS:
            return LIMIT_SETS[key]
    raise ValueError(f"closure={closure!r} is not a Closure nor one of the named sets "
                     f"{sorted(CLOSURE_SETS) + sorted(LIMIT_SETS)}")


def knudsen_factor(n, T, d, m, g, g0=1.0, form="exobase"):
    r"""Weight ``1 - exp(-1/Kn)`` of the density-gradient heat flux [-], with the local
    Knudsen number of a bed under gravity

    .. math:: \mathrm{Kn} = rac{\lambda}{\ell} = rac{m g}{\sqrt2\,\pi d^2 g_0\, n T},
       \quad \lambda = rac{1}{\sqrt2\,\pi n d^2 g_0},\ \ell = rac{T}{m g}

    (mean free path over barometric height; ``Kn = 1`` is the exobase of an atmosphere;
    in a gas with two temperatures ``T`` here is the vertical one, ``T_z``, whose
    barometric height the density follows).
    Why: the ``mu dn/dz`` flux is a collisional (Chapman-Enskog) effect of the density
    dependence of the cooling; in the collisionless limit the steady state in gravity is
    the isothermal barometric Maxwellian (an exact solution of the collisionless Boltzmann
    equation), which has ``dn/dz != 0`` and no heat flux, so the coefficient must vanish
    there.  The weight is the probability that a particle collides within one barometric
    height: 1 in the hydrodynamic bulk, ``1/Kn`` above the exobase.  No constant fitted, but
    a phenomenological correction, not part of the published theory (the set
    ``garzo_dufty_knudsen`` uses it, ``garzo_dufty`` does not); the form of the weight is a
    choice (Bosanquet's ``1/(1 + Kn)`` is another), made before comparing with data.
    Without it the Navier-Stokes ``mu`` drives ``T ~ n^(-mu*/kappa*)`` up without bound in
    the dilute top (``T`` linear in ``z``, Brey & Ruiz-Montero, Europhys. Lett. 66, 805
    (2004)), where hard-sphere simulations show a nearly isothermal top.
    ``form="bosanquet"``: ``1/(1 + Kn)``, the transition-regime interpolation of a free path
    cut off by the barometric height, ``lambda_eff = lambda / (1 + Kn)`` (Bosanquet's form
    for diffusion in the transition regime); the same limits, a slower approach to 1.
    """
    if form not in KNUDSEN_WEIGHTS:
        raise ValueError(f"form={form!r} is not one of: {', '.join(KNUDSEN_WEIGHTS)}")
    n = np.asarray(n, dtype=float)
    kn = m * g / (math.sqrt(2.0) * math.pi * d * d * np.asarray(g0) * n * np.asarray(T))
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        if form == "bosanquet":
            return 1.0 / (1.0 + kn)
        return -np.expm1(-1.0 / kn)


def _eps_accurate(closure: Closure, eta):
    emax = closure.eta_max
    return 1.0 - eta / emax if np.isfinite(emax) else np.ones_like(eta)


# --------------------------------------------------------------------------- pressure etc.

def pressure(n, T, d, e=1.0, closure="paper"):
    r"""Pressure :math:`P = n T Z(\eta)` [Pa], paper eq. 20 corrected.

    ``n`` [m^-3], ``T`` [J], ``d`` [m].  With the elastic Carnahan-Starling set
    :math:`Z = (1+\eta+\eta^2-\eta^3)/(1-\eta)^3 = 1 + 4\eta g_0` (the printed denominator
    ``1 - eta^3`` is a misprint for ``(1 - eta)^3``); with the inelastic factor
    :math:`Z = 1 + 2(1+e)\eta g_0` (Lun et al., J. Fluid Mech. 140, 223, 1984).
    """
    return get_closure(closure).pressure_of(n, T, d, e)


def conductivity(n, T, d, m, g0=None):
    r"""Enskog conductivity of fluctuation energy, paper eq. 19 [1/(m s)]:

    .. math:: k = \frac{4 M G P d}{\sqrt{\pi m}(1+4G) T^{1/2}} = 4 M G n d \sqrt{T/(\pi m)},
       \quad M = 1 + \frac{9\pi}{32}\left(1 + \frac{5}{12 G}\right)^2,\ G = \eta g_0,

    so that ``J = -k dT/dz`` with ``T`` in joules.  The second form (used here, valid for
    any pressure model) follows from ``P / (1 + 4G) = n T``.  Dilute limit:
    ``(75/64) d^-2 sqrt(T / (pi m))``.  ``g0`` defaults to Carnahan-Starling.
    Reference: Viswanathan et al., Phys. Fluids 18, 113302 (2006) (paper ref. 20).
    """
    n = np.asarray(n, dtype=float)
    T = np.asarray(T, dtype=float)
    eta = np.pi * n * d ** 3 / 6.0
    if g0 is None:
        g0 = g0_carnahan_starling(eta)
    # 4 M G n d = 4 G n d + (9 pi/8) n d (G + 5/6 + 25/(144 G)); with n/eta = 6/(pi d^3)
    # the last term stays finite as eta -> 0.
    G = eta * g0
    ndens = n * d
    with np.errstate(divide="ignore", invalid="ignore"):
        tail = np.where(eta > 0, (25.0 / 144.0) * 6.0 / (np.pi * d ** 2 * g0), 0.0)
    four_MGnd = 4.0 * G * ndens + (9.0 * np.pi / 8.0) * (ndens * (G + 5.0 / 6.0) + tail)
    return four_MGnd * np.sqrt(T / (np.pi * m))


def dissipation(n, T, d, m, e, g0=None, model="paper"):
    r"""Collisional dissipation rate of fluctuation energy [W/m^3], paper eq. 21 corrected:

    .. math:: \gamma = \frac{24}{\sqrt{\pi}} (1-e)\, G\, n \frac{T^{3/2}}{\sqrt{m}\, d}
       \quad(\text{paper}),\qquad
       \gamma = \frac{12}{\sqrt{\pi}} (1-e^2)\, G\, n \frac{T^{3/2}}{\sqrt{m}\, d}
       \quad(\text{Lun et al. 1984}),

    ``G = eta g0``.  The paper form is the nearly elastic one; the two differ by the factor
    ``2 / (1 + e)`` (1.6 at ``e = 0.25``).  ``g0`` defaults to Carnahan-Starling.
    References: paper ref. 20 (Viswanathan et al. 2006) for eq. 21; Lun, Savage, Jeffrey &
    Chepurniy, J. Fluid Mech. 140, 223 (1984).
    """
    n = np.asarray(n, dtype=float)
    T = np.asarray(T, dtype=float)
    eta = np.pi * n * d ** 3 / 6.0
    if g0 is None:
        g0 = g0_carnahan_starling(eta)
    model = _coerce(DissipationModel, model, "model")
    coef = 24.0 * (1.0 - e) if model is DissipationModel.PAPER else 12.0 * (1.0 - e * e)
    return coef / _SQRT_PI * eta * g0 * n * T ** 1.5 / (np.sqrt(m) * d)


# --------------------------------------------------------------------------- inversion

def eta_from_pressure(P, T, d, e=1.0, closure="paper", rtol=1e-13, maxiter=100):
    r"""Volume fraction from pressure and temperature [-]: solve eq. 20,

    .. math:: \eta\, Z(\eta) = \frac{\pi d^3 P}{6 T},

    ``P`` [Pa], ``T`` [J], ``d`` [m].  ``eta Z`` increases monotonically from 0 to infinity
    on ``[0, eta_max)``, so the root is unique.  Safeguarded Newton (bisection bracket) in
    ``u = logit(eta / eta_max)``, in which ``eta Z`` is close to exponential at both ends.
    Vectorised; ``P = 0`` gives 0.
    """
    cl = get_closure(closure)
    P, T = np.broadcast_arrays(np.asarray(P, dtype=float), np.asarray(T, dtype=float))
    if not (np.all(np.isfinite(P)) and np.all(P >= 0) and np.all(np.isfinite(T))
            and np.all(T > 0)):
        raise ValueError("eta_from_pressure needs finite P >= 0 [Pa] and T > 0 [J]")
    q = np.pi * d ** 3 * P / (6.0 * T)
    out = np.zeros_like(q)
    pos = q > 0
    if not np.any(pos):
        return out
    qp = q[pos]
    if cl.pressure is PressureModel.IDEAL:
        out[pos] = qp / cl._z0(e)
        return out
    emax = cl.eta_max
    lq = np.log(qp)
    lo = np.full_like(qp, -750.0)
    hi = np.full_like(qp, 750.0)
    # initial guess: dilute eta = q, dense eps ~ from the divergence
    u = np.clip(np.log(qp / emax) - np.log1p(-np.minimum(qp / emax, 0.5)), -700, 700)
    for _ in range(maxiter):
        eta, eps, dlog = _eta_of_u(u, emax)
        lz, dlz = cl._log_etaz_and_slope(eta, eps, dlog, e)
        F = lz - lq
        conv = np.abs(F) <= rtol
        if np.all(conv):
            break
        hi = np.where(F > 0, u, hi)
        lo = np.where(F < 0, u, lo)
        un = u - F / dlz
        bad = ~((un > lo) & (un < hi))
        un = np.where(bad, 0.5 * (lo + hi), un)
        u = np.where(conv, u, un)
    out[pos] = _eta_of_u(u, emax)[0]
    return out


def _eta_of_u(u, emax):
    """eta = emax expit(u), eps = 1 - eta/emax = expit(-u), d ln(eta)/du = eps."""
    eps = expit(-u)
    eta = emax * expit(u)
    return eta, eps, eps


def _log_etaz_and_slope(self, eta, eps, dlog_eta, e):
    """ln(eta Z) and d ln(eta Z)/du in the logit variable u (internal)."""
    X = self._z0(e)
    c = self._zcoef(e) * _gd.collisional_anisotropy(X)
    g, dlg = self._g0_and_slope(eta, eps)
    Z = X + c * eta * g
    dZ = c * g * (1.0 + eta * dlg)  # dZ/deta
    deta_du = eta * eps
    return np.log(eta * Z), dlog_eta + dZ * deta_du / Z


Closure._log_etaz_and_slope = _log_etaz_and_slope
