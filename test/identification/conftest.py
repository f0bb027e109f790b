# SPDX-License-Identifier: Apache-2.0
"""Test set-up for driver_sim.identification.

Tests marked ``slow`` (the 50-trial Table 4.2 acceptance runs, a few minutes) are skipped
unless selected with ``-m slow`` or ``DRIVER_SIM_RUN_SLOW=1`` (``make test`` sets it).
"""

from __future__ import annotations

import os

import pytest


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if 'slow' in (config.getoption('markexpr', '') or '') or \
            os.environ.get('DRIVER_SIM_RUN_SLOW') == '1':
        return
    skip = pytest.mark.skip(reason='slow: run with -m slow or DRIVER_SIM_RUN_SLOW=1')
    for item in items:
        if 'slow' in item.keywords and 'identification' in str(item.fspath):
            item.add_marker(skip)
