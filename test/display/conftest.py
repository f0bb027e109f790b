# SPDX-License-Identifier: Apache-2.0
"""One offscreen software-rendered Engine for the whole session (ShowBase is one per process)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from driver_sim.display.params import DisplayParams

#: The renders' parameters: 800x450 offscreen (p3tinydisplay), eye at the lane centre.
RENDER_PARAMS = DisplayParams(display='offscreen', width_px=800, height_px=450,
                              seat_offset_m=0.0, max_extrapolation_s=0.0)


@pytest.fixture(scope='session')
def engine() -> Iterator[object]:
    pytest.importorskip('panda3d')
    from driver_sim.display.engine import Engine
    e = Engine(RENDER_PARAMS)
    yield e
    e.close()
