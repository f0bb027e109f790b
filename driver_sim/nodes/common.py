# SPDX-License-Identifier: Apache-2.0
"""What every node shares: QoS and topics, parameter declaration, diagnostics and ``main``."""

from __future__ import annotations

import cProfile
import importlib
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.signals import SignalHandlerOptions

from driver_sim.core.speed_control import SpeedChoiceParams
from driver_sim.core.vehicle_model import VehicleParams
from driver_sim.errors import ConfigError, DriverSimError
from driver_sim.io.node_schema import CLOCK_MODE, NODE_SCHEMAS, RUN_ID, undeclared_anywhere
from driver_sim.io.param_schema import SPEED_CHOICE, VEHICLE, Param, ParamGroup
from driver_sim.io.params_file import flat_names, load_params
from driver_sim.sim.realtime import (
    OFF,
    REALTIME,
    GcPacer,
    RealtimeParams,
    apply_realtime,
)
from driver_sim.topics import qos_spec, topic
from driver_sim.trial_info import TrialInfo

__all__ = [
    'ACK_QOS',
    'ACK_TOPIC',
    'CLOCK_MODES',
    'LATCHED_QOS',
    'Diagnostics',
    'RunFilter',
    'check_parameters',
    'declare',
    'declare_clock_mode',
    'declare_group',
    'declare_param',
    'declare_realtime',
    'is_hot_path',
    'declare_speed_choice',
    'declare_vehicle',
    'make_executor',
    'message_class',
    'publisher',
    'qos_profile',
    'run_node',
    'run_nodes',
    'stream_qos',
    'subscription',
]

CLOCK_MODES = ('realtime', 'accelerated')
ACK_TOPIC = topic('step_ack').name

def _profile(qos_class: str, clock_mode: str = 'realtime') -> QoSProfile:
    """The rclpy QoSProfile of the table's `driver_sim.topics.qos_spec` (keep last)."""
    spec = qos_spec(qos_class, clock_mode)
    return QoSProfile(
        depth=spec.depth, history=HistoryPolicy.KEEP_LAST,
        reliability=(ReliabilityPolicy.RELIABLE if spec.reliability == 'reliable'
                     else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if spec.durability == 'transient_local'
                    else DurabilityPolicy.VOLATILE))


#: Road geometry, trial events: reliable, and late joiners get the last one.
LATCHED_QOS = _profile('latched')
#: Lock-step acknowledgements; transient local so a node that joins late still sees the
#: "ready" of the others.
ACK_QOS = _profile('ack')
#: Accelerated mode: nothing may be dropped; the lock-step bounds the backlog far below this.
_LOCKSTEP_QOS = _profile('stream', 'accelerated')
#: Low-rate and visualisation topics: what rclpy makes of a bare depth of 10.
DEFAULT_QOS = _profile('default')
#: Real time: sensor-data semantics (best effort, never blocks the 500 Hz loop) with a
#: deeper history than qos_profile_sensor_data's 5, so a busy subscriber rides out bursts.
_REALTIME_QOS = _profile('stream', 'realtime')


def declare_clock_mode(node: Node) -> str:
    """Declare and check ``clock_mode`` (realtime | accelerated)."""
    mode = declare_param(node, CLOCK_MODE)
    if mode not in CLOCK_MODES:
        raise ConfigError(f'parameter clock_mode of node {node.get_name()!r} must be one of '
                          f'{", ".join(CLOCK_MODES)}, got {mode!r}')
    return str(mode)


def stream_qos(clock_mode: str) -> QoSProfile:
    """QoS of the 20-500 Hz streams: sensor data in real time, reliable when lock-step."""
    return _REALTIME_QOS if clock_mode == 'realtime' else _LOCKSTEP_QOS


def qos_profile(qos_class: str, clock_mode: str) -> QoSProfile:
    """The QoSProfile of a `driver_sim.topics` QoS class in `clock_mode`."""
    if qos_class == 'stream':
        return stream_qos(clock_mode)
    profiles = {'latched': LATCHED_QOS, 'ack': ACK_QOS, 'default': DEFAULT_QOS}
    if qos_class not in profiles:
        raise ConfigError(f'unknown QoS class {qos_class!r}; valid: stream, '
                          f'{", ".join(profiles)}')
    return profiles[qos_class]


