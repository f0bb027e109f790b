# SPDX-License-Identifier: Apache-2.0
"""The topic table: every topic of the graph, its message type, QoS class and rate. No ROS.

Nodes create their publishers and subscriptions from it (`nodes.common.publisher`,
`nodes.common.subscription`, which turn the QoS class into a QoSProfile for the clock
mode), the recorder records the topics marked ``recorded`` with the same QoS, and the bag
reader knows their types (`io.bag.TOPIC_TYPES`). Names are relative to the namespace
unless they start with ``/``.

QoS classes (profiles in `nodes.common`):

``stream``
    20-500 Hz data: sensor-data semantics (best effort, depth 200) in real time, reliable
    (depth 2000) in accelerated lock-step, where nothing may be dropped.
``latched``
    Road geometry and trial events: reliable, transient local, depth 1 (late joiners get
    the last one).
``ack``
    Lock-step acknowledgements: reliable, transient local, depth 100.
``default``
    rclpy's default (reliable, volatile, depth 10): low-rate and visualisation topics.
"""

from __future__ import annotations

from dataclasses import dataclass

from driver_sim.errors import ConfigError

__all__ = ['QOS_CLASSES', 'RECORDED_TOPICS', 'TOPICS', 'Topic', 'topic']

QOS_CLASSES = ('stream', 'latched', 'ack', 'default')


@dataclass(frozen=True, slots=True)
class Topic:
    """One topic of the graph.

    Attributes
    ----------
    name : str
        Topic name (relative unless it starts with ``/``).
    type : str
        Message type, ``package/msg/Name``.
    qos : str
        QoS class, one of `QOS_CLASSES`.
    rate : str
        When it is published (for people: docs and ``--help``).
    recorded : bool
        The recorder writes it into each trial's bag.
    """

    name: str
    type: str
    qos: str
    rate: str
    recorded: bool = True

    def __post_init__(self) -> None:
        if self.qos not in QOS_CLASSES:
            raise ConfigError(f'topic {self.name!r}: QoS class must be one of '
                              f'{", ".join(QOS_CLASSES)}, got {self.qos!r}')


_MSGS = 'driver_sim_msgs/msg/'

#: Every topic, by name. The recorded ones come first, in the order the bags list them.
TOPICS: dict[str, Topic] = {t.name: t for t in (
    Topic('trial', _MSGS + 'TrialEvent', 'latched',
          'start and end of each trial (experiment runner)'),
    Topic('road', _MSGS + 'Road', 'latched', 'once per trial (road_server)'),
    Topic('vehicle_state', _MSGS + 'VehicleState', 'stream',
          '500 Hz real time; state_rate_hz and every driver instant accelerated'),
    Topic('steer_cmd', _MSGS + 'SteerCommand', 'stream',
          'virtual driver: every driver instant (20 Hz); CAN bridge: every wheel frame'),
    Topic('pedals', _MSGS + 'Pedals', 'stream',
          'virtual driver in free speed: every driver instant; CAN bridge: every pedal '
          'frame'),
    Topic('torque_demand', _MSGS + 'TorqueDemand', 'stream',
          'with every vehicle state, when publish_torque (human steering)'),
    Topic('lateral_error', _MSGS + 'LateralError', 'stream', 'one per vehicle_state'),
    Topic('driver_internals', _MSGS + 'DriverInternals', 'stream',
          'every driver instant (virtual driver)'),
    Topic('wheel_state', _MSGS + 'WheelState', 'stream', 'every wheel frame (CAN bridge)'),
    Topic('vehicle_pose', 'geometry_msgs/msg/PoseStamped', 'default',
          'pose_rate_hz (visualisation)'),
    Topic('road_markers', 'visualization_msgs/msg/MarkerArray', 'latched',
          'with each road (visualisation)'),
    Topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', 'default',
          '1 Hz wall time, every node'),
    Topic('road_path', 'nav_msgs/msg/Path', 'latched', 'with each road (visualisation)',
          recorded=False),
    Topic('vehicle_state_sampled', _MSGS + 'VehicleState', 'stream',
          'driver instants (every driver_period_s)', recorded=False),
    Topic('step_ack', _MSGS + 'StepAck', 'ack',
          'ready per trial; every ack_every_ticks in lock-step; recorder: bag closed',
          recorded=False),
    Topic('/clock', 'rosgraph_msgs/msg/Clock', 'default',
          'accelerated: every driver instant (vehicle_dynamics)', recorded=False),
    Topic('hand_target', _MSGS + 'SteerCommand', 'stream',
          "wheel emulator's hand target (e.g. a remapped steer_cmd)", recorded=False),
    Topic('pedal_target', _MSGS + 'Pedals', 'stream', "wheel emulator's pedal positions",
          recorded=False),
)}

#: The topics of a trial's bag, in bag order.
RECORDED_TOPICS: tuple[str, ...] = tuple(t.name for t in TOPICS.values() if t.recorded)


def topic(name: str) -> Topic:
    """The table's entry of `name`; ConfigError listing the known topics if none."""
    try:
        return TOPICS[name]
    except KeyError:
        raise ConfigError(f'unknown topic {name!r}; known: {", ".join(TOPICS)}') from None
