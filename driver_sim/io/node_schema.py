# SPDX-License-Identifier: Apache-2.0
"""Every node's parameters, by node name: what a parameter file may give each node (R22).

A `NodeSchema` is the list a node declares from (``nodes.common.declare_param`` /
``declare_group``): the parameter groups of `io.param_schema` (the driver, the vehicle,
...), the node's own `Param` s defined here once (the recorder's ``out_dir``, the vehicle's
``await_wheel``, ...), the ones every node of a run declares (``clock_mode``, ``run_id``,
``lockstep_graph``) and the ones rclpy declares itself (``use_sim_time``). The nodes take
their own parameters from here, and ``test/nodes/test_node_declarations.py`` checks, node by
node, that what a constructed node declared is exactly its schema.

`io.params_file.load_params` checks every parameter file against `NODE_SCHEMAS`, offline
and in the graph (the experiment runner, before any node starts; each node, at start-up,
for the files it is given): a section that names no node, or a key its node does not
declare, is a ConfigError listing the valid names. The CAN nodes' groups live in
``nodes.can_params`` (python-can); they are imported only when a file has a CAN section.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from driver_sim.core.param_meta import ParamMeta
from driver_sim.io.param_schema import DRIVER, ROAD, SPEED_CHOICE, VEHICLE, Param, ParamGroup
from driver_sim.topics import RECORDED_TOPICS

__all__ = [
    'CLOCK_MODE',
    'DRIVER_IDENTIFIER',
    'LATERAL_ERROR',
    'LOCKSTEP_GRAPH',
    'NODE_SCHEMAS',
    'RECORDER',
    'ROAD_SERVER',
    'ROS_BUILTINS',
    'RUN_ID',
    'VEHICLE_DYNAMICS',
    'NodeSchema',
    'node_schema',
    'undeclared_anywhere',
]


def _p(name: str, default: Any, doc: str, *, unit: str = '',
       range: tuple[float, float] | None = None,    # noqa: A002 (ParamMeta's name)
       choices: tuple[str, ...] = ()) -> Param:
    return Param(name, type(default), default, ParamMeta(unit, doc, range, choices))


def _table(*params: Param) -> dict[str, Param]:
    return {p.name: p for p in params}


#: realtime (a human drives) | accelerated (lock-step, virtual driver); every graph node.
CLOCK_MODE = _p('clock_mode', 'realtime', 'realtime (a human drives) | accelerated '
                '(lock-step, virtual driver)', choices=('realtime', 'accelerated'))
#: The run a node belongs to (experiment runner; '' standalone: any trial event is taken).
RUN_ID = _p('run_id', '', "the experiment run this node belongs to: trial events of "
            "another run are ignored (empty: standalone, take every run's)")
#: The run's node names: ready waits for the table's streams between them to match.
LOCKSTEP_GRAPH = _p('lockstep_graph', '', 'the nodes of the run (set by the experiment '
                    'runner), comma-separated; ready waits until every stream the topic '
                    'table lists between them is matched (empty: standalone, no wait)')
#: What rclpy declares on every node (Jazzy): accepted in every section.
ROS_BUILTINS = ('use_sim_time', 'start_type_description_service')

#: The recorder's own parameters.
RECORDER = _table(
    _p('out_dir', 'bags', 'root directory of the bags'),
    _p('storage', 'mcap', 'bag storage', choices=('mcap', 'sqlite3')),
    _p('compression', 'zstd', 'MCAP chunk compression (sqlite3 bags: none)',
       choices=('zstd', 'none')),
    _p('flush_period_s', 0.5, 'flush (kill safety) period, wall time', unit='s',
       range=(0.05, 60.0)),
    _p('topics', ','.join(RECORDED_TOPICS), 'comma-separated topics to record'),
    _p('ack_every_ticks', 25, 'acknowledge every N ticks', unit='-', range=(1, 100000)),
    _p('rate_hz', 500.0, 'vehicle rate', unit='Hz', range=(1.0, 5000.0)),
    _p('auto_trial', True, 'open a bag at start (standalone use)'),
    _p('await_final_estimates', 0, "online identification: before closing a trial's bag, "
       'wait for this many final driver_estimate messages (one per model; 0: do not wait)',
       unit='-', range=(0, 100)),
    _p('final_estimate_timeout_s', 120.0, 'the longest the close of a bag waits for its '
       'final estimates (wall time)', unit='s', range=(0.0, 3600.0)))

#: The lateral-error monitor's own parameters.
LATERAL_ERROR = _table(
    _p('ack_every_ticks', 25, 'accelerated: acknowledge every N ticks', unit='-',
       range=(1, 100000)),
    _p('percentile', 95.0, 'running percentile of |e|', unit='%', range=(1.0, 100.0)))

#: The road server's own parameters (its road: ``ROAD``; the vehicle's width).
ROAD_SERVER = _table(
    _p('publish_on_start', True, "publish the parameters' road at start (standalone use)"))

#: The vehicle node's own parameters (the scheduler's: `sim.vehicle_scheduler` takes its
#: defaults from here).
VEHICLE_DYNAMICS = _table(
    _p('rate_hz', 500.0, 'integration rate', unit='Hz', range=(10.0, 5000.0)),
    Param('driver_period_s', float, DRIVER['sample_period_s'].default,
          DRIVER['sample_period_s'].meta),
    _p('lockstep_ready_nodes', '', 'nodes whose ready a trial waits for, comma-separated'),
    _p('lockstep_step_nodes', '', 'nodes whose step acks each lock-step waits for, '
       'comma-separated'),
    _p('steer_source', 'virtual', 'initially active steering source',
       choices=('human', 'virtual')),
    _p('steer_timeout_s', 0.02, 'wheel input stale after', unit='s', range=(0.001, 10.0)),
    _p('virtual_steer_timeout_s', 0.12, 'virtual driver stale after', unit='s',
       range=(0.001, 10.0)),
    _p('state_every_ticks', 1, 'publish vehicle_state every N integration steps (1 = every '
       'step; driver instants are always published)', unit='-', range=(1, 1000)),
    _p('pose_rate_hz', 50.0, 'pose rate', unit='Hz', range=(1.0, 500.0)),
    _p('tick_on_input', True, 'real time, human wheel: run the step a wheel frame falls in '
       'at once instead of at the next timer tick'),
    _p('await_pedals', False, "accelerated free-speed trials: also wait for the virtual "
       "driver's pedals at each instant"),
    _p('await_wheel', True, "real time, human source: start a trial only once the wheel's "
       'steer input is fresh'),
    _p('auto_start', True, 'start when a road arrives (standalone)'),
    _p('fixed_speed_mps', 20.0, 'standalone speed; 0 = pedals', unit='m/s',
       range=(0.0, 100.0)),
    _p('publish_torque', True, 'publish torque_demand'))

#: The online identifier's own parameters (issue 13); `online.identifier.OnlineSpec`, a
#: session's ``online_identification:``, takes its defaults from here.
DRIVER_IDENTIFIER = _table(
    _p('models', 'G_I', 'models fitted at each update, comma-separated (G_I ... G_VIII)'),
    _p('delay_s', 0.2, "the fits' fixed delay tau'", unit='s', range=(0.0, 2.0)),
    _p('noise_order', '2/2', "noise model H' = C/A: nc/na (the thesis's [2/2]), aic, bic or "
       'white, as driver-sim identify --noise-order'),
    _p('max_iterations', 10, 'model/noise iterations per fit (chapter 5: 10)', unit='-',
       range=(1, 100)),
    _p('update_period_s', 10.0, 'trial time between updates', unit='s', range=(1.0, 3600.0)),
    _p('window_s', 0.0, 'fit only the last window_s of the trial (0: all since the warm-up)',
       unit='s', range=(0.0, 36000.0)),
    _p('ack_every_ticks', 25, 'accelerated: acknowledge every N ticks received', unit='-',
       range=(1, 100000)))


@dataclass(frozen=True)
class NodeSchema:
    """What one node declares.

    Attributes
    ----------
    name : str
        The node name (the section of a parameter file).
    groups : tuple of ParamGroup
        Its parameter groups (keys ``prefix + name``).
    params : tuple of Param
        Its single parameters (own and common ones).
    lazy_groups : tuple of str
        Names of groups in ``driver_sim.nodes.can_params``, or ``module:NAME`` (a group, or
        a tuple of groups, in another module; imported when needed).
    hot_path : bool
        A node of the 500 Hz path: it also declares ``realtime.*``
        (`driver_sim.sim.realtime.REALTIME`, imported when needed: sim is above io).
    """

    name: str
    groups: tuple[ParamGroup, ...] = ()
    params: tuple[Param, ...] = ()
    lazy_groups: tuple[str, ...] = ()
    hot_path: bool = False

    @property
    def names(self) -> frozenset[str]:
        """Every parameter name the node declares, rclpy's own included."""
        groups = list(self.groups)
        for g in self.lazy_groups:
            module, _, attr = g.rpartition(':')
            found = getattr(importlib.import_module(module or 'driver_sim.nodes.can_params'),
                            attr)
            groups += list(found) if isinstance(found, tuple) else [found]
        if self.hot_path:
            groups.append(importlib.import_module('driver_sim.sim.realtime').REALTIME)
        return frozenset({*(g.prefix + p.name for g in groups for p in g.params),
                          *(p.name for p in self.params), *ROS_BUILTINS})


