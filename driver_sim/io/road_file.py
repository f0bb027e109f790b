# SPDX-License-Identifier: Apache-2.0
"""Road files: a documented, diffable text format for `core.road.Road`.

Format (``.road.csv``)::

    # driver_sim road v1
    # name: random_psd
    # x0_m: 0.0
    # y0_m: 0.0
    # metadata: {"generator": "random", "seed": 3, ...}
    s_m,heading_rad,width_m
    0.0,0.0,3.5
    4.0,0.0012,3.5
    ...

Header lines start with ``#`` and hold ``key: value``; ``metadata`` is one line of JSON.
Then one CSV header and one row per node: distance along the spine [m] (strictly
increasing), spine heading [rad] (linear in s between nodes), lane width of the segment
starting at the node [m]. Values are written with ``repr`` precision, so a write/read
round trip is exact.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from driver_sim.core.road import Road
from driver_sim.errors import RoadError

__all__ = ['MAGIC', 'read_road', 'write_road']

MAGIC = '# driver_sim road v1'
_COLUMNS = ('s_m', 'heading_rad', 'width_m')


def write_road(road: Road, path: str | Path) -> Path:
    """Write `road` to `path` in the format above; returns the path."""
    p = Path(path)
    lines = [MAGIC, f'# name: {road.name}', f'# x0_m: {road.x0_m!r}',
             f'# y0_m: {road.y0_m!r}',
             f'# metadata: {json.dumps(road.metadata, sort_keys=True, default=float)}',
             ','.join(_COLUMNS)]
    lines += [f'{s!r},{h!r},{w!r}' for s, h, w in
              zip(road.s_m.tolist(), road.heading_rad.tolist(), road.width_m.tolist())]
    p.write_text('\n'.join(lines) + '\n')
    return p


def read_road(path: str | Path) -> Road:
    """Read a road file.

    Parameters
    ----------
    path : str or Path
        A file written by `write_road` (or by hand in that format).

    Returns
    -------
    Road
        The road.

    Raises
    ------
    RoadError
        If the file is missing, lacks the header, has a malformed or non-finite value (the
        message gives line and column), or describes an invalid road.
    """
    p = Path(path)
    try:
        text = p.read_text().splitlines()
    except FileNotFoundError:
        raise RoadError(f'road file {p} does not exist') from None
    except UnicodeDecodeError as err:
        raise RoadError(f'{p} is not a driver_sim road file (binary data at byte {err.start}): '
                        f'a road file is text whose first line is {MAGIC!r}; '
                        'write one with `driver-sim road`') from None
    if not text or text[0].strip() != MAGIC:
        raise RoadError(f'{p} is not a driver_sim road file: the first line must be {MAGIC!r}')
    header: dict[str, str] = {}
    i = 1
    while i < len(text) and text[i].startswith('#'):
        key, _, value = text[i][1:].partition(':')
        header[key.strip()] = value.strip()
        i += 1
    if i >= len(text) or tuple(c.strip() for c in text[i].split(',')) != _COLUMNS:
        raise RoadError(f'{p}: expected the column line {",".join(_COLUMNS)!r} at line {i + 1}')
    rows = []
    for lineno, line in enumerate(text[i + 1:], start=i + 2):
        if not line.strip():
            continue
        parts = line.split(',')
        if len(parts) != 3:
            raise RoadError(f'{p} line {lineno}: expected 3 values, got {len(parts)}')
        row = []
        for col, part in zip(_COLUMNS, parts):
            try:
                v = float(part)
            except ValueError:
                raise RoadError(f'{p} line {lineno}: {col} {part.strip()!r} is not a '
                                'number') from None
            if not np.isfinite(v):
                raise RoadError(f'{p} line {lineno}: {col} is {part.strip()}; every value '
                                'must be finite, fix or regenerate the road')
            row.append(v)
        rows.append(row)
    if len(rows) < 2:
        raise RoadError(f'{p}: a road needs at least 2 nodes, found {len(rows)}')
    data = np.array(rows)
    try:
        meta = json.loads(header.get('metadata', '{}'))
        x0, y0 = float(header.get('x0_m', 0.0)), float(header.get('y0_m', 0.0))
    except (ValueError, json.JSONDecodeError) as err:
        raise RoadError(f'{p}: malformed header ({err})') from err
    return Road(data[:, 0], data[:, 1], data[:, 2], x0, y0, header.get('name', p.stem), meta)
