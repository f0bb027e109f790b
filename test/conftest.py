# SPDX-License-Identifier: Apache-2.0
"""Test set-up shared by every test (runs before numpy or rclpy are imported).

* One BLAS thread: the core and the fits work on small matrices, where a threaded BLAS
  only adds overhead, and on a loaded 2-core machine oversubscription makes a dense
  85-state DARE ten times slower (has an effect only before numpy is imported).
* Nothing may leave this machine: localhost-only DDS discovery with the RTPS ports bound to
  127.0.0.1 (the runner's Fast DDS profile), a claimed ROS_DOMAIN_ID of this run, one per
  xdist worker (node tests claim their own per test), and ROS logs in a temporary directory.
"""

from __future__ import annotations

import os
import tempfile

import pytest

for _name in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_name, '1')
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
# RTPS ports on 127.0.0.1 only, for the test's own participants and the nodes it starts
os.environ.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', os.path.join(
    os.path.dirname(__file__), os.pardir, 'driver_sim', 'experiment', 'dds',
    'fastdds_localhost.xml'))
if os.environ.get('PYTEST_XDIST_WORKER') or 'ROS_DOMAIN_ID' not in os.environ:
    # the domain of the tests that claim none: this process's own, held while it lives
    # (under xdist each worker has its own)
    from driver_sim.experiment.domains import claim_domain

    _RUN_DOMAIN = claim_domain()
    os.environ['ROS_DOMAIN_ID'] = str(_RUN_DOMAIN.domain_id)
os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='driver_sim_ros_log_'))

#: The tests that start node processes run one at a time, on one xdist worker, first: two
#: of them at once loaded this 2-core machine to 9 and the real-time ones missed their
#: bounds. Every other file is one unit (module fixtures built once) for the other worker.
_NODE_TESTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'nodes') + os.sep


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Under ``--dist loadgroup`` (``make test``): the node tests one group, first; every
    other file a group of its own."""
    if getattr(config.option, 'dist', 'no') != 'loadgroup':
        return
    items.sort(key=lambda item: not str(item.path).startswith(_NODE_TESTS))   # stable
    for item in items:
        nodes = str(item.path).startswith(_NODE_TESTS)
        item.add_marker(pytest.mark.xdist_group('nodes' if nodes else item.nodeid.split('::')[0]))
