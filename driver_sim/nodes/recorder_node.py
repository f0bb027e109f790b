# SPDX-License-Identifier: Apache-2.0
"""Recorder: every graph topic into one rosbag2 per trial (MCAP by default), via rosbags.

Topics (relative): sub every ``recorded`` topic of `driver_sim.topics` as raw CDR, with the
table's QoS (latched ones transient local), ``trial``; pub ``step_ack`` (ready when a bag is
open, steps in accelerated mode, closed when a bag is finished), ``/diagnostics`` (with
``messages_<topic>``: what it has recorded of each topic since it started). Messages
are logged at their header stamp, so an accelerated run with the same seed gives the same
bag. The bag is flushed every ``flush_period_s`` (wall time): a SIGKILL loses at most that
much; SIGINT/SIGTERM close it cleanly. A bag is written as ``<name>.partial/<name>`` and
takes its name when its trial ends (standalone: when SIGINT/SIGTERM end the recording); a
trial that does not end (a crash, a write error, an interrupted run) leaves it there for
``driver-sim bag salvage``, so the same run again finds the name free. Trial events of
another run (``run_id``) are ignored and counted (``foreign_trial_events``). With online
identification (``await_final_estimates`` > 0) a trial's end closes its bag only once that
many final ``driver_estimate`` s of the trial are written, or ``final_estimate_timeout_s``
later (they come on another topic than the end event: DDS does not order the two).
"""

from __future__ import annotations

import time

from rclpy.clock import Clock as WallClock
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message

from driver_sim.errors import ConfigError
from driver_sim.io.bag import STORAGES, TOPIC_TYPES
from driver_sim.io.node_schema import RECORDER
from driver_sim.nodes import convert
from driver_sim.nodes.common import (
    Diagnostics,
    RunFilter,
    declare_clock_mode,
    declare_param,
    publisher,
    run_node,
    subscription,
)
from driver_sim.nodes.matching import StreamMatching
from driver_sim.sim.trial_recorder import TrialRecorder
from driver_sim.trial_info import TrialInfo
from driver_sim_msgs.msg import DriverEstimate, TrialEvent