def message_class(type_name: str) -> type:
    """The rclpy message class of ``package/msg/Name``."""
    pkg, _, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)  # type: ignore[no-any-return]


def publisher(node: Node, name: str, clock_mode: str) -> Any:
    """A publisher of topic `name` with the table's type and QoS (`driver_sim.topics`)."""
    t = topic(name)
    return node.create_publisher(message_class(t.type), t.name, qos_profile(t.qos, clock_mode))


def subscription(node: Node, name: str, callback: Callable[[Any], None], clock_mode: str, *,
                 raw: bool = False, newest_only: bool = False) -> Any:
    """A subscription to topic `name` with the table's type and QoS (raw: CDR bytes).

    `newest_only` keeps the class's reliability and durability but a history of one: for a
    consumer that acts on the latest value only (the bridge's torque demand), so a busy
    executor never works through a backlog of stale ones.
    """
    t = topic(name)
    qos = qos_profile(t.qos, clock_mode)
    if newest_only:
        qos = QoSProfile(depth=1, reliability=qos.reliability, durability=qos.durability,
                         history=HistoryPolicy.KEEP_LAST)
    return node.create_subscription(message_class(t.type), t.name, callback, qos, raw=raw)


_ROS_TYPES = {float: Parameter.Type.DOUBLE, int: Parameter.Type.INTEGER,
              str: Parameter.Type.STRING, bool: Parameter.Type.BOOL,
              list: Parameter.Type.DOUBLE_ARRAY}


def _descriptor(description: str, low: float | None, high: float | None, kind: type,
                read_only: bool) -> ParameterDescriptor:
    d = ParameterDescriptor(description=description, read_only=read_only)
    if low is not None and high is not None:
        if kind is int:
            d.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=0)]
        elif kind is float:
            d.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                         to_value=float(high), step=0.0)]
    return d


def declare(node: Node, name: str, default: Any, description: str, *,
            low: float | None = None, high: float | None = None,
            read_only: bool = True, kind: type | None = None) -> Any:
    """Declare one parameter with a descriptor and return its value.

    Out-of-range or mistyped values (a YAML ``25`` for a float) make rclpy raise; that is
    turned into a ConfigError naming the parameter, so the node exits at start-up. A None
    `default` declares the parameter of type `kind` unset: its value is None unless given.
    """
    kind = type(default) if kind is None else kind
    try:
        value = _ROS_TYPES[kind] if default is None else default
        return node.declare_parameter(
            name, value, _descriptor(description, low, high, kind, read_only)).value
    except Exception as err:   # rclpy raises several unrelated types here
        raise ConfigError(f'parameter {name!r} of node {node.get_name()!r}: {err}; '
                          f'({description})') from err


def declare_param(node: Node, param: Param, *, prefix: str = '',
                  default: Any = None, read_only: bool = True) -> Any:
    """Declare one schema parameter: its default (or `default`), description, range.

    A required parameter is declared unset, so the node fails at start-up without it.
    Nodes declare every parameter through this (or `declare_group`) from the
    `driver_sim.io.node_schema` of the node, so a parameter file is checked against what
    the node really declares.
    """
    value = None if param.required else param.default if default is None else default
    low, high = param.meta.range if param.meta.range is not None else (None, None)
    got = declare(node, prefix + param.name, value, param.description, low=low, high=high,
                  kind=param.kind, read_only=read_only)
    return [float(v) for v in got] if param.kind is list and got is not None else got


def declare_group(node: Node, group: ParamGroup, *,
                  defaults: Mapping[str, Any] | None = None) -> Any:
    """Declare a parameter group (driver_sim.io.param_schema) and build its object.

    Each parameter is declared from its dataclass field (default, unit, range); the values
    received then go through the same `ParamGroup.load` as a file read offline, so one file
    builds one object in the graph and offline.

    Parameters
    ----------
    node : Node
        The node declaring them.
    group : ParamGroup
        E.g. ``DRIVER``, ``VEHICLE``, ``BUS``.
    defaults : mapping, optional
        Other defaults of this node for some keys (the co-located CAN demo: a virtual bus).

    Returns
    -------
    object
        What the group builds (a VehicleParams, a DriverSetup, ...).
    """
    defaults = defaults or {}
    values = {p.name: declare_param(node, p, prefix=group.prefix, default=defaults.get(p.name))
              for p in group.params}
    return group.load({k: v for k, v in values.items() if v is not None},
                      source=f'parameters of node {node.get_name()!r}')


