# SPDX-License-Identifier: Apache-2.0
"""Virtual LQR driver: any of G_I...G_VIII, steering exactly as a human's wheel would.

Topics (relative): sub ``road``, ``trial`` (latched), ``vehicle_state_sampled`` (the states
at driver instants); pub ``steer_cmd`` (SteerCommand, source VIRTUAL, stamped with the state
it answers), ``driver_internals`` (preview offsets used, noise sample, LQR output),
``pedals`` (free-speed trials with ``speed_choice.enabled``, stamped likewise), ``step_ack``
(ready per trial), ``/diagnostics``. It sees only what a human sees: the road and the
vehicle's motion; it computes its preview itself (section 3.4.2). In a free-speed trial
(speed 0) with speed choice it also drives the pedals and designs its steering for the
speed it is doing (`core.speed_control.FreeSpeedDriver`).
"""

from __future__ import annotations

import numpy as np
from rclpy.node import Node

from driver_sim.core.lqr_driver import LqrPreviewDriver
from driver_sim.core.preview import preview_offsets
from driver_sim.core.speed_control import FreeSpeedDriver
from driver_sim.io.params_file import DRIVER_KEYS, virtual_driver_from_mapping
from driver_sim.nodes import convert
from driver_sim.nodes.common import (
    Diagnostics,
    declare,
    declare_clock_mode,
    declare_speed_choice,
    declare_vehicle,
    publisher,
    run_node,
    subscription,
)
from driver_sim.nodes.matching import StreamMatching
from driver_sim.sim.trial_readiness import TrialReadiness
from driver_sim_msgs.msg import (
    Road,
    SteerCommand,
    TrialEvent,
    VehicleState,
)

_DEFAULTS = {'model': 'G_I', 'q_y': 0.14, 'q_theta': 19.4, 'preview_time_s': 4.0,
             'sample_period_s': 0.05, 'delay_states': 4, 'nms_freq_hz': 1.0,
             'nms_damping': -1.0, 'lead_freq_hz': 9.0, 'lead_damping': 0.707,
             'steer_weight': 1.0, 'loop_delay_s': 0.2, 'noise_rms_rad': 0.0,
             'noise_colour': 'M', 'noise_entry': '', 'max_steer_rad': 3.0 * np.pi, 'seed': 0,
             'design_speed_mps': 0.0}


