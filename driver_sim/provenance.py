# SPDX-License-Identifier: Apache-2.0
"""Which source made a result: the git revision recorded in bags and results stores."""

from __future__ import annotations

import subprocess
from pathlib import Path

__all__ = ['git_revision', 'software_version']


def git_revision(repo: Path | None = None) -> str:
    """``git rev-parse HEAD`` of the source tree, with ``-dirty`` if modified.

    Parameters
    ----------
    repo : Path, optional
        A directory in the work tree (default: the one holding this package).

    Returns
    -------
    str
        The commit hash (``-dirty`` appended when ``git status`` lists changes), or
        ``driver_sim-<version>`` of the installed package where there is no git or no
        repository.
    """
    root = repo or Path(__file__).resolve().parents[1]
    try:
        rev = subprocess.run(['git', '-C', str(root), 'rev-parse', 'HEAD'], check=True,
                             capture_output=True, text=True, timeout=5).stdout.strip()
        dirty = subprocess.run(['git', '-C', str(root), 'status', '--porcelain'], check=True,
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return rev + ('-dirty' if dirty else '')
    except (OSError, subprocess.SubprocessError):
        from importlib.metadata import version
        return f'driver_sim-{version("driver_sim")}'


def software_version() -> str:
    """``driver_sim <version> (<git revision>)``: what made a result, and ``--version``."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        v = version('driver_sim')
    except PackageNotFoundError:
        v = 'source'
    return f'driver_sim {v} ({git_revision()})'

