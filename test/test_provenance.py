# SPDX-License-Identifier: Apache-2.0
"""git_revision: the commit of this work tree, or the package version outside a repository."""

from __future__ import annotations

import re
import subprocess
from importlib.metadata import version
from pathlib import Path

from driver_sim.provenance import git_revision

REPO = Path(__file__).resolve().parents[1]


def test_revision_of_this_tree_is_its_head_commit():
    head = subprocess.run(['git', '-C', str(REPO), 'rev-parse', 'HEAD'], check=True,
                          capture_output=True, text=True).stdout.strip()
    rev = git_revision(REPO)
    assert re.fullmatch(r'[0-9a-f]{40}(-dirty)?', rev), rev
    assert rev.removesuffix('-dirty') == head


def test_outside_a_repository_it_is_the_installed_version(tmp_path):
    assert git_revision(tmp_path) == f'driver_sim-{version("driver_sim")}'
