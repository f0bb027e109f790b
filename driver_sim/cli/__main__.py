# SPDX-License-Identifier: Apache-2.0
"""``python -m driver_sim.cli``."""

import sys

from driver_sim.cli import main

sys.exit(main())
