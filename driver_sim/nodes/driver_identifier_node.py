# SPDX-License-Identifier: Apache-2.0
"""Online driver identifier: fits the driver at the wheel while the trial runs (issue 13).

Topics (relative): sub ``trial``, ``road`` (latched), ``vehicle_state``, ``steer_cmd``; pub
``driver_estimate`` (DriverEstimate: every ``update_period_s`` of trial time after the
warm-up and a final fit over the whole trial), ``step_ack`` (ready per trial; accelerated:
every ``ack_every_ticks`` states received, so the lock-step never outruns what it has
buffered), ``/diagnostics`` (updates, merged, waiting, last compute time). Parameters:
`driver_sim.io.node_schema.DRIVER_IDENTIFIER` (the fields of
`driver_sim.online.identifier.OnlineSpec`) and ``clock_mode``.

The node only buffers and publishes: `OnlineIdentifier` decides what to fit, and the fits
run in a worker process of their own (one, niced in real time), so neither this node's
callbacks nor the vehicle's loop wait for a fit.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from rclpy.clock import Clock as WallClock
from rclpy.node import Node

from driver_sim.io.node_schema import DRIVER_IDENTIFIER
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
from driver_sim.online.identifier import OnlineIdentifier, OnlineSpec, run_update, worker_init
from driver_sim.sim.trial_readiness import TrialReadiness
from driver_sim_msgs.msg import Road, SteerCommand, TrialEvent, VehicleState

#: How often finished fits are collected [s, wall time].
_POLL_S = 0.05


class DriverIdentifierNode(Node):
    """Wire the trial's messages into an OnlineIdentifier; publish its estimates."""

    def __init__(self) -> None:
        super().__init__('driver_identifier')
        p = {name: declare_param(self, param) for name, param in DRIVER_IDENTIFIER.items()}
        self._spec = OnlineSpec.from_mapping(
            {k: v for k, v in p.items() if k != 'ack_every_ticks'},
            where='driver_identifier parameters')
        self._ack_every = p['ack_every_ticks']
        self._mode = mode = declare_clock_mode(self)   # before the pool (its niceness)
        self._run = RunFilter(self)
        self._pool = self._new_pool()
        self._ident = OnlineIdentifier(self._spec, self._submit, realtime=mode == 'realtime')
        self._pub = publisher(self, 'driver_estimate', mode)
        self._ack = publisher(self, 'step_ack', mode)
        subscription(self, 'trial', self._on_trial, mode)
        subscription(self, 'road', self._on_road, mode)
        subscription(self, 'vehicle_state', self._on_state, mode)
        subscription(self, 'steer_cmd', self._on_steer, mode)
        self._matching = StreamMatching(self)
        self._trial = TrialReadiness()
        self._published = 0
        self.create_timer(_POLL_S, self._poll, clock=WallClock())
        Diagnostics(self, 'driver_identifier', self._status, run=self._run)
        self.get_logger().info(f'identifying {", ".join(self._spec.models)} every '
                               f'{self._spec.update_period_s:g} s of trial time')

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        """One worker process (spawned: no rclpy state in it), niced in real time."""
        return cf.ProcessPoolExecutor(
            max_workers=1, mp_context=multiprocessing.get_context('spawn'),
            initializer=worker_init, initargs=(10 if self._mode == 'realtime' else 0,))

    def _submit(self, request: Any) -> Any:
        try:
            return self._pool.submit(run_update, request)
        except BrokenProcessPool:      # a fit killed the worker: a new one
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = self._new_pool()
            return self._pool.submit(run_update, request)

    def _status(self) -> tuple[int, str, dict[str, Any]]:
        st = self._ident.status()
        level = 1 if st['merged'] else 0        # real time: fits slower than the period
        text = (f'trial {st["trial"]}: {st["updates"]} fits, {st["waiting"]} waiting'
                + (f', {st["merged"]} updates merged (a fit took longer than '
                   f'update_period_s)' if st['merged'] else ''))
        return level, text, {**st, 'published': self._published}

    def _on_trial(self, msg: TrialEvent) -> None:
        info = convert.trial_from_msg(msg)
        if not self._run.accepts(info):
            return
        if info.event == 'start':
            self._ident.start_trial(info)
            if self._trial.on_start(info):
                self._ready()
        elif info.event == 'end' and info.outcome != 'aborted':
            self._ident.end_trial()    # if the vehicle's last state was lost (real time)

    def _on_road(self, msg: Road) -> None:
        self._ident.on_road(msg.trial_index, convert.road_from_msg(msg))
        if self._trial.on_road(msg.trial_index):
            self._ready()

    def _ready(self) -> None:
        ack = convert.ack(node_name=self.get_name(), trial_index=self._trial.index, tick=0,
                          status='ready', t_s=0.0)
        self._matching.when_matched(lambda: self._ack.publish(ack))

    def _on_state(self, msg: VehicleState) -> None:
        t = convert.seconds(msg.header.stamp)
        self._ident.add('vehicle_state', t, msg, trial_index=msg.trial_index)
        if self._mode == 'accelerated' and (msg.tick % self._ack_every == 0 or msg.trial_done):
            self._ack.publish(convert.ack(node_name=self.get_name(), trial_index=msg.trial_index,
                                          tick=msg.tick, status='step', t_s=t))

    def _on_steer(self, msg: SteerCommand) -> None:
        self._ident.add('steer_cmd', convert.seconds(msg.header.stamp), msg)

    def _poll(self) -> None:
        for est in self._ident.poll():
            self._pub.publish(convert.driver_estimate(est))
            self._published += 1
            values = ', '.join(f'{n} {v:.4g}' for n, v in est.parameters.items()) \
                if est.ok else 'no values'
            self.get_logger().info(
                f'trial {est.trial_index} {est.model} '
                f'{"final" if est.final else f"update {est.update}"}: {values}'
                + (f' [{", ".join(est.flags)}]' if est.flags else '')
                + f' ({est.compute_s:.2f} s)')

    def close(self) -> None:
        """SIGINT/SIGTERM: stop the worker (a running fit is abandoned)."""
        self._pool.shutdown(wait=False, cancel_futures=True)


def main(args: list[str] | None = None) -> None:
    """``ros2 run driver_sim driver_identifier``."""
    run_node(DriverIdentifierNode, 'driver_identifier', args)
