# SPDX-License-Identifier: Apache-2.0
"""Start, watch and stop node processes on an isolated, localhost-only ROS domain."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import sysconfig
import time
from collections.abc import MutableMapping
from dataclasses import dataclass, field
from pathlib import Path

from driver_sim.errors import DriverSimError, NodeCrashedError

__all__ = ['DDS_PROFILE', 'NodeProcess', 'ProcessGroup', 'executable', 'isolated_env',
           'node_dirs', 'pick_domain_id', 'use_localhost_dds']

#: Fast DDS profile of every process of a run: RTPS ports bound to 127.0.0.1 only.
DDS_PROFILE = Path(__file__).with_name('dds') / 'fastdds_localhost.xml'


def use_localhost_dds(env: MutableMapping[str, str]) -> MutableMapping[str, str]:
    """Make `env` localhost-only for DDS: LOCALHOST discovery and the loopback profile.

    The discovery and user-data sockets of each participant are then bound to 127.0.0.1
    instead of 0.0.0.0 (``dds/fastdds_localhost.xml``); a profile file the user set already
    is kept. Returns `env`.
    """
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', str(DDS_PROFILE))
    return env



def pick_domain_id() -> int:
    """A ROS_DOMAIN_ID in 1..101 that no run on this machine holds now (not claimed).

    For a process that will claim it itself (a runner started as a subprocess); a run in
    this process should hold a `domains.claim_domain` instead.
    """
    from driver_sim.experiment.domains import claim_domain

    with claim_domain() as claim:
        return claim.domain_id


def isolated_env(domain_id: int, log_dir: Path) -> dict[str, str]:
    """Environment for a node: its own domain, localhost-only discovery, private logs."""
    env = dict(use_localhost_dds(dict(os.environ)))
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_LOG_DIR=str(log_dir), PYTHONUNBUFFERED='1',
               DRIVER_SIM_PARENT_PID=str(os.getpid()))   # nodes exit if this process dies
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    return env


def node_dirs() -> list[Path]:
    """Where node executables are looked for, in order.

    First ``<prefix>/lib/driver_sim`` of the ament index's driver_sim (the first prefix of
    ``AMENT_PREFIX_PATH`` that has it): where ``ros2 run driver_sim <node>`` looks, the
    entry points of a colcon install or the wrappers of the pip/venv layout. Then this
    environment's console scripts (``pip install .``, with or without an ament index).
    """
    dirs = []
    try:
        from ament_index_python.packages import get_package_prefix

        dirs.append(Path(get_package_prefix('driver_sim')) / 'lib' / 'driver_sim')
    except (ImportError, LookupError, OSError):    # no index, or driver_sim not in it
        pass
    for d in (Path(sysconfig.get_path('scripts')), Path(sys.executable).parent):
        if d not in dirs:
            dirs.append(d)
    return dirs


def executable(name: str) -> str:
    """Path of the node executable `name` (the first of `node_dirs` that has it)."""
    dirs = node_dirs()
    for d in dirs:
        p = d / name
        if p.is_file() and os.access(p, os.X_OK):
            return str(p)
    raise DriverSimError(f'node executable {name!r} not found in {", ".join(map(str, dirs))}'
                         '; run `make setup` (or `pip install .`), or source the colcon '
                         'install (AMENT_PREFIX_PATH)')


@dataclass
class NodeProcess:
    """One running node and where its output goes."""

    name: str
    popen: subprocess.Popen[bytes]
    log_path: Path
    expect_exit: bool = False

    def tail(self, lines: int = 15) -> str:
        """The end of its output."""
        try:
            text = self.log_path.read_text(errors='replace').splitlines()
        except OSError:
            return ''
        return '\n'.join(text[-lines:])


def _tree_cpu_s(pid: int) -> float | None:
    """User + system CPU seconds of `pid` and its live descendants (None if gone)."""
    tick = os.sysconf('SC_CLK_TCK')
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return None
    total = (int(fields[11]) + int(fields[12])) / tick
    children: set[str] = set()
    for task in Path(f'/proc/{pid}/task').glob('*'):    # children of any of its threads
        try:
            children.update((task / 'children').read_text().split())
        except OSError:
            continue
    for child in sorted(children):
        total += _tree_cpu_s(int(child)) or 0.0
    return total


@dataclass
class ProcessGroup:
    """The nodes of one run; `stop` leaves none behind."""

    env: dict[str, str]
    log_dir: Path
    nodes: list[NodeProcess] = field(default_factory=list)

    def start(self, name: str, args: list[str]) -> NodeProcess:
        """Start `name` (a console script) with ``--ros-args`` `args`."""
        self.log_dir.mkdir(parents=True, exist_ok=True)
        log = self.log_dir / f'{name}.log'
        with log.open('wb') as out:
            popen = subprocess.Popen([executable(name), '--ros-args', *args], env=self.env,
                                     stdout=out, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        proc = NodeProcess(name, popen, log)
        self.nodes.append(proc)
        return proc

    def check(self) -> None:
        """Raise NodeCrashedError if a node has exited."""
        for n in self.nodes:
            code = n.popen.poll()
            if code is not None and not n.expect_exit:
                raise NodeCrashedError(f'node {n.name} exited with code {code}:\n{n.tail()}')

    def cpu_seconds(self) -> dict[str, float]:
        """CPU time (user + system) each running node has used so far, its live child
        processes included (the online identifier's fit worker) (Linux /proc)."""
        out = {}
        for n in self.nodes:
            total = _tree_cpu_s(n.popen.pid)
            if total is not None:
                out[n.name] = total
        return out

    def stop(self, *, timeout_s: float = 8.0) -> dict[str, int | None]:
        """SIGINT every node, then SIGTERM, then SIGKILL; returns the exit codes.

        Each SIGINT and SIGTERM is followed by a SIGCONT, so a stopped node (SIGSTOP, ^Z)
        handles it and exits cleanly (the recorder closing its bag) instead of waiting
        for the SIGKILL.
        """
        for n in self.nodes:
            n.expect_exit = True
        for sig, wait in ((signal.SIGINT, timeout_s), (signal.SIGTERM, 3.0),
                          (signal.SIGKILL, 3.0)):
            alive = [n for n in self.nodes if n.popen.poll() is None]
            if not alive:
                break
            for n in alive:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(n.popen.pid, sig)   # its own session: the node and children
                    if sig != signal.SIGKILL:     # a stopped node (SIGSTOP, a stall) too:
                        os.killpg(n.popen.pid, signal.SIGCONT)   # it closes its bag
            deadline = time.monotonic() + wait
            while time.monotonic() < deadline and any(n.popen.poll() is None for n in alive):
                time.sleep(0.05)
        return {n.name: n.popen.poll() for n in self.nodes}
