"""``python -m uav_planner``: the CLI."""

import sys

from .cli import main

sys.exit(main())
