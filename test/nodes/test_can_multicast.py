# SPDX-License-Identifier: Apache-2.0
"""Across processes: emulator and bridge as separate executables on udp_multicast.

python-can's udp_multicast would send out of the host's network interface, so the whole
exchange runs in a private network namespace this test creates (``unshare -n``) with only
a loopback device; nothing leaves the machine, and ROS discovery stays inside too.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from ros_helpers import new_domain_id

pytestmark = pytest.mark.ros

PEER = Path(__file__).with_name('can_multicast_peer.py')
NETNS = ('ip link set lo up && ip link set lo multicast on && '
         'ip route add 224.0.0.0/4 dev lo && exec "$0" "$@"')


def _private_netns_available() -> str:
    if shutil.which('unshare') is None or shutil.which('ip') is None:
        return 'needs unshare (util-linux) and ip (iproute2)'
    probe = subprocess.run(['unshare', '-n', 'sh', '-c', NETNS, 'true'], capture_output=True,
                           text=True, timeout=10)
    if probe.returncode:
        return f'cannot create a private network namespace: {probe.stderr.strip()}'
    return ''


def test_emulator_and_bridge_processes_talk_over_udp_multicast(tmp_path):
    why = _private_netns_available()
    if why:
        pytest.skip(why)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_LOG_DIR=str(tmp_path / 'ros_log'), PYTHONUNBUFFERED='1')
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    run = subprocess.run(['unshare', '-n', 'sh', '-c', NETNS, sys.executable, str(PEER),
                          str(new_domain_id()), str(tmp_path)], env=env, capture_output=True,
                         text=True, timeout=120)
    lines = [ln for ln in run.stdout.splitlines() if ln.startswith('{')]
    logs = '\n'.join(p.read_text(errors='replace')[-2000:] for p in tmp_path.glob('*.log'))
    assert lines, f'no result (exit {run.returncode}):\n{run.stderr[-3000:]}\n{logs}'
    got = json.loads(lines[-1])
    assert got['exit_codes'] == {'wheel_emulator': 0, 'can_bridge': 0}, logs
    # 500 Hz across processes; 178 Hz measured beside a CPU hog and other suites (load 12)
    assert 100.0 <= got['steer_hz'] <= 550.0
    assert got['angle_max'] > 0.15 and got['angle_min'] < -0.15   # the scripted sine
    assert got['motor_torque_nm'] == pytest.approx(1.0, abs=1e-3)  # torque went back
    bridge, emulator = got['bridge'], got['emulator']
    # UDP drops datagrams when a receiver falls behind; in the steady state (between two
    # diagnostics, after start-up) the counters see it. How much is this host's, not the
    # product's: 4.5 % to 55 % of the frames beside a CPU hog and other suites (load 10-13),
    # so it is printed, not bounded. Zero loss is the benchmark's claim, on the virtual bus.
    for side, start, key in ((bridge, got['bridge_start'], 'wheel_frames'),
                             (emulator, got['emulator_start'], 'torque_frames')):
        frames = int(side[key]) - int(start[key])
        lost = int(side['frames_lost']) - int(start['frames_lost'])
        print(f'{key}: {frames} received, {lost} lost over UDP')
        assert frames > 100 and lost >= 0, (key, frames, lost)
    assert int(bridge['echo_frames']) > 0                     # its own frames looped back
    assert int(bridge['foreign_frames']) == 0 and int(emulator['foreign_frames']) == 0
