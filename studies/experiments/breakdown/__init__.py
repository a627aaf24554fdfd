"""Where kinetic theory breaks down (``python -m studies breakdown``): the map over restitution,
depth and drive (``study``, its figures in ``figures``), the hard-sphere limits of both engines at deep points (``limits``:
``python -m studies breakdown limits``), and the heat flux separated from the drive-locked
transport (``heatflux``)."""
from __future__ import annotations

import sys

from .study import *          # noqa: F401,F403  (the map's public names)
from .study import __all__ as _study_all
from .study import _canon, _config_bed, _grid, main as map_main   # noqa: F401
from .figures import plot_boundaries, plot_maps, plot_profiles

__all__ = list(_study_all) + ["plot_maps", "plot_boundaries", "plot_profiles"]


def main(argv=None) -> int:
    """``breakdown [map options]`` or ``breakdown limits [options]``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "limits":
        from .limits import main as limits_main
        return limits_main(argv[1:])
    return map_main(argv)
