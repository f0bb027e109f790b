# SPDX-License-Identifier: Apache-2.0
"""The trial contract: what a trial event says about its trial, typed, with one default each.

The experiment runner publishes it as the ``metadata_json`` of a ``TrialEvent``
(`nodes.convert.trial_event`), every node decodes it once (`nodes.convert.trial_from_msg`),
and the recorder writes it into the trial's bag (metadata.yaml ``custom_data``), where the
offline readers find it again (`io.bag.BagMetadata.trial`). No ROS here: nodes, the runner,
``io`` and ``sim`` all import it.

Decoding is strict: a key that is not a field of `TrialInfo` (nor one of the legacy keys
older bags hold), or a value of the wrong type, is a ConfigError naming the key; a missing
key takes the field's default, so bags written before a field existed still read.
"""

from __future__ import annotations

import dataclasses
import json
import typing
from dataclasses import dataclass, field
from typing import Any

from driver_sim.errors import ConfigError

__all__ = ['TRIAL_DEFAULTS', 'TRIAL_EVENTS', 'TRIAL_OUTCOMES', 'TrialInfo']

#: The events a trial has, in order.
TRIAL_EVENTS = ('start', 'end')
#: How a trial ended (its end event; '' on the start event and in older bags).
TRIAL_OUTCOMES = ('', 'completed', 'aborted')

#: Keys older bags hold that are no field any more: key -> the field it duplicated.
_LEGACY = {'index': 'trial_index'}