def _graph(*extra: Param, lockstep: bool = True) -> tuple[Param, ...]:
    common = (CLOCK_MODE, RUN_ID, *((LOCKSTEP_GRAPH,) if lockstep else ()))
    return (*extra, *common)


_WIDTH = VEHICLE['vehicle_width_m']

#: Node name -> what it declares; the sections a parameter file may have (and ``/**``).
NODE_SCHEMAS: dict[str, NodeSchema] = {s.name: s for s in (
    NodeSchema('virtual_driver', (DRIVER, VEHICLE, SPEED_CHOICE), _graph()),
    NodeSchema('vehicle_dynamics', (VEHICLE,), _graph(*VEHICLE_DYNAMICS.values()),
               hot_path=True),
    NodeSchema('lateral_error_monitor', (), _graph(*LATERAL_ERROR.values())),
    NodeSchema('recorder', (), _graph(*RECORDER.values())),
    NodeSchema('road_server', (ROAD,), (_WIDTH, *ROAD_SERVER.values(), RUN_ID)),
    NodeSchema('can_bridge', (), (RUN_ID,), ('PROTOCOL', 'BUS', 'BRIDGE'), hot_path=True),
    NodeSchema('wheel_emulator', (), (RUN_ID,), ('PROTOCOL', 'BUS', 'EMULATOR', 'DEVICE'),
               hot_path=True),
    NodeSchema('driver_identifier', (), _graph(*DRIVER_IDENTIFIER.values())),
    NodeSchema('driver_display', (), (CLOCK_MODE, RUN_ID),
               ('driver_sim.nodes.display_params:DISPLAY_GROUPS',)),
)}


def node_schema(name: str) -> NodeSchema:
    """The schema of node `name`; ConfigError naming the valid nodes if there is none."""
    from driver_sim.errors import ConfigError

    if name not in NODE_SCHEMAS:
        raise ConfigError(f'no node is called {name!r}; valid nodes: '
                          f'{", ".join(NODE_SCHEMAS)}, or /** for every node')
    return NODE_SCHEMAS[name]


def undeclared_anywhere(keys: Iterable[str]) -> list[str]:
    """Those of `keys` that no node declares (a ``/**`` key must be some node's), sorted.

    The CAN nodes' names are looked up only for keys no other node declares: importing
    their groups (python-can, cantools) takes seconds on a loaded machine, and every
    node checks the vehicle file's ``/**`` keys at start-up.
    """
    left = set(keys)
    for lazy in (False, True):
        for s in NODE_SCHEMAS.values():
            if left and bool(s.lazy_groups) == lazy:
                left -= s.names
    return sorted(left)
