# SPDX-License-Identifier: Apache-2.0
"""One file, one object: node processes declare the dataclasses' parameters and build what
the offline loader builds (driver_sim.io.param_schema)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import (
    DescribeParameters,
    GetParameters,
    GetParameterTypes,
    ListParameters,
)
from rclpy.parameter import parameter_value_to_python
from ros_helpers import PARAMS

from driver_sim.can.bridge import BridgeParams
from driver_sim.can.device import DeviceParams
from driver_sim.can.emulator import ColumnParams, HandParams
from driver_sim.can.link import BusConfig
from driver_sim.can.torque_limiter import TorqueLimits
from driver_sim.core.driver_model import DriverParams
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.speed_control import SpeedChoiceParams
from driver_sim.core.speed_models import TABLE_2_1
from driver_sim.core.vehicle_model import VehicleParams
from driver_sim.io.param_schema import DRIVER, ROAD, SPEED_CHOICE, VEHICLE, ParamGroup
from driver_sim.io.params_file import driver_mapping, driver_setup_from_mapping, params_for
from driver_sim.io.road_spec import RoadSpec
from driver_sim.nodes.can_bridge_emulated_node import VIRTUAL_BUS
from driver_sim.nodes.can_params import BRIDGE, BUS, DEVICE, EMULATOR, PROTOCOL

pytestmark = pytest.mark.ros

#: A driver file giving only the required keys and one optional one.
SPARSE = """virtual_driver:
  ros__parameters:
    model: G_V
    q_y: 0.08
    q_theta: 12.0
    noise_rms_rad: 0.1
