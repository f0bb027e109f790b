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

``speed_mps: 0`` is free speed choice (pedals); such a trial ends at the end of the road.
Paths are relative to the session file's directory's parent's parent (the repository) when
they do not exist relative to the current directory.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from driver_sim.errors import ConfigError
from driver_sim.experiment.can_session import CanSection, can_section
from driver_sim.io.road_spec import RoadSpec
from driver_sim.trial_info import TRIAL_DEFAULTS

__all__ = ['STEERING_SOURCES', 'Session', 'Trial', 'load_session']

STEERING_SOURCES = ('human', 'virtual')
_SESSION_KEYS = ('session', 'description', 'subject', 'steering', 'clock_mode', 'driver',
                 'vehicle', 'warmup_s', 'road', 'trials', 'initial_speed_mps', 'rate_hz',
                 'state_rate_hz', 'can', 'speed_choice')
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

    def __post_init__(self) -> None:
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


def _resolve(path: str, base: Path) -> str:
    p = Path(path)
    if p.is_absolute() or p.exists():
        return str(p)
    for root in (base, base.parent, base.parent.parent):
        if (root / p).exists():
            return str(root / p)
    return str(p)


def load_session(path: str | Path) -> Session:
    """Read a session file.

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
        On unknown keys, missing trials or impossible combinations.
    """
    p = Path(path)
    try:
        doc = yaml.safe_load(p.read_text())
    except FileNotFoundError:
        raise ConfigError(f'session file {p} does not exist; see params/experiments/') from None
    except yaml.YAMLError as err:
        raise ConfigError(f'{p} is not valid YAML: {err}') from err
    if not isinstance(doc, dict):
        raise ConfigError(f'{p}: a session file is a mapping with a trials: list')
    unknown = sorted(set(doc) - set(_SESSION_KEYS))
    if unknown:
        raise ConfigError(f'{p}: unknown key(s) {", ".join(unknown)}; valid keys: '
                          f'{", ".join(_SESSION_KEYS)}')
    road_defaults = dict(doc.get('road') or {})
    warmup = float(doc.get('warmup_s', TRIAL_DEFAULTS.warmup_s))
    init_speed = float(doc.get('initial_speed_mps', TRIAL_DEFAULTS.initial_speed_mps))
    trials = []
    for i, t in enumerate(doc.get('trials') or []):
        if not isinstance(t, dict):
            raise ConfigError(f'{p}: trial {i} must be a mapping')
        bad = sorted(set(t) - set(_TRIAL_KEYS))
        if bad:
            raise ConfigError(f'{p}: trial {i}: unknown key(s) {", ".join(bad)}; valid: '
                              f'{", ".join(_TRIAL_KEYS)}')
        for key in ('speed_mps', 'width_m'):
            if key not in t:
                raise ConfigError(f'{p}: trial {i} is missing {key}')
        width = float(t['width_m'])
        spec = {**road_defaults, 'width_m': width, **(t.get('road') or {})}
        if spec.get('path'):
            spec['path'] = _resolve(str(spec['path']), p.parent)
        try:
            road = RoadSpec(**spec)
        except TypeError as err:
            raise ConfigError(f'{p}: trial {i} road: {err}; valid keys: '
                              f'{", ".join(f.name for f in dataclasses.fields(RoadSpec))}') \
                from err
        trials.append(Trial(index=i, track=int(t.get('track', i + 1)),
                            speed_mps=float(t['speed_mps']), width_m=width, road=road,
                            warmup_s=float(t.get('warmup_s', warmup)),
                            initial_speed_mps=float(t.get('initial_speed_mps', init_speed)),
                            max_duration_s=float(t.get('max_duration_s',
                                                       TRIAL_DEFAULTS.max_duration_s))))
    return Session(
        name=str(doc.get('session', p.stem)), trials=tuple(trials),
        subject=str(doc.get('subject', '')), steering=str(doc.get('steering', 'virtual')),
        clock_mode=str(doc.get('clock_mode', 'accelerated')),
        driver=_resolve(str(doc.get('driver', 'params/drivers/typical.yaml')), p.parent),
        vehicle=_resolve(str(doc.get('vehicle', 'params/vehicle.yaml')), p.parent),
        speed_choice=_resolve(str(doc['speed_choice']), p.parent)
        if doc.get('speed_choice') else '',
        description=str(doc.get('description', '')), rate_hz=float(doc.get('rate_hz', 500.0)),
        state_rate_hz=float(doc.get('state_rate_hz', 100.0)),
        source=str(p), can=can_section(doc.get('can'), source=str(p), base=p.parent))
