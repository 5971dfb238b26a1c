"""``python -m icub_aff_sim.cli``: the command line, as the ``icub-aff-sim`` script."""

import sys

from . import main

sys.exit(main())
