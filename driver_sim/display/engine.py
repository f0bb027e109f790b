# SPDX-License-Identifier: Apache-2.0
"""The thin Panda3D layer: draw a Scene, the eye, the speedometer, the frame tag and text.

Modes (`DisplayParams.display`): ``window`` opens an on-screen OpenGL window (pandagl, with
video sync), ``offscreen`` renders in software (p3tinydisplay) into an offscreen buffer, no
GPU and no X server needed. Only this module imports Panda3D; ShowBase is one per process
(`Engine.close` destroys it, so another can be opened afterwards).

Settings (notes "display_headless"): no auxiliary display (no silent fallback),
``auto-flip`` (the swap happens at the end of the frame, not at the start of the next: one
frame less delay), null audio. The flat layers (ground, verges, road, lines) are drawn in
order without depth test (coplanar layers z-fight in the software renderer); barriers and
trees are depth-tested. Needle and marks are triangles (tinydisplay draws no wide lines).
"""

from __future__ import annotations

import math
import os
import time
from typing import Any

import numpy as np
import numpy.typing as npt

from driver_sim.display.camera import EyePose
from driver_sim.display.frame_tag import FrameTag
from driver_sim.display.mesh import Mesh, strip
from driver_sim.display.params import DisplayParams
from driver_sim.display.scene import COLORS, FLAT_LAYERS, LAYERS, Scene
from driver_sim.display.speedometer import Dial, dial_mesh, hub_mesh, needle_mesh, readout
from driver_sim.errors import ConfigError

__all__ = ['DisplayUnavailableError', 'Engine', 'prc_settings']

#: Ground plane: half-size [m] and tessellation (one huge triangle is mis-clipped).
_GROUND_HALF_M, _GROUND_CELLS = 3000.0, 40


class DisplayUnavailableError(ConfigError):
    """``display: window`` but no window can be opened here."""


def prc_settings(params: DisplayParams) -> str:
    """The Panda3D configuration of `params` (applied before ShowBase starts)."""
    lines = [f'win-size {params.width_px} {params.height_px}', 'aux-display',
             'auto-flip #t', 'audio-library-name null', 'notify-level-x11display fatal',
             'notify-level-device fatal', 'notify-level-display error',
             'window-title driver_sim', 'show-frame-rate-meter #f', 'framebuffer-multisample 0',
             'print-pipe-types #f']
    if params.display == 'window':
        lines += ['load-display pandagl', 'window-type onscreen', 'sync-video #t',
                  f'fullscreen {"#t" if params.fullscreen else "#f"}']
    else:
        lines += ['load-display p3tinydisplay', 'window-type offscreen', 'sync-video #f']
    return '\n'.join(lines)


def _geom_node(name: str, mesh: Mesh, *, flat2d: bool = False) -> Any:
    """A GeomNode of `mesh` (vertex + float colour, uint32 triangles), from numpy bytes."""
    from panda3d.core import (
        Geom,
        GeomEnums,
        GeomNode,
        GeomTriangles,
        GeomVertexArrayFormat,
        GeomVertexData,
        GeomVertexFormat,
        InternalName,
    )
    fmt = _geom_node.__dict__.get('fmt')
    if fmt is None:
        arr = GeomVertexArrayFormat()
        arr.addColumn(InternalName.getVertex(), 3, GeomEnums.NT_float32, GeomEnums.C_point)
        arr.addColumn(InternalName.getColor(), 4, GeomEnums.NT_float32, GeomEnums.C_color)
        fmt = GeomVertexFormat.registerFormat(GeomVertexFormat(arr))
        _geom_node.__dict__['fmt'] = fmt
    v = mesh.vertices
    if flat2d:                                   # dial units (x, y) -> aspect2d (X, Z)
        v = np.stack([v[:, 0], v[:, 2], v[:, 1]], 1)
    data = np.ascontiguousarray(np.concatenate([v, mesh.colors], 1), dtype=np.float32)
    vdata = GeomVertexData(name, fmt, Geom.UHStatic)
    vdata.uncleanSetNumRows(data.shape[0])
    memoryview(vdata.modifyArray(0)).cast('B')[:] = data.tobytes()
    prim = GeomTriangles(Geom.UHStatic)
    prim.setIndexType(GeomEnums.NT_uint32)
    idx = np.ascontiguousarray(mesh.triangles.ravel(), dtype=np.uint32)
    handle = prim.modifyVertices()
    handle.uncleanSetNumRows(idx.size)
    memoryview(handle).cast('B')[:] = idx.tobytes()
    geom = Geom(vdata)
    geom.addPrimitive(prim)
    node = GeomNode(name)
    node.addGeom(geom)
    return node