@dataclass(frozen=True, slots=True)
class TrialInfo:
    """One trial of a session, as its trial event and its bag describe it.

    The fields a node acts on come first (identity, speed, timing); then what is recorded
    for the analysis (who, how, which files); the nested records (``road``, ``vehicle``,
    ``driver``, ...) are JSON objects kept as they were written.

    Attributes
    ----------
    run_id : str
        The experiment run that published the event (uuid4 hex; '' standalone and in bags
        from before runs had ids). A node given a ``run_id`` ignores trial events of any
        other run (`nodes.common.RunFilter`).
    session : str
        Session id ('standalone' for a recorder with no runner, 'simulation' offline).
    trial_index : int
        0-based position in the session.
    trial_count : int
        Trials in the session (0: unknown); the display shows "session complete" after
        the last.
    event : str
        The trial event this came with: ``start`` or ``end``.
    track : int or None
        Track number as in Table 5.1; None when there is none (the bag is then named
        ``trial_NN`` without ``_track_MM``).
    speed_mps : float
        Fixed speed U [m/s]; 0 for free speed choice with the pedals.
    width_m : float or None
        Lane width W [m], if known.
    warmup_s : float
        Leading data flagged as warm-up and left out of the statistics [s] (section 5.1.2).
    initial_speed_mps : float
        Start speed of a free-speed trial [m/s].
    max_duration_s : float
        A free-speed trial's longest duration [s] (0: the road's length at 5 m/s).
    duration_s : float
        Driving time at the fixed speed [s] (0 for free speed: until the end of the road).
    time_limit_s : float
        When the vehicle ends the trial at the latest [s]; 0: no limit.
    start_time_s : float
        Simulation time of the trial's first tick [s] (the trial event's stamp).
    driver_period_s : float or None
        Driver sample period T [s] of the run, if recorded.
    rate_hz : float or None
        Vehicle integration rate [Hz] of the run, if recorded.
    road_seed : int or None
        Seed of a generated road.
    noise_seed : int or None
        Seed of an offline simulation's driver noise.
    road : dict or None
        The road to drive: `io.road_spec.RoadSpec` fields (runner; road_server builds
        it), or the road's name and metadata (an offline simulation). None: the road
        server keeps its own.
    subject, description, steering, clock_mode, source : str
        Subject id; free text; ``human`` / ``virtual``; ``realtime`` / ``accelerated`` /
        ``offline``; the program that wrote an offline bag.
    session_file, vehicle_file, git_revision : str
        The session and vehicle files, and the source revision, of the run.
    started_wall, salvaged_from : str
        Wall-clock start of a standalone recording; the damaged bag a salvaged one came
        from.
    vehicle, node_parameters, driver, speed_choice : dict
        Vehicle parameters; every node's parameters; the virtual driver (``file``,
        ``truth``); its speed choice (``file`` and parameters).
    outcome : str
        One of `TRIAL_OUTCOMES`: the end event says ``completed`` or ``aborted`` (the
        subject pressed Esc or closed the display window); the recorder writes it into the
        bag's metadata when it closes the bag.
    abort_reason : str
        Why an aborted trial was aborted (one line), '' otherwise.
    """

    run_id: str = ''
    session: str = ''
    trial_index: int = 0
    trial_count: int = 0
    event: str = 'start'
    track: int | None = None
    speed_mps: float = 0.0
    width_m: float | None = None
    warmup_s: float = 10.0
    initial_speed_mps: float = 20.0
    max_duration_s: float = 0.0
    duration_s: float = 0.0
    time_limit_s: float = 0.0
    start_time_s: float = 0.0
    driver_period_s: float | None = None
    rate_hz: float | None = None
    road_seed: int | None = None
    noise_seed: int | None = None
    road: dict[str, Any] | None = None
    subject: str = ''
    description: str = ''
    steering: str = ''
    clock_mode: str = ''
    source: str = ''
    session_file: str = ''
    vehicle_file: str = ''
    git_revision: str = ''
    started_wall: str = ''
    salvaged_from: str = ''
    vehicle: dict[str, Any] = field(default_factory=dict)
    node_parameters: dict[str, Any] = field(default_factory=dict)
    driver: dict[str, Any] = field(default_factory=dict)
    speed_choice: dict[str, Any] = field(default_factory=dict)
    outcome: str = ''
    abort_reason: str = ''

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            _check_type(f.name, value, _HINTS[f.name])
            if isinstance(value, int) and not isinstance(value, bool) \
                    and float in _kinds(_HINTS[f.name]):
                object.__setattr__(self, f.name, float(value))    # JSON 20 for 20.0
        if self.event not in TRIAL_EVENTS:
            raise ConfigError(f'trial event must be one of {", ".join(TRIAL_EVENTS)}, got '
                              f'{self.event!r}')
        if self.outcome not in TRIAL_OUTCOMES:
            raise ConfigError('trial outcome must be one of '
                              f'{", ".join(map(repr, TRIAL_OUTCOMES))}, got {self.outcome!r}')
        for name in ('speed_mps', 'warmup_s', 'initial_speed_mps', 'max_duration_s',
                     'duration_s', 'time_limit_s'):
            if not getattr(self, name) >= 0.0:
                raise ConfigError(f'trial {name} must be >= 0, got {getattr(self, name)!r}')

    # -- JSON -------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Every field, JSON-able (nested records copied)."""
        return {f.name: _copy(getattr(self, f.name)) for f in dataclasses.fields(self)}

    def to_json(self) -> str:
        """The JSON text of `to_dict` (``TrialEvent.metadata_json``, the bag's metadata)."""
        return json.dumps(self.to_dict(), default=str)

    @classmethod
    def from_dict(cls, values: dict[str, Any], *, source: str = 'trial metadata',
                  ) -> TrialInfo:
        """Strict decoding of a mapping; missing keys take their defaults.

        Raises
        ------
        ConfigError
            On a key that is no field (the message lists the valid ones) or a value of
            the wrong type, naming `source`.
        """
        if not isinstance(values, dict):
            raise ConfigError(f'{source} must be a JSON object, got {type(values).__name__}')
        known = set(_HINTS)
        kwargs: dict[str, Any] = {}
        for key, value in values.items():
            if key in _LEGACY:
                continue
            if key not in known:
                raise ConfigError(f'{source}: unknown key {key!r} (value {value!r}); valid keys: '
                                  f'{", ".join(_HINTS)}')
            kwargs[key] = value
        for key, target in _LEGACY.items():    # a bag with only the legacy spelling
            if key in values and target not in values:
                kwargs[target] = values[key]
        try:
            return cls(**kwargs)
        except ConfigError as err:
            raise ConfigError(f'{source}: {err}; write trial metadata with '
                              'TrialInfo.to_json()') from err

    @classmethod
    def from_json(cls, text: str, *, source: str = 'trial metadata') -> TrialInfo:
        """Strict decoding of `to_json` text ('' is all defaults); see `from_dict`."""
        try:
            values = json.loads(text) if text.strip() else {}
        except json.JSONDecodeError as err:
            raise ConfigError(f'{source} is not JSON ({err}): {text[:80]!r}') from err
        return cls.from_dict(values, source=source)

    @classmethod
    def from_event(cls, metadata_json: str, *, session: str, trial_index: int, event: str,
                   speed_mps: float, warmup_s: float, start_time_s: float,
                   source: str = 'trial event') -> TrialInfo:
        """A trial event's metadata with the event's own fields (which win) merged in."""
        info = cls.from_json(metadata_json, source=f'{source} metadata_json')
        try:
            return dataclasses.replace(info, session=str(session), trial_index=int(trial_index),
                                       event=str(event), speed_mps=float(speed_mps),
                                       warmup_s=float(warmup_s),
                                       start_time_s=float(start_time_s))
        except ConfigError as err:
            raise ConfigError(f'{source}: {err}') from err


_HINTS: dict[str, Any] = typing.get_type_hints(TrialInfo)


def _copy(value: Any) -> Any:
    return json.loads(json.dumps(value, default=str)) if isinstance(value, dict) else value


def _kinds(hint: Any) -> tuple[type, ...]:
    args = typing.get_args(hint)
    if not args or typing.get_origin(hint) is dict:
        return (typing.get_origin(hint) or hint,)
    return tuple(typing.get_origin(a) or a for a in args)


def _matches(value: Any, kind: type) -> bool:
    if kind is type(None):
        return value is None
    if isinstance(value, bool):
        return kind is bool
    if kind is float:
        return isinstance(value, (int, float))
    return isinstance(value, kind)


def _check_type(key: str, value: Any, hint: Any) -> None:
    kinds = _kinds(hint)
    if not any(_matches(value, k) for k in kinds):
        names = ' or '.join('null' if k is type(None) else k.__name__ for k in kinds)
        raise ConfigError(f'trial {key} must be {names}, got {value!r} '
                          f'({type(value).__name__})')


#: Every default, once: ``TRIAL_DEFAULTS.warmup_s`` is the warm-up a trial has unless set.
TRIAL_DEFAULTS = TrialInfo()
