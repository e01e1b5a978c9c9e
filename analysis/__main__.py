"""``python -m bearcert``: the command line (same as the ``bearcert`` console script)."""

import sys

from .cli import main

sys.exit(main())
