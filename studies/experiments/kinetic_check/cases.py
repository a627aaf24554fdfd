"""The reference beds of the kinetic check: which beds, with which physics.

The reference beds (:data:`CASES`) are the paper's spheres and box (``PaperBed``: d = 12 mm,
rho = 1000 kg/m^3, 80 x 80 mm periodic) with N = round(N_L Lx Ly / d^2) spheres for a depth of
N_L layers, floor s(t) = A sin(2 pi f t) with A = 1 mm, f = 50 Hz, elastic and frictionless,
smooth spheres of constant restitution e, and the TC rule (Luding & McNamara, Granular Matter
1, 113 (1998)) at t_c = 1e-6 s, far below the time between a sphere's collisions in all but
the coldest bed, so that it makes under 1% of the collisions elastic (``tc_fraction`` in the
summary; e = 0.5 at 12 layers: 14.5%, and at t_c = 1e-7 s a sphere chattering on the floor
stops that bed with ``ed_bed.EventStorm``).

Initial state: spheres on a loose lattice (6 x 6 per layer, layers 1.5 d apart) with
Maxwellian velocities at T0 = m g d, not the bed poured at rest: a monolayer at rest bounces
vertically for ever without a pair collision (horizontal velocities stay zero), which is a
set of independent bouncing balls, not a gas.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd

from ...bed import PaperBed

__all__ = ["Case", "CASES", "FRICTION_CASES", "DEFAULT_DIR", "AMPLITUDE", "FREQUENCY", "TC",
           "MASK_FRACTION", "SEARCH_FRACTION", "reference_bed", "gas_state",
           "softdem_tangential_restitution"]

#: the shipped reference tables
DEFAULT_DIR = Path(__file__).resolve().parents[2] / "data" / "kinetic_check"

AMPLITUDE = 0.001      # A [m]
FREQUENCY = 50.0       # f [Hz]
TC = 1e-6              # t_c of the TC rule [s]
MASK_FRACTION = 0.05   # heights compared: ED's n above this fraction of its maximum
SEARCH_FRACTION = 0.01  # heights searched for a T minimum: the rise of T is in the dilute top


@dataclasses.dataclass(frozen=True)
class Case:
    """One reference bed: restitution e and depth N_L = N d^2 / (Lx Ly) in layers.

    ``asserted``: the case belongs to issue 15's assertion (e in {0.95, 0.9, 0.8}, 1-2 layers);
    the others are reported only. ``engine``, ``friction`` (mu) and ``tangential_restitution``
    (Walton's beta0 of ed_bed, -1 smooth) make the frictional variants (:data:`FRICTION_CASES`);
    softdem's spheres are frictionless at mu = 0.
    """
    restitution: float
    layers: float
    asserted: bool = False
    engine: str = "ed_bed"
    friction: float = 0.0
    tangential_restitution: float = -1.0

    def __post_init__(self):
        if not 0 <= self.restitution < 1:
            raise ValueError(f"Case.restitution: must be in [0, 1), got {self.restitution}")
        if not self.layers > 0:
            raise ValueError(f"Case.layers: must be > 0, got {self.layers}")
        if self.engine not in ("ed_bed", "softdem"):
            raise ValueError(f"Case.engine: must be 'ed_bed' or 'softdem', got {self.engine!r}")
        if not self.friction >= 0:
            raise ValueError(f"Case.friction: must be >= 0, got {self.friction}")
        if not -1 <= self.tangential_restitution <= 1:
            raise ValueError(f"Case.tangential_restitution: must be in [-1, 1], got "
                             f"{self.tangential_restitution}")

    @property
    def name(self) -> str:
        base = f"e{self.restitution:.2f}_L{self.layers:g}"
        if self.engine == "softdem":
            return base + f"_softdem_mu{self.friction:g}"
        if self.friction > 0 and self.tangential_restitution > -1:
            return base + f"_rough_mu{self.friction:g}_b{self.tangential_restitution:g}"
        return base

    @property
    def n(self) -> int:
        bed = PaperBed()
        return max(1, int(round(self.layers * bed.area / bed.diameter ** 2)))


CASES = tuple(
    [Case(e, L, True) for e in (0.95, 0.9, 0.8) for L in (1, 2)]
    + [Case(0.5, L) for L in (1, 2)]
    + [Case(e, L) for e in (0.95, 0.8) for L in (4, 12)]
    + [Case(0.5, L) for L in (4, 12)])


#: frictional references at e = 0.9, 2 layers: softdem frictionless and with the paper's
#: mu = 0.9; rough ED (Walton) with the paper's mu = 0.9 and beta0 = 0.68, softdem's tangential
#: restitution of the contact point in its sticking impacts (psi = v_t / v_n <= 0.3: 0.66-0.75),
#: and with Walton's (mu, beta0) = (0.145, 0.68) fitted to softdem's beta(psi) over psi <= 2
#: (rms 0.12; beyond psi = 2 softdem keeps beta near -0.2 to 0.1, which Walton's rule cannot)
FRICTION_CASES = (Case(0.9, 2, engine="softdem", friction=0.0),
                  Case(0.9, 2, engine="softdem", friction=0.9),
                  Case(0.9, 2, engine="ed_bed", friction=0.9, tangential_restitution=0.68),
                  Case(0.9, 2, engine="ed_bed", friction=0.145, tangential_restitution=0.68))


def reference_bed(case: Case) -> PaperBed:
    """The paper's spheres and box with the case's N, e and tangential physics, A = 1 mm,
    f = 50 Hz and an elastic frictionless floor."""
    return PaperBed(amplitude=AMPLITUDE, frequency=FREQUENCY, n=case.n,
                    restitution=case.restitution, friction=case.friction,
                    tangential_restitution=case.tangential_restitution,
                    floor_restitution=1.0, floor_friction=0.0)


def gas_state(bed: PaperBed, seed=0, engine="ed_bed"):
    """(scene, State) of ``engine`` for the references: ``PaperBed.gas_state`` (6 x 6 sites
    per layer for the paper's box)."""
    return bed.gas_state(engine, seed)


def softdem_tangential_restitution(psi, restitution=0.9, friction=0.9, normal_speed=0.5,
                                   bed=None):
    """Tangential restitution beta(psi) and normal restitution of softdem's impacts of two of
    the paper's spheres (no gravity, no floor) at psi = v_t / v_n of the contact point [-].

    beta = -(t . v_c') / (t . v_c), v_c the relative velocity of the contact points,
    v_c = v_1 - v_2 + R (w_1 + w_2) x n, read at the step the spheres separate (n then); Walton's
    beta0 is its small-psi (sticking) value. Returns a DataFrame (psi, beta, e_n).
    """
    import softdem
    bed = PaperBed() if bed is None else bed
    R = bed.radius
    mat = softdem.Material(youngs_modulus=bed.youngs_modulus, poisson_ratio=bed.poisson_ratio,
                           shear_modulus=bed.shear_modulus, restitution=restitution,
                           friction=friction)
    scene = softdem.Scene(radius=np.full(2, R), density=bed.density, material=mat,
                          box=softdem.Box(0.5, 0.5, 0.5, periodic=(False, False, False)),
                          gravity=0.0, floor=None)
    rows = []
    for p in np.atleast_1d(psi):
        vt = float(p) * normal_speed
        x = np.array([[0.25, 0.25, 0.25], [0.25 + 2 * R * 1.0005, 0.25, 0.25]])
        v = np.array([[normal_speed / 2, vt / 2, 0.0], [-normal_speed / 2, -vt / 2, 0.0]])
        sim = softdem.Simulation(scene, softdem.State.from_arrays(scene, x=x, v=v),
                                 softdem.Options())
        t, touched = 0.0, False
        while True:
            t += 1e-5
            sim.advance_to(t)
            smp = sim.sample()
            gap = np.linalg.norm(smp.x[1] - smp.x[0]) - 2 * R
            touched |= gap < 0
            if (touched and gap > 0) or t > 0.01:
                break
        n = smp.x[1] - smp.x[0]
        n /= np.linalg.norm(n)
        vc = smp.v[0] - smp.v[1] + R * np.cross(smp.w[0] + smp.w[1], n)
        vc_t = vc - vc.dot(n) * n
        rows.append({"psi": float(p), "beta": float(-vc_t[1] / vt) if vt else np.nan,
                     "e_n": float(-(smp.v[0] - smp.v[1]).dot(n) / normal_speed)})
    return pd.DataFrame(rows)
