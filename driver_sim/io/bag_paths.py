# SPDX-License-Identifier: Apache-2.0
"""Where the bags are: bag directories named on a command line, or found below them."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from driver_sim.errors import ConfigError

__all__ = ['expand_bags']


def expand_bags(paths: Iterable[str | Path]) -> list[Path]:
    """Bag directories named, or found below the directories named."""
    out: list[Path] = []
    for p in map(Path, paths):
        if not p.exists():
            raise ConfigError(f'{p} does not exist')
        if any(p.glob('*.mcap')) or any(p.glob('*.db3')) or (p / 'metadata.yaml').exists():
            out.append(p)
            continue
        found = sorted({f.parent for pat in ('*.mcap', '*.db3', 'metadata.yaml')
                        for f in p.rglob(pat)})
        if not found:
            raise ConfigError(f'{p} holds no bags (no .mcap, .db3 or metadata.yaml below it)')
        out.extend(found)
    return list(dict.fromkeys(out))
