"""The research layer: the driver, observers, the paper's bed, studies, benchmarks.

``studies`` imports the three engines; they import nothing of it.
"""
from .bed import PAPER_CASES, PaperBed
from .cache import CaseCache, sweep
from .driver import Run, RunStatus, run
from .fields import ProfileObserver
from .measurement import make_simulation, run_profile
from .trajectory import DumpObserver

__all__ = ["PaperBed", "PAPER_CASES", "run", "Run", "RunStatus", "ProfileObserver",
           "DumpObserver", "run_profile", "make_simulation", "CaseCache", "sweep"]
