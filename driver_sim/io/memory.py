# SPDX-License-Identifier: Apache-2.0
"""How much a run may hold in memory on this machine, checked before anything allocates."""

from __future__ import annotations

import os
from pathlib import Path

from driver_sim.errors import ConfigError

__all__ = ['BYTES_PER_DRIVER_SAMPLE', 'BYTES_PER_ROAD_NODE', 'available_memory_bytes',
           'check_run_fits']

#: A driver sample of a simulation result: its preview row (81 floats at 4 s / 0.05 s) and
#: ~25 scalar series, with the working copies made on the way (measured: ~3x the result).
BYTES_PER_DRIVER_SAMPLE = 3 * 8 * (81 + 25)
#: A road node (4 m spacing): s, heading, width, x, y, curvature and the generator's
#: spectral work arrays (~16 floats per node in random_road).
BYTES_PER_ROAD_NODE = 16 * 8
#: Share of the available memory one run may take.
SHARE = 0.5


def available_memory_bytes() -> int:
    """MemAvailable of /proc/meminfo (Linux), else the physical memory, in bytes."""
    try:
        for line in Path('/proc/meminfo').read_text().splitlines():
            if line.startswith('MemAvailable:'):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return int(os.sysconf('SC_PAGE_SIZE') * os.sysconf('SC_PHYS_PAGES'))


def check_run_fits(*, duration_s: float, sample_period_s: float, road_length_m: float,
                   flag: str) -> None:
    """ConfigError naming `flag` if a run of `duration_s` on `road_length_m` of road would
    take more than half the available memory (the largest value that fits is given).

    Parameters
    ----------
    duration_s : float
        Run length [s].
    sample_period_s : float
        Driver period T [s].
    road_length_m : float
        Road to generate [m].
    flag : str
        The option the user sets (``--duration-s``, ``road length_m``), for the message.
    """
    if not (duration_s == duration_s and road_length_m == road_length_m) \
            or duration_s < 0 or road_length_m < 0:
        raise ConfigError(f'{flag} must be a finite number >= 0')
    need = (duration_s / sample_period_s * BYTES_PER_DRIVER_SAMPLE
            + road_length_m / 4.0 * BYTES_PER_ROAD_NODE)
    budget = SHARE * available_memory_bytes()
    if need > budget:
        scale = budget / need
        raise ConfigError(
            f'{flag} is too large for this machine: the run would need about '
            f'{need / 2**30:.1f} GiB but half the available memory is {budget / 2**30:.1f} '
            f'GiB; at most about {scale * duration_s:.0f} s ({scale * road_length_m:.0f} m of '
            'road) fits: use a shorter run, or several')
