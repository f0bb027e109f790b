# SPDX-License-Identifier: Apache-2.0
"""The topic table: every topic of the graph, its message type, QoS class and rate. No ROS.

Nodes create their publishers and subscriptions from it (`nodes.common.publisher`,
`nodes.common.subscription`, which turn the QoS class into a QoSProfile for the clock
mode), the recorder records the topics marked ``recorded`` with the same QoS, and the bag
reader knows their types (`io.bag.TOPIC_TYPES`). Names are relative to the namespace
unless they start with ``/``.

QoS classes (profiles: `qos_spec`; the rclpy QoSProfiles of them: `nodes.common`):

``stream``
    20-500 Hz data: sensor-data semantics (best effort, depth 200) in real time, reliable
    (depth 2000) in accelerated lock-step, where nothing may be dropped.
    (The numbers: `qos_spec`.)
``latched``
    Road geometry and trial events: reliable, transient local, depth 1 (late joiners get
    the last one).
``ack``
    Lock-step acknowledgements: reliable, transient local, depth 100.
``default``
    rclpy's default (reliable, volatile, depth 10): low-rate and visualisation topics.

Matched streams: a ``stream`` or ``default`` topic is volatile, so a message published
before a reader has matched its writer is lost to that reader. The table names, for the
topics a trial needs whole (the lock-step, and every bag from the trial's start), which
nodes publish them (``publishers``) and which subscribe (``subscribers``);
`matched_streams` turns that into what each node of a run, accelerated or real time, must
see matched before it acknowledges ``ready`` (`nodes.matching`). Latched and ack topics
need no such wait: late joiners get their history.
"""

from __future__ import annotations

from dataclasses import dataclass

from driver_sim.errors import ConfigError

__all__ = ['HUMAN_SOURCES', 'MATCHING_NODES', 'QOS_CLASSES', 'RECORDED_TOPICS', 'RUNNER_NODE',
           'TOPICS', 'QosSpec', 'StreamNeeds', 'Topic', 'bag_name', 'matched_streams',
           'qos_spec', 'table_name', 'topic']

QOS_CLASSES = ('stream', 'latched', 'ack', 'default')



@dataclass(frozen=True, slots=True)
class QosSpec:
    """A QoS profile as plain data (`nodes.common` makes the rclpy QoSProfile of it, the bag
    writer the offered QoS it records).

    Attributes
    ----------
    reliability : {'reliable', 'best_effort'}
    durability : {'volatile', 'transient_local'}
    depth : int
        Keep-last history depth.
    """

    reliability: str
    durability: str
    depth: int


#: (QoS class, clock mode) -> profile; one entry for both modes except ``stream``.
_QOS: dict[tuple[str, str], QosSpec] = {
    ('stream', 'realtime'): QosSpec('best_effort', 'volatile', 200),
    ('stream', 'accelerated'): QosSpec('reliable', 'volatile', 2000),
    ('latched', ''): QosSpec('reliable', 'transient_local', 1),
    ('ack', ''): QosSpec('reliable', 'transient_local', 100),
    ('default', ''): QosSpec('reliable', 'volatile', 10),
}


def qos_spec(qos_class: str, clock_mode: str) -> QosSpec:
    """The profile of a QoS class in `clock_mode` (``realtime`` | ``accelerated``)."""
    if clock_mode not in ('realtime', 'accelerated'):
        raise ConfigError(f"clock mode must be realtime or accelerated, got {clock_mode!r}")
    spec = _QOS.get((qos_class, clock_mode)) or _QOS.get((qos_class, ''))
    if spec is None:
        raise ConfigError(f'unknown QoS class {qos_class!r}; valid: {", ".join(QOS_CLASSES)}')
    return spec


def bag_name(name: str) -> str:
    """The absolute name a topic has in the graph and in bags (``road`` -> ``/road``)."""
    return name if name.startswith('/') else '/' + name


def table_name(name: str) -> str:
    """The table's name of a topic as a bag stores it: ``/road`` -> ``road`` (older bags
    store the relative name itself); a name the table does not know is returned as is."""
    if name in TOPICS:
        return name
    rel = name.lstrip('/')
    return rel if rel in TOPICS and not TOPICS[rel].name.startswith('/') else name


