# SPDX-License-Identifier: Apache-2.0
"""The display keys of a session: what the human subject sees, hears and drives with.

Sessions with ``steering: human`` run ``driver_display`` (`driver_sim.nodes.driver_display_node`)
from these top-level keys::

    display: window          # window (on-screen OpenGL) | offscreen (software) | none
    input: desk              # can (the CAN bridge: the lab's wheel) | desk (the window's
                             # mouse and keys) | joystick (a game wheel through SDL)
    audio: on                # on (speed tone and lane buzzer) | none
    display_params: params/display/laptop.yaml   # optional: more driver_display parameters

Defaults: ``window``, ``can``, ``on``. ``input: desk|joystick`` starts no CAN node (exactly
one human input publishes ``steer_cmd``); ``input: can`` starts the CAN nodes and the
display publishes none. ``display: none`` with ``audio: none`` and ``input: can`` starts no
display at all (the emulated-wheel demo). Every value is checked when the session is
loaded, and ``display: window`` where no window can be opened is refused before any node
starts (`preflight`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from driver_sim.display.audio_output import AUDIO_MODES
from driver_sim.display.params import DISPLAY_MODES
from driver_sim.display.session_io import INPUT_MODES, window_unavailable
from driver_sim.errors import ConfigError

__all__ = ['DISPLAY_KEYS', 'DISPLAY_NODE', 'DisplaySection', 'display_node_parameters',
           'display_process', 'display_section', 'preflight']

#: The session keys of this hook.
DISPLAY_KEYS = ('display', 'input', 'audio', 'display_params')
#: The display's node name (its parameter file, its ``ready`` and ``aborted`` acks).
DISPLAY_NODE = 'driver_display'


@dataclass(frozen=True)
class DisplaySection:
    """A human session's display keys (module docstring).

    Attributes
    ----------
    display : str
        One of `DISPLAY_MODES`.
    input : str
        One of `INPUT_MODES`.
    audio : str
        ``on`` or ``none``.
    params_file : str
        More driver_display parameters (a ROS parameter file), '' for none.
    """

    display: str = 'window'
    input: str = 'can'
    audio: str = 'on'
    params_file: str = ''

    @property
    def runs_display(self) -> bool:
        """driver_display is started (not for ``none``/``can``/``none``)."""
        return not (self.display == 'none' and self.audio == 'none' and self.input == 'can')

    @property
    def runs_can(self) -> bool:
        """The CAN nodes are started (``input: can``)."""
        return self.input == 'can'


def display_section(doc: Mapping[str, Any], *, source: str, steering: str,
                    resolve: Any = str) -> DisplaySection:
    """Validate the display keys of session mapping `doc`.

    Parameters
    ----------
    doc : mapping
        The whole session mapping (only `DISPLAY_KEYS` are read).
    source : str
        The session file, for messages.
    steering : str
        The session's steering: the keys are for ``human`` only.
    resolve : callable, optional
        Path -> resolved path (the session's rule for relative paths).

    Raises
    ------
    ConfigError
        A value that is not one of its choices, keys in a virtual session, a missing or bad
        ``display_params`` file, or ``input: desk`` without a display; the message names
        the key.
    """
    given = [k for k in DISPLAY_KEYS if k in doc]
    if steering != 'human':
        if given:
            raise ConfigError(f'{source}: {", ".join(given)}: for steering: human only (the '
                              'subject\'s display and input); remove it or set steering: human')
        return DisplaySection(display='none', input='can', audio='none')
    values = {}
    for key, choices, default in (('display', DISPLAY_MODES, 'window'),
                                  ('input', INPUT_MODES, 'can'),
                                  ('audio', AUDIO_MODES, 'on')):
        raw = doc.get(key, default)
        value = 'on' if raw is True else 'none' if raw in (False, None) else raw
        if value not in choices:
            raise ConfigError(f'{source}: {key} must be one of {", ".join(choices)}, got '
                              f'{raw!r}')
        values[key] = str(value)
    if values['input'] == 'desk' and values['display'] == 'none':
        raise ConfigError(f'{source}: input: desk steers with the display window\'s mouse and '
                          'keys, but display is none; set display: window (or offscreen), '
                          'or input: can or joystick')
    params_file = ''
    if doc.get('display_params'):
        params_file = str(resolve(str(doc['display_params'])))
        _check_params_file(params_file, source)
    return DisplaySection(params_file=params_file, **values)


def _check_params_file(path: str, source: str) -> None:
    from driver_sim.io.params_file import params_for

    if not Path(path).is_file():
        raise ConfigError(f'{source}: display_params file {path} does not exist')
    try:
        params = params_for(path, DISPLAY_NODE)
    except ConfigError as err:
        raise ConfigError(f'{source}: display_params: {err}') from err
    moved = sorted(set(params) & {'display', 'input', 'audio'})   # (keys: the strict loader)
    if moved:
        raise ConfigError(f'{source}: display_params {path} sets {", ".join(moved)}; set '
                          'it in the session file instead')


def preflight(section: DisplaySection) -> None:
    """Refuse ``display: window`` where no window can be opened (before any node starts).

    Raises
    ------
    ConfigError
        One line naming the ``display`` key and the ``offscreen`` / ``none`` options.
    """
    if section.display != 'window':
        return
    why = window_unavailable()
    if why is not None:
        raise ConfigError(f'session key display is window but no window can be opened here '
                          f'({why}); use display: offscreen (software renderer, no X server '
                          'or GPU) or display: none')


def display_node_parameters(section: DisplaySection) -> dict[str, dict[str, Any]]:
    """The driver_display parameter file of a human session (empty: no display)."""
    if not section.runs_display:
        return {}
    return {DISPLAY_NODE: {'display': section.display, 'input': section.input,
                           'audio': section.audio, 'clock_mode': 'realtime'}}


def display_process(section: DisplaySection, files: dict[str, Path]) -> list[tuple[str,
                                                                                  list[str]]]:
    """(console script, ros-args) of the display; pops its parameter file from `files`."""
    own = files.pop(DISPLAY_NODE, None)
    if own is None:
        return []
    extra = ['--params-file', section.params_file] if section.params_file else []
    return [(DISPLAY_NODE, [*extra, '--params-file', str(own)])]
