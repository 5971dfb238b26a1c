"""``python -m icub_aff_sim``: the command line, as the ``icub-aff-sim`` script."""

import sys

from .cli import main

sys.exit(main())
