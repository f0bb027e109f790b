# SPDX-License-Identifier: Apache-2.0
"""Real-time measures of a hot-path process: what is applied, what a refusal says (no ROS).

The OS is a fake (`System`), so the tests neither need nor take real-time privileges; the
GC pacer runs on a controllable clock.
"""

from __future__ import annotations

import errno
import gc
import sys

import pytest

from driver_sim.errors import ConfigError
from driver_sim.sim.realtime import (
    OFF,
    REALTIME,
    GcPacer,
    RealtimeParams,
    System,
    apply_realtime,
    parse_cpus,
)


class FakeSystem(System):
    """Three threads; refuses what it is told to with EPERM, records the rest."""

    def __init__(self, refuse: tuple[str, ...] = ()) -> None:
        self.refuse = refuse
        self.calls: list[tuple] = []

    def _maybe_refuse(self, what: str) -> None:
        if what in self.refuse:
            raise PermissionError(errno.EPERM, 'Operation not permitted')

    def threads(self) -> list[int]:
        return [11, 12, 13]

    def set_fifo(self, tid: int, priority: int) -> None:
        self._maybe_refuse('fifo')
        self.calls.append(('fifo', tid, priority))

    def set_affinity(self, tid: int, cpus: frozenset[int]) -> None:
        self._maybe_refuse('affinity')
        self.calls.append(('affinity', tid, cpus))

    def lock_memory(self) -> None:
        self._maybe_refuse('mlock')
        self.calls.append(('mlock',))


@pytest.fixture
def restore_interpreter():
    """apply_realtime changes the GIL switch interval and the GC of this interpreter."""
    interval = sys.getswitchinterval()
    yield
    sys.setswitchinterval(interval)
    gc.unfreeze()
    gc.enable()


def test_every_thread_gets_fifo_and_the_affinity_and_memory_is_locked(restore_interpreter):
    fake = FakeSystem()
    report = apply_realtime(RealtimeParams(sched_priority=20, cpu_affinity='1',
                                           switch_interval_s=0.001, gc_period_s=0.0),
                            system=fake)
    assert [c for c in fake.calls if c[0] == 'fifo'] == [('fifo', t, 20) for t in (11, 12, 13)]
    assert [c for c in fake.calls if c[0] == 'affinity'] == [
        ('affinity', t, frozenset({1})) for t in (11, 12, 13)]
    assert ('mlock',) in fake.calls
    assert report.scheduling == 'SCHED_FIFO 20'
    assert report.notes[:3] == ('SCHED_FIFO 20 on 3 threads', 'pinned to CPU 1', 'memory locked')
    assert sys.getswitchinterval() == pytest.approx(0.001)
    assert gc.isenabled()                        # gc_period_s 0: automatic GC stays on
    assert gc.get_freeze_count() > 0


def test_a_refused_measure_says_so_in_one_line_and_the_process_runs_on(restore_interpreter):
    fake = FakeSystem(refuse=('fifo', 'mlock'))
    report = apply_realtime(RealtimeParams(sched_priority=10, gc_freeze=False,
                                           gc_period_s=0.5), system=fake)
    assert report.scheduling == 'normal'
    fifo, mlock = report.notes[0], report.notes[1]
    assert fifo.startswith('SCHED_FIFO 10 refused (Operation not permitted): normal '
                           'scheduling') and 'CAP_SYS_NICE' in fifo
    assert mlock.startswith('mlockall refused') and 'ulimit -l' in mlock
    assert not gc.isenabled()                    # the pacer collects from now on
    assert report.values()['realtime_scheduling'] == 'normal'


def test_off_asks_nothing_of_the_os_and_leaves_the_interpreter_alone(restore_interpreter):
    fake = FakeSystem()
    interval = sys.getswitchinterval()
    assert apply_realtime(OFF, system=fake).notes == ()
    assert fake.calls == [] and gc.isenabled() and sys.getswitchinterval() == interval


def test_the_pacer_collects_at_safe_points_only_at_its_period():
    now = [0.0]
    runs = []

    def collect() -> None:
        runs.append(now[0])
        now[0] += 0.0004                         # the collection takes 0.4 ms

    pacer = GcPacer(1.0, collect=collect, clock=lambda: now[0])
    for t in (0.5, 0.99, 1.0, 1.2, 2.0, 2.001):
        now[0] = t
        pacer.safe_point()
    assert runs == [1.0, 2.001]                  # once per period, counted from its end (1.0004)
    v = pacer.values()
    assert v['gc_collections'] == 2 and v['gc_max_ms'] == pytest.approx(0.4)
    assert not GcPacer(0.0, collect=collect).safe_point()


def test_bad_values_are_refused_with_what_to_write():
    with pytest.raises(ConfigError, match='cpu_affinity must list CPU numbers'):
        RealtimeParams(cpu_affinity='one')
    with pytest.raises(ConfigError, match='executor must be one of events, single_threaded'):
        RealtimeParams(executor='multi')
    with pytest.raises(ConfigError, match=r'sched_priority must be in \[0, 99\]'):
        RealtimeParams(sched_priority=120)
    assert parse_cpus(' 0, 1 ') == frozenset({0, 1}) and parse_cpus('') == frozenset()


def test_the_parameters_are_the_dataclass_fields_under_realtime():
    assert REALTIME.prefix == 'realtime.'
    assert REALTIME.names == tuple(f for f in RealtimeParams.__dataclass_fields__)
    assert REALTIME.load({'sched_priority': 10}, source='test') == RealtimeParams(
        sched_priority=10)
    assert RealtimeParams().sched_priority == 0      # opt-in: see its docstring
    with pytest.raises(ConfigError, match='unknown key'):
        REALTIME.load({'sched_prio': 0}, source='test')
