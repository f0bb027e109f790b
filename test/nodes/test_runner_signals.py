# SPDX-License-Identifier: Apache-2.0
"""Stopping `driver-sim experiment run` from outside leaves no node behind, and no data lost."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from ros_helpers import PARAMS, Probe, alive_pids, child_pids, new_domain_id
from rosgraph_msgs.msg import Clock

from driver_sim.io.trial_data import load_trial

pytestmark = pytest.mark.ros


def _start(tmp: Path) -> tuple[subprocess.Popen[bytes], list[int], Path]:
    session = tmp / 'long.yaml'
    session.write_text(textwrap.dedent(f"""\
        session: long
        steering: virtual
        clock_mode: accelerated
        driver: {PARAMS / 'drivers' / 'typical.yaml'}
        vehicle: {PARAMS / 'vehicle.yaml'}
        road: {{kind: random, length_m: 20000.0, cutoff_cycles_per_m: 0.1}}
        trials:
          - {{track: 1, speed_mps: 20.0, width_m: 3.5, road: {{seed: 5}}}}
        """))
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_LOG_DIR=str(tmp / 'roslog'))
    domain = new_domain_id()
    runner = subprocess.Popen([sys.executable, '-m', 'driver_sim.cli', 'experiment', 'run',
                               str(session), '--out', str(tmp / 'out'), '--domain-id',
                               str(domain)], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE)
    # an interrupted trial: its bag is closed but kept aside, its name left free
    bag_dir = tmp / 'out' / 'long' / 'trial_00_track_01.partial' / 'trial_00_track_01'
    probe = Probe(domain)      # driving: /clock 2 s past the trial's start (t0 = 1 s)
    try:
        clock = probe.collect(Clock, '/clock', 10)
        deadline = time.monotonic() + 180.0
        while not (clock and clock[-1].clock.sec >= 3):
            assert runner.poll() is None, runner.stderr.read().decode() if runner.stderr else ''
            assert time.monotonic() < deadline, 'the trial did not start'
            probe.spin_for(0.2)
    finally:
        probe.close()
    nodes = alive_pids(child_pids(runner.pid))
    assert len(nodes) >= 5, nodes            # road, vehicle, monitor, driver, recorder
    return runner, nodes, bag_dir


def _wait_gone(pids: list[int], timeout_s: float) -> list[int]:
    deadline = time.monotonic() + timeout_s
    while alive_pids(pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    return alive_pids(pids)


@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGINT])
def test_sigterm_or_ctrl_c_to_the_runner_stops_every_node(tmp_path, sig):
    """Also while rclpy converts a message (a signal raising there once ended the run as
    a RuntimeError, exit 1: the runner now raises only between spins)."""
    runner, nodes, bag_dir = _start(tmp_path)
    runner.send_signal(sig)
    code = runner.wait(timeout=30)
    err = runner.stderr.read().decode() if runner.stderr else ''
    assert code == 130, err                               # reported as interrupted
    assert _wait_gone(nodes, 5.0) == []
    assert load_trial(bag_dir).stream('vehicle_state')['time_s'].size > 100


def test_nodes_of_a_sigkilled_runner_close_and_exit_by_themselves(tmp_path):
    """The runner cannot clean up after SIGKILL; its nodes notice and exit, and the recorder
    closes its bag on the way out, so it reads without salvage."""
    runner, nodes, bag_dir = _start(tmp_path)
    runner.kill()
    runner.wait(timeout=10)
    try:
        assert _wait_gone(nodes, 15.0) == []
    finally:
        for p in alive_pids(nodes):                   # never leave our own processes behind
            os.kill(p, signal.SIGKILL)
    data = load_trial(bag_dir)
    assert data.stream('vehicle_state')['time_s'].size > 100
