# SPDX-License-Identifier: Apache-2.0
"""The node schema is what the nodes declare, and nodes refuse parameters they do not
declare (issue 10, point 5)."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest
from ros_helpers import PARAMS

from driver_sim.io.node_schema import NODE_SCHEMAS

pytestmark = pytest.mark.ros

TYPICAL = (PARAMS / 'drivers' / 'typical.yaml').read_text()

#: Builds every node (defaults only, nothing else on the domain) in a fresh process and
#: prints what each declared, read back from the node itself.
_DECLARED = textwrap.dedent("""\
    import json, sys, tempfile
    import rclpy
    from driver_sim.nodes.can_bridge_emulated_node import VIRTUAL_BUS
    from driver_sim.nodes.can_bridge_node import CanBridgeNode
    from driver_sim.nodes.common import declare_realtime, is_hot_path
    from driver_sim.nodes.driver_display_node import DriverDisplayNode
    from driver_sim.nodes.driver_identifier_node import DriverIdentifierNode
    from driver_sim.nodes.lateral_error_node import LateralErrorNode
    from driver_sim.nodes.recorder_node import RecorderNode
    from driver_sim.nodes.road_server_node import RoadServerNode
    from driver_sim.nodes.vehicle_dynamics_node import VehicleDynamicsNode
    from driver_sim.nodes.virtual_driver_node import VirtualDriverNode
    from driver_sim.nodes.wheel_emulator_node import WheelEmulatorNode

    out = tempfile.mkdtemp()
    rclpy.init(args=['--ros-args', '-p', 'model:=G_I', '-p', 'q_y:=0.1', '-p',
                     'q_theta:=10.0', '-p', 'auto_trial:=false', '-p', f'out_dir:={out}',
                     '-p', 'display:=none', '-p', 'audio:=none'])
    factories = [VirtualDriverNode, VehicleDynamicsNode, LateralErrorNode, RecorderNode,
                 RoadServerNode, lambda: CanBridgeNode(bus_defaults=VIRTUAL_BUS),
                 lambda: WheelEmulatorNode(bus_defaults=VIRTUAL_BUS), DriverDisplayNode,
                 DriverIdentifierNode]
    declared = {}
    for make in factories:
        node = make()
        if is_hot_path([node]):        # as run_nodes does for a process of the 500 Hz path
            declare_realtime([node])
        declared[node.get_name()] = sorted(node._parameters)
        closer = getattr(node, 'close', None)
        if closer is not None:
            closer()
        node.destroy_node()
    rclpy.try_shutdown()
    print(json.dumps(declared))
    """)


def test_every_node_declares_exactly_its_schema(nodes):
    proc = subprocess.run([sys.executable, '-c', _DECLARED], env=nodes.env, text=True,
                          capture_output=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    declared = json.loads(proc.stdout.strip().splitlines()[-1])
    assert set(declared) == set(NODE_SCHEMAS), 'a node without a schema, or the reverse'
    for name, names in declared.items():
        schema = NODE_SCHEMAS[name].names
        assert set(names) <= schema, f'{name} declares {set(names) - schema} not in its schema'
        assert schema <= set(names), f'{name} schema lists {schema - set(names)} not declared'
    assert {'lockstep_graph', 'await_wheel', 'use_sim_time', 'run_id'} <= \
        set(declared['vehicle_dynamics'])


def _bad(tmp_path, old: str, new: str):
    p = tmp_path / 'driver.yaml'
    p.write_text(TYPICAL.replace(old, new))
    return p


@pytest.mark.parametrize(('old', 'new', 'named'), [
    ('q_theta: 19.4', 'q_thetaa: 19.4', 'q_thetaa'),
    ('virtual_driver:', 'virtual_drivr:', "'virtual_drivr' names no node"),
])
def test_a_node_started_with_a_bad_params_file_exits_2_naming_it(nodes, tmp_path, old, new,
                                                                 named):
    p = nodes.start('virtual_driver', '--params-file', str(PARAMS / 'vehicle.yaml'),
                    '--params-file', str(_bad(tmp_path, old, new)), '-p', 'model:=G_I',
                    '-p', 'q_y:=0.1', '-p', 'q_theta:=10.0')
    assert p.wait(timeout=60) == 2
    log = nodes.log('virtual_driver')
    assert named in log and 'fatal' in log and 'valid' in log


def test_an_undeclared_override_exits_2(nodes):
    p = nodes.start('lateral_error_monitor', '-p', 'percentil:=90.0')
    assert p.wait(timeout=60) == 2
    log = nodes.log('lateral_error_monitor')
    assert 'percentil' in log and 'percentile' in log


def test_a_key_of_another_node_under_the_wildcard_is_fine(nodes, probe):
    """params/vehicle.yaml's ``/**`` keys reach the monitor too, which declares none."""
    from driver_sim.nodes.common import LATCHED_QOS
    from driver_sim_msgs.msg import Road

    nodes.start('road_server', '--params-file', str(PARAMS / 'vehicle.yaml'))
    nodes.start('lateral_error_monitor', '--params-file', str(PARAMS / 'vehicle.yaml'))
    roads = probe.collect(Road, 'road', LATCHED_QOS)
    probe.spin_until(lambda: roads, 60.0, 'the road server to start with the vehicle file')
    assert nodes.procs['lateral_error_monitor'].poll() is None, \
        nodes.log('lateral_error_monitor')