#: The experiment runner's own node (it watches ``vehicle_state_sampled``).
RUNNER_NODE = 'experiment_runner'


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
    publishers, subscribers : tuple of str
        Nodes of a run between which every message of it must arrive: a trial starts
        only once each pair of them present in the run is matched (empty: nothing to wait
        for, e.g. latched topics).
    one_publisher : bool
        The publishers are alternatives (the steering source: the virtual driver, the CAN
        bridge, or the display's desk/joystick input): of those present in the run, a
        reader waits for whichever the graph shows, at least one.
    """

    name: str
    type: str
    qos: str
    rate: str
    recorded: bool = True
    publishers: tuple[str, ...] = ()
    subscribers: tuple[str, ...] = ()
    one_publisher: bool = False

    def __post_init__(self) -> None:
        if self.qos not in QOS_CLASSES:
            raise ConfigError(f'topic {self.name!r}: QoS class must be one of '
                              f'{", ".join(QOS_CLASSES)}, got {self.qos!r}')


_MSGS = 'driver_sim_msgs/msg/'
_VEHICLE, _DRIVER = 'vehicle_dynamics', 'virtual_driver'
_MONITOR, _RECORDER = 'lateral_error_monitor', 'recorder'
_BRIDGE, _DISPLAY = 'can_bridge', 'driver_display'
_IDENTIFIER = 'driver_identifier'

#: The human's input nodes: they publish streams the run's readers wait for (the bag must
#: have them from the start) but acknowledge nothing, so they hold no ``ready`` themselves.
HUMAN_SOURCES: tuple[str, ...] = (_BRIDGE, _DISPLAY)
_SOURCES = (_DRIVER, *HUMAN_SOURCES)

#: Every topic, by name. The recorded ones come first, in the order the bags list them.
TOPICS: dict[str, Topic] = {t.name: t for t in (
    Topic('trial', _MSGS + 'TrialEvent', 'latched',
          'start and end of each trial (experiment runner)'),
    Topic('road', _MSGS + 'Road', 'latched', 'once per trial (road_server)'),
    Topic('vehicle_state', _MSGS + 'VehicleState', 'stream',
          '500 Hz real time; state_rate_hz and every driver instant accelerated',
          publishers=(_VEHICLE,), subscribers=(_MONITOR, _RECORDER, _IDENTIFIER)),
    Topic('steer_cmd', _MSGS + 'SteerCommand', 'stream',
          'virtual driver: every driver instant (20 Hz); CAN bridge: every wheel frame; '
          'driver_display (input desk|joystick): desk.rate_hz / joystick.rate_hz',
          publishers=_SOURCES, subscribers=(_VEHICLE, _RECORDER, _IDENTIFIER),
          one_publisher=True),
    Topic('pedals', _MSGS + 'Pedals', 'stream',
          'virtual driver in free speed: every driver instant; CAN bridge: every pedal '
          'frame; driver_display (input desk|joystick): with steer_cmd',
          publishers=_SOURCES, subscribers=(_VEHICLE, _RECORDER), one_publisher=True),
    Topic('torque_demand', _MSGS + 'TorqueDemand', 'stream',
          'with every vehicle state, when publish_torque (human steering)',
          publishers=(_VEHICLE,), subscribers=(_RECORDER,)),
    Topic('lateral_error', _MSGS + 'LateralError', 'stream', 'one per vehicle_state',
          publishers=(_MONITOR,), subscribers=(_RECORDER,)),
    Topic('driver_internals', _MSGS + 'DriverInternals', 'stream',
          'every driver instant (virtual driver)', publishers=(_DRIVER,),
          subscribers=(_RECORDER,)),
    Topic('wheel_state', _MSGS + 'WheelState', 'stream', 'every wheel frame (CAN bridge)',
          publishers=(_BRIDGE,), subscribers=(_RECORDER,)),
    Topic('frame_timing', _MSGS + 'FrameTiming', 'stream',
          'every presented frame (driver_display): state age, frame interval',
          publishers=(_DISPLAY,), subscribers=(_RECORDER,)),
    Topic('driver_estimate', _MSGS + 'DriverEstimate', 'default',
          'every update_period_s of trial time after the warm-up, and the final fit '
          '(driver_identifier, sessions with online_identification)',
          publishers=(_IDENTIFIER,), subscribers=(_RECORDER,)),
    Topic('vehicle_pose', 'geometry_msgs/msg/PoseStamped', 'default',
          'pose_rate_hz (visualisation)', publishers=(_VEHICLE,), subscribers=(_RECORDER,)),
    Topic('road_markers', 'visualization_msgs/msg/MarkerArray', 'latched',
          'with each road (visualisation)'),
    Topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', 'default',
          '1 Hz wall time, every node'),
    Topic('road_path', 'nav_msgs/msg/Path', 'latched', 'with each road (visualisation)',
          recorded=False),
    Topic('vehicle_state_sampled', _MSGS + 'VehicleState', 'stream',
          'driver instants (every driver_period_s)', recorded=False,
          publishers=(_VEHICLE,), subscribers=(_DRIVER, RUNNER_NODE)),
    Topic('step_ack', _MSGS + 'StepAck', 'ack',
          'ready per trial (driver_display: its road on screen); every ack_every_ticks in '
          'lock-step; recorder: bag closed; driver_display: aborted (Esc, window closed)',
          recorded=False),
    Topic('/clock', 'rosgraph_msgs/msg/Clock', 'default',
          'accelerated: every driver instant (vehicle_dynamics)', recorded=False),
    Topic('hand_target', _MSGS + 'SteerCommand', 'stream',
          "wheel emulator's hand target (e.g. a remapped steer_cmd)", recorded=False),
    Topic('pedal_target', _MSGS + 'Pedals', 'stream', "wheel emulator's pedal positions",
          recorded=False),
)}

#: The nodes named in the publishers/subscribers columns, the runner's own node and the
#: human sources aside: each holds its ``ready`` until its streams are matched (parameter
#: ``lockstep_graph``).
MATCHING_NODES: tuple[str, ...] = tuple(sorted(
    {n for t in TOPICS.values() for n in (*t.publishers, *t.subscribers)}
    - {RUNNER_NODE, *HUMAN_SOURCES}))

#: The topics of a trial's bag, in bag order.
RECORDED_TOPICS: tuple[str, ...] = tuple(t.name for t in TOPICS.values() if t.recorded)


def topic(name: str) -> Topic:
    """The table's entry of `name`; ConfigError listing the known topics if none."""
    try:
        return TOPICS[name]
    except KeyError:
        raise ConfigError(f'unknown topic {name!r}; known: {", ".join(TOPICS)}') from None


@dataclass(frozen=True, slots=True)
class StreamNeeds:
    """What one node of a run must see matched before it acknowledges ``ready``.

    Attributes
    ----------
    readers : dict
        topic -> the run's nodes publishing it, for the topics the node subscribes to (its
        subscription must have matched that many publishers).
    writers : dict
        topic -> the run's nodes subscribing to it, for the topics the node publishes (its
        publisher must have matched each of them).
    any_of : frozenset of str
        The reader topics whose nodes are alternatives (`Topic.one_publisher`): one of
        them suffices.
    """

    readers: dict[str, tuple[str, ...]]
    writers: dict[str, tuple[str, ...]]
    any_of: frozenset[str] = frozenset()

    def __bool__(self) -> bool:
        return bool(self.readers or self.writers)


def matched_streams(node: str, run_nodes: tuple[str, ...] | list[str]) -> StreamNeeds:
    """The streams `node` must see matched, in a run of `run_nodes` (from the table)."""
    present = set(run_nodes)
    readers, writers, any_of = {}, {}, set()
    for t in TOPICS.values():
        pubs = tuple(n for n in t.publishers if n in present and n != node)
        subs = tuple(n for n in t.subscribers if n in present and n != node)
        if node in t.subscribers and pubs:
            readers[t.name] = pubs
            if t.one_publisher:
                any_of.add(t.name)
        if node in t.publishers and subs:
            writers[t.name] = subs
    return StreamNeeds(readers, writers, frozenset(any_of))
