# SPDX-License-Identifier: Apache-2.0
"""A run takes only its own trial events (run id), and a failed run leaves nothing that
blocks the same run again (issue 10, points 2 and 7)."""

from __future__ import annotations

import dataclasses
import os
import signal
import textwrap
import threading
import time
from pathlib import Path

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from ros_helpers import PARAMS, new_domain_id
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock

from driver_sim.errors import ExperimentError
from driver_sim.experiment.runner import ExperimentRunner
from driver_sim.experiment.session import load_session
from driver_sim.io.bag import read_bag_metadata, typestore
from driver_sim.io.bag_paths import find_bags
from driver_sim.io.trial_data import load_trial
from driver_sim.nodes import convert
from driver_sim.nodes.common import LATCHED_QOS
from driver_sim.trial_info import TrialInfo
from driver_sim_msgs.msg import TrialEvent

pytestmark = [pytest.mark.ros, pytest.mark.slow]

SPEED = 20.0


def _session(tmp: Path, length_m: float) -> Path:
    path = tmp / 'session.yaml'
    path.write_text(textwrap.dedent(f"""\
        session: iso
        steering: virtual
        clock_mode: accelerated
        driver: {PARAMS / 'drivers' / 'typical.yaml'}
        vehicle: {PARAMS / 'vehicle.yaml'}
        warmup_s: 2.0
        road: {{kind: random, length_m: {length_m}, cutoff_cycles_per_m: 0.1}}
        trials:
          - {{track: 1, speed_mps: {SPEED}, width_m: 3.5, road: {{seed: 5}}}}
        """))
    return path


class _Intruder:
    """A participant of the run's domain, in its own thread: watches /clock and
    /diagnostics, and calls `act` once the simulated time passes `at_s`."""

    def __init__(self, domain_id: int, at_s: float, act) -> None:  # noqa: ANN001
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node('intruder', context=self.context)
        self.clock: list[float] = []
        self.diagnostics: dict[str, int] = {}
        self.node.create_subscription(Clock, '/clock', lambda m: self.clock.append(
            m.clock.sec + m.clock.nanosec * 1e-9), 10)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 50)
        self.pub = self.node.create_publisher(TrialEvent, 'trial', LATCHED_QOS)
        self.acted: list[float] = []
        self._at, self._act = at_s, act
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            for kv in s.values:
                if kv.key == 'foreign_trial_events':
                    self.diagnostics[s.name] = max(self.diagnostics.get(s.name, 0),
                                                   int(kv.value))

    def _spin(self) -> None:
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self.node)
        while not self._stop.is_set():
            executor.spin_once(timeout_sec=0.05)
            if not self.acted and self.clock and self.clock[-1] > self._at:
                self._act(self)
                self.acted.append(time.monotonic())

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=10)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _trial_events(bag: Path) -> list[TrialInfo]:
    store = typestore()
    out = []
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        reader.typestore = store
        conns = [c for c in reader.connections if c.topic == '/trial']
        for conn, _, raw in reader.messages(connections=conns):
            msg = store.deserialize_cdr(raw, conn.msgtype)
            out.append(TrialInfo.from_json(msg.metadata_json))
    return out


def test_a_foreign_trial_event_during_a_run_is_ignored_and_the_bag_is_clean(tmp_path):
    domain = new_domain_id()
    session = load_session(_session(tmp_path, 250.0))
    runner = ExperimentRunner(session, tmp_path / 'out', domain_id=domain)
    info = runner.trial_info(session.trials[0], 1.0)
    foreign = dataclasses.replace(info, run_id='f' * 32, speed_mps=35.0,
                                  road={**(info.road or {}), 'seed': 99})

    def publish_foreign(intruder: _Intruder) -> None:
        # another run's start (another road, another speed), then its end
        intruder.pub.publish(convert.trial_event(foreign, event='start'))
        intruder.pub.publish(convert.trial_event(foreign, event='end'))

    intruder = _Intruder(domain, 3.0, publish_foreign)
    try:
        (outcome,) = runner.run()
    finally:
        intruder.close()
    assert intruder.acted, 'the run ended before the foreign event was published'
    assert len(runner.run_id) == 32 and runner.run_id != foreign.run_id
    data = load_trial(outcome.bag_path)
    n_ticks = int(round(outcome.trial.duration_s / 0.002))
    vs = data.stream('vehicle_state')
    assert vs['tick'].tolist() == list(range(0, n_ticks + 1, 5)), 'vehicle_state incomplete'
    assert (vs['speed_mps'] == SPEED).all()
    events = _trial_events(outcome.bag_path)
    assert [e.event for e in events] == ['start', 'end']
    assert {e.run_id for e in events} == {runner.run_id}
    meta = read_bag_metadata(outcome.bag_path).trial
    assert meta is not None and meta.run_id == runner.run_id      # recorded in the bag
    logs = runner.run_dir / 'logs'
    for node in ('recorder', 'vehicle_dynamics', 'virtual_driver', 'road_server'):
        assert f"from run '{foreign.run_id}'" in (logs / f'{node}.log').read_text(), node
    assert intruder.diagnostics.get('recorder', 0) >= 1, intruder.diagnostics


def test_a_run_that_fails_midway_leaves_its_data_aside_and_runs_again(tmp_path):
    session_file = _session(tmp_path, 250.0)
    out = tmp_path / 'out'
    domain = new_domain_id()
    runner = ExperimentRunner(load_session(session_file), out, domain_id=domain)

    def crash_the_monitor(_: _Intruder) -> None:
        assert runner.processes is not None
        (monitor,) = [n for n in runner.processes.nodes if n.name == 'lateral_error_monitor']
        os.kill(monitor.popen.pid, signal.SIGKILL)

    intruder = _Intruder(domain, 3.0, crash_the_monitor)
    try:
        with pytest.raises(ExperimentError, match='lateral_error_monitor exited'):
            runner.run()
    finally:
        intruder.close()
    session_dir = out / 'iso'
    (left,) = [p for p in session_dir.iterdir() if p.name.startswith('trial_00_track_01')]
    assert left.name == 'trial_00_track_01.partial'     # no finished-looking bag
    kept = load_trial(left / 'trial_00_track_01')       # the data is kept, closed
    assert kept.stream('vehicle_state')['time_s'].size > 100

    # the same command again: succeeds, the bag takes the name, the failed data stays
    (outcome,) = ExperimentRunner(load_session(session_file), out,
                                  domain_id=new_domain_id()).run()
    assert outcome.bag_path == session_dir / 'trial_00_track_01'
    assert (left / 'trial_00_track_01' / 'metadata.yaml').is_file()
    assert find_bags([out]).bags == [outcome.bag_path]
