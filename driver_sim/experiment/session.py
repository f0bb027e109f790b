# SPDX-License-Identifier: Apache-2.0
"""Sessions and trials of an experiment (Odhams 2006, Table 5.1 and section 2.1.7).

A session file (``params/experiments/*.yaml``)::

    session: table5_1_session_01
    subject: '1'
    steering: human            # human (CAN wheel) or virtual (params/drivers/*.yaml)
    clock_mode: realtime       # realtime, or accelerated (virtual driver, lock-step)
    driver: params/drivers/typical.yaml
    speed_choice: ''           # free-speed virtual driver: params/drivers/speed_choice_*.yaml
    vehicle: params/vehicle.yaml
    warmup_s: 10.0             # data before this is flagged as warm-up (section 5.1.2)
    road: {kind: random, length_m: 4000.0, cutoff_cycles_per_m: 0.1}   # defaults
    trials:
      - {track: 1, speed_mps: 20.0, width_m: 2.5, road: {seed: 1001}}
    can: {interface: socketcan, channel: can0}   # steering: human; experiment.can_session
    display: window            # steering: human: window | offscreen | none (display_session)
    input: can                 # can | desk | joystick: who publishes the human's steer_cmd
    audio: on                  # on | none: speed tone and lane buzzer
    stall_timeout_s: 30.0      # fail the run if simulated time stops advancing this long
    online_identification:     # identify the driver while each trial runs (driver_identifier)
      {models: [G_I], delay_s: 0.2, noise_order: 2/2, update_period_s: 10.0, window_s: 0}

``speed_mps: 0`` is free speed choice (pedals); such a trial ends at the end of the road.
Paths are relative to the session file's directory's parent's parent (the repository) when
they do not exist relative to the current directory.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from driver_sim.errors import ConfigError
from driver_sim.experiment.can_session import CanSection, can_section
from driver_sim.experiment.display_session import DISPLAY_KEYS, DisplaySection, display_section
from driver_sim.io.road_spec import RoadSpec
from driver_sim.online.identifier import OnlineSpec
from driver_sim.trial_info import TRIAL_DEFAULTS

__all__ = ['DEFAULT_STALL_TIMEOUT_S', 'STEERING_SOURCES', 'Session', 'Trial',
           'check_stall_timeout', 'load_session']

STEERING_SOURCES = ('human', 'virtual')
_SESSION_KEYS = ('session', 'description', 'subject', 'steering', 'clock_mode', 'driver',
                 'vehicle', 'warmup_s', 'road', 'trials', 'initial_speed_mps', 'rate_hz',
                 'state_rate_hz', 'can', 'speed_choice', 'stall_timeout_s',
                 'online_identification', *DISPLAY_KEYS)
#: Wall time a trial's simulated time may stand still before the run fails [s].
DEFAULT_STALL_TIMEOUT_S = 30.0
_TRIAL_KEYS = ('track', 'speed_mps', 'width_m', 'road', 'warmup_s', 'initial_speed_mps',
               'max_duration_s')


@dataclass(frozen=True)
class Trial:
    """One track of a session.

    Attributes
    ----------
    index : int
        0-based position in the session.
    track : int
        Track number as in Table 5.1 (1-15).
    speed_mps : float
        Fixed speed U [m/s]; 0 for free speed choice with the pedals.
    width_m : float
        Lane width W [m].
    road : RoadSpec
        The road to generate.
    warmup_s : float
        Leading data flagged as warm-up [s].
    initial_speed_mps : float
        Start speed of a free-speed trial [m/s].
    max_duration_s : float
        A free-speed trial also ends after this long [s]; 0: the road's length at 5 m/s
        (so a driver who stops, or a virtual driver who leaves the road, cannot hold the
        session forever).
    """

    index: int
    track: int
    speed_mps: float
    width_m: float
    road: RoadSpec
    warmup_s: float = TRIAL_DEFAULTS.warmup_s
    initial_speed_mps: float = TRIAL_DEFAULTS.initial_speed_mps
    max_duration_s: float = TRIAL_DEFAULTS.max_duration_s

    @property
    def duration_s(self) -> float:
        """Driving time: the road's length at the fixed speed, 0 (until the end) if free."""
        return self.road.length_m / self.speed_mps if self.speed_mps > 0.0 else 0.0

    @property
    def time_limit_s(self) -> float:
        """When the vehicle ends the trial at the latest: `duration_s` at a fixed speed, else
        `max_duration_s` (default: the road's length at 5 m/s) [s]."""
        if self.speed_mps > 0.0:
            return self.duration_s
        return self.max_duration_s or self.road.length_m / 5.0


