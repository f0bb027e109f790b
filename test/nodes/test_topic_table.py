# SPDX-License-Identifier: Apache-2.0
"""Every topic the graph's nodes create is in `driver_sim.topics`, with its type and QoS.

The graph's node processes (and the runner's own node) are started on a private domain;
what ROS discovery says they publish and subscribe is compared with the table: the names
and types, and for every endpoint the reliability and durability of the table's QoS class
in that node's clock mode. The recorder must subscribe to every recorded topic with them.
"""

from __future__ import annotations

import pytest
from ros_helpers import PARAMS

from driver_sim.experiment.runner_node import RunnerNode
from driver_sim.nodes.common import qos_profile
from driver_sim.topics import RECORDED_TOPICS, TOPICS, bag_name

pytestmark = pytest.mark.ros

#: ROS's own topics, which every rclpy node has.
_ROS_OWN = {'/rosout', '/parameter_events'}

#: What each node's docstring says it publishes and subscribes (and its clock mode here).
WIRING: dict[str, tuple[str, set[str], set[str]]] = {
    'road_server': ('realtime', {'road', 'road_markers', 'road_path', '/diagnostics'},
                    {'trial'}),
    'vehicle_dynamics': ('accelerated', {'vehicle_state', 'vehicle_state_sampled',
                                         'vehicle_pose', 'torque_demand', '/clock',
                                         '/diagnostics'},
                         {'steer_cmd', 'pedals', 'road', 'trial', 'step_ack'}),
    'virtual_driver': ('accelerated', {'steer_cmd', 'pedals', 'driver_internals', 'step_ack',
                                       '/diagnostics'},
                       {'road', 'trial', 'vehicle_state_sampled'}),
    'lateral_error_monitor': ('accelerated', {'lateral_error', 'step_ack', '/diagnostics'},
                              {'road', 'trial', 'vehicle_state'}),
    'recorder': ('accelerated', {'step_ack', '/diagnostics'}, set(RECORDED_TOPICS)),
    'can_bridge': ('realtime', {'steer_cmd', 'pedals', 'wheel_state', '/diagnostics'},
                   {'torque_demand'}),
    'wheel_emulator': ('realtime', {'/diagnostics'}, {'hand_target', 'pedal_target'}),
    'experiment_runner': ('accelerated', {'trial'}, {'vehicle_state_sampled', 'step_ack'}),
    'driver_display': ('realtime', {'frame_timing', 'step_ack', '/diagnostics'},
                       {'road', 'trial', 'vehicle_state', 'lateral_error'}),
}


def _endpoints(node, name: str) -> list:   # noqa: ANN001 (rclpy Node)
    return [*node.get_publishers_info_by_topic(name),
            *node.get_subscriptions_info_by_topic(name)]


def _wired(node, who: str, topic: str, kind: str) -> bool:   # noqa: ANN001
    infos = (node.get_publishers_info_by_topic(bag_name(topic)) if kind == 'pub'
             else node.get_subscriptions_info_by_topic(bag_name(topic)))
    return any(i.node_name == who for i in infos)


def test_every_topic_of_the_graph_is_in_the_table_with_its_type_and_qos(nodes, probe,
                                                                         tmp_path):
    vehicle = ('--params-file', str(PARAMS / 'vehicle.yaml'))
    fast = ('-p', 'clock_mode:=accelerated')
    nodes.start('road_server', '-p', 'publish_on_start:=false')
    nodes.start('vehicle_dynamics', *vehicle, *fast, '-p', 'auto_start:=false')
    nodes.start('virtual_driver', *vehicle, '--params-file',
                str(PARAMS / 'drivers' / 'typical.yaml'), *fast)
    nodes.start('lateral_error_monitor', *vehicle, *fast)
    nodes.start('recorder', *fast, '-p', f'out_dir:={tmp_path / "bags"}', '-p',
                'auto_trial:=false')
    nodes.start('can_bridge_emulated', *vehicle)
    nodes.start('driver_display', '-p', 'display:=none')
    runner = RunnerNode(probe.context, accelerated=True)
    try:
        node = probe.node
        expected = [(who, topic, kind) for who, (_, pubs, subs) in WIRING.items()
                    for kind, topics in (('pub', pubs), ('sub', subs)) for topic in topics]
        missing = lambda: [e for e in expected if not _wired(node, *e)]  # noqa: E731
        probe.spin_until(lambda: not missing(), 60.0,
                         'every node wired as its docstring says')

        by_name = {bag_name(n): t for n, t in TOPICS.items()}
        graph = {n: types for n, types in node.get_topic_names_and_types()
                 if n not in _ROS_OWN}
        unknown = sorted(set(graph) - set(by_name))
        assert not unknown, f'topics created by the nodes but not in driver_sim.topics: {unknown}'
        for name, types in graph.items():
            assert types == [by_name[name].type], name

        modes = {who: mode for who, (mode, _, _) in WIRING.items()}
        for name in graph:
            for info in _endpoints(node, name):
                if info.node_name == node.get_name():
                    continue
                want = qos_profile(by_name[name].qos, modes[info.node_name])
                got = info.qos_profile
                assert (got.reliability, got.durability) == (want.reliability,
                                                             want.durability), \
                    f'{info.node_name} {info.endpoint_type.name} {name}'

        recorded = {n for n in graph if any(
            i.node_name == 'recorder' for i in node.get_subscriptions_info_by_topic(n))}
        assert recorded == {bag_name(n) for n in RECORDED_TOPICS}
    finally:
        runner.destroy_node()