def declare_vehicle(node: Node) -> VehicleParams:
    """Declare every VehicleParams field (params/vehicle.yaml) and build the dataclass."""
    vehicle: VehicleParams = declare_group(node, VEHICLE)
    return vehicle


def declare_speed_choice(node: Node) -> SpeedChoiceParams | None:
    """Declare ``speed_choice.*`` (params/drivers/speed_choice_*.yaml); None if disabled."""
    speed_choice: SpeedChoiceParams | None = declare_group(node, SPEED_CHOICE)
    return speed_choice


class Diagnostics:
    """Publishes one DiagnosticStatus for a node on /diagnostics at 1 Hz (wall time).

    `process_values`, when a process sets it (`run_nodes`: its real-time measures and GC
    timings), adds the same key-values to every status of the process. With `run` (the
    node's `RunFilter`) every status has ``foreign_trial_events``, and an ignored event of
    another run is reported at once, not at the next tick.
    """

    process_values: Callable[[], dict[str, Any]] | None = None

    def __init__(self, node: Node, name: str,
                 values: Callable[[], tuple[int, str, dict[str, Any]]], *,
                 run: RunFilter | None = None) -> None:
        self._node, self._name, self._values, self._run = node, name, values, run
        self._pub = publisher(node, '/diagnostics', 'realtime')
        node.create_timer(1.0, self.publish, clock=rclpy.clock.Clock())
        if run is not None:
            run.on_foreign = self.publish

    def publish(self) -> None:
        """Publish now (also called on demand, e.g. on a fault)."""
        level, message, values = self._values()
        if self._run is not None:
            values = {**values, 'foreign_trial_events': self._run.foreign}
        if Diagnostics.process_values is not None:
            values = {**values, **Diagnostics.process_values()}
        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        status = DiagnosticStatus(level=bytes([level]), name=self._name, message=message,
                                  hardware_id=self._node.get_fully_qualified_name())
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        msg.status = [status]
        self._pub.publish(msg)


class RunFilter:
    """Take trial events of this node's run only (parameter ``run_id``, issue 10).

    The experiment runner gives every run a unique id, passes it to each node and puts it
    in every trial event (`TrialInfo.run_id`); a node that shares the domain with another
    run (or a stray publisher) ignores the events of any other id, with a throttled
    warning and a count (``foreign_trial_events`` on /diagnostics). An empty ``run_id``
    (standalone) takes every event.
    """

    def __init__(self, node: Node) -> None:
        self.run_id: str = declare_param(node, RUN_ID)
        self.foreign = 0
        self._node = node
        #: Called after each ignored event (`Diagnostics` publishes the count at once).
        self.on_foreign: Callable[[], None] | None = None

    def accepts(self, info: TrialInfo) -> bool:
        """Whether the trial event `info` belongs to this node's run."""
        if not self.run_id or info.run_id == self.run_id:
            return True
        self.foreign += 1
        self._node.get_logger().warning(
            f'ignored trial event {info.event!r} of trial {info.trial_index} from run '
            f'{info.run_id!r}: this node belongs to run {self.run_id!r} '
            f'({self.foreign} ignored so far)', throttle_duration_sec=5.0)
        if self.on_foreign is not None:
            self.on_foreign()
        return False


def _params_files(args: Sequence[str]) -> list[str]:
    """The ``--params-file`` paths of a ROS command line (after ``--ros-args``)."""
    out, ros = [], False
    it = iter(args)
    for a in it:
        if a == '--ros-args':
            ros = True
        elif a == '--' and ros:
            ros = False
        elif ros and a == '--params-file':
            out.append(next(it, ''))
    return [f for f in out if f]


