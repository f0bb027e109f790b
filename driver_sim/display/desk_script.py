# SPDX-License-Identifier: Apache-2.0
"""Scripted desk input: window events replayed from a file, for tests without a person.

A script (a YAML mapping, the driver_display parameter ``desk_script``, read by the node
through `driver_sim.io.mapping_file`; test-only, a person uses the window) stands in for
the window's mouse and keyboard. Each frame it gives the frame's `DeskEvent` list, which
goes through `DeskInput` exactly as the window's would, plus two window actions a person
can take: ``escape`` (the Esc key) and ``close`` (the window's
close button), both of which abort the session::

    follow:                 # optional: a closed-loop pointer (a simple preview driver)
      preview_s: 0.6        # looks this far ahead at the current speed [s]
      gain_rad_per_m: 0.25  # wheel angle per metre of preview-point lateral error [rad/m]
      heading_gain_rad_per_rad: 1.0   # wheel angle per radian of heading error
    events:                 # t_s: since the trial's first drawn road frame [s]
      - {trial: 0, t_s: 0.5, kind: press, name: w}
      - {trial: 1, t_s: 1.5, kind: escape}

The follower moves the pointer to the wheel angle that steers towards the lane centre
ahead, so the recorded ``steer_cmd`` is a closed-loop human-like (linear preview) response
that the identification can fit. Event kinds: ``pointer`` (``x``: 0 left edge .. 1 right
edge), ``press``/``release`` (``name``), ``escape``, ``close``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from driver_sim.core.road import Road, project_point
from driver_sim.display.camera import ViewState
from driver_sim.display.desk_input import DeskEvent
from driver_sim.errors import ConfigError

__all__ = ['ABORT_KINDS', 'DeskScript', 'Follower', 'ScriptedEvent', 'parse_desk_script']

#: Script events that abort the session (the Esc key, the window's close button).
ABORT_KINDS = ('escape', 'close')
_KINDS = ('pointer', 'press', 'release', *ABORT_KINDS)


@dataclass(frozen=True, slots=True)
class ScriptedEvent:
    """One scripted event: trial, time since its first road frame [s], kind, name, x."""

    trial: int
    t_s: float
    kind: str
    name: str = ''
    x: float = 0.5


@dataclass(frozen=True, slots=True)
class Follower:
    """A linear preview driver on the pointer: delta = k_e e_p + k_psi psi_e (positive left).

    Attributes
    ----------
    preview_s : float
        Preview time [s]; the aim point is ``preview_s * U`` ahead of the eye.
    gain_rad_per_m : float
        Wheel angle per metre the aim point lies right of the lane centre [rad/m].
    heading_gain_rad_per_rad : float
        Wheel angle per radian the car points right of the road [rad/rad].
    """

    preview_s: float = 0.6
    gain_rad_per_m: float = 0.25
    heading_gain_rad_per_rad: float = 1.0

    def steer_rad(self, road: Road, state: ViewState, s_hint_m: float | None = None) -> float:
        """The wheel angle that steers `state` back to the lane centre ahead [rad]."""
        ahead = max(self.preview_s * state.speed_mps, 1.0)
        x = state.x_m + ahead * math.cos(state.yaw_rad)
        y = state.y_m + ahead * math.sin(state.yaw_rad)
        p = project_point(road, x, y, s_hint_m=s_hint_m)
        heading_err = math.remainder(float(p.road_heading_rad) - state.yaw_rad, math.tau)
        return (-self.gain_rad_per_m * float(p.lateral_error_m)
                + self.heading_gain_rad_per_rad * heading_err)


class DeskScript:
    """Replay a script frame by frame (see the module docstring).

    Parameters
    ----------
    events : sequence of ScriptedEvent
        Sorted or not; replayed in time order per trial.
    follower : Follower or None
        Closed-loop pointer; None: the pointer moves only with ``pointer`` events.
    max_steer_rad : float
        Desk mode's ``max_steer_rad`` (pointer position of a wheel angle).
    width_px : float
        The window's width [px].
    """

    def __init__(self, events: list[ScriptedEvent], follower: Follower | None, *,
                 max_steer_rad: float, width_px: float) -> None:
        self.events = sorted(events, key=lambda e: (e.trial, e.t_s))
        self.follower, self.max_steer_rad, self.width_px = follower, max_steer_rad, width_px
        self._t0: dict[int, float] = {}
        self._done = 0
        self.abort: str | None = None    # 'escape' or 'close' once one was replayed
        self._s_hint: float | None = None

    def frame(self, now_s: float, trial: int | None, road: Road | None,
              state: ViewState | None) -> list[DeskEvent]:
        """The events of the frame at `now_s` [s], drawn for `trial` (None: a screen).

        Sets `abort` when an ``escape`` or ``close`` event is due.
        """
        out: list[DeskEvent] = []
        if trial is None or state is None:
            return out
        t0 = self._t0.setdefault(trial, now_s)
        while self._done < len(self.events):
            e = self.events[self._done]
            if e.trial > trial or (e.trial == trial and e.t_s > now_s - t0):
                break
            self._done += 1
            if e.trial < trial:
                continue                      # a trial that is over: its events are moot
            if e.kind in ABORT_KINDS:
                self.abort = self.abort or e.kind
            elif e.kind == 'pointer':
                out.append(DeskEvent.pointer(e.x * self.width_px, self.width_px))
            elif e.kind == 'press':
                out.append(DeskEvent.press(e.name))
            else:
                out.append(DeskEvent.release(e.name))
        if self.follower is not None and road is not None:
            angle = self.follower.steer_rad(road, state, self._s_hint)
            u = 0.5 * (1.0 - max(-1.0, min(1.0, angle / self.max_steer_rad)))
            out.append(DeskEvent.pointer(u * self.width_px, self.width_px))
        return out


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise ConfigError(f'{where} must be a finite number, got {value!r}')
    return float(value)


def parse_desk_script(doc: Any, p: str, *, max_steer_rad: float,
                      width_px: float) -> DeskScript:
    """Check a desk script's mapping `doc` (from file `p`; module docstring).

    Raises
    ------
    ConfigError
        Naming the file and the entry that is wrong.
    """
    if not isinstance(doc, dict) or set(doc) - {'follow', 'events'}:
        raise ConfigError(f'desk_script {p}: a mapping with keys follow, events')
    follower = None
    if doc.get('follow') is not None:
        f = doc['follow']
        names = ('preview_s', 'gain_rad_per_m', 'heading_gain_rad_per_rad')
        if not isinstance(f, dict) or set(f) - set(names):
            raise ConfigError(f'desk_script {p}: follow takes {", ".join(names)}')
        follower = Follower(**{k: _number(v, f'desk_script {p}: follow.{k}')
                               for k, v in f.items()})
    events = []
    for i, e in enumerate(doc.get('events') or []):
        where = f'desk_script {p}: events[{i}]'
        if not isinstance(e, dict) or e.get('kind') not in _KINDS:
            raise ConfigError(f'{where}: kind must be one of {", ".join(_KINDS)}, got '
                              f'{e.get("kind") if isinstance(e, dict) else e!r}')
        bad = set(e) - {'trial', 't_s', 'kind', 'name', 'x'}
        if bad:
            raise ConfigError(f'{where}: unknown key(s) {", ".join(sorted(bad))}; valid: '
                              'trial, t_s, kind, name, x')
        events.append(ScriptedEvent(int(_number(e.get('trial', 0), f'{where} trial')),
                                    _number(e.get('t_s', 0.0), f'{where} t_s'), e['kind'],
                                    str(e.get('name', '')),
                                    _number(e.get('x', 0.5), f'{where} x')))
    return DeskScript(events, follower, max_steer_rad=max_steer_rad, width_px=width_px)
