# SPDX-License-Identifier: Apache-2.0
"""Parameter files: ROS 2 ``--params-file`` YAML read into the core's frozen dataclasses.

One file format serves the nodes (``--ros-args --params-file``) and the offline tools::

    vehicle_dynamics:            # node name, or /** for every node
      ros__parameters:
        mass_kg: 1673.0          # floats need a decimal point, as rclpy insists

Keys are the dataclass field names (unit in the name, SI). Unknown keys, missing required
keys and wrongly typed values are errors that name the file, the key and the fix.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import yaml

from driver_sim.core.driver_model import DriverParams
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.noise import NoiseParams
from driver_sim.core.speed_control import SpeedChoiceParams
from driver_sim.core.vehicle_model import VehicleParams
from driver_sim.errors import ConfigError

__all__ = [
    'DRIVER_KEYS',
    'SPEED_CHOICE_KEYS',
    'VEHICLE_KEYS',
    'dataclass_from_mapping',
    'driver_mapping',
    'load_params',
    'params_for',
    'speed_choice_defaults',
    'speed_choice_from_mapping',
    'vehicle_from_mapping',
    'virtual_driver_from_mapping',
]

T = TypeVar('T')

VEHICLE_KEYS = tuple(f.name for f in dataclasses.fields(VehicleParams))

#: Keys of a virtual-driver parameter set (params/drivers/*.yaml), with their types.
DRIVER_KEYS: dict[str, type] = {
    'model': str, 'q_y': float, 'q_theta': float, 'preview_time_s': float,
    'sample_period_s': float, 'delay_states': int, 'nms_freq_hz': float,
    'nms_damping': float, 'lead_freq_hz': float, 'lead_damping': float,
    'steer_weight': float, 'loop_delay_s': float, 'noise_rms_rad': float,
    'noise_colour': str, 'noise_entry': str, 'max_steer_rad': float, 'seed': int,
    'design_speed_mps': float,
}
_DRIVER_REQUIRED = ('model', 'q_y', 'q_theta')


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
        If the file is missing, not YAML, or not in the ``node: ros__parameters:`` form.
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
    return out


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


def _check_type(key: str, value: Any, kind: type, source: str) -> Any:
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, float):
            hint = f'; write {value}.0' if isinstance(value, int) else ''
            raise ConfigError(f'{source}: {key} must be a float, got {value!r}{hint}')
        return value
    if kind is int and (isinstance(value, bool) or not isinstance(value, int)):
        raise ConfigError(f'{source}: {key} must be an integer, got {value!r}')
    if kind is str and not isinstance(value, str):
        raise ConfigError(f'{source}: {key} must be a string, got {value!r}')
    if kind is bool and not isinstance(value, bool):
        raise ConfigError(f'{source}: {key} must be true or false, got {value!r}')
    return value


def _check_keys(mapping: Mapping[str, Any], valid: Iterable[str], required: Iterable[str],
                ignore: Iterable[str], source: str, hint: str) -> None:
    """ConfigError on unknown keys (listing the valid ones) or missing required keys."""
    valid = list(valid)
    unknown = sorted(set(mapping) - set(valid) - set(ignore))
    if unknown:
        raise ConfigError(f'{source}: unknown key(s) {", ".join(unknown)}; valid keys: '
                          f'{", ".join(valid)}')
    missing = [k for k in required if k not in mapping]
    if missing:
        raise ConfigError(f'{source}: missing key(s) {", ".join(missing)}; {hint}')


def dataclass_from_mapping(cls: type[T], mapping: Mapping[str, Any], *, source: str,
                           required: tuple[str, ...] = (),
                           ignore: tuple[str, ...] = ()) -> T:
    """Build a frozen dataclass from a parameter mapping, strictly.

    Parameters
    ----------
    cls : type
        The dataclass.
    mapping : Mapping
        Keys are field names.
    source : str
        Where the mapping came from, for messages (a file and node).
    required : tuple of str, optional
        Keys that must be present.
    ignore : tuple of str, optional
        Keys that belong to someone else and are skipped.

    Returns
    -------
    instance of `cls`

    Raises
    ------
    ConfigError
        On an unknown key (the valid ones are listed), a missing required key or a value of
        the wrong type; the dataclass's own checks raise ConfigError on bad values.
    """
    fields = {f.name: f for f in dataclasses.fields(cls)  # type: ignore[arg-type]
              if f.init}
    _check_keys(mapping, fields, required, ignore, source,
                'add them (units are in the names)')
    kwargs = {}
    for key, value in mapping.items():
        if key in ignore:
            continue
        default = fields[key].default
        kind = type(default) if default is not dataclasses.MISSING and default is not None \
            else float
        kwargs[key] = _check_type(key, value, kind, source)
    return cls(**kwargs)


def vehicle_from_mapping(mapping: Mapping[str, Any], *, source: str,
                         ignore: tuple[str, ...] = ()) -> VehicleParams:
    """A complete vehicle parameter set (every field of VehicleParams is required)."""
    return dataclass_from_mapping(VehicleParams, mapping, source=source,
                                  required=VEHICLE_KEYS, ignore=ignore)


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
    _check_keys(mapping, DRIVER_KEYS, _DRIVER_REQUIRED, ignore, source,
                'a driver needs model, q_y [1/m^2] and q_theta [1/rad^2]')
    m = {k: _check_type(k, v, DRIVER_KEYS[k], source) for k, v in mapping.items()
         if k in DRIVER_KEYS}
    driver_keys = ('model', 'q_y', 'q_theta', 'preview_time_s', 'sample_period_s',
                   'delay_states', 'nms_freq_hz', 'nms_damping', 'lead_freq_hz',
                   'lead_damping', 'steer_weight')
    driver = DriverParams(**{k: m[k] for k in driver_keys if k in m})
    noise = NoiseParams(rms_rad=m.get('noise_rms_rad', 0.0), colour=m.get('noise_colour', 'M'))
    vdp = VirtualDriverParams(driver=driver, loop_delay_s=m.get('loop_delay_s', 0.0),
                              noise=noise, noise_entry=m.get('noise_entry') or None,
                              max_steer_rad=m.get('max_steer_rad', 3.0 * np.pi))
    return vdp, {'seed': m.get('seed', 0), 'design_speed_mps': m.get('design_speed_mps', 0.0)}


#: Keys under ``speed_choice:`` of a virtual driver's parameters (ROS: ``speed_choice.<key>``).
SPEED_CHOICE_KEYS: dict[str, type] = {
    'enabled': bool, 'a4_mps': float, 'b4_m2ps': float, 'c4_1ps': float, 'd4_mps': float,
    'max_speed_mps': float, 'decel_mps2': float, 'lookahead_s': float,
    'time_constant_s': float, 'gain_speed_step_mps': float, 'weight_speeds_mps': list,
    'weight_q_y': list, 'weight_q_theta': list,
}
_SCHEDULE_KEYS = ('weight_speeds_mps', 'weight_q_y', 'weight_q_theta')
_SPEED_SCALARS = ('max_speed_mps', 'decel_mps2', 'lookahead_s', 'time_constant_s',
                  'gain_speed_step_mps')


def speed_choice_defaults() -> dict[str, Any]:
    """Defaults of the scalar `SPEED_CHOICE_KEYS` (the lists have none): disabled, Table 2.1."""
    base = SpeedChoiceParams()
    return {'enabled': False, **base.coefficients,
            **{k: getattr(base, k) for k in _SPEED_SCALARS}}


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
    _check_keys(mapping, SPEED_CHOICE_KEYS, (), (), source, '')
    m: dict[str, Any] = {}
    for k, v in mapping.items():
        if SPEED_CHOICE_KEYS[k] is list:
            if not isinstance(v, (list, tuple)) or not all(
                    isinstance(x, float) and not isinstance(x, bool) for x in v):
                raise ConfigError(f'{source}: speed_choice.{k} must be a list of floats, got '
                                  f'{v!r}')
            m[k] = [float(x) for x in v]
        else:
            m[k] = _check_type(f'speed_choice.{k}', v, SPEED_CHOICE_KEYS[k], source)
    rows = [m.get(k, []) for k in _SCHEDULE_KEYS]
    if len({len(r) for r in rows}) != 1:
        raise ConfigError(f'{source}: speed_choice.weight_speeds_mps, weight_q_y and '
                          f'weight_q_theta must have one length, got {[len(r) for r in rows]}')
    base = SpeedChoiceParams()
    coef = {k: m[k] for k in base.coefficients if k in m}
    kwargs = {k: m[k] for k in _SPEED_SCALARS if k in m}
    return SpeedChoiceParams(coefficients={**base.coefficients, **coef},
                             weight_schedule=tuple(zip(*rows)), **kwargs)