def check_parameters(node: Node, args: Sequence[str] | None = None) -> None:
    """Refuse parameters given to `node` that it does not declare (at start-up).

    rclpy keeps an override for an undeclared name and says nothing (also with
    ``allow_undeclared_parameters=False``), so the node's defaults would silently drive.
    Every ``--params-file`` of the command line goes through the one loader
    (`io.params_file.load_params`: sections that name no node, keys no node of that
    name declares), the section of this node is held against what it did declare, and
    any other override (``-p``, ``/**``) must be declared by this or another node.

    Raises
    ------
    ConfigError
        Naming the key(s), the file and the valid names.
    """
    name = node.get_name()
    declared = set(node._parameters)     # noqa: SLF001  (rclpy keeps them here)
    argv = list(sys.argv if args is None else args)
    for path in _params_files(argv):
        for section, params in load_params(path).items():
            if section.lstrip('/') != name:
                continue
            unknown = sorted(set(flat_names(params)) - declared)
            if unknown:
                raise ConfigError(f'{path}: section {section!r}: node {name!r} declares no '
                                  f'parameter {", ".join(unknown)}; valid: '
                                  f'{", ".join(sorted(declared))}')
    undeclared = set(node._parameter_overrides) - declared     # noqa: SLF001
    stray = undeclared_anywhere(undeclared)
    if stray:
        raise ConfigError(f'parameter(s) {", ".join(stray)} given to node {name!r} are '
                          f'declared by no node; valid for {name!r}: '
                          f'{", ".join(sorted(declared))}')



def make_executor(kind: str = 'events', *,
                  context: Context | None = None) -> rclpy.executors.Executor:
    """The events executor (2-3x less CPU at 500 Hz, notes section 5), else single-threaded.

    `kind` is ``events`` or ``single_threaded`` (`RealtimeParams.executor`); an rclpy
    without the events executor gives the single-threaded one. `context`: rclpy's default.
    """
    if kind == 'events':
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:   # older rclpy
            return rclpy.executors.SingleThreadedExecutor(context=context)
        return EventsExecutor(context=context)
    return rclpy.executors.SingleThreadedExecutor(context=context)


def declare_realtime(nodes: Sequence[Node]) -> RealtimeParams:
    """Declare ``realtime.*`` on each node of a hot-path process; they must agree.

    The measures are the process's (one scheduling, one GC), so the nodes sharing it (the
    co-located bridge and emulator) must ask for the same; a ``/**:`` section gives them
    all the same values.

    Raises
    ------
    ConfigError
        If two nodes of the process were given different values.
    """
    got = [(n.get_name(), declare_group(n, REALTIME)) for n in nodes]
    first_name, first = got[0]
    for name, params in got[1:]:
        if params != first:
            raise ConfigError(f'the realtime.* parameters of nodes {first_name!r} and {name!r} '
                              f'differ ({first} vs {params}); they share one process: give '
                              'them the same, e.g. in a /**: section')
    params: RealtimeParams = first
    return params


def is_hot_path(nodes: Sequence[Node]) -> bool:
    """Some node of the process is on the 500 Hz path (its schema says ``hot_path``)."""
    return any(NODE_SCHEMAS[n.get_name()].hot_path for n in nodes
               if n.get_name() in NODE_SCHEMAS)


def _in_real_time(nodes: Sequence[Node]) -> bool:
    """No node of the process runs lock-step (``clock_mode: accelerated``)."""
    return all(not n.has_parameter('clock_mode')
               or n.get_parameter('clock_mode').value == 'realtime' for n in nodes)


class _OrphanWatch:
    """Started by the experiment runner (``DRIVER_SIM_PARENT_PID``): notice when it is gone.

    The runner stops its nodes itself, but if it is SIGKILLed it cannot; then each node
    sees its parent change, closes (the recorder its bag) and exits instead of running on.
    """

    def __init__(self, period_s: float = 0.5) -> None:
        value = os.environ.get('DRIVER_SIM_PARENT_PID', '')
        self.parent = int(value) if value.isdigit() else None
        self._period, self._next = period_s, 0.0

    def check(self) -> bool:
        """True once the parent process is no longer the one that started this node."""
        if self.parent is None or time.monotonic() < self._next:
            return False
        self._next = time.monotonic() + self._period
        return os.getppid() != self.parent


def run_node(factory: Callable[[], Node], name: str, args: list[str] | None = None, *,
             spin: Callable[[Any, list[Node]], None] | None = None,
             executor: Callable[[], Any] | None = None) -> None:
    """``main`` of every node (Jazzy form): build, spin, shut down; exit 2 on bad config.

    Parameters
    ----------
    factory : callable
        Builds the node (after ``rclpy.init``).
    name : str
        Node name for messages when the node cannot even be built.
    args : list of str, optional
        Command line (``--ros-args ...``).
    spin, executor : callable, optional
        See `run_nodes`.
    """
    run_nodes([factory], name, args, spin=spin, executor=executor)


