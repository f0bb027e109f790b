# SPDX-License-Identifier: Apache-2.0
"""The display window's mouse, keys, Esc and close button, as desk events (Panda3D).

`WindowEvents` binds desk mode's buttons on the engine's ShowBase and collects, per frame,
the button events and the pointer position as `DeskEvent` lists (`DeskInput.feed` takes
them). Esc and the window's close button set `abort` instead of ending the process
(ShowBase's own close handler calls ``sys.exit``): the display node then tells the runner,
which ends the trial as aborted and stops the session (README "Aborting a session").
"""

from __future__ import annotations

from typing import Any

from driver_sim.display.desk_input import DeskEvent

__all__ = ['WindowEvents']


class WindowEvents:
    """Collect desk events and the abort keys of an `Engine`'s window.

    Parameters
    ----------
    engine : Engine
        An open engine (``window`` or ``offscreen``).
    buttons : iterable of str
        Button names to watch (`DeskParams.buttons`); empty: only Esc and close.
    """

    def __init__(self, engine: Any, buttons: tuple[str, ...] = ()) -> None:
        self.engine = engine
        self.abort: str | None = None       # 'escape' or 'close'
        self._events: list[DeskEvent] = []
        base = engine.base
        for name in buttons:
            base.accept(name, self._events.append, [DeskEvent.press(name)])
            base.accept(name + '-up', self._events.append, [DeskEvent.release(name)])
        base.accept('escape', self._abort, ['escape'])
        base.userExit = lambda: self._abort('close')   # ShowBase: the window was closed

    def _abort(self, why: str) -> None:
        self.abort = self.abort or why

    def frame(self) -> list[DeskEvent]:
        """This frame's events (buttons since the last call, then the pointer)."""
        out, self._events[:] = list(self._events), []
        base = self.engine.base
        win = None if base is None else base.win
        if win is not None and hasattr(win, 'getPointer'):
            pointer = win.getPointer(0)
            if pointer.getInWindow():
                out.append(DeskEvent.pointer(pointer.getX(), win.getXSize()))
        if self.abort is None and self.engine.closed():
            self.abort = 'close'
        return out