"""


def _call(probe, srv_type: Any, name: str, request: Any) -> Any:
    client = probe.node.create_client(srv_type, name)
    probe.spin_until(client.service_is_ready, 30.0, f'service {name}')
    future = client.call_async(request)
    probe.spin_until(future.done, 30.0, f'the reply of {name}')
    return future.result()


def _parameters(probe, node: str) -> dict[str, tuple[Any, Any]]:
    """name -> (value, descriptor) of every parameter `node` declared, by its services.

    The value of a parameter declared unset (no default: the dataclass's None) is None;
    rclpy's get_parameters answers nothing at all when asked for one, so ask only for the
    set ones.
    """
    names = list(_call(probe, ListParameters, f'/{node}/list_parameters',
                       ListParameters.Request()).result.names)
    types = _call(probe, GetParameterTypes, f'/{node}/get_parameter_types',
                  GetParameterTypes.Request(names=names)).types
    set_names = [n for n, t in zip(names, types) if t != ParameterType.PARAMETER_NOT_SET]
    values = _call(probe, GetParameters, f'/{node}/get_parameters',
                   GetParameters.Request(names=set_names)).values
    assert len(values) == len(set_names)
    value = dict(zip(set_names, (parameter_value_to_python(v) for v in values)))
    descriptors = _call(probe, DescribeParameters, f'/{node}/describe_parameters',
                        DescribeParameters.Request(names=names)).descriptors
    return {n: (value.get(n), d) for n, d in zip(names, descriptors)}


def _diagnostics(probe, diags: list, name: str) -> dict[str, str]:
    probe.spin_until(lambda: any(s.name == name for a in diags for s in a.status), 30.0,
                     f'{name} on /diagnostics')
    status = next(s for a in diags for s in a.status if s.name == name)
    return {kv.key: kv.value for kv in status.values}


def _assert_declared(declared: dict[str, tuple[Any, Any]], group: ParamGroup,
                     expected: dict[str, Any]) -> None:
    """Every key of `group` is declared with unit, range and the `expected` value."""
    for p in group.params:
        name = group.prefix + p.name
        assert name in declared, f'{name} not declared'
        value, d = declared[name]
        unit = p.meta.unit
        if unit:
            assert f'[{unit}]' in d.description, (name, d.description)
        assert p.meta.doc in d.description and d.read_only
        if p.meta.range is not None and p.kind in (int, float):
            r = (d.floating_point_range if p.kind is float else d.integer_range)[0]
            assert (r.from_value, r.to_value) == p.meta.range, name
        if name in expected:
            want = expected[name]
            if isinstance(want, float):
                assert math.isclose(value, want, rel_tol=1e-12), (name, value, want)
            else:
                assert value == want, (name, value, want)


def test_a_sparse_driver_file_gives_the_dataclass_defaults_in_the_graph(nodes, probe, tmp_path):
    path = tmp_path / 'sparse.yaml'
    path.write_text(SPARSE)
    diags = probe.collect(DiagnosticArray, '/diagnostics', 50)
    nodes.start('virtual_driver', '--params-file', str(path))
    declared = _parameters(probe, 'virtual_driver')

    # defaults straight from the dataclasses, not from the schema
    d = DriverParams('G_V', q_y=0.08, q_theta=12.0)
    v = VirtualDriverParams(driver=d)
    want_driver = {**{f.name: getattr(d, f.name) for f in dataclasses.fields(d)},
                   'loop_delay_s': v.loop_delay_s, 'max_steer_rad': v.max_steer_rad,
                   'noise_rms_rad': 0.1, 'noise_colour': v.noise.colour, 'noise_entry': None,
                   'seed': 0, 'design_speed_mps': 0.0}
    assert want_driver['loop_delay_s'] == 0.0 and want_driver['nms_damping'] is None
    _assert_declared(declared, DRIVER, want_driver)
    _assert_declared(declared, VEHICLE, dataclasses.asdict(VehicleParams()))
    sc = SpeedChoiceParams()
    _assert_declared(declared, SPEED_CHOICE, {
        'speed_choice.enabled': False, **{f'speed_choice.{k}': x for k, x in TABLE_2_1.items()},
        **{f'speed_choice.{k}': getattr(sc, k) for k in (
            'max_speed_mps', 'decel_mps2', 'lookahead_s', 'time_constant_s',
            'gain_speed_step_mps')},
        'speed_choice.weight_speeds_mps': None})

    # the driver the node built is the one the offline loader builds from the file
    offline = driver_setup_from_mapping(params_for(path), source=str(path))
    assert offline.params == VirtualDriverParams(
        driver=d, noise=dataclasses.replace(v.noise, rms_rad=0.1))
    built = _diagnostics(probe, diags, 'virtual_driver')
    for key, value in driver_mapping(offline.params, seed=offline.seed,
                                     design_speed_mps=offline.design_speed_mps).items():
        assert built[key] == str(value), (key, built[key], value)


@pytest.mark.parametrize('name', ['typical', 'novice', 'validation'])
def test_a_shipped_driver_file_builds_the_same_driver_in_the_graph_and_offline(
        nodes, probe, name):
    path = PARAMS / 'drivers' / f'{name}.yaml'
    diags = probe.collect(DiagnosticArray, '/diagnostics', 50)
    nodes.start('virtual_driver', '--params-file', str(PARAMS / 'vehicle.yaml'),
                '--params-file', str(path))
    declared = _parameters(probe, 'virtual_driver')
    graph = driver_setup_from_mapping(
        {p.name: declared[p.name][0] for p in DRIVER.params
         if declared[p.name][0] is not None}, source='virtual_driver parameters')
    offline = driver_setup_from_mapping(params_for(path), source=str(path))
    assert (graph.params, graph.seed, graph.design_speed_mps) == \
        (offline.params, offline.seed, offline.design_speed_mps)
    assert offline.params.loop_delay_s == 0.2          # every preset states it (Table 5.3)
    built = _diagnostics(probe, diags, 'virtual_driver')
    for key, value in driver_mapping(offline.params, seed=offline.seed,
                                     design_speed_mps=offline.design_speed_mps).items():
        assert built[key] == str(value), (key, built[key], value)


def test_a_virtual_driver_without_its_weights_exits_2_naming_them(nodes, tmp_path):
    path = tmp_path / 'no_weights.yaml'
    path.write_text('virtual_driver:\n  ros__parameters:\n    model: G_I\n')
    p = nodes.start('virtual_driver', '--params-file', str(path))
    assert p.wait(timeout=60) == 2
    assert 'missing key(s) q_y, q_theta' in nodes.log('virtual_driver')


def test_the_can_nodes_declare_their_dataclasses_defaults_units_and_ranges(nodes, probe):
    nodes.start('can_bridge_emulated')
    bridge = _parameters(probe, 'can_bridge')
    wheel = _parameters(probe, 'wheel_emulator')
    bus = {**dataclasses.asdict(BusConfig()), **VIRTUAL_BUS, 'bus_kwargs': '{}'}
    del bus['kwargs']
    for declared in (bridge, wheel):
        _assert_declared(declared, BUS, bus)
        _assert_declared(declared, PROTOCOL, {'mapping_file': ''})
    b = BridgeParams()
    _assert_declared(bridge, BRIDGE, {**{f.name: getattr(b, f.name)
                                         for f in dataclasses.fields(b) if f.name != 'limits'},
                                      **dataclasses.asdict(TorqueLimits())})
    _assert_declared(wheel, DEVICE, dataclasses.asdict(DeviceParams()))
    c = ColumnParams()
    _assert_declared(wheel, EMULATOR, {
        'column_inertia_kgm2': c.inertia_kgm2, 'device_damping_nms_per_rad':
        c.damping_nms_per_rad, 'device_stiffness_nm_per_rad': c.stiffness_nm_per_rad,
        'device_friction_nm': c.friction_nm, 'max_angle_rad': c.max_angle_rad,
        **{f'hand_{k}': x for k, x in dataclasses.asdict(HandParams()).items()}})


def test_road_server_and_vehicle_declare_their_dataclasses_defaults(nodes, probe):
    nodes.start('road_server', '-p', 'publish_on_start:=false')
    nodes.start('vehicle_dynamics', '-p', 'auto_start:=false')
    road = _parameters(probe, 'road_server')
    _assert_declared(road, ROAD, dataclasses.asdict(RoadSpec()))
    width = VEHICLE['vehicle_width_m']
    assert road['vehicle_width_m'][0] == VehicleParams().vehicle_width_m
    assert road['vehicle_width_m'][1].description == width.description
    vehicle = _parameters(probe, 'vehicle_dynamics')
    _assert_declared(vehicle, VEHICLE, dataclasses.asdict(VehicleParams()))
    period, d = vehicle['driver_period_s']
    assert period == DriverParams().sample_period_s and '[s]' in d.description
