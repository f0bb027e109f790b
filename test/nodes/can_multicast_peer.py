# SPDX-License-Identifier: Apache-2.0
"""Run inside a private network namespace by test_can_multicast.py (never on the host).

wheel_emulator and can_bridge as separate processes on python-can's udp_multicast bus
(239.74.163.2), this process as the vehicle's stand-in: it publishes torque_demand at
~500 Hz and listens to steer_cmd and wheel_state. Prints one JSON line of what it saw.
Usage: can_multicast_peer.py DOMAIN_ID TMP_DIR
"""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path

from can_helpers import MAPPING, diag
from diagnostic_msgs.msg import DiagnosticArray
from ros_helpers import Nodes, Probe

from driver_sim.nodes.common import stream_qos
from driver_sim_msgs.msg import SteerCommand, TorqueDemand, WheelState

CHANNEL = '239.74.163.2'


def main() -> None:
    domain, tmp = int(sys.argv[1]), Path(sys.argv[2])
    bus = ['-p', 'interface:=udp_multicast', '-p', f'channel:={CHANNEL}',
           '-p', f'mapping_file:={MAPPING}']
    nodes = Nodes(domain, tmp)
    probe = Probe(domain)
    out: dict[str, object] = {}
    try:
        steer = probe.collect(SteerCommand, 'steer_cmd', stream_qos('realtime'))
        wheel = probe.collect(WheelState, 'wheel_state', stream_qos('realtime'))
        diags = probe.collect(DiagnosticArray, '/diagnostics', 50)
        nodes.start('wheel_emulator', *bus, '-p', 'hand_mode:=angle', '-p',
                    'hand_profile:=sine', '-p', 'hand_amplitude:=0.2', '-p',
                    'hand_frequency_hz:=1.0')
        # the stand-in demands a constant torque, no centring spring: against the sine hand
        # it does work the column guard would rightly cut (test_can_column_guard.py)
        nodes.start('can_bridge', *bus, '-p', 'guard_energy_j:=1000000.0')
        pub = probe.node.create_publisher(TorqueDemand, 'torque_demand',
                                          stream_qos('realtime'))
        stop = threading.Event()

        def feed() -> None:
            while not stop.is_set():
                pub.publish(TorqueDemand(column_torque_nm=1.0))
                time.sleep(0.002)
        threading.Thread(target=feed, daemon=True).start()
        probe.spin_until(lambda: len(steer) > 100, 40.0, 'steer_cmd across processes')
        probe.spin_until(lambda: diag(diags, 'wheel_emulator') and diag(diags, 'can_bridge'),
                         5.0, 'diagnostics')
        start = {name: diag(diags, name)[2] for name in ('can_bridge', 'wheel_emulator')}
        n0, t0 = len(steer), time.monotonic()
        probe.spin_for(2.0)
        fresh = [m for m in steer[n0:] if not m.stale]
        t1, k = time.monotonic(), len(diags)
        angles = [m.steer_wheel_angle_rad for m in fresh]
        probe.spin_until(lambda: diag(diags[k:], 'wheel_emulator') and
                         diag(diags[k:], 'can_bridge'), 5.0, 'diagnostics after the window')
        stop.set()
        out = {'steer_hz': len(fresh) / (t1 - t0),
               'angle_min': min(angles), 'angle_max': max(angles),
               'motor_torque_nm': max(w.motor_torque_nm for w in wheel),
               'bridge_start': start['can_bridge'], 'emulator_start': start['wheel_emulator'],
               'bridge': diag(diags, 'can_bridge')[2],
               'emulator': diag(diags, 'wheel_emulator')[2]}
    finally:
        out['exit_codes'] = {name: nodes.stop(name) for name in list(nodes.procs)}
        probe.close()
        print(json.dumps(out), flush=True)


if __name__ == '__main__':
    main()
