# SPDX-License-Identifier: Apache-2.0
"""Real-time hardening of a 500 Hz process (vehicle, CAN bridge, wheel emulator), no ROS.

What a real-time Python process does once it is built, and where each measure is set
(`RealtimeParams`, the ``realtime.*`` parameters of the hot-path nodes):

* **scheduling**: every thread of the process to ``SCHED_FIFO`` at ``sched_priority``, so a
  CPU-bound neighbour (another process on a 2-core machine) no longer delays the loop by
  whole scheduler slices (the 145 ms stalls of issue 10). Threads started later inherit it
  (not ``SCHED_RESET_ON_FORK``: that also resets new *threads*, and the events executor
  starts its timer thread at the first spin; a normal-priority thread holding the GIL
  stalls every real-time one). Needs root, ``CAP_SYS_NICE`` or an ``rtprio`` limit;
  refused, the process runs on with normal scheduling and says so in one line;
* **CPU affinity** (``cpu_affinity``, e.g. ``'1'``): pin the threads to some CPUs;
* **memory locked** (``lock_memory``: ``mlockall(MCL_CURRENT | MCL_FUTURE)``): no page fault
  in the loop for memory that was paged out;
* **the GIL's switch interval** (``switch_interval_s``, Python's default 5 ms): how long a
  thread that wants the GIL waits for one that computes; the 500 Hz threads of a process
  (CAN receive, torque, executor) must hand over well within a 2 ms period;
* **the garbage collector out of the loop**: the objects of the start-up are frozen
  (``gc.freeze``: never scanned again), automatic collection is off, and the process
  collects the young objects at a safe point (between two executor callbacks) every
  ``gc_period_s``, each collection timed (`GcPacer`).

`apply_realtime` applies them through a `System` (the real OS by default, a fake in the
tests) and returns one note per measure: what it did, or why the OS refused it.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from driver_sim.core.param_meta import param
from driver_sim.errors import ConfigError
from driver_sim.io.param_schema import ParamGroup, fields_of

__all__ = ['EXECUTORS', 'OFF', 'REALTIME', 'GcPacer', 'OsSystem', 'RealtimeParams',
           'RealtimeReport', 'System', 'apply_realtime', 'parse_cpus']

#: rclpy executors a hot-path process may spin.
EXECUTORS = ('events', 'single_threaded')

_MCL_CURRENT, _MCL_FUTURE = 1, 2


@dataclass(frozen=True, slots=True)
class RealtimeParams:
    """Real-time measures of a hot-path process (see the module docstring).

    Attributes
    ----------
    sched_priority : int
        SCHED_FIFO priority of every thread, 1-99; 0 keeps normal scheduling, the default:
        on a machine whose cores the rest of the graph shares (the recorder, the monitor,
        the driver), FIFO hot-path processes run before them and can starve them (a FIFO
        vehicle beside a CPU hog let 130 of 1500 states reach a normal-priority probe,
        against 380 without). Set it (10) on a rig where they have cores of their own;
        bench/can_latency.py measures with 10.
    cpu_affinity : str
        Comma-separated CPU numbers the threads run on (``'1'``, ``'0,1'``); empty: all.
    lock_memory : bool
        ``mlockall`` the process's current and future memory.
    switch_interval_s : float
        ``sys.setswitchinterval`` [s]; 0 keeps Python's (5 ms).
    gc_freeze : bool
        Collect once and freeze the start-up's objects (``gc.freeze``).
    gc_period_s : float
        Automatic collection off; collect at a safe point at most this often [s]. 0 keeps
        automatic (allocation-triggered) collection.
    executor : str
        rclpy executor, one of `EXECUTORS`. ``single_threaded`` by default: rclpy's
        experimental events executor queues every message of a keep-last subscription
        (its depth is not honoured), so a process that fell behind works through a
        backlog of old wheel frames and torque demands: in the CAN torque-step test the
        vehicle's force feedback then lagged 65-84 ms on a quiet machine and the column
        guard cut the motor, against 3-5 ms with the single-threaded executor. ``events``
        costs less CPU per callback (bench/can_latency.py measured with it).
    """

    sched_priority: int = param(0, unit='-', doc='SCHED_FIFO priority of every thread '
                                '(1-99, e.g. 10 on a rig); 0: normal scheduling',
                                range=(0, 99))
    cpu_affinity: str = param('', unit='', doc='CPUs the threads run on, comma-separated '
                              '(e.g. 1); empty: all')
    lock_memory: bool = param(True, unit='', doc='mlockall current and future memory')
    switch_interval_s: float = param(0.0005, unit='s', doc="GIL switch interval; 0: "
                                     "Python's 5 ms", range=(0.0, 0.1))
    gc_freeze: bool = param(True, unit='', doc="freeze the start-up's objects (gc.freeze)")
    gc_period_s: float = param(1.0, unit='s', doc='automatic GC off, collect between '
                               'callbacks this often; 0: automatic GC', range=(0.0, 3600.0))
    executor: str = param('single_threaded', unit='', doc='rclpy executor (events: '
                          'less CPU, but it queues every message of a keep-last '
                          'subscription)', choices=EXECUTORS)

    def __post_init__(self) -> None:
        if not 0 <= self.sched_priority <= 99:
            raise ConfigError(f'sched_priority must be in [0, 99] (0: normal scheduling), got '
                              f'{self.sched_priority!r}')
        if self.executor not in EXECUTORS:
            raise ConfigError(f'executor must be one of {", ".join(EXECUTORS)}, got '
                              f'{self.executor!r}')
        if not (0.0 <= self.switch_interval_s <= 0.1 and self.gc_period_s >= 0.0):
            raise ConfigError(f'switch_interval_s must be in [0, 0.1] and gc_period_s >= 0, '
                              f'got {self.switch_interval_s!r}, {self.gc_period_s!r}')
        parse_cpus(self.cpu_affinity)


def parse_cpus(text: str) -> frozenset[int]:
    """``'0,1'`` -> {0, 1}; empty -> empty (all CPUs).

    Raises
    ------
    ConfigError
        If an entry is not a CPU number >= 0.
    """
    cpus = set()
    for part in (p.strip() for p in text.split(',')):
        if not part:
            continue
        if not part.isdigit():
            raise ConfigError(f'cpu_affinity must list CPU numbers, e.g. "1" or "0,1", got '
                              f'{text!r}')
        cpus.add(int(part))
    return frozenset(cpus)


#: No measure at all: what a process gets that is not on the 500 Hz path.
OFF = RealtimeParams(sched_priority=0, lock_memory=False, switch_interval_s=0.0,
                     gc_freeze=False, gc_period_s=0.0, executor='events')


class System(Protocol):
    """What `apply_realtime` asks of the operating system (a fake replaces it in tests)."""

    def threads(self) -> list[int]:
        """Thread ids of this process."""

    def set_fifo(self, tid: int, priority: int) -> None:
        """SCHED_FIFO at `priority` for thread `tid` (OSError if not)."""

    def set_affinity(self, tid: int, cpus: frozenset[int]) -> None:
        """Pin thread `tid` to `cpus` (OSError if not)."""

    def lock_memory(self) -> None:
        """mlockall current and future pages (OSError if not)."""


class OsSystem(System):
    """The real thing (Linux)."""

    def threads(self) -> list[int]:
        """The entries of ``/proc/self/task``, else this thread."""
        try:
            return sorted(int(t) for t in os.listdir('/proc/self/task'))
        except OSError:
            return [0]

    def set_fifo(self, tid: int, priority: int) -> None:
        """``os.sched_setscheduler`` with SCHED_FIFO."""
        os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))

    def set_affinity(self, tid: int, cpus: frozenset[int]) -> None:
        """``os.sched_setaffinity``."""
        os.sched_setaffinity(tid, cpus)

    def lock_memory(self) -> None:
        """libc ``mlockall``."""
        name = ctypes.util.find_library('c')
        if name is None:
            raise OSError('no C library to call mlockall in')
        libc = ctypes.CDLL(name, use_errno=True)
        if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) != 0:
            err = ctypes.get_errno()
            raise OSError(err, os.strerror(err))


@dataclass(frozen=True, slots=True)
class RealtimeReport:
    """What `apply_realtime` got.

    Attributes
    ----------
    scheduling : str
        ``'SCHED_FIFO 10'`` or ``'normal'``.
    notes : tuple of str
        One line per measure: done, or refused and why.
    """

    scheduling: str
    notes: tuple[str, ...]

    def values(self) -> dict[str, str]:
        """For /diagnostics: ``realtime_scheduling`` and ``realtime_notes``."""
        return {'realtime_scheduling': self.scheduling,
                'realtime_notes': '; '.join(self.notes)}


def _refused(what: str, err: OSError, hint: str) -> str:
    return f'{what} refused ({err.strerror or err}): {hint}'


def apply_realtime(params: RealtimeParams, *, system: System | None = None) -> RealtimeReport:
    """Apply `params` to this process once it is built (every thread exists).

    Scheduling and affinity are per thread on Linux: each thread of the process gets them,
    and threads started later inherit them from the thread that starts them. The GC is
    frozen here; `GcPacer` then collects at the process's safe points.

    Parameters
    ----------
    params : RealtimeParams
        The measures.
    system : System, optional
        The operating system (default `OsSystem`).

    Returns
    -------
    RealtimeReport
        The scheduling obtained and one note per measure.
    """
    system = system or OsSystem()
    notes = []
    scheduling = 'normal'
    tids = system.threads()
    if params.sched_priority:
        try:
            for tid in tids:
                system.set_fifo(tid, params.sched_priority)
            scheduling = f'SCHED_FIFO {params.sched_priority}'
            notes.append(f'{scheduling} on {len(tids)} threads')
        except OSError as err:
            notes.append(_refused(f'SCHED_FIFO {params.sched_priority}', err,
                                  'normal scheduling; run as root or grant CAP_SYS_NICE or an '
                                  'rtprio limit (limits.conf)'))
    cpus = parse_cpus(params.cpu_affinity)
    if cpus:
        try:
            for tid in tids:
                system.set_affinity(tid, cpus)
            notes.append(f'pinned to CPU {",".join(map(str, sorted(cpus)))}')
        except OSError as err:
            notes.append(_refused(f'CPU affinity {params.cpu_affinity}', err,
                                  'runs on every CPU; check the CPU numbers (os.cpu_count)'))
    if params.lock_memory:
        try:
            system.lock_memory()
            notes.append('memory locked')
        except OSError as err:
            notes.append(_refused('mlockall', err, 'pages may fault; raise RLIMIT_MEMLOCK '
                                  '(ulimit -l) or grant CAP_IPC_LOCK'))
    if params.switch_interval_s:
        sys.setswitchinterval(params.switch_interval_s)
        notes.append(f'GIL switch interval {params.switch_interval_s * 1e3:g} ms')
    if params.gc_freeze:
        gc.collect()
        gc.freeze()
        notes.append(f'{gc.get_freeze_count()} start-up objects frozen')
    if params.gc_period_s:
        gc.disable()
        notes.append(f'automatic GC off, collected every {params.gc_period_s:g} s between '
                     'callbacks')
    return RealtimeReport(scheduling, tuple(notes))


class GcPacer:
    """Collect garbage at safe points only, at most every `period_s`, and time it.

    Parameters
    ----------
    period_s : float
        Least time between two collections [s]; 0 disables the pacer (automatic GC).
    collect : callable, optional
        Runs one collection (default: ``gc.collect`` of every unfrozen generation).
    clock : callable, optional
        Monotonic time [s] (default ``time.monotonic``).

    Attributes
    ----------
    collections : int
        Collections run.
    max_s, last_s : float
        Longest and latest collection time [s].
    """

    def __init__(self, period_s: float, *, collect: Callable[[], object] = gc.collect,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.period_s = float(period_s)
        self._collect, self._clock = collect, clock
        self._next_s = clock() + self.period_s
        self.collections = 0
        self.max_s = self.last_s = 0.0

    def safe_point(self) -> bool:
        """Call between callbacks: collects if the period is over; True if it did."""
        if not self.period_s:
            return False
        t = self._clock()
        if t < self._next_s:
            return False
        self._collect()
        done = self._clock()
        self.last_s = done - t
        self.max_s = max(self.max_s, self.last_s)
        self.collections += 1
        self._next_s = done + self.period_s
        return True

    def values(self) -> dict[str, object]:
        """For /diagnostics."""
        return {'gc_collections': self.collections,
                'gc_max_ms': round(self.max_s * 1e3, 3),
                'gc_last_ms': round(self.last_s * 1e3, 3)}


#: The hot-path nodes' ``realtime.*`` parameters (``realtime:`` in a file): a RealtimeParams.
REALTIME = ParamGroup('realtime', fields_of(RealtimeParams), lambda v: RealtimeParams(**v),
                      prefix='realtime.')
