# SPDX-License-Identifier: Apache-2.0
"""Test set-up for driver_sim.core.

The core works on small matrices (at most ~100 states), where a multithreaded BLAS only
adds overhead, and on a loaded 2-core machine oversubscription makes a dense 85-state
DARE ten times slower. Ask for one BLAS thread unless the caller chose otherwise; this
has an effect only when numpy is not imported yet.
"""

from __future__ import annotations

import os

for _name in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_name, '1')
