# SPDX-License-Identifier: Apache-2.0
"""Real-time 500 Hz loop timing and state -> driver -> vehicle latency, real processes.

Starts road_server, vehicle_dynamics (real time, 500 Hz), lateral_error_monitor and the
typical virtual_driver on a private localhost-only domain; a probe node subscribes to
``vehicle_state`` and ``steer_cmd`` and timestamps every arrival. Prints one JSON line:

* loop: states received, lost ticks, inter-arrival period error p50/p99/max, fraction of
  ticks within 0.5 ms of 2 ms, the vehicle's own overrun count (catch-up steps);
* latency: from a driver instant's state (its stamp is the vehicle's clock) to the steer
  command for it arriving at the probe (what the vehicle then applies at its next tick).

Usage: python bench/realtime_loop.py [--duration-s 600]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data

from driver_sim.experiment.processes import ProcessGroup, isolated_env, pick_domain_id
from driver_sim_msgs.msg import SteerCommand, VehicleState

REPO = Path(__file__).resolve().parents[1]


def _stats_us(x: np.ndarray) -> dict[str, float]:
    return {'p50_us': round(float(np.percentile(x, 50)) * 1e6, 1),
            'p99_us': round(float(np.percentile(x, 99)) * 1e6, 1),
            'max_us': round(float(np.max(x)) * 1e6, 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration-s', type=float, default=600.0)
    args = ap.parse_args()
    domain = pick_domain_id()
    tmp = Path(tempfile.mkdtemp(prefix='driver_sim_bench_'))
    group = ProcessGroup(isolated_env(domain, tmp / 'ros'), tmp)
    params = REPO / 'params'
    length = 40.0 * (args.duration_s + 60.0)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = Node('bench_probe', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    arrivals: list[tuple[float, int]] = []
    steer: list[tuple[float, float]] = []
    diag: dict[str, str] = {}
    node.create_subscription(VehicleState, 'vehicle_state',
                             lambda m: arrivals.append((time.time(), m.tick)),
                             qos_profile_sensor_data)
    node.create_subscription(SteerCommand, 'steer_cmd', lambda m: steer.append(
        (time.time(), m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)),
        qos_profile_sensor_data)

    def on_diag(m: DiagnosticArray) -> None:
        for s in m.status:
            if s.name == 'vehicle_dynamics':
                diag.update({kv.key: kv.value for kv in s.values})
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
    try:
        group.start('road_server', ['-p', 'kind:=straight', '-p', f'length_m:={length}'])
        group.start('lateral_error_monitor', ['--params-file', str(params / 'vehicle.yaml')])
        group.start('virtual_driver', ['--params-file', str(params / 'vehicle.yaml'),
                                       '--params-file', str(params / 'drivers/typical.yaml')])
        group.start('vehicle_dynamics', ['--params-file', str(params / 'vehicle.yaml'),
                                         '-p', 'fixed_speed_mps:=30.0'])
        end = time.monotonic() + 60.0
        while len(arrivals) < 1000 and time.monotonic() < end:   # warm-up, discarded
            ex.spin_once(timeout_sec=0.01)
            group.check()
        arrivals.clear()
        steer.clear()
        end = time.monotonic() + args.duration_s
        t_end_wall = time.time() + args.duration_s
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        group.check()
        ex.spin_once(timeout_sec=1.0)
        time.sleep(1.2)
        for _ in range(50):
            ex.spin_once(timeout_sec=0.02)
    finally:
        group.stop()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    arrivals = [a for a in arrivals if a[0] <= t_end_wall]     # the measured window only
    t = np.array([a[0] for a in arrivals])
    ticks = np.array([a[1] for a in arrivals])
    dt = np.diff(t)
    err = np.abs(dt - 0.002)
    lat = np.array([w - s for w, s in steer])
    print(json.dumps({
        'bench': 'realtime_loop', 'duration_s': args.duration_s, 'rate_hz': 500.0,
        'states_received': int(ticks.size),
        'lost_ticks': int(ticks[-1] - ticks[0] + 1 - ticks.size) if ticks.size else None,
        'achieved_hz': round(float((ticks.size - 1) / (t[-1] - t[0])), 2),
        'period_error': _stats_us(err),
        'largest_gap_at_s': round(float(t[int(np.argmax(dt))] - t[0]), 3) if dt.size else None,
        'gaps_over_10ms': int(np.sum(dt > 0.010)),
        'on_time_fraction_0p5ms': round(float(
            np.mean(err < 0.5e-3)), 4),
        'vehicle_overruns': int(diag.get('overruns', -1)),
        'vehicle_ticks': int(diag.get('ticks', -1)),
        'state_to_steer_latency': _stats_us(lat) if lat.size else None,
        'steer_samples': int(lat.size),
        'python': sys.version.split()[0],
    }))


if __name__ == '__main__':
    main()
