# SPDX-License-Identifier: Apache-2.0
"""Fixtures of the node tests (see ros_helpers.py)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip('rclpy')
pytest.importorskip('driver_sim_msgs.msg')

from ros_helpers import Nodes, Probe  # noqa: E402
from worker_domains import claim_worker_domain  # noqa: E402


@pytest.fixture
def domain_id() -> Iterator[int]:
    """A domain held by this test alone (no other test or run on the machine gets it)."""
    with claim_worker_domain() as claim:
        yield claim.domain_id


@pytest.fixture
def nodes(domain_id: int, tmp_path: Path) -> Iterator[Nodes]:
    n = Nodes(domain_id, tmp_path)
    yield n
    n.stop_all()


@pytest.fixture
def probe(domain_id: int) -> Iterator[Probe]:
    p = Probe(domain_id)
    yield p
    p.close()
