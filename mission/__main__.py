"""`python -m mission` runs the command line."""

import sys

from mission.cli import main

sys.exit(main())
