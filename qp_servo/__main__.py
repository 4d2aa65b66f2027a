"""``python -m qp_servo ARGS``: the ``qp-servo`` command line."""

import sys

from .cli import main

sys.exit(main())
