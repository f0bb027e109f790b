# SPDX-License-Identifier: Apache-2.0
"""The ``can:`` section of a session: how a human's wheel reaches the vehicle.

Sessions with ``steering: human`` run ``can_bridge``. The optional section::

    can:
      mapping_file: params/can/sim_wheel.yaml   # DBC + role mapping (docs/can.md)
      interface: socketcan                      # python-can interface and channel
      channel: can0
      bitrate: 500000
      emulator: false     # true: no hardware; an emulated wheel on the virtual bus
      hand: track         # emulator's hand: track (a virtual driver steers it), angle,
                          # torque, none
      driver: params/drivers/typical.yaml       # the hands' virtual driver (hand: track)
      bridge: {}          # more can_bridge parameters (max_torque_nm, ...)
      wheel: {}           # more wheel_emulator parameters (hand_amplitude, ...)

With ``emulator: true`` the bridge and the emulator run in one process
(``can_bridge_emulated``, default bus ``virtual``/``driver_sim``); with ``hand: track`` the
virtual driver runs too, its ``steer_cmd`` remapped to the emulator's ``hand_target``, so
the whole hardware path virtual driver -> hands -> CAN -> bridge -> vehicle is exercised
with every node exactly as for a human.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from driver_sim.can.emulator import HAND_MODES
from driver_sim.errors import ConfigError

__all__ = ['CAN_KEYS', 'CanSection', 'can_node_parameters', 'can_processes', 'can_section']

CAN_KEYS = ('mapping_file', 'interface', 'channel', 'bitrate', 'bus_kwargs', 'emulator',
            'hand', 'driver', 'bridge', 'wheel')
#: Node names the CAN hook adds to the runner's parameter files.
CAN_NODES = ('can_bridge', 'wheel_emulator', 'virtual_driver')


@dataclass(frozen=True)
class CanSection:
    """A session's ``can:`` section (see the module docstring).

    Attributes
    ----------
    mapping_file : str
        Mapping YAML; ``''`` is the shipped sim_wheel mapping.
    interface, channel : str
        python-can bus.
    bitrate : int
        [bit/s].
    bus_kwargs : str
        JSON object of extra interface arguments.
    emulator : bool
        Run the emulated wheel instead of real hardware.
    hand : str
        The emulator's hand mode.
    driver : str
        Virtual driver preset steering the emulated hands (hand ``track``); ``''`` is the
        session's ``driver``.
    bridge, wheel : dict
        Extra parameters of can_bridge / wheel_emulator.
    """

    mapping_file: str = ''
    interface: str = ''
    channel: str = ''
    bitrate: int = 500000
    bus_kwargs: str = '{}'
    emulator: bool = False
    hand: str = 'track'
    driver: str = ''
    bridge: dict[str, Any] = field(default_factory=dict)
    wheel: dict[str, Any] = field(default_factory=dict)

    @property
    def bus(self) -> dict[str, Any]:
        """Bus parameters of both nodes (the emulator defaults to the virtual bus)."""
        default = ('virtual', 'driver_sim') if self.emulator else ('socketcan', 'can0')
        return {'interface': self.interface or default[0],
                'channel': self.channel or default[1], 'bitrate': int(self.bitrate),
                'bus_kwargs': self.bus_kwargs, 'mapping_file': self.mapping_file}


def can_section(doc: Mapping[str, Any] | None, *, source: str,
                base: Path | None = None) -> CanSection:
    """Validate a ``can:`` mapping.

    Parameters
    ----------
    doc : mapping or None
        The section (None: all defaults).
    source : str
        The session file, for messages.
    base : Path, optional
        Directory that relative paths are resolved against when they do not exist as given.

    Returns
    -------
    CanSection
        Checked.

    Raises
    ------
    ConfigError
        On unknown keys, a bad hand mode or wrongly typed values.
    """
    d = dict(doc or {})
    bad = sorted(set(d) - set(CAN_KEYS))
    if bad:
        raise ConfigError(f'{source}: can: unknown key(s) {", ".join(bad)}; valid: '
                          f'{", ".join(CAN_KEYS)}')
    hand = str(d.get('hand', 'track'))
    if hand not in HAND_MODES:
        raise ConfigError(f'{source}: can.hand must be one of {", ".join(HAND_MODES)}, got '
                          f'{hand!r}')
    for key in ('bridge', 'wheel'):
        if not isinstance(d.get(key, {}), Mapping):
            raise ConfigError(f'{source}: can.{key} must be a mapping of parameters')
    if not isinstance(d.get('emulator', False), bool):
        raise ConfigError(f'{source}: can.emulator must be true or false')

    def resolve(path: str) -> str:
        p = Path(path)
        if not path or p.is_absolute():
            return path
        for root in (Path.cwd(), *((base, base.parent, base.parent.parent) if base else ())):
            if (root / p).exists():
                return str((root / p).resolve())
        return path

    try:
        return CanSection(
            mapping_file=resolve(str(d.get('mapping_file', ''))),
            interface=str(d.get('interface', '')), channel=str(d.get('channel', '')),
            bitrate=int(d.get('bitrate', 500000)), bus_kwargs=str(d.get('bus_kwargs', '{}')),
            emulator=d.get('emulator', False), hand=hand,
            driver=resolve(str(d.get('driver', ''))),
            bridge=dict(d.get('bridge', {})), wheel=dict(d.get('wheel', {})))
    except (TypeError, ValueError) as err:
        raise ConfigError(f'{source}: can: {err}') from err


def can_node_parameters(section: CanSection) -> dict[str, dict[str, Any]]:
    """Parameters of the CAN nodes of a human session, by node name."""
    nodes: dict[str, dict[str, Any]] = {'can_bridge': {**section.bus, **section.bridge}}
    if section.emulator:
        nodes['wheel_emulator'] = {**section.bus, 'hand_mode': section.hand, **section.wheel}
        if section.hand == 'track':
            nodes['virtual_driver'] = {'clock_mode': 'realtime'}
    return nodes


def can_processes(section: CanSection, files: dict[str, Path], *, vehicle: str,
                  driver: str) -> list[tuple[str, list[str]]]:
    """Processes (console script, ros-args) to start the CAN nodes; pops their files.

    Parameters
    ----------
    section : CanSection
        The session's CAN set-up.
    files : dict
        Node name -> written parameter file; the CAN nodes' entries are removed.
    vehicle : str
        Vehicle parameter file (the emulator's inertia, the hands' driver).
    driver : str
        The session's driver preset (for the hands unless the section names one).

    Returns
    -------
    list of (str, list of str)
        ``can_bridge``, or ``can_bridge_emulated`` (+ ``virtual_driver`` remapped to
        ``hand_target``).
    """
    own = {name: files.pop(name) for name in CAN_NODES if name in files}
    if not section.emulator:
        return [('can_bridge', ['--params-file', str(own['can_bridge'])])]
    starts = [('can_bridge_emulated', ['--params-file', vehicle,
                                       '--params-file', str(own['can_bridge']),
                                       '--params-file', str(own['wheel_emulator'])])]
    if 'virtual_driver' in own:
        starts.append(('virtual_driver', ['--params-file', vehicle,
                                          '--params-file', section.driver or driver,
                                          '--params-file', str(own['virtual_driver']),
                                          '-r', 'steer_cmd:=hand_target']))
    return starts
