# SPDX-License-Identifier: Apache-2.0
"""Dense vs structured preview-LQR synthesis time (Odhams 2006 eqs. 3.8-3.15); one JSON line.

Times ``driver_gains`` (internal model, Riccati solution and driver-frame gains) for G_I at
20 m/s, {q_y, q_theta} = {0.05, 5}, T = 0.05 s with 40, 80, 160 and 320 preview points.
For every size the two solvers are timed side by side, alternating, in one run; each
figure is the median over `REPEATS` timings of `timeit` batches. Targets (reported, not
asserted): dense/structured >= 15x at 80 points and >= 100x at 320; structured < 1 ms at
80 points.

The BLAS is asked for one thread (unless the environment already says otherwise): the
matrices are at most 325 x 325 and on a shared 2-core machine a multithreaded BLAS is
slower and noisier. Run ``python bench/lqr_synthesis.py`` from the repository root.
"""

from __future__ import annotations

import os

for _name in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_name, '1')

import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import timeit  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
import scipy  # noqa: E402

from driver_sim.core.driver_model import DriverParams  # noqa: E402
from driver_sim.core.lqr_preview import driver_gains  # noqa: E402

SIZES = (40, 80, 160, 320)
REPEATS = 7
SPEED_MPS, Q_Y, Q_THETA, T_S = 20.0, 0.05, 5.0, 0.05
#: Target time per timing batch [s]; a batch repeats the call to fill it.
BATCH_S = 0.2


def _gain_vector(params: DriverParams, solver: str) -> np.ndarray:
    g = driver_gains(params, SPEED_MPS, solver=solver, warn=False)
    return np.concatenate((g.ground_state_gains, g.preview_gains))


def _batch_size(params: DriverParams, solver: str) -> int:
    start = timeit.default_timer()
    _gain_vector(params, solver)
    once = max(timeit.default_timer() - start, 1e-6)
    return max(1, int(BATCH_S / once))


def measure(n_points: int) -> dict[str, float]:
    """Median time per synthesis [ms] of both solvers at `n_points` preview points.

    Parameters
    ----------
    n_points : int
        n_p, preview intervals.

    Returns
    -------
    dict
        ``preview_points``, ``dense_ms``, ``structured_ms``, ``ratio`` and
        ``max_rel_gain_diff`` (norm of the gain difference over the norm of the gains).
    """
    params = DriverParams('G_I', q_y=Q_Y, q_theta=Q_THETA, sample_period_s=T_S,
                          preview_time_s=n_points * T_S)
    dense, fast = _gain_vector(params, 'dense'), _gain_vector(params, 'structured')
    batches = {s: _batch_size(params, s) for s in ('dense', 'structured')}
    timers = {s: timeit.Timer(lambda s=s: _gain_vector(params, s)) for s in batches}
    times: dict[str, list[float]] = {s: [] for s in batches}
    for _ in range(REPEATS):
        for solver, timer in timers.items():     # alternate: both see the same load
            times[solver].append(timer.timeit(batches[solver]) / batches[solver])
    dense_ms = 1e3 * statistics.median(times['dense'])
    fast_ms = 1e3 * statistics.median(times['structured'])
    rel_diff = np.linalg.norm(dense - fast) / np.linalg.norm(dense)
    return {'preview_points': n_points, 'dense_ms': round(dense_ms, 4),
            'structured_ms': round(fast_ms, 4), 'ratio': round(dense_ms / fast_ms, 1),
            'max_rel_gain_diff': float(f'{rel_diff:.3g}')}


def main() -> int:
    """Print the benchmark as one JSON line; return the exit status."""
    warnings.simplefilter('ignore')
    rows = [measure(n) for n in SIZES]
    by_n = {r['preview_points']: r for r in rows}
    print(json.dumps({
        'bench': 'lqr_synthesis', 'model': 'G_I', 'speed_mps': SPEED_MPS, 'q_y': Q_Y,
        'q_theta': Q_THETA, 'sample_period_s': T_S, 'timed': 'driver_gains',
        'statistic': f'median of {REPEATS}', 'sizes': rows,
        'targets_met': {'ratio_80_ge_15': by_n[80]['ratio'] >= 15.0,
                        'ratio_320_ge_100': by_n[320]['ratio'] >= 100.0,
                        'structured_80_lt_1ms': by_n[80]['structured_ms'] < 1.0},
        'blas_threads': os.environ.get('OPENBLAS_NUM_THREADS'),
        'python': platform.python_version(), 'numpy': np.__version__,
        'scipy': scipy.__version__}))
    return 0


if __name__ == '__main__':
    sys.exit(main())
