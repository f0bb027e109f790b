# SPDX-License-Identifier: Apache-2.0
"""The column's step response through the real-time hardware path; one JSON line.

Set-up, as test/nodes/test_can_hardware_path.py has it: the emulated wheel
(wheel_emulator, a hand-torque step of 0.5 N m at 1 s of device time) and can_bridge in
this process on python-can's ``virtual`` bus, vehicle_dynamics as its own process (the
installed executable, ``steer_source: human``). The vehicle's force feedback
``-(K_col d + lambda_col d')`` comes back over CAN, so in real time the column follows
``J d'' + lambda_col d' + K_col d = T`` (emulator.column_step_response).

Measured, per attempt (``--attempts``, default 3), from the device's own trace:

- ``rms_err_pct`` / ``max_err_pct``: the column's angle against the closed form from the
  step to 4 s, in % of the steady state T / K_col (1-2 % on a quiet machine);
- ``steady_state_ratio``: mean angle after 2.5 s over T / K_col;
- ``loop_delay_ms``: the lag that best fits the applied torque to ``-(K d + lambda d')`` of
  the column's own earlier state (the whole loop: CAN, bridge, ROS, vehicle, back);
- ``guard_trips``: the bridge's column guard cut the motor (the loop's delay went beyond its
  margin, ~50 ms); then the comparison is meaningless and says so;
- ``largest_device_period_ms``, device torque timeouts.

Each attempt is a fresh bridge and column on the running vehicle, which still holds the
previous attempt's wheel angle: its first demand pushes the fresh column (the guard may
rightly cut it).

``python bench/can_step_response.py [--attempts 3]`` from the repository root after
``pip install .`` (the vehicle runs the installed copy).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from driver_sim.can.emulator import column_step_response, fit_loop_delay_s  # noqa: E402
from driver_sim.core.road_generators import straight_road  # noqa: E402
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE  # noqa: E402
from driver_sim.experiment.processes import (  # noqa: E402
    ProcessGroup,
    isolated_env,
    pick_domain_id,
)
from driver_sim.nodes import convert  # noqa: E402
from driver_sim.nodes.can_bridge_node import CanBridgeNode  # noqa: E402
from driver_sim.nodes.common import LATCHED_QOS  # noqa: E402
from driver_sim.nodes.wheel_emulator_node import WheelEmulatorNode  # noqa: E402
from driver_sim_msgs.msg import Road  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
MAPPING = REPO / 'params' / 'can' / 'sim_wheel.yaml'
J = DEFAULT_VEHICLE.column_inertia_kgm2
K_COL = DEFAULT_VEHICLE.column_stiffness_nm_per_rad
LAMBDA_COL = DEFAULT_VEHICLE.column_damping_nms_per_rad
STEP_NM, STEP_AT_S, STEP_UNTIL_S = 0.5, 1.0, 4.0


def _spin(node: Node, context: Context, stop: threading.Event) -> rclpy.executors.Executor:
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def loop() -> None:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)
    threading.Thread(target=loop, daemon=True).start()
    return executor


def _attempt(context: Context, channel: str) -> dict[str, object]:
    common = [Parameter('interface', value='virtual'), Parameter('channel', value=channel),
              Parameter('mapping_file', value=str(MAPPING))]
    bridge = CanBridgeNode(context=context, parameter_overrides=common)
    em = WheelEmulatorNode(context=context, parameter_overrides=[
        *common, Parameter('hand_mode', value='torque'), Parameter('hand_profile', value='step'),
        Parameter('hand_amplitude', value=STEP_NM), Parameter('hand_start_s', value=STEP_AT_S),
        Parameter('column_inertia_kgm2', value=J)])
    em.device.record()
    stop = threading.Event()
    executors = [_spin(n, context, stop) for n in (bridge, em)]
    try:
        end = time.monotonic() + 60.0
        while em.device.snapshot()['t_s'] <= STEP_UNTIL_S and time.monotonic() < end:
            time.sleep(0.05)
        guard = bridge.bridge.diagnostics()[2]
        stats = em.device.stats()
    finally:
        stop.set()
        time.sleep(0.1)
        for ex, node in zip(executors, (bridge, em)):
            node.close()
            ex.shutdown()
            node.destroy_node()
    tr = em.device.trace()
    keep = (tr['t_s'] >= STEP_AT_S) & (tr['t_s'] <= STEP_UNTIL_S)
    t, angle = tr['t_s'][keep] - STEP_AT_S, tr['angle_rad'][keep]
    ref, _ = column_step_response(t, torque_nm=STEP_NM, inertia_kgm2=J,
                                  damping_nms_per_rad=LAMBDA_COL, stiffness_nm_per_rad=K_COL)
    x_ss = STEP_NM / K_COL
    err = angle - ref
    return {
        'guard_trips': int(guard['guard_trips']),
        'rms_err_pct': round(float(np.sqrt(np.mean(err**2)) / x_ss * 100), 2),
        'max_err_pct': round(float(np.max(np.abs(err)) / x_ss * 100), 2),
        'steady_state_ratio': round(float(np.mean(angle[t > 1.5]) / x_ss), 4),
        'max_abs_angle_rad': round(float(np.max(np.abs(angle))), 4),
        'loop_delay_ms': round(1e3 * fit_loop_delay_s(
            t, angle, tr['rate_radps'][keep], tr['motor_torque_nm'][keep],
            stiffness_nm_per_rad=K_COL, damping_nms_per_rad=LAMBDA_COL), 1),
        'largest_device_period_ms': round(float(np.max(np.diff(tr['t_s']))) * 1e3, 1),
        'device_torque_timeouts': int(stats['torque_timeouts']),
    }


def run(attempts: int, domain_id: int) -> dict[str, object]:
    """Run the benchmark; returns the JSON-able result."""
    tmp = Path(tempfile.mkdtemp(prefix='can_step_'))
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',   # this process too
                      ROS_LOG_DIR=str(tmp / 'ros_log'))
    group = ProcessGroup(isolated_env(domain_id, tmp / 'ros_log'), tmp)
    group.start('vehicle_dynamics', [
        '--params-file', str(REPO / 'params' / 'vehicle.yaml'), '-p', 'steer_source:=human',
        '-p', 'fixed_speed_mps:=20.0', '-p', 'await_wheel:=false'])
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = Node('bench_step', context=context)
    results = []
    try:
        node.create_publisher(Road, 'road', LATCHED_QOS).publish(convert.road_msg(
            straight_road(100000.0, 3.5), trial_index=0, vehicle_width_m=2.0, t_s=0.0))
        time.sleep(3.0)                   # the vehicle starting (it does not wait here)
        for k in range(attempts):
            results.append(_attempt(context, f'bench_step_{k}'))
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        group.stop()
    return {'benchmark': 'can_step_response', 'python': platform.python_version(),
            'cpus': os.cpu_count(), 'load_avg_1min': round(os.getloadavg()[0], 2),
            'step_nm': STEP_NM, 'target_rms_err_pct': 6.0, 'attempts': results}


def main() -> int:
    """Parse the options, run, print one JSON line."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--attempts', type=int, default=3, help='step responses (default 3)')
    p.add_argument('--domain-id', type=int, default=None, help='ROS_DOMAIN_ID (random)')
    args = p.parse_args()
    domain = args.domain_id if args.domain_id is not None else pick_domain_id()
    print(json.dumps(run(args.attempts, domain)), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