class RecorderNode(Node):
    """Wire raw subscriptions into a TrialRecorder."""

    def __init__(self) -> None:
        super().__init__('recorder')
        p = {name: declare_param(self, param) for name, param in RECORDER.items()}
        out_dir, storage, flush, topics = p['out_dir'], p['storage'], p['flush_period_s'], \
            p['topics']
        if storage not in STORAGES:
            raise ConfigError(f'storage must be one of {list(STORAGES)}, got {storage!r}')
        self._mode = declare_clock_mode(self)
        self._run = RunFilter(self)
        self._ack_every, self._step_s = p['ack_every_ticks'], 1.0 / p['rate_hz']
        auto = self._auto = p['auto_trial']
        self._failed = False      # a write failed: the open bag is left as .partial
        self._await_finals = p['await_final_estimates']
        self._final_wait_s = p['final_estimate_timeout_s']
        self._finals: set[tuple[int, str]] = set()      # (trial, model) written
        self._closing: tuple[TrialInfo, bytes, float] | None = None   # end event waiting
        names = [t.strip() for t in topics.split(',') if t.strip()]
        unknown = [t for t in names if t not in TOPIC_TYPES]
        if unknown:
            raise ConfigError(f'unknown topic(s) {unknown}; known: {", ".join(TOPIC_TYPES)}')
        self._rec = TrialRecorder(out_dir, {t: TOPIC_TYPES[t] for t in names}, storage=storage,
                                  clock_mode=self._mode, compression=p['compression'])
        self._ack = publisher(self, 'step_ack', self._mode)
        for t in names:
            if t != 'trial':
                subscription(self, t, self._writer(t), self._mode, raw=True)
        subscription(self, 'trial', self._on_trial, self._mode)
        self._matching = StreamMatching(self)
        self._t0_ns, self._acked = 0, -1
        self._counts = {'messages': 0, 'bags': 0, 'flushes': 0}
        self._per_topic = dict.fromkeys(names, 0)      # since the start, every bag
        self.create_timer(flush, self._flush, clock=WallClock())
        Diagnostics(self, 'recorder', lambda: (
            0, str(self._rec.bag.path if self._rec.bag else 'idle'),
            {**self._counts,
             **{f'messages_{t.lstrip("/")}': n for t, n in self._per_topic.items() if n}}),
            run=self._run)
        if auto:
            self._open(TrialInfo(session='standalone', trial_index=0,
                                 started_wall=time.strftime('%Y%m%dT%H%M%S')))

    def _open(self, trial: TrialInfo) -> None:
        path = self._rec.open(trial)
        self._counts['bags'] += 1
        self._t0_ns = int(round(trial.start_time_s * 1e9))
        self._acked = -1
        self.get_logger().info(f'recording trial {trial.trial_index} to {path}')
        index = trial.trial_index     # ready once every recorded stream is matched
        self._matching.when_matched(lambda: self._send('ready', index, 0))

    def _send(self, status: str, trial: int, tick: int) -> None:
        self._ack.publish(convert.ack(node_name=self.get_name(), trial_index=int(trial),
                                      tick=tick, status=status, t_s=0.0))

    def _on_trial(self, msg: TrialEvent) -> None:
        info = convert.trial_from_msg(msg)
        if not self._run.accepts(info):
            return
        if info.event == 'start':
            self._open(info)
            self._rec.write('trial', serialize_message(msg))
        elif info.event == 'end' and self._rec.bag is not None:
            self._closing = (info, serialize_message(msg), time.monotonic())
            self._close_when_estimated()

    def _close_when_estimated(self) -> None:
        """Close the ended trial's bag once its final driver estimates are in it (online
        identification: driver_identifier fits the whole trial when the vehicle's last
        state or the end event arrives), or after ``final_estimate_timeout_s``."""
        if self._closing is None:
            return
        info, raw, since = self._closing
        have = sum(t == info.trial_index for t, _ in self._finals)
        waited = time.monotonic() - since
        if have < self._await_finals and info.outcome != 'aborted' \
                and waited < self._final_wait_s:
            return
        if have < self._await_finals and info.outcome != 'aborted':
            self.get_logger().warning(
                f'closing trial {info.trial_index} with {have} of {self._await_finals} final '
                f'driver estimates after {waited:.1f} s')
        self._closing = None
        self._rec.write('trial', raw)
        path = self._rec.close(info)
        self.get_logger().info(f'closed {path}' + (f' (trial {info.outcome})'
                                                    if info.outcome else ''))
        self._send('closed', info.trial_index, 0)

    def _writer(self, topic: str):  # noqa: ANN202
        def write(raw: bytes) -> None:
            try:
                self._rec.write(topic, raw)
            except OSError:     # a full disk: the node fails, its bag stays <name>.partial
                self._failed = True
                raise
            self._counts['messages'] += 1
            self._per_topic[topic] += 1
            if topic == 'driver_estimate':
                est = deserialize_message(raw, DriverEstimate)
                if est.final:
                    self._finals.add((int(est.trial_index), est.model))
                    self._close_when_estimated()
            if self._mode == 'accelerated' and topic in ('vehicle_state', 'lateral_error'):
                self._maybe_ack()
        return write

    def _maybe_ack(self) -> None:
        """Acknowledge the ticks both 500 Hz streams have reached."""
        last = self._rec.last_ns
        if 'vehicle_state' not in last or 'lateral_error' not in last:
            return
        tick = int(round((min(last['vehicle_state'], last['lateral_error']) - self._t0_ns)
                         * 1e-9 / self._step_s))
        if tick >= self._acked + self._ack_every:
            self._acked = tick - tick % self._ack_every
            self._send('step', self._rec.trial.trial_index, self._acked)

    def _flush(self) -> None:
        self._close_when_estimated()      # the wait for final estimates times out here
        try:
            self._rec.flush()
        except OSError:     # a full disk: as a failed write
            self._failed = True
            raise
        self._counts['flushes'] += 1

    def close(self) -> None:
        """SIGINT/SIGTERM: finish the open bag."""
        # A bag still open is a trial that did not end (the runner ends each one) unless
        # it is a standalone recording, which SIGINT ends: only that one takes its name.
        failed = self._failed or (not self._auto and self._rec.bag is not None)
        path = self._rec.close(failed=failed)
        if path is not None:
            print(f'[recorder] closed {path}' + (' (unfinished: left for salvage)'
                                                 if failed else ''), flush=True)



def main(args: list[str] | None = None) -> None:
    """``ros2 run driver_sim recorder``."""
    run_node(RecorderNode, 'recorder', args)
