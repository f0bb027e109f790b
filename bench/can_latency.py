# SPDX-License-Identifier: Apache-2.0
"""CAN wheel -> vehicle latency and a sustained 500 Hz both-ways run; one JSON line.

Set-up, as the hardware-free demo deploys it: a scripted wheel device and can_bridge in this
process on python-can's ``virtual`` bus (in-process only), vehicle_dynamics as its own
process (the installed executable), a probe node here. The device sends a wheel-state and
a pedal frame every 2 ms with an angle unique to the frame (0.001 deg steps), and counts
the torque frames coming back; the vehicle, steered by the bridge (``steer_source:
human``), publishes ``torque_demand`` every tick, which the bridge sends at 500 Hz.

Measured:

- ``frame_to_steer_cmd_ms``: frame sent -> its steer_cmd received by the probe (the bridge);
- ``frame_to_vehicle_state_ms``: frame sent -> the first vehicle_state carrying its angle
  (received by the probe, so it includes the hop back). The vehicle integrates on its own
  500 Hz timer, so this includes waiting up to one 2 ms tick for the sample instant;
- ``vehicle_tick_due_to_probe_ms``: a vehicle_state's stamp (its tick's due time, wall
  clock in real time) -> received by the probe: the vehicle's lateness plus the hop back;
- frames sent / received / lost (rolling counters) both ways, their rates, torque watchdog
  expiries, vehicle stale ticks.

Targets (reported, not asserted): frame -> vehicle state p99 < 2 ms; 0 lost frames; 0
torque-watchdog cuts. Default run 10 minutes: ``python bench/can_latency.py [--duration-s
600]`` from the repository root after ``pip install .`` (the vehicle runs the installed
copy).

Real-time measures (`driver_sim.sim.realtime.RealtimeParams`): both processes of the path
apply the same, the vehicle as its node does (``realtime.*`` parameters) and this process,
which hosts the bridge, likewise once built; each field is a flag (``--sched-priority 0``
for normal scheduling, ``--gc-period-s 0`` for automatic GC, ``--executor
single_threaded``, ...) to measure one measure against another; ``--sched-priority``
defaults to 10 here (the nodes' default is 0). The JSON line carries the
machine's load (``os.getloadavg()`` at the start and at the end, the CPU count) and what
each process got (its scheduling, the OS's refusals, its longest GC pause).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import can  # noqa: E402
import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402

from driver_sim.can.link import BusConfig, CanLink  # noqa: E402
from driver_sim.can.periodic import PeriodicThread  # noqa: E402
from driver_sim.can.protocol import CanProtocol, load_protocol  # noqa: E402
from driver_sim.can.watchdog import RollingCounter  # noqa: E402
from driver_sim.core.road_generators import straight_road  # noqa: E402
from driver_sim.experiment.processes import (  # noqa: E402
    ProcessGroup,
    isolated_env,
    pick_domain_id,
)
from driver_sim.nodes import convert  # noqa: E402
from driver_sim.nodes.can_bridge_node import CanBridgeNode  # noqa: E402
from driver_sim.nodes.common import LATCHED_QOS, make_executor  # noqa: E402
from driver_sim.sim.realtime import (  # noqa: E402
    REALTIME,
    GcPacer,
    RealtimeParams,
    apply_realtime,
)
from driver_sim_msgs.msg import Road, SteerCommand, VehicleState  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
CHANNEL = 'bench_can_latency'
#: 20000 distinct angles, -10..+10 deg in 0.001 deg steps: 40 s before one repeats.
N_ANGLES = 20000


def _angle_rad(k: int) -> float:
    return math.radians(0.001 * (k % N_ANGLES) - 10.0)


def _key(angle_rad: float) -> int:
    return int(round((math.degrees(angle_rad) + 10.0) * 1000.0)) % N_ANGLES


class Device:
    """The wheel: frames with unique angles at 500 Hz out, torque frames counted in."""

    def __init__(self, proto: CanProtocol) -> None:
        self.proto = proto
        self.k = 0
        self.sent_ns: dict[int, int] = {}          # angle key -> send time of its frame
        self.torque_rx = 0
        self.counter = RollingCounter(proto.counter_modulo('torque') or 256)
        self.link = CanLink(BusConfig(interface='virtual', channel=CHANNEL), self._on_frame)
        self.loop = PeriodicThread(0.002, self._tick, name='bench-device')

    def _on_frame(self, msg: can.Message) -> None:
        d = self.proto.decode(msg.arbitration_id, msg.data)
        if d.ok and d.group == 'torque':
            self.torque_rx += 1
            if d.counter is not None:
                self.counter.check(d.counter)

    def _tick(self, _now: float) -> None:
        k = self.k
        wheel = self.proto.encode('wheel', {'angle': _angle_rad(k), 'rate': 0.0}, counter=k)
        pedals = self.proto.encode('pedals', {'throttle': 0.0}, counter=k)
        self.sent_ns[k % N_ANGLES] = time.monotonic_ns()
        self.link.send(wheel)
        self.link.send(pedals)
        self.k = k + 1

    def start(self) -> None:
        self.link.start()
        self.loop.start()

    def stop(self) -> None:
        self.loop.stop()

    def close(self) -> None:
        self.link.close()


class Probe(Node):
    """Receive times of steer_cmd and vehicle_state per frame angle."""

    def __init__(self, context: Context, device: Device) -> None:
        super().__init__('bench_probe', context=context)
        self.device = device
        self.recording = False
        self.bridge_ms: list[float] = []
        self.vehicle_ms: list[float] = []
        self.hop_ms: list[float] = []
        self.steer_rx = 0
        self.states = 0
        self.stale_states = 0
        self.vehicle_diag: dict[str, str] = {}
        self._last_key = -1
        self.create_subscription(SteerCommand, 'steer_cmd', self._on_steer,
                                 qos_profile_sensor_data)
        self.create_subscription(VehicleState, 'vehicle_state', self._on_state,
                                 qos_profile_sensor_data)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)
        self.road = self.create_publisher(Road, 'road', LATCHED_QOS)

    def _latency_ms(self, angle_rad: float) -> float | None:
        sent = self.device.sent_ns.get(_key(angle_rad))
        return None if sent is None else (time.monotonic_ns() - sent) * 1e-6

    def _on_steer(self, msg: SteerCommand) -> None:
        if not self.recording or msg.stale:
            return
        self.steer_rx += 1
        ms = self._latency_ms(msg.steer_wheel_angle_rad)
        if ms is not None:
            self.bridge_ms.append(ms)

    def _on_state(self, msg: VehicleState) -> None:
        self.states += 1
        if not self.recording:
            return
        self.stale_states += msg.steer_input_stale
        self.hop_ms.append((time.time() - convert.seconds(msg.header.stamp)) * 1e3)
        key = _key(msg.steer_wheel_angle_rad)
        if key == self._last_key:            # the same frame held over another tick
            return
        self._last_key = key
        ms = self._latency_ms(msg.steer_wheel_angle_rad)
        if ms is not None:
            self.vehicle_ms.append(ms)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name == 'vehicle_dynamics':
                self.vehicle_diag = {kv.key: kv.value for kv in s.values}


def _stats(ms: list[float]) -> dict[str, float]:
    if not ms:
        return {'n': 0}
    a = np.asarray(ms)
    return {'n': int(a.size), 'p50': round(float(np.percentile(a, 50)), 3),
            'p99': round(float(np.percentile(a, 99)), 3), 'max': round(float(a.max()), 3),
            'mean': round(float(a.mean()), 3)}


def _spin(node: Node, context: Context, stop: threading.Event, kind: str,
          pacer: GcPacer | None = None) -> rclpy.executors.Executor:
    """The node's own executor (`kind`, as run_node makes it) on its own thread."""
    executor = make_executor(kind, context=context)
    executor.add_node(node)

    def loop() -> None:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)
            if pacer is not None:
                pacer.safe_point()
    threading.Thread(target=loop, daemon=True).start()
    return executor


