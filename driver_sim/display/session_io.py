# SPDX-License-Identifier: Apache-2.0
"""The display's part in a session, without ROS: readiness, sound, human input, abort.

`DisplaySession` is called by the driver_display node once per presented frame. It

* says when the display is **up** for a trial (its road drawn in a presented frame, or the
  trial's start event seen with ``display: none``), so the node acknowledges ``ready`` and
  the vehicle starts the trial only then (as ``await_wheel`` waits for the wheel);
* hands each frame to the **sound** (``nodes.display_io.DisplaySound``: the tone from the
  shown state's speed; the lane buzzer from the ``lateral_error`` topic);
* feeds **desk mode** the window's mouse and key events (or a test's `DeskScript`);
* notices **Esc** and the window's **close** button: `abort` says why, and the node tells
  the runner (a StepAck ``aborted``), which ends the trial as aborted.

Exactly one human input is active: ``input: desk`` or ``joystick`` here, ``can`` is the CAN
bridge (then the display publishes no ``steer_cmd``).
"""

from __future__ import annotations

import ctypes.util
import os
from dataclasses import dataclass
from typing import Any, Protocol

from driver_sim.core.param_meta import param
from driver_sim.display.desk_input import DeskEvent
from driver_sim.display.view import DriverView, FrameRecord
from driver_sim.errors import ConfigError

__all__ = ['ABORT_REASONS', 'INPUT_MODES', 'DisplaySession', 'InputParams',
           'window_unavailable']

#: ``can``: the CAN bridge (the lab's wheel); ``desk``: the window's mouse and keys;
#: ``joystick``: a game wheel through SDL.
INPUT_MODES = ('can', 'desk', 'joystick')
#: Why a display aborts a session: the Esc key, the window's close button.
ABORT_REASONS = {'escape': 'the subject pressed Esc',
                 'close': 'the display window was closed'}


@dataclass(frozen=True, slots=True)
class InputParams:
    """Which human input the display runs.

    Attributes
    ----------
    input : str
        One of `INPUT_MODES`.
    desk_script : str
        Test-only: YAML of scripted desk events (`driver_sim.display.desk_script`); ''
        (default): the window's own mouse and keyboard.
    """

    input: str = param('can', unit='', doc='human input: can (the CAN bridge drives) | '
                       'desk (window mouse and keys) | joystick', choices=INPUT_MODES)
    desk_script: str = param('', unit='', doc='test-only: replay desk events (and Esc / '
                             'close) from this YAML instead of the window')

    def __post_init__(self) -> None:
        if self.input not in INPUT_MODES:
            raise ConfigError(f'input must be one of {", ".join(INPUT_MODES)}, got '
                              f'{self.input!r}')


def window_unavailable() -> str | None:
    """Why an on-screen OpenGL window (``display: window``) cannot open here, or None.

    Cheap and without opening anything: an X display must be named (``DISPLAY``; Panda3D's
    pandagl is an X11/GLX window, XWayland included) and an OpenGL library must exist.
    """
    if not os.environ.get('DISPLAY'):
        return 'DISPLAY is not set: no X display'
    if ctypes.util.find_library('GL') is None:
        return 'no OpenGL library (libGL) found'
    return None


class _EventSource(Protocol):
    abort: str | None


class DisplaySession:
    """Per-frame session logic of the display (see the module docstring).

    Parameters
    ----------
    view : DriverView
        The node's view (scene, states, screens).
    sound : DisplaySound or None
        The sound: its ``frame_hook(None, record)`` is called each frame.
    desk : DeskInputPublisher or None
        Desk mode (``input: desk``), fed each frame.
    events : WindowEvents or DeskScript or None
        Where the frame's events come from: the window (`display.window_events`), a script
        (`display.desk_script`), or nothing (``display: none``).
    """

    def __init__(self, view: DriverView, *, sound: Any = None, desk: Any = None,
                 events: Any = None) -> None:
        self.view, self.sound, self.desk, self.events = view, sound, desk, events
        self.started: set[int] = set()       # trials whose start event came
        self.ready: set[int] = set()         # trials the display said it is up for
        self.current: int = 0                # the newest trial started

    def on_start(self, trial_index: int) -> None:
        """A trial's start event."""
        self.started.add(trial_index)
        self.current = trial_index

    def on_frame(self, record: FrameRecord, now_s: float) -> int | None:
        """After each presented frame; the trial the display is now up for (once), or None.

        Parameters
        ----------
        record : FrameRecord
            The frame just presented.
        now_s : float
            The node's time [s] (a script's clock).
        """
        state = record.state
        if self.sound is not None:
            self.sound.frame_hook(None, record)
        frame_events: list[DeskEvent] = []
        src = self.events
        if src is not None and hasattr(src, 'frame'):
            if hasattr(src, 'follower'):                 # a DeskScript
                road = self.view.scene.road if self.view.scene is not None else None
                drawn = self.view.road_trial if record.text is None else None
                frame_events = src.frame(now_s, drawn, road, state)
            else:                                       # the window
                frame_events = src.frame()
        if self.desk is not None:
            self.desk.on_frame(frame_events)
        return self._up(record)

    def _up(self, record: FrameRecord) -> int | None:
        """The trial this frame shows the display is up for, the first time it does."""
        k = self.current
        if k in self.ready or k not in self.started:
            return None
        if self.view.engine is not None and self.view.road_trial != k:
            return None           # drawing: up once a frame was presented with its road
        self.ready.add(k)
        return k

    @property
    def abort(self) -> str | None:
        """``escape`` or ``close`` once the subject did one (None before)."""
        src: _EventSource | None = self.events
        return None if src is None else src.abort
