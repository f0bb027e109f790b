# SPDX-License-Identifier: Apache-2.0
"""The CAN nodes' parameter sets (bus, protocol, bridge, device, emulator), read off the
``driver_sim.can`` dataclasses with the machinery of ``io.param_schema``.

Here and not in io: they import python-can (through the ``can`` dataclasses' modules),
which the offline tools must not need.
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any

from driver_sim.can.bridge import BridgeParams
from driver_sim.can.device import DeviceParams
from driver_sim.can.emulator import ColumnParams, HandParams, WheelEmulator
from driver_sim.can.link import BusConfig
from driver_sim.can.torque_limiter import TorqueLimits
from driver_sim.core.param_meta import ParamMeta
from driver_sim.errors import ConfigError
from driver_sim.io.param_schema import Param, ParamGroup, field_param, fields_of

__all__ = ['BRIDGE', 'BUS', 'CAN_GROUPS', 'DEVICE', 'EMULATOR', 'PROTOCOL']

# -- CAN ------------------------------------------------------------------------------------

_BUS_FIELDS = tuple(f.name for f in dataclasses.fields(BusConfig) if f.name != 'kwargs')
_BUS_KWARGS = dataclasses.replace(field_param(BusConfig, 'kwargs', name='bus_kwargs'),
                                  kind=str, default='{}')


def _build_bus(v: dict[str, Any]) -> BusConfig:
    raw = v['bus_kwargs']
    try:
        kwargs = json.loads(raw)
    except json.JSONDecodeError as err:
        raise ConfigError(f'parameter bus_kwargs must be a JSON object, got {raw!r}: {err}; '
                          'e.g. \'{"fd": false}\'') from err
    if not isinstance(kwargs, dict):
        raise ConfigError(f'parameter bus_kwargs must be a JSON object, got {raw!r}')
    return BusConfig(kwargs=kwargs, **{k: v[k] for k in _BUS_FIELDS})


#: How a CAN node opens its bus: builds a BusConfig.
BUS = ParamGroup('bus', (*fields_of(BusConfig, _BUS_FIELDS), _BUS_KWARGS), _build_bus)

#: A CAN node's protocol: ``mapping_file`` (the YAML naming the DBC); the value, '' for
#: params/can/sim_wheel.yaml.
PROTOCOL = ParamGroup('protocol', (Param('mapping_file', str, '', ParamMeta(
    '', 'CAN mapping YAML (names the DBC); empty: params/can/sim_wheel.yaml')),),
    lambda v: v['mapping_file'])

_LIMIT_FIELDS = tuple(f.name for f in dataclasses.fields(TorqueLimits))
_BRIDGE_FIELDS = tuple(f.name for f in dataclasses.fields(BridgeParams) if f.name != 'limits')

#: The bridge's timing and torque limits: builds a BridgeParams.
BRIDGE = ParamGroup(
    'bridge', (*fields_of(BridgeParams, _BRIDGE_FIELDS), *fields_of(TorqueLimits)),
    lambda v: BridgeParams(limits=TorqueLimits(**{k: v[k] for k in _LIMIT_FIELDS}),
                           **{k: v[k] for k in _BRIDGE_FIELDS}))

#: The emulated device's timing and fixed pedals: builds a DeviceParams.
DEVICE = ParamGroup('device', fields_of(DeviceParams), lambda v: DeviceParams(**v))

#: ROS name -> ColumnParams field (the column's own names clash with the hand's).
_COLUMN_NAMES = {'column_inertia_kgm2': 'inertia_kgm2',
                 'device_damping_nms_per_rad': 'damping_nms_per_rad',
                 'device_stiffness_nm_per_rad': 'stiffness_nm_per_rad',
                 'device_friction_nm': 'friction_nm', 'max_angle_rad': 'max_angle_rad'}
_HAND_FIELDS = tuple(f.name for f in dataclasses.fields(HandParams))

#: The emulated wheel's column and hand (``hand_*``): builds a WheelEmulator.
EMULATOR = ParamGroup(
    'emulator',
    (*(field_param(ColumnParams, f, name=n) for n, f in _COLUMN_NAMES.items()),
     *fields_of(HandParams, prefix='hand_')),
    lambda v: WheelEmulator(ColumnParams(**{f: v[n] for n, f in _COLUMN_NAMES.items()}),
                            HandParams(**{f: v[f'hand_{f}'] for f in _HAND_FIELDS})))

#: The CAN groups, by name.
CAN_GROUPS = {g.name: g for g in (BUS, PROTOCOL, BRIDGE, DEVICE, EMULATOR)}
