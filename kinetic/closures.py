"""Constitutive closures of the 1-D kinetic model (seed paper section 2.2, corrected).

Every function here is vectorised over NumPy arrays and works in SI units; the
temperature ``T`` is in joules, ``T = m <|v|^2> / 3`` (paper eq. 16).  Equation numbers
are the paper's (Liu, Wang & Zhang, Acta Phys. Sin. 63, 044502, 2014); the corrected
forms are those of ``PAPER_NOTES.md``.

A :class:`Closure` is a frozen choice of one model for each of: the radial distribution
at contact ``g0``, the pressure (compressibility ``Z = P / (n T)``), the dissipation and
the floor flux.  Named sets (``CLOSURE_SETS``, see :func:`get_closure`):

``paper``
    the paper's choices, dimensionally corrected: Carnahan-Starling ``g0`` (eq. 19), the
    elastic Carnahan-Starling pressure (eq. 20 with its denominator corrected to
    ``(1 - eta)^3``), Enskog conductivity (eq. 19), dissipation with ``(1 - e)`` (eq. 21),
    small-amplitude floor flux (corrected eq. 23).  Taken literally this predicts a plug for
    the paper's own bed (see ``PAPER_NOTES.md``).
``dense``
    as ``paper`` but with the Lun-Savage ``g0 = (1 - eta/eta_c)^(-2.5 eta_c)``,
    ``eta_c = 0.64``, which diverges at random close packing.
``torquato``
    as ``paper`` but with Torquato's (1995) ``g0``: Carnahan-Starling up to the freezing
    fraction 0.49, then diverging like ``1 / (eta_c - eta)`` at ``eta_c = 0.64``.  Its slope
    jumps at 0.49, which makes the solver's right-hand side discontinuous (solve_bvp's
    residual criterion can then never be met): the set rounds the kink with a C^2 blend
    over 0.49 +- ``torquato_width`` (0.005), a change of g0 of at most 5e-4 relative.
``lun``
    the consistent Lun et al. (1984) set: Lun-Savage ``g0``, inelastic pressure
    ``Z = 1 + 2 (1 + e) G``, dissipation with ``(12/sqrt(pi)) (1 - e^2)``, exact
    phase-averaged floor flux.
``dilute`` (in :data:`LIMIT_SETS`, not in ``CLOSURE_SETS``: for shallow beds only)
    the low-density limit used for the few-layer test: ``g0 = 1``, ideal-gas pressure
    ``P = n T``, Lun dissipation ``(1 - e^2)``, small-amplitude floor flux.  The
    conductivity keeps eq. 19 with ``G = eta`` (its dilute limit is (75/64) d^-2 sqrt(T/(pi m))).

Any set can be modified with ``dataclasses.replace``, e.g.
``replace(get_closure("dense"), floor_flux="exact")``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from scipy.special import expit, ndtr

__all__ = [
    "G0Model", "PressureModel", "DissipationModel", "FloorFluxModel", "Closure",
    "CLOSURE_SETS", "LIMIT_SETS", "get_closure",
    "g0_carnahan_starling", "g0_lun_savage", "g0_torquato",
    "pressure", "conductivity", "dissipation",
    "floor_flux_small", "floor_flux_exact", "eta_from_pressure",
    "ETA_RCP", "ETA_FREEZE",
]

ETA_RCP = 0.64
"""Random close packing of monodisperse spheres, the default ``eta_c`` of the dense g0."""
ETA_FREEZE = 0.49
"""Freezing volume fraction of hard spheres (Torquato's crossover)."""

_SQRT_PI = np.sqrt(np.pi)
_INV_SQRT_2PI = 1.0 / np.sqrt(2.0 * np.pi)


class G0Model(IntEnum):
    """Radial distribution function at contact."""

    CARNAHAN_STARLING = 0
    LUN_SAVAGE = 1
    TORQUATO = 2
    ONE = 3  # dilute: g0 = 1


class PressureModel(IntEnum):
    """Equation of state ``P = n T Z(eta)``."""

    ELASTIC = 0  # Z = 1 + 4 G  (Carnahan-Starling when g0 is)
    INELASTIC = 1  # Z = 1 + 2 (1 + e) G  (Lun et al. 1984)
    IDEAL = 2  # Z = 1


class DissipationModel(IntEnum):
    """Collisional dissipation rate."""

    PAPER = 0  # (24/sqrt(pi)) (1 - e)  eq. 21, nearly elastic form
    LUN = 1  # (12/sqrt(pi)) (1 - e^2)  Lun et al. 1984


class FloorFluxModel(IntEnum):
    """Energy flux from the vibrating floor."""

    SMALL_AMPLITUDE = 0  # corrected eq. 23, leading order in A omega / sqrt(T0/m)
    EXACT = 1  # exact phase average over a Maxwellian at rest


def _coerce(enum_cls, value, name):
    if isinstance(value, enum_cls):
        return value
    if isinstance(value, str):
        key = value.strip().upper().replace("-", "_").replace(" ", "_")
        aliases = {"CS": "CARNAHAN_STARLING", "SMALL": "SMALL_AMPLITUDE", "DILUTE": "ONE"}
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


# --------------------------------------------------------------------------- g0

def g0_carnahan_starling(eta):
    r"""Carnahan-Starling contact value :math:`g_0 = (2-\eta) / (2 (1-\eta)^3)` [-].

    Paper eq. 19 (below it); Carnahan & Starling, J. Chem. Phys. 51, 635 (1969).
    Diverges only at ``eta = 1``.
    """
    eta = np.asarray(eta, dtype=float)
    return (2.0 - eta) / (2.0 * (1.0 - eta) ** 3)


def _dg0_carnahan_starling(eta):
    return (5.0 - 2.0 * eta) / (2.0 * (1.0 - eta) ** 4)


def g0_lun_savage(eta, eta_c=ETA_RCP):
    r"""Lun-Savage contact value :math:`g_0 = (1 - \eta/\eta_c)^{-2.5 \eta_c}` [-].

    Lun & Savage, Acta Mech. 63, 15 (1986); diverges at random close packing ``eta_c``.
    """
    eta = np.asarray(eta, dtype=float)
    return (1.0 - eta / eta_c) ** (-2.5 * eta_c)


def g0_torquato(eta, eta_c=ETA_RCP, eta_f=ETA_FREEZE, width=0.0):
    r"""Torquato's contact value [-]: Carnahan-Starling for :math:`\eta \le \eta_f`, then
    :math:`g_0^{CS}(\eta_f)\,(\eta_c - \eta_f)/(\eta_c - \eta)`.

    Torquato, Phys. Rev. E 51, 3170 (1995); ``eta_f = 0.49`` (freezing), ``eta_c = 0.64``.
    Continuous at ``eta_f`` but its slope jumps there (by 28% in d ln g0/d eta).  With
    ``width > 0`` the two branches are blended with a C^2 smoothstep over
    ``eta_f +- width`` (what the solver uses, see :class:`Closure`).
    """
    eta = np.asarray(eta, dtype=float)
    return _torquato(eta, 1.0 - eta / eta_c, eta_c, eta_f, width)[0]


def _torquato(eta, eps, ec, ef, width):
    """Torquato g0 and d ln g0/d eta, ``eps = 1 - eta/ec`` given accurately."""
    el = np.minimum(eta, ef + width)
    gl = g0_carnahan_starling(el)
    dl = (5.0 - 2.0 * el) / ((2.0 - el) * (1.0 - el))
    with np.errstate(divide="ignore", invalid="ignore"):
        gd = g0_carnahan_starling(ef) * (ec - ef) / (ec * eps)
        dd = 1.0 / (ec * eps)
    if width <= 0.0:
        low = eta <= ef
        return np.where(low, gl, gd), np.where(low, dl, dd)
    t = np.clip((eta - (ef - width)) / (2.0 * width), 0.0, 1.0)
    sig = t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
    dsig = 30.0 * t * t * (1.0 - t) ** 2 / (2.0 * width)
    gdm = np.where(t > 0, gd, 0.0)
    glm = np.where(t < 1, gl, 0.0)
    g = (1.0 - sig) * glm + sig * gdm
    dg = ((1.0 - sig) * glm * dl + sig * gdm * np.where(t > 0, dd, 0.0)
          + dsig * (gdm - glm))
    return g, dg / g


# --------------------------------------------------------------------------- closure set

@dataclass(frozen=True)
class Closure:
    """A frozen choice of closures.  Fields accept the enum members or their names.

    ``eta_c`` is the divergence of the dense ``g0`` models (ignored by Carnahan-Starling,
    which diverges at 1).  ``eta_max`` (derived) is where this set's ``Z`` diverges: the
    largest volume fraction the model can reach.  ``eta_jam`` is the packing above which
    a profile is reported as a plug (the fluid description is meaningless there).
    ``torquato_width``: half-width of the rounding of Torquato's slope kink at 0.49.
    """

    name: str = "custom"
    g0: G0Model = G0Model.CARNAHAN_STARLING
    pressure: PressureModel = PressureModel.ELASTIC
    dissipation: DissipationModel = DissipationModel.PAPER
    floor_flux: FloorFluxModel = FloorFluxModel.SMALL_AMPLITUDE
    eta_c: float = ETA_RCP
    eta_jam: float = ETA_RCP
    torquato_width: float = 0.005
    description: str = field(default="", compare=False)

    def __post_init__(self):
        object.__setattr__(self, "g0", _coerce(G0Model, self.g0, "g0"))
        object.__setattr__(self, "pressure", _coerce(PressureModel, self.pressure, "pressure"))
        object.__setattr__(self, "dissipation",
                           _coerce(DissipationModel, self.dissipation, "dissipation"))
        object.__setattr__(self, "floor_flux",
                           _coerce(FloorFluxModel, self.floor_flux, "floor_flux"))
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
        return 1.0

    def to_dict(self) -> dict:
        return {"name": self.name, "g0": self.g0.name.lower(),
                "pressure": self.pressure.name.lower(),
                "dissipation": self.dissipation.name.lower(),
                "floor_flux": self.floor_flux.name.lower(),
                "eta_c": self.eta_c, "eta_jam": self.eta_jam}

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
            return _torquato(eta, eps, self.eta_c, ETA_FREEZE, self.torquato_width)
        return np.ones_like(eta), np.zeros_like(eta)

    def _zcoef(self, e):
        if self.pressure is PressureModel.ELASTIC:
            return 4.0
        if self.pressure is PressureModel.INELASTIC:
            return 2.0 * (1.0 + e)
        return 0.0

    def compressibility(self, eta, e):
        """``Z = P / (n T)`` [-] (eq. 20 corrected: ``1 + 4 G`` elastic, ``1 + 2(1+e) G``
        inelastic, 1 ideal)."""
        eta = np.asarray(eta, dtype=float)
        return 1.0 + self._zcoef(e) * eta * self.g0_of(eta)

    # ---- the dimensional closures, bound to this set
    def pressure_of(self, n, T, d, e):
        """Pressure [Pa] from number density ``n`` [m^-3] and ``T`` [J]."""
        n = np.asarray(n, dtype=float)
        eta = np.pi * n * d ** 3 / 6.0
        return n * np.asarray(T, dtype=float) * self.compressibility(eta, e)

    def conductivity_of(self, n, T, d, m):
        """Conductivity [1/(m s)] of eq. 19 with this set's g0."""
        return conductivity(n, T, d, m, g0=self.g0_of(np.pi * np.asarray(n) * d ** 3 / 6.0))

    def dissipation_of(self, n, T, d, m, e):
        """Dissipation rate [W/m^3] of eq. 21 (``paper``) or Lun et al. (``lun``)."""
        return dissipation(n, T, d, m, e, g0=self.g0_of(np.pi * np.asarray(n) * d ** 3 / 6.0),
                           model=self.dissipation)

    def eta_of(self, P, T, d, e):
        """Volume fraction [-] from ``P`` [Pa] and ``T`` [J]: the inversion of eq. 20."""
        return eta_from_pressure(P, T, d, e, self)

    def floor_flux_of(self, P0, T0, m, A, f, e_w=1.0):
        """Floor energy flux [W/m^2] (corrected eq. 23) with this set's model."""
        if self.floor_flux is FloorFluxModel.EXACT:
            return floor_flux_exact(P0, T0, m, A, f, e_w)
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

LIMIT_SETS: dict[str, Closure] = {
    "dilute": Closure("dilute", "one", "ideal", "lun", "small_amplitude", eta_jam=1.0,
                      description="dilute limit: g0 = 1, P = nT, (1-e^2), small-amplitude floor"),
}
"""Closure sets for limits and checks only (not in :data:`CLOSURE_SETS`): the ideal gas of
``dilute`` has no excluded volume, so in a deep bed it compresses without bound."""


def get_closure(closure) -> Closure:
    """A :class:`Closure` from a set name (``CLOSURE_SETS``) or a Closure itself."""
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


# --------------------------------------------------------------------------- floor flux

def _check_ew(e_w):
    if not (0.0 <= e_w <= 1.0):
        raise ValueError(f"e_w={e_w!r} must lie in [0, 1]")


def floor_flux_small(P0, T0, m, A, f, e_w=1.0):
    r"""Floor energy flux at small amplitude [W/m^2], corrected paper eq. 23.

    Floor ``s = A sin(omega t)``, ``<V^2> = (A omega)^2 / 2``, gas at the floor Maxwellian at
    rest with temperature ``T0`` [J] and wall pressure ``P0`` [Pa] (so the impact rate is
    ``P0 / T0`` times the one-sided mean speed).  To second order in ``A omega / sigma``,
    ``sigma = sqrt(T0/m)``:

    .. math:: J = \frac{P_0}{\sqrt{2\pi}\,\sigma}\left[2(1+e_w)\langle V^2\rangle
       - (1-e_w^2)\left(\sigma^2 + \tfrac{3}{2}\langle V^2\rangle\right)\right].

    For ``e_w = 1`` this is ``sqrt(2/pi) P0 2<V^2> / sigma`` (PAPER_NOTES.md).  The term
    ``(3/2)<V^2>`` of the inelastic floor is of the same order as the gain and is missing
    from the PAPER_NOTES formula (impacts on a moving floor are faster and lose more).
    Relative error against :func:`floor_flux_exact` for ``e_w = 1``: ``nu0^2 / 8`` with
    ``nu0 = A omega / sigma`` (0.5% at ``nu0 = 0.2``, 3% at 0.5).  Derived here from the
    impact flux of a Maxwellian (see :func:`floor_flux_exact`); the paper's eq. 23 (its
    refs. 20, 22) is dimensionally a pressure and is not used.
    """
    _check_ew(e_w)
    T0 = np.asarray(T0, dtype=float)
    sigma = np.sqrt(T0 / m)
    V2 = 0.5 * (A * 2.0 * np.pi * f) ** 2
    return (np.asarray(P0, dtype=float) * _INV_SQRT_2PI / sigma
            * (2.0 * (1.0 + e_w) * V2 - (1.0 - e_w ** 2) * (T0 / m + 1.5 * V2)))


def _flux_kernel(nu, e_w):
    """J(V) / (P0 sigma) at one floor velocity nu = V / sigma (exact, Maxwellian at rest).

    Impacts with relative speed c on the floor moving at V: rate density
    n0 c f(V - c), energy gain (m/2)[(V + e_w c)^2 - (V - c)^2].  Integrated over c:
    (1+e_w) nu I2 - (1-e_w^2)/2 I3 with
    I2 = (1+nu^2) Phi(nu) + nu phi(nu),  I3 = (nu^3 + 3 nu) Phi(nu) + (nu^2 + 2) phi(nu).
    """
    Phi = ndtr(nu)
    phi = _INV_SQRT_2PI * np.exp(-0.5 * nu * nu)
    I2 = (1.0 + nu * nu) * Phi + nu * phi
    I3 = (nu ** 3 + 3.0 * nu) * Phi + (nu * nu + 2.0) * phi
    return (1.0 + e_w) * nu * I2 - 0.5 * (1.0 - e_w ** 2) * I3


def floor_flux_exact(P0, T0, m, A, f, e_w=1.0):
    r"""Floor energy flux [W/m^2], exact phase average (any ``A omega / sqrt(T0/m)``).

    A Maxwellian gas at rest (temperature ``T0`` [J], wall pressure ``P0`` [Pa], so the
    wall-contact density is ``P0/T0``) above a floor moving at ``V = A omega cos(phase)``.
    Particles hit the floor with relative speed ``c`` at the rate ``n0 c f(V - c) dc``
    (``f`` the 1-D Maxwellian of variance ``sigma^2 = T0/m``) and leave with
    ``V + e_w c``, gaining ``(m/2)[(V + e_w c)^2 - (V - c)^2]``.  Integrating over ``c`` in
    closed form (``nu = V/sigma``, ``Phi``, ``phi`` the normal cdf and pdf):

    .. math:: J(V) = P_0\sigma\left[(1+e_w)\,\nu\,I_2(\nu) - \tfrac12(1-e_w^2)\,I_3(\nu)\right],
       \quad I_2 = (1+\nu^2)\Phi + \nu\phi,\quad I_3 = (\nu^3+3\nu)\Phi + (\nu^2+2)\phi,

    then averaging over the phase (the impact-rate weighting is inside ``J(V)``) with the
    midpoint rule in the phase, spectrally accurate for this smooth periodic integrand
    (enough points are taken to resolve ``nu0 = A omega / sigma``).  Limits:
    small ``nu0``: :func:`floor_flux_small`; large ``nu0`` (``e_w = 1``):
    ``(4/(3 pi)) P0 (A omega)^3 / sigma^2``.
    """
    _check_ew(e_w)
    T0 = np.asarray(T0, dtype=float)
    P0 = np.asarray(P0, dtype=float)
    sigma = np.sqrt(T0 / m)
    Aw = A * 2.0 * np.pi * f
    nu0 = Aw / sigma
    npts = int(min(8192, max(48, 8.0 * float(np.max(nu0, initial=0.0)))))
    # J(V) + J(-V) over half a period: midpoints of theta in (0, pi/2) suffice by symmetry
    theta = (np.arange(npts) + 0.5) * (0.5 * np.pi / npts)
    c = np.cos(theta)
    nu = np.multiply.outer(nu0, c)
    sym = 0.5 * (_flux_kernel(nu, e_w) + _flux_kernel(-nu, e_w))
    return P0 * sigma * sym.mean(axis=-1)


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
        out[pos] = qp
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
    c = self._zcoef(e)
    g, dlg = self._g0_and_slope(eta, eps)
    Z = 1.0 + c * eta * g
    dZ = c * g * (1.0 + eta * dlg)  # dZ/deta
    deta_du = eta * eps
    return np.log(eta * Z), dlog_eta + dZ * deta_du / Z


Closure._log_etaz_and_slope = _log_etaz_and_slope
