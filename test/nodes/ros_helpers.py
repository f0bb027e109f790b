# SPDX-License-Identifier: Apache-2.0
"""Launch-free helpers: real node processes on a private, localhost-only ROS domain."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from worker_domains import claim_worker_domain

from driver_sim.experiment.processes import executable

REPO = Path(__file__).resolve().parents[2]
PARAMS = REPO / 'params'


def new_domain_id() -> int:
    """A ROS_DOMAIN_ID (1..101) no run on this machine holds now, for a runner that claims it.

    LOCALHOST discovery keeps it on this machine; tests that start nodes themselves hold
    the claim for the whole test (the ``domain_id`` fixture). From this test worker's
    share (`worker_domains`): the other worker cannot claim it before the runner does.
    """
    with claim_worker_domain() as claim:
        return claim.domain_id


class Nodes:
    """Start node executables as subprocesses; stop them; never leave one behind."""

    def __init__(self, domain_id: int, tmp: Path) -> None:
        self.domain_id = domain_id
        self.tmp = tmp
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id),
                        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                        ROS_LOG_DIR=str(tmp / 'ros_log'), PYTHONUNBUFFERED='1')
        self.env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
        self.procs: dict[str, subprocess.Popen[bytes]] = {}

    def start(self, name: str, *ros_args: str, exe: str | None = None) -> subprocess.Popen[bytes]:
        """Start console script `exe` (default `name`) with ``--ros-args`` `ros_args`."""
        log = (self.tmp / f'{name}.log').open('wb')
        p = subprocess.Popen([executable(exe or name), '--ros-args', *ros_args], env=self.env,
                             stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        self.procs[name] = p
        return p

    def log(self, name: str) -> str:
        """Everything the node printed."""
        return (self.tmp / f'{name}.log').read_text(errors='replace')

    def stop(self, name: str, sig: int = signal.SIGINT, timeout_s: float = 10.0) -> int:
        """Send `sig`, wait, return the exit code (kill if it does not exit)."""
        p = self.procs[name]
        if p.poll() is None:
            os.killpg(p.pid, sig)
            try:
                p.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=5)
                raise AssertionError(f'{name} ignored signal {sig}:\n{self.log(name)}') from None
        return int(p.returncode)

    def stop_all(self) -> None:
        for name, p in self.procs.items():
            if p.poll() is None:
                with contextlib.suppress(AssertionError):
                    self.stop(name)


class Probe:
    """An in-process rclpy node on the test's domain, to subscribe and publish."""

    def __init__(self, domain_id: int) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node('test_probe', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def collect(self, msg_type: Any, topic: str, qos: Any) -> list[Any]:
        """Subscribe and return the (growing) list of received messages."""
        got: list[Any] = []
        self.node.create_subscription(msg_type, topic, got.append, qos)
        return got

    def spin_until(self, condition: Callable[[], bool], timeout_s: float,
                   what: str = 'condition') -> None:
        """Spin until `condition()` or fail after `timeout_s`."""
        end = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > end:
                raise AssertionError(f'timed out after {timeout_s} s waiting for {what}')
            self.executor.spin_once(timeout_sec=0.05)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


# -- processes, from /proc (Linux) -----------------------------------------------------------
def _stat_fields(pid: int | str) -> list[str] | None:
    """Fields of /proc/<pid>/stat after the command name (state first), None if gone."""
    try:
        return Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return None


def child_pids(pid: int) -> list[int]:
    """The processes whose parent is `pid`."""
    return [int(d.name) for d in Path('/proc').iterdir()
            if d.name.isdigit() and (f := _stat_fields(d.name)) and int(f[1]) == pid]


def alive_pids(pids: list[int]) -> list[int]:
    """Those of `pids` still running (zombies count as gone)."""
    return [p for p in pids if (f := _stat_fields(p)) and f[0] != 'Z']


def nodes_started_by(pid: int) -> list[int]:
    """Live processes started as nodes of a run in process `pid` (their environment has
    ``DRIVER_SIM_PARENT_PID=<pid>``, `experiment.processes.isolated_env`)."""
    mark = f'DRIVER_SIM_PARENT_PID={pid}'.encode()
    found = []
    for d in Path('/proc').iterdir():
        if not d.name.isdigit():
            continue
        try:
            if mark in (d / 'environ').read_bytes().split(b'\0'):
                found.append(int(d.name))
        except OSError:
            continue
    return alive_pids(found)

