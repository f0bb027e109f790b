# SPDX-License-Identifier: Apache-2.0
"""Every parameter set of a file or a node, read off its dataclasses (STYLE R22).

A `ParamGroup` lists the keys of one parameter set (the driver, its speed choice, the
vehicle, the road; the CAN bus, bridge, device and emulator are in ``nodes.can_params``)
as `Param` s whose type, default, unit, range and doc come from the dataclass fields
(`driver_sim.core.param_meta.param`); the few keys that are no field (a driver's
``seed``, ``speed_choice.enabled``) are declared here, once. Both paths use a group the same way:

* offline, `ParamGroup.load` checks a file's mapping (unknown keys, missing required keys,
  types, ranges, choices) and builds the dataclass;
* in the graph, ``nodes.common.declare_group`` declares each `Param` as a ROS parameter (the
  default, ``description`` with the unit, the range) and passes the values it receives to
  the same `ParamGroup.load`.

So a default, unit or range lives in its dataclass only, and one file builds one object
whichever path reads it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from driver_sim.core.driver_model import DriverParams
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.noise import NoiseParams
from driver_sim.core.param_meta import ParamMeta, param, param_meta
from driver_sim.core.path_error_speed import PathErrorChoiceParams
from driver_sim.core.speed_control import (
    COEFFICIENT_META,
    WEIGHT_SCHEDULE_META,
    WIDTH_SCHEDULE_META,
    SpeedChoiceParams,
)
from driver_sim.core.speed_models import TABLE_2_1
from driver_sim.core.vehicle_model import VehicleParams
from driver_sim.errors import ConfigError
from driver_sim.io.road_spec import RoadSpec

__all__ = [
    'DRIVER',
    'GROUPS',
    'ROAD',
    'SPEED_CHOICE',
    'VEHICLE',
    'DriverSetup',
    'Param',
    'ParamGroup',
    'field_param',
    'fields_of',
]

_KINDS: dict[str, type] = {'float': float, 'int': int, 'str': str, 'bool': bool}


@dataclass(frozen=True, slots=True)
class Param:
    """One key of a parameter file, one ROS parameter.

    Attributes
    ----------
    name : str
        The key (= the ROS parameter name without the group's prefix).
    kind : type
        float, int, str, bool, or list (a list of floats).
    default : object
        The dataclass's default; None: unset (the dataclass's None, or no default).
    meta : ParamMeta
        Unit, doc, range, choices.
    required : bool
        A file (and a node's parameters) must give it.
    """

    name: str
    kind: type
    default: Any
    meta: ParamMeta
    required: bool = False

    @property
    def description(self) -> str:
        """The ROS description: doc, unit, choices and range (``'T [s], in [0.001, 0.5]'``)."""
        text = self.meta.doc
        if self.meta.unit:
            text += f' [{self.meta.unit}]'
        if self.meta.choices:
            text += f'; one of {", ".join(self.meta.choices)}'
        if self.meta.range is not None:
            text += f'; in [{self.meta.range[0]:g}, {self.meta.range[1]:g}]'
        if self.required:
            text += '; required'
        return text

    def check(self, value: Any, source: str, prefix: str = '') -> Any:
        """`value` if it has the right type and lies in range and choices, else ConfigError."""
        key = prefix + self.name
        if self.kind is list:
            if not isinstance(value, (list, tuple)) or not all(
                    isinstance(x, float) and not isinstance(x, bool) for x in value):
                raise ConfigError(f'{source}: {key} must be a list of floats, got {value!r}; '
                                  'write e.g. [20.0, 40.0]')
            return [float(x) for x in value]
        if self.kind is float:
            if isinstance(value, bool) or not isinstance(value, float):
                hint = f'; write {value}.0' if isinstance(value, int) else ''
                raise ConfigError(f'{source}: {key} must be a float, got {value!r}{hint}')
        elif self.kind is int and (isinstance(value, bool) or not isinstance(value, int)):
            raise ConfigError(f'{source}: {key} must be an integer, got {value!r}')
        elif self.kind is str and not isinstance(value, str):
            raise ConfigError(f'{source}: {key} must be a string, got {value!r}')
        elif self.kind is bool and not isinstance(value, bool):
            raise ConfigError(f'{source}: {key} must be true or false, got {value!r}')
        lo_hi = self.meta.range
        if lo_hi is not None and not lo_hi[0] <= value <= lo_hi[1]:
            raise ConfigError(f'{source}: {key} must be in [{lo_hi[0]:g}, {lo_hi[1]:g}] '
                              f'[{self.meta.unit}], got {value!r}')
        if self.meta.choices and value not in self.meta.choices and value != '':
            raise ConfigError(f'{source}: {key} must be one of {", ".join(self.meta.choices)}, '
                              f'got {value!r}')
        return value


def field_param(cls: type, field_name: str, *, name: str | None = None,
                required: bool = False) -> Param:
    """The Param of dataclass field `field_name` of `cls` (declared with ``param``).

    Parameters
    ----------
    cls : type
        The dataclass.
    field_name : str
        Its field.
    name : str, optional
        The key, if not the field's name (``noise_rms_rad`` for NoiseParams.rms_rad).
    required : bool, optional
        Whether files must give it.

    Returns
    -------
    Param
    """
    f = {f.name: f for f in dataclasses.fields(cls)}[field_name]
    meta = param_meta(f)
    if meta is None:
        raise TypeError(f'{cls.__name__}.{field_name} has no param() metadata')
    if f.default is not dataclasses.MISSING:
        default = f.default
    elif f.default_factory is not dataclasses.MISSING:
        default = f.default_factory()
    else:
        default = None
    annotation = str(f.type).split('|')[0].strip()
    return Param(name or field_name, _KINDS.get(annotation, str), default, meta, required)


@dataclass(frozen=True)
class ParamGroup:
    """The keys of one parameter set and how they build its object.

    Attributes
    ----------
    name : str
        What it is, for messages (``'driver'``).
    params : tuple of Param
        Its keys.
    build : callable
        Values (every key; None where unset) -> the object.
    prefix : str
        Of the ROS names (``'speed_choice.'``); files nest the keys under it instead.
    hint : str
        What to do when a required key is missing.
    """

    name: str
    params: tuple[Param, ...]
    build: Callable[[dict[str, Any]], Any]
    prefix: str = ''
    hint: str = ''

    @property
    def names(self) -> tuple[str, ...]:
        """The keys, in declaration order."""
        return tuple(p.name for p in self.params)

    def __getitem__(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(f'{self.name} has no parameter {name!r}; valid: {", ".join(self.names)}')

    def defaults(self) -> dict[str, Any]:
        """Key -> default, for the keys that have one."""
        return {p.name: p.default for p in self.params if p.default is not None}

    def load(self, mapping: Mapping[str, Any], *, source: str,
             ignore: Iterable[str] = ()) -> Any:
        """Check `mapping` and build the object.

        Parameters
        ----------
        mapping : Mapping
            Key -> value (a file's ``ros__parameters``, or what a node received).
        source : str
            Where it came from, for messages.
        ignore : iterable of str, optional
            Keys that belong to another group.

        Returns
        -------
        object
            What `build` makes.

        Raises
        ------
        ConfigError
            On an unknown key (the valid ones are listed), a missing required key, a value
            of the wrong type, out of range or not among the choices; the dataclass's own
            checks raise ConfigError on values that do not fit together.
        """
        ignore = set(ignore)
        unknown = sorted(set(mapping) - set(self.names) - ignore)
        if unknown:
            raise ConfigError(f'{source}: unknown key(s) {", ".join(unknown)}; valid keys: '
                              f'{", ".join(self.names)}')
        missing = [p.name for p in self.params if p.required and mapping.get(p.name) is None]
        if missing:
            raise ConfigError(f'{source}: missing key(s) {", ".join(missing)}; {self.hint}')
        values = {p.name: p.default for p in self.params}
        for p in self.params:
            if mapping.get(p.name) is not None:
                values[p.name] = p.check(mapping[p.name], source, self.prefix)
        return self.build(values)


def fields_of(cls: type, names: Iterable[str] | None = None, *, prefix: str = '',
            required: Iterable[str] = ()) -> tuple[Param, ...]:
    names = [f.name for f in dataclasses.fields(cls)] if names is None else list(names)
    req = set(required)
    return tuple(field_param(cls, n, name=prefix + n, required=n in req) for n in names)


# -- driver ---------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class DriverSetup:
    """A driver file: the driver, its noise seed and the speed it is designed for.

    Attributes
    ----------
    params : VirtualDriverParams
        The driver.
    seed : int
        Noise seed; trial k draws from ``default_rng([seed, k])``.
    design_speed_mps : float
        Speed the controller is designed for [m/s]; 0: the trial's.
    """

    params: VirtualDriverParams
    seed: int = param(0, unit='-', doc='noise seed (trial k: default_rng([seed, k]))',
                      range=(0, 2**31 - 1))
    design_speed_mps: float = param(0.0, unit='m/s', doc="design speed of the controller; 0: "
                                    "the trial's speed", range=(0.0, 200.0))


_DRIVER_FIELDS = tuple(f.name for f in dataclasses.fields(DriverParams))
_VIRTUAL_FIELDS = ('loop_delay_s', 'noise_entry', 'max_steer_rad')


def _build_driver(v: dict[str, Any]) -> DriverSetup:
    driver = DriverParams(**{k: v[k] for k in _DRIVER_FIELDS})
    noise = NoiseParams(rms_rad=v['noise_rms_rad'], colour=v['noise_colour'])
    params = VirtualDriverParams(driver=driver, loop_delay_s=v['loop_delay_s'], noise=noise,
                                 noise_entry=v['noise_entry'] or None,   # '': the model's
                                 max_steer_rad=v['max_steer_rad'])
    return DriverSetup(params, seed=v['seed'], design_speed_mps=v['design_speed_mps'])


#: A virtual driver (params/drivers/*.yaml; node virtual_driver): builds a DriverSetup.
DRIVER = ParamGroup(
    'driver',
    (*fields_of(DriverParams, required=('model', 'q_y', 'q_theta')),
     *fields_of(VirtualDriverParams, _VIRTUAL_FIELDS),
     field_param(NoiseParams, 'rms_rad', name='noise_rms_rad'),
     field_param(NoiseParams, 'colour', name='noise_colour'),
     *fields_of(DriverSetup, ('seed', 'design_speed_mps'))),
    _build_driver,
    hint='a driver needs model, q_y [1/m^2] and q_theta [1/rad^2] (see '
         'params/drivers/typical.yaml)')


# -- speed choice ---------------------------------------------------------------------------

_SPEED_SCALARS = ('max_speed_mps', 'decel_mps2', 'lookahead_s', 'time_constant_s',
                  'gain_speed_step_mps', 'model')
_PATH_ERROR_FIELDS = tuple(f.name for f in dataclasses.fields(PathErrorChoiceParams))
_ENABLED = Param('enabled', bool, False, ParamMeta(
    '', 'choose the speed with the pedals in free-speed trials (speed_mps 0)'))


def _build_speed_choice(v: dict[str, Any]) -> SpeedChoiceParams | None:
    if not v['enabled']:
        return None
    rows = [v[k] or [] for k in WEIGHT_SCHEDULE_META]
    if len({len(r) for r in rows}) != 1:
        raise ConfigError(f'speed_choice.{", ".join(WEIGHT_SCHEDULE_META)} must have one '
                          f'length, got {[len(r) for r in rows]}')
    wrows = [v[k] or [] for k in WIDTH_SCHEDULE_META]
    if len({len(r) for r in wrows}) != 1:
        raise ConfigError(f'speed_choice.{", ".join(WIDTH_SCHEDULE_META)} must have one '
                          f'length, got {[len(r) for r in wrows]}')
    return SpeedChoiceParams(coefficients={k: v[k] for k in COEFFICIENT_META},
                             weight_schedule=tuple(zip(*rows)),
                             width_schedule=tuple(zip(*wrows)),
                             path_error=PathErrorChoiceParams(
                                 **{k: v[k] for k in _PATH_ERROR_FIELDS}),
                             **{k: v[k] for k in _SPEED_SCALARS})


#: A virtual driver's speed choice (``speed_choice:`` in a file, ``speed_choice.*`` in ROS):
#: builds a SpeedChoiceParams, or None when not enabled.
SPEED_CHOICE = ParamGroup(
    'speed choice',
    (_ENABLED,
     *(Param(k, float, TABLE_2_1[k], m) for k, m in COEFFICIENT_META.items()),
     *fields_of(SpeedChoiceParams, _SPEED_SCALARS),
     *(Param(k, list, None, m) for k, m in WEIGHT_SCHEDULE_META.items()),
     *(Param(k, list, None, m) for k, m in WIDTH_SCHEDULE_META.items()),
     *fields_of(PathErrorChoiceParams)),
    _build_speed_choice, prefix='speed_choice.')


# -- vehicle --------------------------------------------------------------------------------

#: The vehicle (params/vehicle.yaml): builds a VehicleParams.
VEHICLE = ParamGroup('vehicle', fields_of(VehicleParams), lambda v: VehicleParams(**v),
                     hint='every vehicle key is required (see params/vehicle.yaml)')


# -- road -----------------------------------------------------------------------------------

#: The road_server's road (its parameters; experiment sessions' ``road:``): a RoadSpec.
ROAD = ParamGroup('road', fields_of(RoadSpec), lambda v: RoadSpec(**v))


#: Every group of the driver, vehicle and road, by name (the CAN groups: nodes.can_params,
#: which may import python-can; the offline tools never need it).
GROUPS = {g.name: g for g in (DRIVER, SPEED_CHOICE, VEHICLE, ROAD)}