class Engine:
    """Panda3D renderer of the driver's view.

    Parameters
    ----------
    params : DisplayParams
        Mode, size, field of view, screens, speedometer unit.
    tag : FrameTag, optional
        Frame tag layout (default: 16 squares of 8 px in the top-left corner).

    Raises
    ------
    DisplayUnavailableError
        ``window`` mode and no window can be opened (no X display).
    """

    def __init__(self, params: DisplayParams, tag: FrameTag | None = None) -> None:
        if params.display not in ('window', 'offscreen'):
            raise ConfigError(f'the engine draws display window or offscreen, not '
                              f'{params.display!r}')
        self.params, self.tag = params, tag if tag is not None else FrameTag()
        self.dial = Dial(params.speed_unit, params.speedometer_max_mps)
        self._open()

    # -- set-up -------------------------------------------------------------------------
    def _open(self) -> None:
        p = self.params
        if p.display == 'window' and not os.environ.get('DISPLAY'):
            raise DisplayUnavailableError(_NO_DISPLAY.format(why='DISPLAY is not set'))
        from direct.showbase.ShowBase import ShowBase
        from panda3d.core import loadPrcFileData
        loadPrcFileData('driver_sim', prc_settings(p))
        try:
            self.base = ShowBase(windowType='onscreen' if p.display == 'window' else 'offscreen')
        except Exception as err:     # ShowBase raises a bare Exception: no window
            raise DisplayUnavailableError(_NO_DISPLAY.format(why=err)) from err
        if self.base.win is None:
            self.base.destroy()
            raise DisplayUnavailableError(_NO_DISPLAY.format(why='no window opened'))
        b = self.base
        b.disableMouse()
        b.setBackgroundColor(*COLORS['sky'])
        self.world = b.render.attachNewNode('world')
        self.world.setTwoSided(True)
        self.world.setLightOff()
        self.rig = b.render.attachNewNode('eye')
        self._cameras()
        self._ground()
        self._speedometer()
        self._frame_tag()
        self._overlay()
        self.scene: Scene | None = None
        self._chunk_nodes: dict[int, Any] = {}
        self._shown: set[int] = set()
        self._hud_root: Any = None          # a replay's overlay box (`hud`), built on use
        self._hud_layout: Any = None

    def _cameras(self) -> None:
        from panda3d.core import PerspectiveLens
        p, b = self.params, self.base
        n = 3 if p.three_screens else 1
        aspect = p.width_px / n / p.height_px
        vfov = 2.0 * math.atan(math.tan(0.5 * p.hfov_rad) / aspect)
        self.cameras = []
        for k in range(n):
            lens = PerspectiveLens()
            lens.setFov(math.degrees(p.hfov_rad), math.degrees(vfov))
            lens.setNearFar(0.1, 2.0 * _GROUND_HALF_M)
            if n == 1:
                cam = b.cam
                b.camNode.setLens(lens)
            else:
                cam = b.makeCamera(b.win, displayRegion=(k / 3, (k + 1) / 3, 0.0, 1.0),
                                   lens=lens)
            cam.reparentTo(self.rig)
            cam.setPosHpr(0, 0, 0, math.degrees(p.hfov_rad) * (1 - k) if n == 3 else 0, 0, 0)
            self.cameras.append(cam)
        if n == 3:
            b.camNode.setActive(False)

    def _ground(self) -> None:
        g = np.linspace(-_GROUND_HALF_M, _GROUND_HALF_M, _GROUND_CELLS + 1)
        parts = []
        for i in range(_GROUND_CELLS):
            a = np.stack([np.full_like(g, g[i]), g, np.zeros_like(g)], 1)
            c = np.stack([np.full_like(g, g[i + 1]), g, np.zeros_like(g)], 1)
            parts.append(strip(a, c, COLORS['grass']))
        from driver_sim.display.mesh import concat
        self.ground = self.base.render.attachNewNode(_geom_node('ground', concat(parts)))
        self._flat(self.ground, 0)
        self.ground.setTwoSided(True)

    @staticmethod
    def _flat(node: Any, order: int) -> None:
        node.setBin('background', order)
        node.setDepthWrite(False)
        node.setDepthTest(False)

    def _speedometer(self) -> None:
        from panda3d.core import TextNode
        a2d = self.base.aspect2d
        aspect = self.params.width_px / self.params.height_px
        right = aspect / 3.0 if self.params.three_screens else aspect
        self.dial_radius = 0.38
        self.dial_centre = (right - self.dial_radius - 0.06, -1.0 + self.dial_radius + 0.06)
        root = a2d.attachNewNode('speedometer')
        root.setPos(self.dial_centre[0], 0, self.dial_centre[1])
        root.setScale(self.dial_radius)
        face = root.attachNewNode(_geom_node('dial', dial_mesh(self.dial), flat2d=True))
        face.setBin('fixed', 0)
        for value, angle in self.dial.marks():
            t = TextNode(f'mark{value:.0f}')
            t.setText(f'{value:.0f}')
            t.setAlign(TextNode.ACenter)
            t.setTextColor(0.92, 0.92, 0.92, 1)
            n = root.attachNewNode(t)
            n.setScale(0.13)
            n.setPos(0.64 * math.cos(angle), 0, 0.64 * math.sin(angle) - 0.045)
            n.setBin('fixed', 1)
        self.needle = root.attachNewNode(_geom_node('needle', needle_mesh(), flat2d=True))
        self.needle.setBin('fixed', 2)
        hub = root.attachNewNode(_geom_node('hub', hub_mesh(), flat2d=True))
        hub.setBin('fixed', 3)
        self.readout = TextNode('readout')
        self.readout.setAlign(TextNode.ACenter)
        self.readout.setTextColor(1, 1, 1, 1)
        r = root.attachNewNode(self.readout)
        r.setScale(0.17)
        r.setPos(0, 0, -0.45)
        r.setBin('fixed', 4)
        self.speedometer = root

    def _frame_tag(self) -> None:
        from panda3d.core import CardMaker
        cm = CardMaker('tag')
        cm.setFrame(0, 1, -1, 0)
        self.tag_cells = []
        for x, y in self.tag.cells_px():
            n = self.base.pixel2d.attachNewNode(cm.generate())
            n.setPos(x, 0, -y)
            n.setScale(self.tag.cell_px)
            n.setBin('fixed', 100)
            self.tag_cells.append(n)

    def _overlay(self) -> None:
        from panda3d.core import CardMaker, TextNode
        cm = CardMaker('overlay')
        cm.setFrame(-1, 1, -1, 1)
        self.overlay = self.base.render2d.attachNewNode(cm.generate())
        self.overlay.setColor(0.05, 0.05, 0.08, 1)
        self.overlay.setBin('fixed', 50)
        self.text = TextNode('screen_text')
        self.text.setAlign(TextNode.ACenter)
        self.text.setTextColor(1, 1, 1, 1)
        t = self.base.aspect2d.attachNewNode(self.text)
        t.setScale(0.12)
        t.setPos(0, 0, 0.2)
        t.setBin('fixed', 51)
        self.text_node = t
        self.overlay.hide()
        self.text_node.hide()

    # -- per trial ------------------------------------------------------------------------
    def set_scene(self, scene: Scene) -> None:
        """Draw `scene` from now on (the previous one's nodes are removed)."""
        for node in self._chunk_nodes.values():
            node.removeNode()
        self._chunk_nodes, self._shown, self.scene = {}, set(), scene

    def _chunk(self, j: int) -> Any:
        node = self._chunk_nodes.get(j)
        if node is None:
            assert self.scene is not None
            chunk = self.scene.chunk(j)
            node = self.world.attachNewNode(f'chunk{j}')
            for layer in LAYERS:
                mesh = chunk.meshes[layer]
                if mesh.n_triangles:
                    child = node.attachNewNode(_geom_node(f'{layer}{j}', mesh))
                    if layer in FLAT_LAYERS:
                        self._flat(child, 1 + FLAT_LAYERS.index(layer))
            node.detachNode()
            self._chunk_nodes[j] = node
        return node

    # -- per frame ------------------------------------------------------------------------
    def show(self, pose: EyePose | None, speed_mps: float, counter: int,
             text: str | None = None, s_m: float | None = None) -> None:
        """Set what the next frame shows.

        Parameters
        ----------
        pose : EyePose or None
            The eye (None: keep the last).
        speed_mps : float
            Speedometer.
        counter : int
            Frame tag.
        text : str, optional
            Full-screen text (between trials); None shows the road.
        s_m : float, optional
            The eye's distance along the spine: chunks from 60 m behind to
            ``view_range_m`` ahead are drawn.
        """
        if pose is not None:
            self.rig.setPos(pose.x_m, pose.y_m, pose.z_m)
            self.rig.setHpr(math.degrees(pose.yaw_rad) - 90.0, 0.0, 0.0)
            cell = 2.0 * _GROUND_HALF_M / _GROUND_CELLS
            self.ground.setPos(round(pose.x_m / cell) * cell, round(pose.y_m / cell) * cell, 0)
        if self.scene is not None and s_m is not None:
            want = set(self.scene.visible(s_m, self.params.view_range_m))
            for j in self._shown - want:
                self._chunk_nodes[j].detachNode()
            for j in want - self._shown:
                self._chunk(j).reparentTo(self.world)
            self._shown = want
        self.needle.setR(-math.degrees(self.dial.needle_angle_rad(speed_mps)))
        text_now = readout(speed_mps, self.dial)
        if text_now != self.readout.getText():
            self.readout.setText(text_now)
        for cell, bit in zip(self.tag_cells, self.tag.pattern(counter)):
            v = 1.0 if bit else 0.0
            cell.setColor(v, v, v, 1)
        if text is None:
            self.overlay.hide()
            self.text_node.hide()
            self.speedometer.show()
        else:
            if text != self.text.getText():
                self.text.setText(text)
            self.overlay.show()
            self.text_node.show()
            self.speedometer.hide()

    def hud(self, text: str | None, layout: Any = None, lamp: bool = False) -> None:
        """Draw a text box into the frame from the next frame on (a replay's overlay).

        Parameters
        ----------
        text : str or None
            Lines of text; None removes the box.
        layout : OverlayLayout, optional
            The box, the line pitch and the lamp size in pixels
            (`driver_sim.display.replay.overlay_layout`); needed with text.
        lamp : bool, optional
            The lamp on the last line's right is red (else dark grey).
        """
        if text is None:
            if self._hud_root is not None:
                self._hud_root.hide()
            return
        assert layout is not None
        if self._hud_layout != layout:
            self._hud_build(layout)
        if text != self._hud_text.getText():
            self._hud_text.setText(text)
        self._hud_lamp.setColor(*((0.9, 0.1, 0.1, 1) if lamp else (0.25, 0.25, 0.25, 1)))
        self._hud_root.show()

    def _hud_build(self, layout: Any) -> None:
        from panda3d.core import CardMaker, TextNode
        if self._hud_root is not None:
            self._hud_root.removeNode()
        root = self.base.pixel2d.attachNewNode('hud')
        cm = CardMaker('hud_box')
        x, y, w, h = layout.x_px, layout.y_px, layout.width_px, layout.height_px
        cm.setFrame(x, x + w, -(y + h), -y)
        box = root.attachNewNode(cm.generate())
        box.setColor(0.05, 0.05, 0.08, 1)
        box.setBin('fixed', 110)
        line = layout.line_px
        self._hud_text = TextNode('hud_text')
        self._hud_text.setTextColor(1, 1, 1, 1)
        t = root.attachNewNode(self._hud_text)
        t.setScale(0.8 * line)
        tx, ty = layout.text_origin_px()
        t.setPos(tx, 0, -ty)
        t.setBin('fixed', 111)
        side = layout.lamp_px
        lx, ly = layout.lamp_px_xy()
        cm = CardMaker('hud_lamp')
        cm.setFrame(lx, lx + side, -(ly + side), -ly)
        self._hud_lamp = root.attachNewNode(cm.generate())
        self._hud_lamp.setBin('fixed', 112)
        self._hud_root, self._hud_layout = root, layout

    def render(self) -> float:
        """Render and present one frame (Panda's task manager steps once); the wall time
        (``time.monotonic``) just after the frame was presented."""
        self.base.taskMgr.step()
        return time.monotonic()

    def closed(self) -> bool:
        """True once the window was closed by the user (window mode)."""
        win = self.base.win
        return win is None or (win.isClosed() if hasattr(win, 'isClosed') else False)

    def grab(self) -> npt.NDArray[np.uint8]:
        """The last presented frame, (height, width, 3) uint8, row 0 at the top."""
        tex = self.base.win.getScreenshot()
        img = np.frombuffer(tex.getRamImageAs('RGB'), np.uint8)
        return img.reshape(tex.getYSize(), tex.getXSize(), 3)[::-1]

    def needle_px(self) -> tuple[float, float]:
        """The needle's pivot in pixels (x right, y down from the top-left)."""
        w, h = self.params.width_px, self.params.height_px
        aspect = w / h
        cx, cy = self.dial_centre
        return (cx / aspect + 1.0) * 0.5 * w, (1.0 - cy) * 0.5 * h

    def close(self) -> None:
        """Destroy ShowBase (a new Engine may be opened afterwards in this process)."""
        base = getattr(self, 'base', None)
        if base is not None:
            base.destroy()
            self.base = None


_NO_DISPLAY = ('parameter display is window but no window can be opened ({why}); use '
               'display:=offscreen (software renderer, no X server) or display:=none')
