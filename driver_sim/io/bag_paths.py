# SPDX-License-Identifier: Apache-2.0
"""Where the bags are: bag directories named on a command line, or found below them."""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from driver_sim.errors import ConfigError

__all__ = ['PARTIAL_SUFFIX', 'BagSearch', 'expand_bags', 'find_bags', 'is_partial',
           'storage_files']

#: A bag being written, or left by a failed run (io.bag.BagWriter): ``<name>.partial``.
PARTIAL_SUFFIX = '.partial'


def is_partial(d: Path) -> bool:
    """Whether `d` is a partial directory (``x.partial``, ``x.partial.2``): a bag being
    written, or the data of a failed run (for ``driver-sim bag salvage``)."""
    return re.fullmatch(r'.+\.partial(\.[0-9]+)?', d.name) is not None


def storage_files(d: Path) -> list[Path]:
    """The rosbag2 storage files directly in `d` (files only: a directory may be called
    ``x.mcap``, as ``driver-sim simulate --out x.mcap`` makes)."""
    return sorted(f for pat in ('*.mcap', '*.db3') for f in d.glob(pat) if f.is_file())


@dataclass(frozen=True)
class BagSearch:
    """What `find_bags` found.

    Attributes
    ----------
    bags : list of Path
        Bag directories, each once, in order.
    ignored : list of (Path, str)
        Storage files that are not inside a bag directory, with the reason.
    """

    bags: list[Path]
    ignored: list[tuple[Path, str]]


def find_bags(paths: Iterable[str | Path]) -> BagSearch:
    """Bag directories named, or found below the directories named.

    A directory is a bag if it holds ``metadata.yaml``, or if it holds storage files
    (``*.mcap``, ``*.db3``; e.g. a recording killed before it wrote its metadata) and no
    bag lies below it. Storage files beside bag directories are reported as ignored, never
    taken to make their whole directory one bag.

    Raises
    ------
    ConfigError
        If a path does not exist, is a file, or holds no bag.
    """
    bags: list[Path] = []
    ignored: list[tuple[Path, str]] = []

    def walk(d: Path) -> bool:
        if (d / 'metadata.yaml').is_file():
            bags.append(d)
            return True
        found = False
        for sub in sorted(x for x in d.iterdir() if x.is_dir()):
            if is_partial(sub):    # a failed or unfinished recording: salvage, not data
                ignored.append((sub, 'unfinished or failed recording; driver-sim bag '
                                'salvage it to use its data'))
                continue
            found = walk(sub) or found
        files = storage_files(d)
        if files and not found:
            bags.append(d)
            return True
        ignored.extend((f, 'not inside a bag directory (it has bags below it)') for f in files)
        return found

    for p in map(Path, paths):
        if not p.exists():
            raise ConfigError(f'{p} does not exist')
        if not p.is_dir():
            raise ConfigError(f'{p} is a file; a rosbag2 bag is a directory: name the '
                              'directory that holds it (with its metadata.yaml)')
        if not walk(p):
            raise ConfigError(f'{p} holds no bags (no .mcap, .db3 or metadata.yaml below it)')
    return BagSearch(list(dict.fromkeys(bags)), ignored)


def expand_bags(paths: Iterable[str | Path]) -> list[Path]:
    """The bag directories of `find_bags` (ignored stray files dropped)."""
    return find_bags(paths).bags
