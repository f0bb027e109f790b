# SPDX-License-Identifier: Apache-2.0
"""Three screens (section 2.1.2's first set-up: 180 deg): three viewports, in a process of
their own (ShowBase is one per process and the session's engine has one screen)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip('panda3d')

REPO = Path(__file__).resolve().parents[2]

_CHILD = """
import json, sys
import numpy as np
sys.path.insert(0, 'test/display')
from render_helpers import road_px, state_on, white
from driver_sim.core.road_generators import straight_road
from driver_sim.display.camera import eye_pose
from driver_sim.display.engine import Engine
from driver_sim.display.params import DisplayParams
from driver_sim.display.scene import build_scene
from driver_sim.display.view import tree_rng
p = DisplayParams(display='offscreen', width_px=960, height_px=180, three_screens=True,
                  seat_offset_m=0.0)
e = Engine(p)
road = straight_road(3000.0, 3.5)
e.set_scene(build_scene(road, p, rng=tree_rng(1)))
st = state_on(road, 500.0)
e.show(eye_pose(st, p), 25.0, 0, None, 500.0)
e.render()
img = e.grab()
if len(sys.argv) > 1:
    e.base.win.saveScreenshot(__import__('panda3d.core').core.Filename.fromOsSpecific(sys.argv[1]))
tarmac = road_px(img)
h = img.shape[0]
cols = np.nonzero(tarmac[h // 2 + 3])[0]              # the road just below the horizon
thirds = [int(tarmac[:, k * 320:(k + 1) * 320].sum()) for k in range(3)]
print(json.dumps({'near_horizon_cols': [int(cols.min()), int(cols.max())], 'thirds': thirds,
                  'needle_x': e.needle_px()[0]}))
e.close()
"""


def test_three_screens_show_the_road_ahead_in_the_centre_viewport():
    out = subprocess.run([sys.executable, '-c', _CHILD], capture_output=True, text=True,
                         cwd=REPO, timeout=300, check=False)
    assert out.returncode == 0, out.stderr[-3000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    lo, hi = got['near_horizon_cols']
    assert 320 < lo < 480 < hi < 640                     # the vanishing road: centre screen
    left, centre, right = got['thirds']
    assert centre > right > left                         # tarmac mostly ahead; the right
    # screen sees the right lane beside the car (left-hand traffic), the left the verge
    assert got['needle_x'] < 640                         # the speedometer on the centre screen