@dataclass(frozen=True)
class Session:
    """A session: one subject driving trials in order.

    Attributes
    ----------
    name : str
        Session id.
    trials : tuple of Trial
        In driving order.
    subject : str
        Subject id.
    steering : str
        ``human`` or ``virtual``.
    clock_mode : str
        ``realtime`` or ``accelerated``.
    driver : str
        Virtual driver preset (path) when steering is virtual.
    speed_choice : str
        Speed-choice file (path) of the virtual driver for free-speed trials; '' for none
        (then free-speed trials need a human on the pedals).
    vehicle : str
        Vehicle parameter file (path).
    description : str
        Free text.
    rate_hz : float
        Vehicle integration rate (500 Hz, section 2.1.2).
    state_rate_hz : float
        Accelerated mode only: rate at which vehicle states (and so lateral errors) are
        published and recorded (100 Hz); the integration stays at `rate_hz` and every driver
        instant is published. Real time always publishes every step.
    source : str
        The session file.
    extra : dict
        Anything else worth recording.
    can : CanSection
        How the human's wheel is reached (``can:``, see experiment.can_session).
    display : DisplaySection
        What the human sees, hears and drives with (``display``, ``input``, ``audio``,
        ``display_params``; see experiment.display_session).
    stall_timeout_s : float
        The run fails when a trial's simulated time stops advancing (or its bag is not
        closed) for this long [s of wall time], naming the node(s) that did not answer.
    online_identification : OnlineSpec or None
        Run ``driver_identifier`` (``online_identification:``; ``{}`` for the defaults: G_I,
        tau' = 0.2 s, [2/2], every 10 s): each bag then has the trial's ``driver_estimate`` s.
    """

    name: str
    trials: tuple[Trial, ...]
    subject: str = ''
    steering: str = 'virtual'
    clock_mode: str = 'accelerated'
    driver: str = 'params/drivers/typical.yaml'
    speed_choice: str = ''
    vehicle: str = 'params/vehicle.yaml'
    description: str = ''
    rate_hz: float = 500.0
    state_rate_hz: float = 100.0
    source: str = ''
    extra: dict[str, Any] = field(default_factory=dict)
    can: CanSection = field(default_factory=CanSection)
    display: DisplaySection = field(default_factory=DisplaySection)
    stall_timeout_s: float = DEFAULT_STALL_TIMEOUT_S
    online_identification: OnlineSpec | None = None

    def __post_init__(self) -> None:
        check_stall_timeout(self.stall_timeout_s, f'{self.source}: stall_timeout_s')
        if self.steering not in STEERING_SOURCES:
            raise ConfigError(f'{self.source}: steering must be one of '
                              f'{", ".join(STEERING_SOURCES)}, got {self.steering!r}')
        if self.clock_mode not in ('realtime', 'accelerated'):
            raise ConfigError(f'{self.source}: clock_mode must be realtime or accelerated, '
                              f'got {self.clock_mode!r}')
        if self.clock_mode == 'accelerated' and self.steering == 'human':
            raise ConfigError(f'{self.source}: a human cannot drive in accelerated time; use '
                              'clock_mode: realtime or steering: virtual')
        if self.speed_choice and self.steering != 'virtual':
            raise ConfigError(f'{self.source}: speed_choice is for a virtual driver; remove it '
                              'or set steering: virtual')
        if (self.clock_mode == 'accelerated' and not self.speed_choice
                and any(t.speed_mps <= 0.0 for t in self.trials)):
            raise ConfigError(f'{self.source}: free-speed trials (speed_mps: 0) in accelerated '
                              'time need a virtual driver that chooses its speed; add '
                              'speed_choice: params/drivers/speed_choice_table_2_1.yaml, or '
                              'run them in realtime with a human on the pedals')
        if not self.trials:
            raise ConfigError(f'{self.source}: a session needs at least one trial')
        if not 0.0 < self.state_rate_hz <= self.rate_hz:
            raise ConfigError(f'{self.source}: state_rate_hz must be in (0, rate_hz='
                              f'{self.rate_hz}], got {self.state_rate_hz}')

    def replace(self, **changes: Any) -> Session:
        """A copy with `changes` (e.g. ``steering='virtual'``), validated again."""
        return dataclasses.replace(self, **changes)


def check_stall_timeout(value: Any, what: str = 'stall_timeout_s') -> float:
    """A stall timeout [s]: finite and > 0, else ConfigError naming `what` and the value."""
    v = _number(value, f'{what} [s of wall time]', low_open=True)
    if v > 86400.0:
        raise ConfigError(f'{what} must be at most 86400 s (a day), got {value!r}')
    return v


