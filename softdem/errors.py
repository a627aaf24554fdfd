"""Named numerical failures of softdem (DESIGN principle 7).

Every exception carries the simulated time, the particle ids involved (the ids of the
State the simulation was built from) and advice on what to change.
"""


class SimulationError(RuntimeError):
    """Base class of every numerical failure raised by a softdem Simulation."""

    def __init__(self, message, t=None, particles=()):
        super().__init__(message)
        self.t = t
        self.particles = tuple(int(p) for p in particles)


class OverlapError(SimulationError):
    """A contact overlap grew beyond ``Options.overlap_bound`` times the smaller radius."""


class InitialOverlapError(OverlapError, ValueError):
    """The initial State already overlaps beyond ``Options.overlap_bound``: bad input, raised by
    the constructor (a ValueError naming ``State.x``), and an OverlapError with the pair's ids
    and t = t_0."""


class NonFiniteError(SimulationError):
    """A position, velocity or force became inf or NaN."""


class EnergyGrowthError(SimulationError):
    """The energy held by the bed grew beyond what the floor (and lid) put in."""


class NeighbourOverflowError(SimulationError):
    """The neighbour list needed more entries than it could be given."""


class ParallelStallError(SimulationError):
    """A thread of the parallel step loop never reached a barrier (``softdem._barrier``)."""
