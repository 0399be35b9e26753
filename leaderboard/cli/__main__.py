"""``python -m leaderboard.cli`` is ``crazyland``."""

import sys

from leaderboard.cli import main

sys.exit(main())