def run_nodes(factories: Sequence[Callable[[], Node]], name: str,
              args: list[str] | None = None, *,
              spin: Callable[[Any, list[Node]], None] | None = None,
              executor: Callable[[], Any] | None = None) -> None:
    """``main`` of a process with one or more nodes on one executor (STYLE R15).

    Builds the nodes in order, spins them until SIGINT/SIGTERM, and on the way out calls
    each node's ``close()`` (if any) before destroying it, in reverse order. Exits with 2
    on a DriverSimError (bad configuration), 1 on any other exception.

    A process of the 500 Hz path (a node whose `io.node_schema.NodeSchema` is ``hot_path``:
    vehicle_dynamics, can_bridge, wheel_emulator) declares the ``realtime.*`` parameters
    (`driver_sim.sim.realtime.RealtimeParams`) and,
    unless one of its nodes runs lock-step, applies them once built (real-time scheduling,
    locked memory, the GIL's switch interval, the GC frozen and collected between
    callbacks), logging one line per measure (what the OS refused, and what to do) and
    reporting them on /diagnostics. Other processes keep Python's and the OS's defaults.

    Parameters
    ----------
    factories : sequence of callable
        Each builds one node (after ``rclpy.init``).
    name : str
        Process name for messages.
    args : list of str, optional
        Command line (``--ros-args ...``); a ``--params-file`` keyed by node name reaches
        each node.
    spin : callable, optional
        ``spin(executor, nodes)`` replaces one ``executor.spin_once(timeout_sec=0.1)`` of
        the loop, for a node that drives its own loop (the display: render a frame, serve
        the callbacks until the next). It should return within about 0.1 s.
    executor : callable, optional
        Builds the executor instead of `make_executor`. The display takes a
        SingleThreadedExecutor, which takes from the subscription's keep-last-1 history:
        with the events executor and a loop that was late drawing, states seconds old were
        delivered (its event queue held more than one; measured with a loop that then also
        served no callbacks while late, since fixed). On time, both kept p95 near 30 ms.
    """
    # Our own SIGINT/SIGTERM handling: the events executor's spin() ignores rclpy's
    # handlers (checked on rclpy 7.1.6), so spin_once in a loop that watches a flag.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    nodes: list[Node] = []
    code = 0
    profile_dir = os.environ.get('DRIVER_SIM_PROFILE_DIR')   # developers: cProfile a node
    profiler = cProfile.Profile() if profile_dir else None
    try:
        for factory in factories:
            nodes.append(factory())
        realtime = is_hot_path(nodes)
        rt = declare_realtime(nodes) if realtime else OFF
        if not _in_real_time(nodes):
            rt = OFF       # lock-step: every message matters, none of the measures apply
        for node in nodes:
            check_parameters(node, args)         # an unknown key: exit 2 at start-up
        executor = executor() if executor is not None else make_executor(rt.executor)
        for node in nodes:
            executor.add_node(node)
        pacer = GcPacer(0.0)
        if realtime and _in_real_time(nodes):
            report = apply_realtime(rt)          # every thread exists now
            for note in report.notes:
                nodes[0].get_logger().info(f'realtime: {note}')
            pacer = GcPacer(rt.gc_period_s)
            Diagnostics.process_values = lambda: {**report.values(), **pacer.values()}
        if profiler is not None:
            profiler.enable()
        orphan = _OrphanWatch()
        while not stop.is_set() and rclpy.ok():
            if spin is None:
                executor.spin_once(timeout_sec=0.1)
            else:
                spin(executor, nodes)
            pacer.safe_point()                   # between callbacks: the GC's safe point
            if orphan.check():
                print(f'[{name}] the experiment runner (pid {orphan.parent}) is gone; '
                      'shutting down', file=sys.stderr, flush=True)
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except DriverSimError as err:
        print(f'[{name}] fatal: {err}', file=sys.stderr, flush=True)
        code = 2
    except Exception:
        traceback.print_exc()
        code = 1
    finally:
        if profiler is not None and profile_dir:
            profiler.disable()
            profiler.dump_stats(os.path.join(profile_dir, f'{name}.prof'))
        for node in reversed(nodes):
            closer = getattr(node, 'close', None)
            if closer is not None:
                closer()
            node.destroy_node()
        rclpy.try_shutdown()
    if code:
        sys.exit(code)
