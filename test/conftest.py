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
_NODE_TESTS = 'test/nodes/'


def _unit(nodeid: str) -> str:
    """The scheduling unit of a test: ``nodes`` for the node tests, else its file."""
    path = nodeid.split('::', 1)[0]
    return 'nodes' if path.startswith(_NODE_TESTS) else path


def pytest_xdist_make_scheduler(config: pytest.Config, log: object) -> object | None:
    """``--dist loadfile`` (``make test``): a file at a time per worker, the node tests
    all one unit. (xdist 3.8's ``loadgroup`` cannot group on pytest 9: it renames
    ``item._nodeid``, which pytest 9 no longer has.)"""
    if config.getvalue('dist') != 'loadfile':
        return None
    from xdist.scheduler import LoadScopeScheduling

    # units in collection order, the node tests first (`pytest_collection_modifyitems`);
    # xdist's default puts the units with the most tests first, and a worker that ran a
    # file of many parametrised tests before the node tests ran those at niceness 10
    config.option.loadscopereorder = False

    class NodeTestsTogether(LoadScopeScheduling):
        def _split_scope(self, nodeid: str) -> str:
            return _unit(nodeid)

    return NodeTestsTogether(config, log)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """On an xdist worker: the node tests first (the longest unit), the rest in order."""
    if hasattr(config, 'workerinput'):
        items.sort(key=lambda item: _unit(item.nodeid) != 'nodes')


#: Niceness of a worker once it runs other tests than the node tests: the CPU-bound ones
#: (fits, validation pools) then take only what the node tests' processes leave, so those
#: see about the machine a user's quiet laptop would give them.
_NICE_BESIDE_NODE_TESTS = 10


def pytest_runtest_setup(item: pytest.Item) -> None:
    if hasattr(item.config, 'workerinput') and _unit(item.nodeid) != 'nodes':
        now = os.getpriority(os.PRIO_PROCESS, 0)
        if now < _NICE_BESIDE_NODE_TESTS:       # once per worker (its pools inherit it)
            os.setpriority(os.PRIO_PROCESS, 0, _NICE_BESIDE_NODE_TESTS)