def _resolve(path: str, base: Path) -> str:
    p = Path(path)
    if p.is_absolute() or p.exists():
        return str(p)
    for root in (base, base.parent, base.parent.parent):
        if (root / p).exists():
            return str(root / p)
    return str(p)


def _number(value: Any, what: str, *, low: float = 0.0, low_open: bool = False) -> float:
    """A finite float >= `low` (> `low` if `low_open`), or ConfigError naming `what`."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f'{what} must be a number, got {value!r}')
    v = float(value)
    if not np.isfinite(v) or v < low or (low_open and v == low):
        raise ConfigError(f'{what} must be a finite number {">" if low_open else ">="} {low:g}, '
                          f'got {value!r}')
    return v


def _integer(value: Any, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f'{what} must be an integer, got {value!r}')
    return int(value)


#: Road kinds whose shape a seed decides: a session must give every trial's seed, since a
#: forgotten one would silently make every track the same road.
_SEEDED_KINDS = ('random', 'chapter2')


def _road_spec(spec: dict[str, Any], where: str) -> RoadSpec:
    """A RoadSpec from a merged session/trial mapping, with typed values and named keys."""
    fields = {f.name: f for f in dataclasses.fields(RoadSpec)}
    unknown = sorted(set(spec) - set(fields))
    if unknown:
        raise ConfigError(f'{where} road: unknown key(s) {", ".join(unknown)}; valid keys: '
                          f'{", ".join(fields)}')
    kind = spec.get('kind', fields['kind'].default)
    if kind in _SEEDED_KINDS and 'seed' not in spec:
        raise ConfigError(f'{where} road: no seed; every {kind} road needs its own '
                          '(e.g. road: {seed: 1001}), or every track would be the same road')
    typed: dict[str, Any] = {}
    for key, value in spec.items():
        default = fields[key].default
        what = f'{where} road {key}'
        if isinstance(default, str):
            if not isinstance(value, str):
                raise ConfigError(f'{what} must be a string, got {value!r}')
            typed[key] = value
        elif isinstance(default, int):
            typed[key] = _integer(value, what)
        elif key in ('psd_exponent',):
            typed[key] = _number(value, what, low=-np.inf)
        else:
            typed[key] = _number(value, what, low_open=key != 'psd_magnitude')
    return RoadSpec(**typed)


def load_session(path: str | Path) -> Session:
    """Read a session file.

    Every value is checked here, before any node starts: numbers are finite and in range,
    lanes wider than the vehicle, every random road has its seed, and a fixed-speed track
    lasts longer than its warm-up.

    Parameters
    ----------
    path : str or Path
        ``params/experiments/<name>.yaml``.

    Returns
    -------
    Session
        Validated; road specs merged from the session defaults and each trial.

    Raises
    ------
    ConfigError
        On unknown keys, missing trials, values of the wrong type or range, or impossible
        combinations (each message names the trial and key).
    """
    p = Path(path)
    try:
        doc = yaml.safe_load(p.read_text())
    except FileNotFoundError:
        raise ConfigError(f'session file {p} does not exist; see params/experiments/') from None
    except UnicodeDecodeError as err:
        raise ConfigError(f'{p} is not a text (YAML) file ({err.reason}); a session file is '
                          'YAML, see params/experiments/') from None
    except yaml.YAMLError as err:
        raise ConfigError(f'{p} is not valid YAML: {err}') from err
    if not isinstance(doc, dict):
        raise ConfigError(f'{p}: a session file is a mapping with a trials: list')
    unknown = sorted(set(doc) - set(_SESSION_KEYS))
    if unknown:
        raise ConfigError(f'{p}: unknown key(s) {", ".join(unknown)}; valid keys: '
                          f'{", ".join(_SESSION_KEYS)}')
    road_defaults = doc.get('road') or {}
    if not isinstance(road_defaults, dict):
        raise ConfigError(f'{p}: road must be a mapping of road keys, got {road_defaults!r}')
    warmup = _number(doc.get('warmup_s', TRIAL_DEFAULTS.warmup_s), f'{p}: warmup_s')
    init_speed = _number(doc.get('initial_speed_mps', TRIAL_DEFAULTS.initial_speed_mps),
                         f'{p}: initial_speed_mps', low_open=True)
    vehicle = _resolve(str(doc.get('vehicle', 'params/vehicle.yaml')), p.parent)
    vehicle_width = _vehicle_width_m(vehicle)
    trials_doc = doc.get('trials') or []
    if not isinstance(trials_doc, list):
        raise ConfigError(f'{p}: trials must be a list of trial mappings')
    trials = []
    for i, t in enumerate(trials_doc):
        where = f'{p}: trial {i}'
        if not isinstance(t, dict):
            raise ConfigError(f'{where} must be a mapping')
        bad = sorted(set(t) - set(_TRIAL_KEYS))
        if bad:
            raise ConfigError(f'{where}: unknown key(s) {", ".join(bad)}; valid: '
                              f'{", ".join(_TRIAL_KEYS)}')
        for key in ('speed_mps', 'width_m'):
            if key not in t:
                raise ConfigError(f'{where} is missing {key}')
        speed = _number(t['speed_mps'], f'{where} speed_mps [m/s] (0: free speed)')
        width = _number(t['width_m'], f'{where} width_m [m]', low_open=True)
        if width <= vehicle_width:
            raise ConfigError(f'{where} width_m {width:g} m is not wider than the vehicle '
                              f'({vehicle_width:g} m, vehicle_width_m in {vehicle}): the '
                              'buzzer would sound all the time; use a wider lane')
        trial_road = t.get('road') or {}
        if not isinstance(trial_road, dict):
            raise ConfigError(f'{where} road must be a mapping, got {trial_road!r}')
        spec = {**road_defaults, 'width_m': width, **trial_road}
        if spec.get('path'):
            spec['path'] = _resolve(str(spec['path']), p.parent)
        road = _road_spec(spec, where)
        trial_warmup = _number(t.get('warmup_s', warmup), f'{where} warmup_s')
        trial = Trial(index=i, track=_integer(t.get('track', i + 1), f'{where} track'),
                      speed_mps=speed, width_m=width, road=road, warmup_s=trial_warmup,
                      initial_speed_mps=_number(t.get('initial_speed_mps', init_speed),
                                                f'{where} initial_speed_mps',
                                                low_open=True),
                      max_duration_s=_number(
                          t.get('max_duration_s', TRIAL_DEFAULTS.max_duration_s),
                          f'{where} max_duration_s'))
        if road.kind in ('random', 'straight') and speed > 0.0 \
                and trial.duration_s <= trial_warmup:
            raise ConfigError(f'{where}: its {road.length_m:g} m road lasts '
                              f'{trial.duration_s:.1f} s at {speed:g} m/s, not longer than its '
                              f'{trial_warmup:g} s warm-up; lengthen road length_m beyond '
                              f'{speed * trial_warmup:.0f} m')
        trials.append(trial)
    return Session(
        name=str(doc.get('session', p.stem)), trials=tuple(trials),
        subject=str(doc.get('subject', '')), steering=str(doc.get('steering', 'virtual')),
        clock_mode=str(doc.get('clock_mode', 'accelerated')),
        driver=_resolve(str(doc.get('driver', 'params/drivers/typical.yaml')), p.parent),
        vehicle=vehicle,
        speed_choice=_resolve(str(doc['speed_choice']), p.parent)
        if doc.get('speed_choice') else '',
        description=str(doc.get('description', '')),
        rate_hz=_number(doc.get('rate_hz', 500.0), f'{p}: rate_hz', low_open=True),
        state_rate_hz=_number(doc.get('state_rate_hz', 100.0), f'{p}: state_rate_hz',
                              low_open=True),
        source=str(p), can=can_section(doc.get('can'), source=str(p), base=p.parent),
        display=display_section(doc, source=str(p), steering=str(doc.get('steering',
                                                                          'virtual')),
                                resolve=lambda path: _resolve(path, p.parent)),
        stall_timeout_s=check_stall_timeout(
            doc.get('stall_timeout_s', DEFAULT_STALL_TIMEOUT_S), f'{p}: stall_timeout_s'),
        online_identification=OnlineSpec.from_mapping(
            doc['online_identification'], where=f'{p}: online_identification')
        if 'online_identification' in doc and doc['online_identification'] is not False
        else None)


def _vehicle_width_m(vehicle_file: str) -> float:
    """W_v of the session's vehicle file (the default vehicle's if the file does not say)."""
    from driver_sim.core.vehicle_model import DEFAULT_VEHICLE
    from driver_sim.io.params_file import params_for

    if not Path(vehicle_file).is_file():
        raise ConfigError(f'vehicle file {vehicle_file} does not exist; see params/vehicle.yaml')
    width = params_for(vehicle_file, '/**').get('vehicle_width_m', DEFAULT_VEHICLE.vehicle_width_m)
    return _number(width, f'{vehicle_file}: vehicle_width_m', low_open=True)
