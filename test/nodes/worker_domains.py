# SPDX-License-Identifier: Apache-2.0
"""ROS domains for tests, one share of 1..101 per pytest-xdist worker.

``make test`` runs the suite on two workers. A test that picks a free domain and hands it
to a runner (which claims it itself, `experiment.processes.pick_domain_id`) leaves a moment
in which the domain is free again; from disjoint shares (ids ``k mod n`` for worker ``k``
of ``n``) the other worker cannot take it then. Without xdist the share is every id.
"""

from __future__ import annotations

import os

from driver_sim.experiment.domains import DOMAIN_ID_MAX, DomainClaim, claim_domain

__all__ = ['claim_worker_domain', 'worker_share']


def worker_share() -> list[int]:
    """This worker's domain ids (all of 1..101 outside xdist)."""
    worker = os.environ.get('PYTEST_XDIST_WORKER', '')          # 'gw0', 'gw1', ...
    count = int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1'))
    k = int(worker[2:]) if worker.startswith('gw') else 0
    return [i for i in range(1, DOMAIN_ID_MAX + 1) if count <= 1 or i % count == k % count]


def claim_worker_domain() -> DomainClaim:
    """Claim a free domain of this worker's share, at random (held until released)."""
    return claim_domain(among=worker_share())
