"""`python -m mountopt ...`: the console script's entry, for an environment without it on PATH."""

import sys

from .entry import main

sys.exit(main())
