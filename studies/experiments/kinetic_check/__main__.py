"""``python -m studies.experiments.kinetic_check``: the command line of :func:`main`."""
from . import main

raise SystemExit(main())
