# SPDX-License-Identifier: Apache-2.0
"""Virtual LQR driver: any of G_I...G_VIII, steering exactly as a human's wheel would.

Topics (relative): sub ``road``, ``trial`` (latched), ``vehicle_state_sampled`` (the states
at driver instants); pub ``steer_cmd`` (SteerCommand, source VIRTUAL, stamped with the state
it answers), ``driver_internals`` (preview offsets used, noise sample, LQR output),
``pedals`` (free-speed trials with ``speed_choice.enabled``, stamped likewise), ``step_ack``
(ready per trial), ``/diagnostics`` (also the driver as built, key by key of
params/drivers/*.yaml). Parameters: those of `driver_sim.io.param_schema` ``DRIVER``
(``model``, ``q_y``, ``q_theta`` required), ``VEHICLE`` and ``SPEED_CHOICE``
(``speed_choice.*``), and ``clock_mode``. It sees only what a human sees: the road and the
vehicle's motion; it computes its preview itself (section 3.4.2). In a free-speed trial
(speed 0) with speed choice it also drives the pedals and designs its steering for the
speed it is doing (`core.speed_control.FreeSpeedDriver`). Each state is one call of
`core.driver_step.DriverStepper.step` (the same step as the offline simulations).
"""

from __future__ import annotations

import numpy as np
from rclpy.node import Node

from driver_sim.core.driver_step import DriverStepper
from driver_sim.core.path_error_speed import PathErrorExperience
from driver_sim.core.speed_control import FreeSpeedDriver
from driver_sim.io.param_schema import DRIVER, DriverSetup
from driver_sim.io.params_file import driver_mapping
from driver_sim.nodes import convert
from driver_sim.nodes.common import (
    Diagnostics,
    RunFilter,
    declare_clock_mode,
    declare_group,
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


class VirtualDriverNode(Node):
    """Wire sampled vehicle states through a DriverStepper."""

    def __init__(self) -> None:
        super().__init__('virtual_driver')
        # params/drivers/*.yaml, through the loader `driver-sim simulate --driver` uses
        setup: DriverSetup = declare_group(self, DRIVER)
        self._params, self._seed = setup.params, setup.seed
        self._design_speed = setup.design_speed_mps
        self._driver_values = driver_mapping(setup.params, seed=setup.seed,
                                             design_speed_mps=setup.design_speed_mps)
        self._vehicle = declare_vehicle(self)
        self._speed_choice = declare_speed_choice(self)
        self._mode = declare_clock_mode(self)
        self._run = RunFilter(self)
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
        self._driver: DriverStepper | None = None   # one per trial: hint, delay, noise
        self._experience: PathErrorExperience | None = None
        self._speed = 0.0
        self._counts = {'samples': 0, 'saturated': 0}
        Diagnostics(self, 'virtual_driver', lambda: (
            0, f'{self._params.driver.model} at {self._speed:g} m/s',
            {**self._counts, **self._driver_values}), run=self._run)

    def _on_trial(self, msg: TrialEvent) -> None:
        info = convert.trial_from_msg(msg)
        if not self._run.accepts(info):
            return
        if info.event == 'start' and self._trial.on_start(info):
            self._ready()

    def _on_road(self, msg: Road) -> None:
        self._road = convert.road_from_msg(msg)
        self._driver = None   # built at the first state: the speed is known then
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
        ack = convert.ack(node_name=self.get_name(), trial_index=self._trial.index, tick=0,
                          status='ready', t_s=0.0)
        self._matching.when_matched(lambda: self._ack.publish(ack))

    def _build(self, speed: float) -> DriverStepper:
        free = self._speed_choice is not None and self._trial_speed <= 0.0
        stepper = DriverStepper(   # one noise stream per trial, reproducible from the seed
            self._params, self._road, vehicle=self._vehicle, speed_mps=None if free else speed,
            speed_choice=self._speed_choice if free else None,
            rng=np.random.default_rng([self._seed, self._trial.index]),
            experience=self._experience)   # a path-error driver learns across trials
        self._speed = speed
        model = self._params.driver.model
        if isinstance(stepper.driver, FreeSpeedDriver):
            self.get_logger().info(f'{model} choosing its speed, at most '
                                   f'{stepper.driver.stable_speed_mps:g} m/s (steering stability)')
            if stepper.driver.chooser is not None:
                self._experience = stepper.driver.chooser.experience
                self.get_logger().info(f'path-error speed choice, experience of '
                                       f'{self._experience.curves} curves')
        else:
            self.get_logger().info(f'{model} designed for {speed:g} m/s')
        return stepper

    def _on_state(self, msg: VehicleState) -> None:
        if self._road is None or msg.trial_index != self._trial.index or msg.trial_done:
            return
        if self._driver is None:
            self._driver = self._build(self._design_speed or self._trial_speed or msg.speed_mps)
        out = self._driver.step(convert.seconds(msg.header.stamp),
                                convert.vehicle_state_array(msg))
        self._speed = out.design_speed_mps
        if out.pedals is not None:   # pedals first: in lock-step the vehicle waits for both
            self._pub_pedals.publish(convert.pedals(*out.pedals, stamp_msg=msg.header.stamp))
        self._pub.publish(convert.steer_command(out.steer_wheel_angle_rad,
                                                out.steer_wheel_rate_radps,
                                                source=SteerCommand.SOURCE_VIRTUAL,
                                                stamp_msg=msg.header.stamp))
        self._pub_int.publish(convert.driver_internals(out, stamp_msg=msg.header.stamp,
                                                       model=self._params.driver.model))
        self._counts['samples'] += 1
        self._counts['saturated'] += out.saturated


def main(args: list[str] | None = None) -> None:
    """``ros2 run driver_sim virtual_driver``."""
    run_node(VirtualDriverNode, 'virtual_driver', args)