class VirtualDriverNode(Node):
    """Wire sampled vehicle states through an LqrPreviewDriver."""

    def __init__(self) -> None:
        super().__init__('virtual_driver')
        raw = {k: declare(self, k, _DEFAULTS[k], f'{k} (params/drivers/*.yaml)')
               for k in DRIVER_KEYS}
        if raw['nms_damping'] < 0.0:   # -1: the model's default damping
            del raw['nms_damping']
        self._params, extra = virtual_driver_from_mapping(raw, source='virtual_driver params')
        self._seed, self._design_speed = extra['seed'], extra['design_speed_mps']
        self._vehicle = declare_vehicle(self)
        self._speed_choice = declare_speed_choice(self)
        self._mode = declare_clock_mode(self)
        mode = self._mode
        self._pub = publisher(self, 'steer_cmd', mode)
        self._pub_pedals = publisher(self, 'pedals', mode)
        self._pub_int = publisher(self, 'driver_internals', mode)
        self._ack = publisher(self, 'step_ack', mode)
        subscription(self, 'road', self._on_road, mode)
        subscription(self, 'trial', self._on_trial, mode)
        subscription(self, 'vehicle_state_sampled', self._on_state, mode)
        self._matching = StreamMatching(self)
        self._road, self._trial = None, TrialReadiness()
        self._driver: LqrPreviewDriver | FreeSpeedDriver | None = None
        self._speed = 0.0
        self._s_hint: float | None = None
        self._last_steer = 0.0
        self._counts = {'samples': 0, 'saturated': 0}
        Diagnostics(self, 'virtual_driver', lambda: (
            0, f'{self._params.driver.model} at {self._speed:g} m/s', dict(self._counts)))

    def _on_trial(self, msg: TrialEvent) -> None:
        info = convert.trial_from_msg(msg)
        if info.event == 'start' and self._trial.on_start(info):
            self._ready()

    def _on_road(self, msg: Road) -> None:
        self._road = convert.road_from_msg(msg)
        self._driver = None   # built at the first state: the speed is known then
        self._s_hint = None
        if self._trial.on_road(msg.trial_index):
            self._ready()

    @property
    def _trial_speed(self) -> float:
        """The trial's speed (0: free speed); 0 also standalone, with no start event."""
        info = self._trial.info(self._trial.index)
        return info.speed_mps if info is not None else 0.0

    def _ready(self) -> None:
        """Road and start event in: design now if the trial is free-speed, then tell the
        vehicle it may start (once the lock-step streams are matched)."""
        if self._speed_choice is not None and self._trial_speed <= 0.0:
            self._driver = self._build(0.0)       # free speed: design every band now
            self._last_steer = 0.0
        ack = convert.ack(node_name=self.get_name(), trial_index=self._trial.index, tick=0,
                          status='ready', t_s=0.0)
        self._matching.when_matched(lambda: self._ack.publish(ack))

    def _build(self, speed: float) -> LqrPreviewDriver | FreeSpeedDriver:
        # one noise stream per trial, reproducible from the seed
        rng = np.random.default_rng([self._seed, self._trial.index])
        self._speed = speed
        if self._speed_choice is not None and self._trial_speed <= 0.0:
            drv = FreeSpeedDriver(self._params, self._speed_choice, self._road,
                                  self._vehicle, rng=rng)
            self.get_logger().info(f'{self._params.driver.model} choosing its speed, at most '
                                   f'{drv.stable_speed_mps:g} m/s (steering stability)')
            return drv
        self.get_logger().info(f'{self._params.driver.model} designed for {speed:g} m/s')
        return LqrPreviewDriver(self._params, speed, self._vehicle, rng=rng)

    def _on_state(self, msg: VehicleState) -> None:
        if self._road is None or msg.trial_index != self._trial.index or msg.trial_done:
            return
        if self._driver is None:
            speed = self._design_speed or self._trial_speed or msg.speed_mps
            self._driver = self._build(speed)
            self._last_steer = 0.0
        free = isinstance(self._driver, FreeSpeedDriver)
        if free:
            self._speed = self._driver.schedule(msg.speed_mps)
        period = self._params.driver.sample_period_s
        pv = preview_offsets(self._road, msg.x_m, msg.y_m, msg.yaw_rad, speed_mps=self._speed,
                             sample_period_s=period,
                             preview_points=self._params.driver.preview_points,
                             s_hint_m=self._s_hint)
        self._s_hint = pv.s_p0_m + msg.speed_mps * period
        step = self._driver.steer(msg.lateral_velocity_mps, msg.yaw_rate_radps, pv.offsets_m)
        if free:   # pedals first: in lock-step the vehicle waits for both
            throttle, brake = self._driver.pedals(msg.speed_mps, pv.s_p0_m)
            self._pub_pedals.publish(convert.pedals(throttle, brake, stamp_msg=msg.header.stamp))
        rate = (step.steer_wheel_angle_rad - self._last_steer) / period
        self._last_steer = step.steer_wheel_angle_rad
        self._pub.publish(convert.steer_command(step.steer_wheel_angle_rad, rate,
                                                source=SteerCommand.SOURCE_VIRTUAL,
                                                stamp_msg=msg.header.stamp))
        self._pub_int.publish(convert.driver_internals(
            step, stamp_msg=msg.header.stamp, model=self._params.driver.model,
            speed_mps=self._speed, spacing_m=self._speed * period, s_p0_m=pv.s_p0_m,
            offsets_m=pv.offsets_m))
        self._counts['samples'] += 1
        self._counts['saturated'] += step.saturated


def main(args: list[str] | None = None) -> None:
    """``ros2 run driver_sim virtual_driver``."""
    run_node(VirtualDriverNode, 'virtual_driver', args)