def _ros_value(value: object) -> str:
    return str(value).lower() if isinstance(value, bool) else repr(value) if isinstance(
        value, str) else str(value)


def run(duration_s: float, warmup_s: float, domain_id: int,
        rt: RealtimeParams) -> dict[str, object]:
    """Run the benchmark; returns the JSON-able result."""
    load_start = os.getloadavg()
    tmp = Path(tempfile.mkdtemp(prefix='can_latency_'))
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',   # this process too
                      ROS_LOG_DIR=str(tmp / 'ros_log'))
    group = ProcessGroup(isolated_env(domain_id, tmp / 'ros_log'), tmp)
    group.start('vehicle_dynamics', [
        '--params-file', str(REPO / 'params' / 'vehicle.yaml'), '-p', 'steer_source:=human',
        '-p', 'fixed_speed_mps:=20.0',
        *(a for p in REALTIME.params for a in (
            '-p', f'{REALTIME.prefix}{p.name}:={_ros_value(getattr(rt, p.name))}'))])
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    proto = load_protocol(REPO / 'params' / 'can' / 'sim_wheel.yaml')
    device = Device(proto)
    bridge = CanBridgeNode(context=context, parameter_overrides=[
        Parameter('interface', value='virtual'), Parameter('channel', value=CHANNEL)])
    probe = Probe(context, device)
    stop = threading.Event()
    pacer = GcPacer(rt.gc_period_s)
    executors = [_spin(bridge, context, stop, rt.executor, pacer),
                 _spin(probe, context, stop, rt.executor)]
    try:
        device.start()
        report = apply_realtime(rt)          # as run_nodes does, once every thread exists
        probe.road.publish(convert.road_msg(straight_road(100000.0, 3.5), trial_index=0,
                                            vehicle_width_m=2.0, t_s=0.0))
        end = time.monotonic() + 60.0
        while probe.states < 100:
            group.check()                          # exited: NodeCrashedError, its output
            if time.monotonic() > end:
                raise RuntimeError('vehicle_dynamics did not start; see '
                                   f'{tmp / "vehicle_dynamics.log"}')
            time.sleep(0.05)
        time.sleep(warmup_s)
        b0 = bridge.bridge.diagnostics()[2]
        d0 = (device.k, device.torque_rx, device.counter.lost, device.counter.jumps)
        probe.recording = True
        t0 = time.monotonic()
        time.sleep(duration_s)
        probe.recording = False
        wall = time.monotonic() - t0
        b1 = bridge.bridge.diagnostics()[2]
        d1 = (device.k, device.torque_rx, device.counter.lost, device.counter.jumps)
    finally:
        device.stop()
        stop.set()
        time.sleep(0.1)
        bridge.close()
        device.close()
        for ex in executors:
            ex.shutdown()
        bridge.destroy_node()
        probe.destroy_node()
        rclpy.try_shutdown(context=context)
        group.stop()

    def delta(key: str) -> int:
        return int(b1[key]) - int(b0[key])

    load_end = os.getloadavg()
    wheel_sent = d1[0] - d0[0]
    torque_sent = delta('torque_frames')
    bridge_ms, vehicle_ms = _stats(probe.bridge_ms), _stats(probe.vehicle_ms)
    return {
        'benchmark': 'can_latency', 'duration_s': round(wall, 1), 'interface': 'virtual',
        'python': platform.python_version(), 'cpus': os.cpu_count(),
        'load_avg_1_5_15_start': [round(v, 2) for v in load_start],
        'load_avg_1_5_15_end': [round(v, 2) for v in load_end],
        'realtime': {p.name: getattr(rt, p.name) for p in REALTIME.params},
        'bench_process': {**report.values(), **pacer.values()},
        'vehicle_process': {k: v for k, v in probe.vehicle_diag.items()
                            if k.startswith(('realtime_', 'gc_'))},
        'frame_to_steer_cmd_ms': bridge_ms, 'frame_to_vehicle_state_ms': vehicle_ms,
        'vehicle_tick_due_to_probe_ms': _stats(probe.hop_ms),
        'target_p99_ms': 2.0,
        'p99_target_met': bool(vehicle_ms.get('p99', math.inf) < 2.0),
        'wheel_frames_sent': wheel_sent, 'wheel_frames_received': delta('wheel_frames'),
        'wheel_frames_lost': delta('frames_lost'),
        'wheel_counter_duplicates': delta('counter_duplicates'),
        'wheel_rate_hz': round(wheel_sent / wall, 2),
        'torque_frames_sent': torque_sent, 'torque_frames_received': d1[1] - d0[1],
        'torque_frames_lost': d1[2] - d0[2], 'torque_rate_hz': round(torque_sent / wall, 2),
        'send_failures': delta('send_failures'), 'bus_errors': delta('bus_errors'),
        'torque_watchdog_timeouts': delta('torque_timeouts'),
        'late_torque_ticks': delta('late_torque_ticks'),
        'wheel_timeouts': delta('wheel_timeouts'),
        'steer_cmd_received': probe.steer_rx,
        'vehicle_stale_states': probe.stale_states,
        'vehicle_overruns': probe.vehicle_diag.get('overruns', ''),
    }


def main() -> int:
    """Parse the options, run, print one JSON line."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--duration-s', type=float, default=600.0,
                   help='measured run length [s] (default %(default)s: 10 minutes)')
    p.add_argument('--warmup-s', type=float, default=2.0, help='discarded start [s]')
    p.add_argument('--domain-id', type=int, default=None, help='ROS_DOMAIN_ID (random)')
    kinds = {bool: lambda v: v.lower() in ('1', 'true', 'yes', 'on')}
    # one flag per real-time measure, its default the field's, but real-time scheduling on
    # (the path alone on the machine: no recorder to starve)
    defaults = {'sched_priority': 10}
    for q in REALTIME.params:
        p.add_argument(f'--{q.name.replace("_", "-")}', type=kinds.get(q.kind, q.kind),
                       default=defaults.get(q.name, q.default),
                       help=f'{q.description} (default %(default)s)')
    args = p.parse_args()
    domain = args.domain_id if args.domain_id is not None else pick_domain_id()
    rt = RealtimeParams(**{q.name: getattr(args, q.name) for q in REALTIME.params})
    print(json.dumps(run(args.duration_s, args.warmup_s, domain, rt)), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
