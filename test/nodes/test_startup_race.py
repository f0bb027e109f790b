# SPDX-License-Identifier: Apache-2.0
"""No start-up race with other participants on the domain, and no silent stall.

Extra DDS participants (RViz, ``ros2 topic echo``, a recorder of every topic) used to make
accelerated runs hang at the start or lose the first seconds of ``steer_cmd``: "ready" did
not mean the volatile lock-step streams were matched, and the extra subscriber could make
a writer's count look complete. Here participants subscribed to every topic of the table
are on the domain before the run and join during it; every run must give a complete bag.
A trial that stops advancing (a SIGSTOPped monitor) must fail the run within
``stall_timeout_s``, naming the monitor, every node stopped and the bag closed.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from ros_helpers import PARAMS, new_domain_id
from rosgraph_msgs.msg import Clock

from driver_sim.errors import ExperimentError
from driver_sim.experiment.runner import ExperimentRunner
from driver_sim.experiment.session import load_session
from driver_sim.io.trial_data import load_trial

pytestmark = [pytest.mark.ros, pytest.mark.slow]

HERE = Path(__file__).resolve().parent
SPEED = 20.0


def _session(tmp: Path, length_m: float, *, stall_timeout_s: float = 30.0) -> Path:
    path = tmp / 'session.yaml'
    path.write_text(textwrap.dedent(f"""\
        session: race
        steering: virtual
        clock_mode: accelerated
        driver: {PARAMS / 'drivers' / 'typical.yaml'}
        vehicle: {PARAMS / 'vehicle.yaml'}
        warmup_s: 2.0
        stall_timeout_s: {stall_timeout_s}
        road: {{kind: random, length_m: {length_m}, cutoff_cycles_per_m: 0.1}}
        trials:
          - {{track: 1, speed_mps: {SPEED}, width_m: 3.5, road: {{seed: 5}}}}
        """))
    return path


class _Extra:
    """An extra participant in a subprocess (test/nodes/extra_participant.py)."""

    def __init__(self, domain_id: int, log: Path) -> None:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED='1')
        self.log = log
        with log.open('wb') as out:
            self.proc = subprocess.Popen([sys.executable, str(HERE / 'extra_participant.py')],
                                         env=env, stdout=out, stderr=subprocess.STDOUT,
                                         start_new_session=True)

    def wait_up(self, timeout_s: float = 60.0) -> None:
        end = time.monotonic() + timeout_s
        while 'up' not in self.log.read_text(errors='replace'):
            assert self.proc.poll() is None, self.log.read_text(errors='replace')
            assert time.monotonic() < end, 'the extra participant did not come up'
            time.sleep(0.05)

    def stop(self) -> dict[str, int]:
        """SIGINT it; its message counts per topic."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=5)
        lines = self.log.read_text(errors='replace').splitlines()
        return json.loads(lines[-1]) if lines and lines[-1].startswith('{') else {}


class _InProcess:
    """An extra participant in this process, in its own thread and context."""

    def __init__(self, domain_id: int) -> None:
        sys.path.insert(0, str(HERE))
        from extra_participant import subscribe_to_everything

        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node('extra_in_process', context=self.context)
        self.counts = subscribe_to_everything(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self.node)
        while not self._stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=10)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _assert_complete(bag: Path, duration_s: float) -> None:
    """Every tick at 100 Hz with its lateral error; steer_cmd and driver_internals from
    t0 at every driver instant."""
    data = load_trial(bag)
    n_ticks = int(round(duration_s / 0.002))
    vs, le = data.stream('vehicle_state'), data.stream('lateral_error')
    assert vs['tick'].tolist() == list(range(0, n_ticks + 1, 5)), 'vehicle_state incomplete'
    assert le['time_s'].size == vs['tick'].size, 'lateral_error incomplete'
    steer, internals = data.stream('steer_cmd'), data.stream('driver_internals')
    assert steer['time_s'].size == n_ticks // 25, 'steer_cmd incomplete'
    assert steer['time_s'][0] == vs['time_s'][0], 'steer_cmd does not start at t0'
    assert internals['time_s'].size == n_ticks // 25, 'driver_internals incomplete'


