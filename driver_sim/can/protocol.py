# SPDX-License-Identifier: Apache-2.0
"""The wheel's CAN protocol as data: a DBC file and a mapping of its signals to roles.

A mapping file (``params/can/sim_wheel.yaml``) names the DBC and, for each frame group, the
DBC message and which signal plays which role, with the conversion to SI units::

    dbc: sim_wheel.dbc                       # relative to the mapping file
    frames:
      wheel:                                 # device -> host
        message: WHEEL_STATE
        roles:
          angle: {signal: WheelAngle, scale: 0.017453292519943295, sign: 1.0, offset: 0.0}
          counter: {signal: Counter}

A role value is ``sign * scale * physical + offset``, where ``physical`` is what cantools
decodes with the DBC's own factor and offset (e.g. degrees) and the role value is SI (rad).
Groups and roles (required ones starred):

========  ==============  ===============================================================
group     direction       roles
========  ==============  ===============================================================
wheel*    device -> host  angle* [rad], rate [rad/s], motor_torque [N m], counter
pedals    device -> host  throttle [0-1], brake [0-1], counter
status    device -> host  status (0 = OK), enabled (motor on), counter
torque*   host -> device  torque* [N m], enable, counter
========  ==============  ===============================================================

``counter``, ``status``, ``enable`` and ``enabled`` are integers taken as they are; they
accept no scale, sign or offset. Frames are decoded and encoded by cantools only.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can
import cantools
import yaml

from driver_sim.errors import ConfigError

__all__ = [
    'DEVICE_GROUPS',
    'FRAME_ERRORS',
    'GROUP_ROLES',
    'HOST_GROUPS',
    'CanProtocol',
    'Decoded',
    'RoleMap',
    'default_mapping_path',
    'load_protocol',
]

#: Roles of each frame group; the first one is required where the group is.
GROUP_ROLES: dict[str, tuple[str, ...]] = {
    'wheel': ('angle', 'rate', 'motor_torque', 'counter'),
    'pedals': ('throttle', 'brake', 'counter'),
    'status': ('status', 'enabled', 'counter'),
    'torque': ('torque', 'enable', 'counter'),
}
DEVICE_GROUPS = ('wheel', 'pedals', 'status')
HOST_GROUPS = ('torque',)
_REQUIRED_GROUPS = ('wheel', 'torque')
_REQUIRED_ROLES = {'wheel': 'angle', 'torque': 'torque'}
_INTEGER_ROLES = frozenset({'counter', 'status', 'enable', 'enabled'})
_ROLE_KEYS = ('signal', 'scale', 'sign', 'offset')

#: Why a received frame was refused (Decoded.error).
FRAME_ERRORS = ('unknown_id', 'wrong_length', 'malformed', 'out_of_range')


@dataclass(frozen=True, slots=True)
class RoleMap:
    """One role's signal and its conversion ``si = sign * scale * physical + offset``.

    Attributes
    ----------
    role : str
        Role name (``angle``, ``torque``, ...).
    signal : str
        DBC signal name.
    scale : float
        > 0; e.g. pi/180 for a signal in degrees.
    sign : float
        +1 or -1 (a device that counts clockwise positive gets -1).
    offset : float
        Added after scaling, in SI units (e.g. the angle of the wheel's straight ahead).
    """

    role: str
    signal: str
    scale: float = 1.0
    sign: float = 1.0
    offset: float = 0.0

    def to_si(self, physical: float) -> float:
        """SI value of a decoded physical value."""
        return self.sign * self.scale * physical + self.offset

    def from_si(self, value: float) -> float:
        """Physical value to encode for an SI value."""
        return (value - self.offset) / (self.sign * self.scale)


@dataclass(frozen=True, slots=True)
class Decoded:
    """A received frame, decoded or refused (failure is data).

    Attributes
    ----------
    group : str
        Frame group (``wheel``, ...); ``''`` for an unknown identifier.
    values : dict
        SI value per role, the counter excluded; empty when refused.
    counter : int or None
        The rolling counter, if the group has one.
    error : str
        ``''`` if the frame is good, else one of FRAME_ERRORS.
    detail : str
        What was wrong, for the log.
    """

    group: str
    values: dict[str, float] = field(default_factory=dict)
    counter: int | None = None
    error: str = ''
    detail: str = ''

    @property
    def ok(self) -> bool:
        """The frame decoded and every value is in its DBC range."""
        return not self.error


@dataclass(frozen=True, slots=True)
class _Group:
    """A frame group; what the 500 Hz encode and decode need is worked out once, here."""

    name: str
    message: Any                 # cantools Message
    roles: dict[str, RoleMap]
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)  # signal -> DBC
    initial: dict[str, float] = field(default_factory=dict)   # unmapped signals' values


def _group(name: str, message: Any, roles: dict[str, RoleMap]) -> _Group:
    """A _Group with its signal ranges and clamped initial values precomputed."""
    ranges = {sig.name: _range(sig) for sig in message.signals}
    initial = {sig.name: min(max(float(sig.initial or 0.0), ranges[sig.name][0]),
                             ranges[sig.name][1]) for sig in message.signals}
    return _Group(name, message, roles, ranges, initial)


def _range(sig: Any) -> tuple[float, float]:
    """DBC [min, max] of a signal, or the raw range when the DBC gives none ([0|0])."""
    lo, hi = sig.minimum, sig.maximum
    if lo is None or hi is None or (lo == 0 and hi == 0):
        raw_lo = -(2 ** (sig.length - 1)) if sig.is_signed else 0
        raw_hi = 2 ** (sig.length - 1) - 1 if sig.is_signed else 2 ** sig.length - 1
        lo, hi = raw_lo * sig.scale + sig.offset, raw_hi * sig.scale + sig.offset
    return float(min(lo, hi)), float(max(lo, hi))


class CanProtocol:
    """Encode and decode the wheel's frames by role.

    Parameters
    ----------
    database : cantools.database.can.Database
        The DBC.
    frames : mapping
        The ``frames:`` section of a mapping file (see the module docstring).
    source : str, optional
        Where `frames` came from, for error messages.

    Raises
    ------
    ConfigError
        For an unknown group, role or key, a message or signal the DBC lacks, a missing
        required group or role, a scale <= 0, a sign other than +-1 or a counter that is
        not an unsigned integer signal.
    """

    def __init__(self, database: Any, frames: Mapping[str, Any], *, source: str = '') -> None:
        where = source or 'CAN mapping'
        if not isinstance(frames, Mapping):
            raise ConfigError(f'{where}: frames must be a mapping of groups '
                              f'({", ".join(GROUP_ROLES)})')
        unknown = sorted(set(frames) - set(GROUP_ROLES))
        if unknown:
            raise ConfigError(f'{where}: unknown frame group(s) {", ".join(unknown)}; valid: '
                              f'{", ".join(GROUP_ROLES)}')
        for g in _REQUIRED_GROUPS:
            if g not in frames:
                raise ConfigError(f'{where}: the {g!r} frame group is required')
        self._groups: dict[str, _Group] = {}
        for name, spec in frames.items():
            self._groups[name] = self._group(database, name, spec, where)
        self._by_id = {(g.message.frame_id, bool(g.message.is_extended_frame)): g
                       for g in self._groups.values()}
        if len(self._by_id) != len(self._groups):
            raise ConfigError(f'{where}: two frame groups use the same DBC message')
        self.database = database
        self.source = source

    @staticmethod
    def _group(db: Any, name: str, spec: Any, where: str) -> _Group:
        if not isinstance(spec, Mapping) or 'message' not in spec or 'roles' not in spec:
            raise ConfigError(f'{where}: frames.{name} needs message: and roles:')
        bad = sorted(set(spec) - {'message', 'roles'})
        if bad:
            raise ConfigError(f'{where}: frames.{name}: unknown key(s) {", ".join(bad)}; '
                              'valid: message, roles')
        try:
            msg = db.get_message_by_name(str(spec['message']))
        except KeyError:
            names = ', '.join(m.name for m in db.messages)
            raise ConfigError(f'{where}: frames.{name}: the DBC has no message '
                              f'{spec["message"]!r}; it has {names}') from None
        roles: dict[str, RoleMap] = {}
        for role, rspec in (spec['roles'] or {}).items():
            if role not in GROUP_ROLES[name]:
                raise ConfigError(f'{where}: frames.{name}: unknown role {role!r}; valid: '
                                  f'{", ".join(GROUP_ROLES[name])}')
            rspec = {'signal': rspec} if isinstance(rspec, str) else dict(rspec or {})
            extra = sorted(set(rspec) - set(_ROLE_KEYS))
            if extra:
                raise ConfigError(f'{where}: frames.{name}.{role}: unknown key(s) '
                                  f'{", ".join(extra)}; valid: {", ".join(_ROLE_KEYS)}')
            if role in _INTEGER_ROLES and set(rspec) - {'signal'}:
                raise ConfigError(f'{where}: frames.{name}.{role} is an integer role; give '
                                  'only signal:, no scale, sign or offset')
            signal = str(rspec.get('signal', ''))
            try:
                sig = msg.get_signal_by_name(signal)
            except KeyError:
                names = ', '.join(s.name for s in msg.signals)
                raise ConfigError(f'{where}: frames.{name}.{role}: message {msg.name} has no '
                                  f'signal {signal!r}; it has {names}') from None
            scale, sign = float(rspec.get('scale', 1.0)), float(rspec.get('sign', 1.0))
            offset = float(rspec.get('offset', 0.0))
            if not (math.isfinite(scale) and scale > 0.0):
                raise ConfigError(f'{where}: frames.{name}.{role}.scale must be > 0, got '
                                  f'{scale!r}; use sign: -1.0 to reverse a direction')
            if sign not in (1.0, -1.0):
                raise ConfigError(f'{where}: frames.{name}.{role}.sign must be 1.0 or -1.0, '
                                  f'got {sign!r}')
            if not math.isfinite(offset):
                raise ConfigError(f'{where}: frames.{name}.{role}.offset must be finite')
            if role == 'counter' and (sig.is_signed or sig.scale != 1 or sig.offset != 0):
                raise ConfigError(f'{where}: frames.{name}.counter: signal {signal} must be '
                                  'an unsigned integer (factor 1, offset 0) in the DBC')
            roles[role] = RoleMap(role, signal, scale, sign, offset)
        required = _REQUIRED_ROLES.get(name)
        if required and required not in roles:
            raise ConfigError(f'{where}: frames.{name} needs the {required!r} role')
        return _group(name, msg, roles)

    # -- what the mapping holds ---------------------------------------------------
    @property
    def groups(self) -> tuple[str, ...]:
        """The frame groups of this mapping."""
        return tuple(self._groups)

    def has(self, group: str, role: str | None = None) -> bool:
        """Whether the mapping has `group` (and `role` in it)."""
        g = self._groups.get(group)
        return g is not None and (role is None or role in g.roles)

    def frame_id(self, group: str) -> int:
        """CAN identifier of a group's message."""
        return int(self._group_of(group).message.frame_id)

    def message_name(self, group: str) -> str:
        """DBC name of a group's message."""
        return str(self._group_of(group).message.name)

    def cycle_time_s(self, group: str) -> float | None:
        """The DBC's GenMsgCycleTime of a group's message [s], if set."""
        ms = self._group_of(group).message.cycle_time
        return ms / 1000.0 if ms else None

    def counter_modulo(self, group: str) -> int | None:
        """2**bits of a group's counter signal, or None without a counter."""
        g = self._group_of(group)
        if 'counter' not in g.roles:
            return None
        return 2 ** g.message.get_signal_by_name(g.roles['counter'].signal).length

    def role_range(self, group: str, role: str) -> tuple[float, float]:
        """[low, high] of a role in SI units, from its signal's DBC range."""
        g = self._group_of(group)
        rm = g.roles[role]
        lo, hi = _range(g.message.get_signal_by_name(rm.signal))
        a, b = rm.to_si(lo), rm.to_si(hi)
        return min(a, b), max(a, b)

    def _group_of(self, group: str) -> _Group:
        try:
            return self._groups[group]
        except KeyError:
            raise ConfigError(f'{self.source or "CAN mapping"} has no frame group {group!r}; '
                              f'it has {", ".join(self._groups)}') from None

    # -- frames -------------------------------------------------------------------
    def decode(self, arbitration_id: int, data: bytes, *,
               is_extended_id: bool = False) -> Decoded:
        """Decode a received frame into SI role values, or say why it is refused.

        Parameters
        ----------
        arbitration_id : int
            CAN identifier.
        data : bytes
            Payload.
        is_extended_id : bool, optional
            29-bit identifier.

        Returns
        -------
        Decoded
            ``error`` is ``unknown_id`` (not a mapped message), ``wrong_length`` (DLC is
            not the DBC's), ``malformed`` (cantools could not decode it) or
            ``out_of_range`` (a mapped signal outside its DBC [min, max]).
        """
        g = self._by_id.get((arbitration_id, bool(is_extended_id)))
        if g is None:
            return Decoded('', error='unknown_id', detail=f'id 0x{arbitration_id:x}')
        if len(data) != g.message.length:
            return Decoded(g.name, error='wrong_length',
                           detail=f'{g.message.name}: {len(data)} bytes, DBC says '
                                  f'{g.message.length}')
        try:
            phys = g.message.decode(bytes(data), decode_choices=False)
        except Exception as err:   # cantools raises DecodeError and a few others
            return Decoded(g.name, error='malformed', detail=f'{g.message.name}: {err}')
        values: dict[str, float] = {}
        counter = None
        for role, rm in g.roles.items():
            v = float(phys[rm.signal])
            lo, hi = g.ranges[rm.signal]
            if not (lo <= v <= hi):   # also refuses NaN
                return Decoded(g.name, error='out_of_range',
                               detail=f'{g.message.name}.{rm.signal} = {v:g}, DBC range '
                                      f'[{lo:g}, {hi:g}]')
            if role == 'counter':
                counter = int(v)
            else:
                values[role] = v if role in _INTEGER_ROLES else rm.to_si(v)
        return Decoded(g.name, values, counter)

    def encode(self, group: str, values: Mapping[str, float], *, counter: int = 0,
               ) -> can.Message:
        """A frame of `group` carrying SI role `values`.

        Values outside a signal's DBC range are saturated to it, so a device model or a
        limiter never produces a frame the other side must refuse. Signals of the message
        that no role maps are sent at their DBC initial value (0 if none).

        Parameters
        ----------
        group : str
            Frame group.
        values : mapping
            SI value per role (missing roles are sent as 0).
        counter : int, optional
            Rolling counter value, taken modulo the counter's range.

        Returns
        -------
        can.Message
            Ready to send.
        """
        g = self._group_of(group)
        out = dict(g.initial)
        for role, rm in g.roles.items():
            if role == 'counter':
                mod = self.counter_modulo(group) or 1
                out[rm.signal] = int(counter) % mod
                continue
            v = float(values.get(role, 0.0))
            phys = v if role in _INTEGER_ROLES else rm.from_si(v)
            lo, hi = g.ranges[rm.signal]
            out[rm.signal] = min(max(phys, lo), hi) if math.isfinite(phys) else 0.0
        data = g.message.encode(out, strict=False)
        return can.Message(arbitration_id=g.message.frame_id, data=data,
                           is_extended_id=bool(g.message.is_extended_frame))


def default_mapping_path() -> Path:
    """The shipped ``params/can/sim_wheel.yaml``: installed share/ first, then the source tree.

    Returns
    -------
    Path
        The first candidate that exists (the source tree's if none does).
    """
    rel = Path('share') / 'driver_sim' / 'params' / 'can' / 'sim_wheel.yaml'
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    candidates = [Path(p) / rel for p in prefixes] + [Path(sys.prefix) / rel]
    source_tree = Path(__file__).resolve().parents[2] / 'params' / 'can' / 'sim_wheel.yaml'
    for c in candidates + [source_tree]:
        if c.exists():
            return c
    return source_tree


def load_protocol(mapping_path: str | Path | None = None) -> CanProtocol:
    """Read a mapping file and its DBC.

    Parameters
    ----------
    mapping_path : str or Path, optional
        ``params/can/<device>.yaml``; the shipped sim_wheel mapping if None or empty.

    Returns
    -------
    CanProtocol
        Validated against the DBC.

    Raises
    ------
    ConfigError
        If a file is missing or invalid, naming the file and the fix.
    """
    path = Path(mapping_path) if mapping_path else default_mapping_path()
    try:
        doc = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f'CAN mapping file {path} does not exist; see params/can/ and '
                          'docs/can.md') from None
    except yaml.YAMLError as err:
        raise ConfigError(f'{path} is not valid YAML: {err}') from err
    if not isinstance(doc, dict) or 'dbc' not in doc or 'frames' not in doc:
        raise ConfigError(f'{path}: a CAN mapping has dbc: and frames: (see docs/can.md)')
    bad = sorted(set(doc) - {'dbc', 'frames', 'description'})
    if bad:
        raise ConfigError(f'{path}: unknown key(s) {", ".join(bad)}; valid: dbc, frames, '
                          'description')
    dbc = Path(str(doc['dbc']))
    if not dbc.is_absolute():
        dbc = path.parent / dbc
    try:
        db = cantools.database.load_file(str(dbc), strict=True)
    except FileNotFoundError:
        raise ConfigError(f'{path}: DBC file {dbc} does not exist; fix dbc:') from None
    except Exception as err:   # cantools parse errors have several types
        raise ConfigError(f'{path}: cannot read DBC {dbc}: {err}') from err
    return CanProtocol(db, doc['frames'], source=str(path))
