# SPDX-License-Identifier: Apache-2.0
"""Test set-up for driver_sim.identification.

* One BLAS thread (as ``test/core/conftest.py``): the fits solve thousands of tiny
  problems, where a threaded BLAS on a loaded 2-core machine is many times slower.
* Tests marked ``slow`` (the 50-trial Table 4.2 acceptance runs, a few minutes) are
  skipped unless selected with ``-m slow`` or ``DRIVER_SIM_RUN_SLOW=1``.
"""

from __future__ import annotations

import os

import pytest

for _name in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_name, '1')


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if 'slow' in (config.getoption('markexpr', '') or '') or \
            os.environ.get('DRIVER_SIM_RUN_SLOW') == '1':
        return
    skip = pytest.mark.skip(reason='slow: run with -m slow or DRIVER_SIM_RUN_SLOW=1')
    for item in items:
        if 'slow' in item.keywords and 'identification' in str(item.fspath):
            item.add_marker(skip)
