"""``python -m qp_servo ARGS``: the ``qp-servo`` command line."""

import sys

from .cli.entry import main

sys.exit(main())