#: Runs in `make test` (each ~40 s); DRIVER_SIM_STARTUP_RACE_RUNS=20 repeats the hand check.
RUNS = int(os.environ.get('DRIVER_SIM_STARTUP_RACE_RUNS', '2'))


@pytest.mark.parametrize('run', range(RUNS))
def test_extra_participants_before_and_during_the_run_cannot_race_its_start(tmp_path, run):
    domain = new_domain_id()
    before = _Extra(domain, tmp_path / 'extra_before.log')
    during: list[_Extra] = []
    in_process: list[_InProcess] = []
    before.wait_up()
    delay_s = (0.3, 2.0, 1.0, 5.0, 3.0)[run % 5]     # join at different phases of the start

    def join_during() -> None:
        time.sleep(delay_s)
        during.append(_Extra(domain, tmp_path / 'extra_during.log'))
        in_process.append(_InProcess(domain))

    joiner = threading.Thread(target=join_during, daemon=True)
    joiner.start()
    session = load_session(_session(tmp_path, 200.0))
    try:
        (outcome,) = ExperimentRunner(session, tmp_path / 'out', domain_id=domain).run()
    finally:
        joiner.join(timeout=30)
        seen = before.stop()
        for extra in during:
            extra.stop()
        for extra in in_process:
            extra.close()
    assert seen.get('vehicle_state', 0) > 0, f'the extra participant saw nothing: {seen}'
    _assert_complete(outcome.bag_path, outcome.trial.duration_s)


def test_a_stopped_monitor_fails_the_run_within_the_stall_timeout_naming_it(tmp_path):
    stall_s = 5.0
    domain = new_domain_id()
    session = load_session(_session(tmp_path, 2000.0, stall_timeout_s=stall_s))
    runner = ExperimentRunner(session, tmp_path / 'out', domain_id=domain)
    stopped: list[tuple[int, float]] = []
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    watcher = Node('stall_test_clock', context=context)
    clock: list[float] = []
    watcher.create_subscription(Clock, '/clock', lambda m: clock.append(
        m.clock.sec + m.clock.nanosec * 1e-9), 10)

    def stop_monitor_while_driving() -> None:
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(watcher)
        deadline = time.monotonic() + 180.0
        while time.monotonic() < deadline and not stopped:
            executor.spin_once(timeout_sec=0.05)
            if clock and clock[-1] > 4.0 and runner.processes is not None:  # 3 s driven
                for n in runner.processes.nodes:
                    if n.name == 'lateral_error_monitor' and n.popen.poll() is None:
                        os.kill(n.popen.pid, signal.SIGSTOP)
                        stopped.append((n.popen.pid, time.monotonic()))

    t = threading.Thread(target=stop_monitor_while_driving, daemon=True)
    t.start()
    try:
        with pytest.raises(ExperimentError) as err:
            runner.run()
        failed_at = time.monotonic()
    finally:
        t.join(timeout=10)
        for pid, _ in stopped:          # ours: never leave it stopped or running
            for sig in (signal.SIGCONT, signal.SIGKILL):
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, sig)
        watcher.destroy_node()
        rclpy.try_shutdown(context=context)
    assert stopped, 'the trial ended before the monitor could be stopped'
    text = str(err.value)
    assert 'stalled' in text and 'node(s) not answering: lateral_error_monitor' in text, text
    # detected after stall_timeout_s (+ 1 s diagnostics period), nodes stopped in a few s
    assert failed_at - stopped[0][1] < stall_s + 15.0, text
    assert runner.processes is not None
    assert all(n.popen.poll() is not None for n in runner.processes.nodes), 'orphans left'
    (bag,) = (tmp_path / 'out' / 'race').glob('trial_00_track_01*')
    assert bag.name == 'trial_00_track_01.partial'    # a failed trial: kept aside for salvage
    data = load_trial(bag / 'trial_00_track_01')   # closed: it reads, with the driven states
    assert data.stream('vehicle_state')['time_s'].size > 100
