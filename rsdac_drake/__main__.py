"""``python -m rsdac_drake``: the rsdac-drake command line."""

import sys

from .study.cli import main

sys.exit(main())
