"""softdem: Hertz-Mindlin soft-sphere DEM of a vertically vibrated granular bed.

Public API (all SI units)::

    mat = softdem.Material(youngs_modulus, poisson_ratio, shear_modulus=None, restitution, friction)
    scene = softdem.Scene(radius, density, material, box=softdem.Box(lx, ly, lz, periodic),
                          gravity=9.81, floor=softdem.Floor(amplitude, frequency, phase, material),
                          lid=None)
    state = softdem.State.from_arrays(scene, x, v=None, w=None, t=0.0)
    sim = softdem.Simulation(scene, state, softdem.Options(dt=None, ...))
    sim.advance_to(t); sim.sample(); sim.ledger; sim.save(path); softdem.Simulation.load(path)
    state = softdem.pour(scene, seed=0)

The contact law and its energy bookkeeping are documented in ``softdem.contact``, the
integrator in ``softdem._kernel``, the neighbour list in ``softdem.neighbours``.
"""
from .scene import Box, Floor, Material, Scene
from .options import Options
from .state import State
from .ledger import Ledger, Sample
from .errors import (EnergyGrowthError, NeighbourOverflowError, NonFiniteError,
                     OverlapError, SimulationError)
from .simulation import Simulation
from .prepare import pour, PAPER_BED_SETTLED, paper_scene

__all__ = ["Material", "Box", "Floor", "Scene", "Options", "State", "Simulation", "Sample",
           "Ledger", "pour", "paper_scene", "PAPER_BED_SETTLED", "SimulationError",
           "OverlapError", "NonFiniteError", "EnergyGrowthError", "NeighbourOverflowError"]
