# SPDX-License-Identifier: Apache-2.0
"""Parameter files: ROS 2 ``--params-file`` YAML read into the core's frozen dataclasses.

One file format serves the nodes (``--ros-args --params-file``) and the offline tools::

    vehicle_dynamics:            # node name, or /** for every node
      ros__parameters:
        mass_kg: 1673.0          # floats need a decimal point, as rclpy insists

Keys are the dataclass field names (unit in the name, SI); their types, defaults, units and
ranges are the dataclasses' (`driver_sim.io.param_schema`), and the nodes declare and build
them through the same schema, so one file gives one object offline and in the graph.
Sections that name no node, keys the node does not declare (`io.node_schema`), missing
required keys, wrongly typed values and values out of range are errors that name the file,
the key and the fix; `load_params` is the one reader of these files, offline, in the
experiment runner and in each node at start-up.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.speed_control import SpeedChoiceParams
from driver_sim.core.vehicle_model import VehicleParams
from driver_sim.errors import ConfigError
from driver_sim.io.node_schema import NODE_SCHEMAS, undeclared_anywhere
from driver_sim.io.param_schema import DRIVER, SPEED_CHOICE, VEHICLE, DriverSetup

__all__ = [
    'DRIVER_KEYS',
    'SPEED_CHOICE_KEYS',
    'VEHICLE_KEYS',
    'check_section',
    'driver_mapping',
    'driver_setup_from_mapping',
    'flat_names',
    'load_params',
    'params_for',
    'speed_choice_defaults',
    'speed_choice_from_mapping',
    'vehicle_from_mapping',
    'virtual_driver_from_mapping',
]

#: Keys of a vehicle file (every one required), from VehicleParams.
VEHICLE_KEYS = VEHICLE.names
#: Keys of a virtual-driver parameter set (params/drivers/*.yaml), with their types.
DRIVER_KEYS: dict[str, type] = {p.name: p.kind for p in DRIVER.params}
#: Keys under ``speed_choice:`` of a virtual driver's parameters (ROS: ``speed_choice.<key>``).
SPEED_CHOICE_KEYS: dict[str, type] = {p.name: p.kind for p in SPEED_CHOICE.params}


def load_params(path: str | Path) -> dict[str, dict[str, Any]]:
    """Read a ROS 2 parameter file.

    Parameters
    ----------
    path : str or Path
        The YAML file.

    Returns
    -------
    dict
        node name (``'/**'`` included) -> its ``ros__parameters`` mapping.

    Raises
    ------
    ConfigError
        If the file is missing, not YAML, or not in the ``node: ros__parameters:`` form,
        or a section names no node or a key its node does not declare (`check_section`).
    """
    p = Path(path)
    try:
        doc = yaml.safe_load(p.read_text())
    except FileNotFoundError:
        raise ConfigError(f'parameter file {p} does not exist') from None
    except yaml.YAMLError as err:
        raise ConfigError(f'{p} is not valid YAML: {err}') from err
    if not isinstance(doc, dict) or not doc:
        raise ConfigError(f'{p} must map node names to {{ros__parameters: ...}}')
    out: dict[str, dict[str, Any]] = {}
    for node, body in doc.items():
        if not isinstance(body, dict) or not isinstance(body.get('ros__parameters'), dict):
            raise ConfigError(f'{p}: entry {node!r} needs a ros__parameters: mapping '
                              '(see params/vehicle.yaml for the layout)')
        out[str(node)] = dict(body['ros__parameters'])
    for node, params in out.items():
        check_section(node, params, source=str(p))
    return out


def flat_names(params: Mapping[str, Any], prefix: str = '') -> list[str]:
    """Parameter names of a ``ros__parameters`` mapping (nested mappings: ``a.b``)."""
    names: list[str] = []
    for key, value in params.items():
        if isinstance(value, Mapping):
            names += flat_names(value, f'{prefix}{key}.')
        else:
            names.append(f'{prefix}{key}')
    return names


def _eager_names() -> set[str]:
    return {n for s in NODE_SCHEMAS.values() if not s.lazy_groups for n in s.names}


def check_section(node: str, params: Mapping[str, Any], *, source: str) -> None:
    """Refuse a section that names no node, or a key its node does not declare.

    The one check of every parameter file, offline and in the graph (the runner before
    any node starts, each node at start-up): `io.node_schema.NODE_SCHEMAS` lists what each
    node declares; a ``/**`` (or other wildcard) key must be declared by some node.

    Parameters
    ----------
    node : str
        The section (``virtual_driver``, ``/virtual_driver``, ``/**``).
    params : Mapping
        Its ``ros__parameters``.
    source : str
        For messages (the file).

    Raises
    ------
    ConfigError
        Naming the section or key(s) and listing the valid names.
    """
    name = node.lstrip('/')
    if '*' in node:
        unknown = undeclared_anywhere(flat_names(params))
        if unknown:
            raise ConfigError(f'{source}: section {node!r} (every node): key(s) '
                              f'{", ".join(unknown)} no node declares; valid keys: '
                              f'{", ".join(sorted(_eager_names()))} (and the CAN nodes\')')
        return
    if name not in NODE_SCHEMAS:
        raise ConfigError(f'{source}: section {node!r} names no node; valid sections: '
                          f'{", ".join(NODE_SCHEMAS)}, /** (every node)')
    valid = NODE_SCHEMAS[name].names
    unknown = sorted(set(flat_names(params)) - valid)
    if unknown:
        raise ConfigError(f'{source}: section {node!r}: unknown key(s) {", ".join(unknown)}; '
                          f'valid keys: {", ".join(sorted(valid))}')


def params_for(path: str | Path, node_name: str | None = None) -> dict[str, Any]:
    """Parameters a node would receive from `path` (``/**`` merged under its own).

    Parameters
    ----------
    path : str or Path
        The YAML file.
    node_name : str, optional
        Node whose entry to take; None takes the file's only (or ``/**``) entry.

    Returns
    -------
    dict
        Parameter name -> value.
    """
    entries = load_params(path)
    merged = dict(entries.get('/**', {}))
    if node_name is None:
        others = [k for k in entries if k != '/**']
        if len(others) > 1:
            raise ConfigError(f'{path} has entries for {others}; say which node to read')
        node_name = others[0] if others else '/**'
    merged.update(entries.get(node_name, {}) if node_name != '/**' else {})
    return merged


def vehicle_from_mapping(mapping: Mapping[str, Any], *, source: str,
                         ignore: tuple[str, ...] = ()) -> VehicleParams:
    """A complete vehicle parameter set (every field of VehicleParams is required in a file).

    Parameters
    ----------
    mapping : Mapping
        Keys of `VEHICLE_KEYS`.
    source : str
        For messages.
    ignore : tuple of str, optional
        Keys for other consumers.

    Returns
    -------
    VehicleParams
    """
    missing = [k for k in VEHICLE_KEYS if k not in mapping]
    if missing:
        raise ConfigError(f'{source}: missing key(s) {", ".join(missing)}; {VEHICLE.hint}')
    params: VehicleParams = VEHICLE.load(mapping, source=source, ignore=ignore)
    return params


def driver_mapping(params: VirtualDriverParams, *, seed: int = 0,
                   design_speed_mps: float = 0.0) -> dict[str, Any]:
    """The flat parameter mapping of a virtual driver (inverse of the loader).

    Parameters
    ----------
    params : VirtualDriverParams
        The driver.
    seed : int, optional
        Noise seed to record.
    design_speed_mps : float, optional
        Speed the controller is designed for (0: the trial's).

    Returns
    -------
    dict
        Keys of `DRIVER_KEYS`.
    """
    d = params.driver
    out: dict[str, Any] = {
        'model': d.model, 'q_y': float(d.q_y), 'q_theta': float(d.q_theta),
        'preview_time_s': float(d.preview_time_s), 'sample_period_s': float(d.sample_period_s),
        'delay_states': int(d.delay_states), 'nms_freq_hz': float(d.nms_freq_hz),
        'lead_freq_hz': float(d.lead_freq_hz), 'lead_damping': float(d.lead_damping),
        'steer_weight': float(d.steer_weight), 'loop_delay_s': float(params.loop_delay_s),
        'noise_rms_rad': float(params.noise.rms_rad), 'noise_colour': params.noise.colour,
        'noise_entry': params.noise_entry or '', 'max_steer_rad': float(params.max_steer_rad),
        'seed': int(seed), 'design_speed_mps': float(design_speed_mps),
    }
    if d.nms_damping is not None:    # absent: the model's default damping
        out['nms_damping'] = float(d.nms_damping)
    return out


def driver_setup_from_mapping(mapping: Mapping[str, Any], *, source: str,
                              ignore: tuple[str, ...] = ()) -> DriverSetup:
    """A driver file's driver, seed and design speed (the virtual_driver node's path too).

    Parameters
    ----------
    mapping : Mapping
        Keys of `DRIVER_KEYS`; ``model``, ``q_y`` and ``q_theta`` are required, every other
        key takes its dataclass's default (``loop_delay_s`` 0: see VirtualDriverParams).
    source : str
        For messages.
    ignore : tuple of str, optional
        Keys for other consumers.

    Returns
    -------
    DriverSetup
    """
    setup: DriverSetup = DRIVER.load(mapping, source=source, ignore=ignore)
    return setup


def virtual_driver_from_mapping(mapping: Mapping[str, Any], *, source: str,
                                ignore: tuple[str, ...] = (),
                                ) -> tuple[VirtualDriverParams, dict[str, Any]]:
    """A virtual driver from a flat mapping (params/drivers/*.yaml).

    Parameters
    ----------
    mapping : Mapping
        Keys of `DRIVER_KEYS`; ``model``, ``q_y`` and ``q_theta`` are required.
    source : str
        For messages.
    ignore : tuple of str, optional
        Keys for other consumers.

    Returns
    -------
    params : VirtualDriverParams
        The driver.
    extra : dict
        ``seed`` (int) and ``design_speed_mps`` (float, 0 = use the trial speed).
    """
    setup = driver_setup_from_mapping(mapping, source=source, ignore=ignore)
    return setup.params, {'seed': setup.seed, 'design_speed_mps': setup.design_speed_mps}


def speed_choice_defaults() -> dict[str, Any]:
    """Defaults of the scalar `SPEED_CHOICE_KEYS` (the lists have none): disabled, Table 2.1."""
    return SPEED_CHOICE.defaults()


def speed_choice_from_mapping(mapping: Mapping[str, Any] | None, *,
                              source: str) -> SpeedChoiceParams | None:
    """A virtual driver's speed choice from the ``speed_choice:`` mapping of its parameters.

    Parameters
    ----------
    mapping : Mapping or None
        Keys of `SPEED_CHOICE_KEYS` (``a4_mps``... eq. 2.3; the three ``weight_*`` lists
        give the steering-weight schedule row by row). None or ``enabled: false``: no
        speed choice.
    source : str
        For messages.

    Returns
    -------
    SpeedChoiceParams or None
        None when disabled.
    """
    if not mapping or not mapping.get('enabled', False):
        return None
    params: SpeedChoiceParams | None = SPEED_CHOICE.load(mapping, source=source)
    return params
