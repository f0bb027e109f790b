# SPDX-License-Identifier: Apache-2.0
"""Write an offline simulation's time series (NPZ; bags come from ``io.bag``)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from driver_sim.core.closed_loop import SimulationResult
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.road import Road
from driver_sim.io.params_file import driver_mapping

__all__ = ['write_simulation']


def write_simulation(result: SimulationResult, road: Road, driver: VirtualDriverParams,
                     path: str | Path, *, metadata: dict[str, Any] | None = None) -> Path:
    """Write `result` to `path` (.npz); every array under its field name, plus ``meta``."""
    p = Path(path)
    meta = {'driver': driver_mapping(driver, design_speed_mps=result.speed_mps),
            'road': {'name': road.name, **road.metadata}, **(metadata or {})}
    arrays = {f.name: np.asarray(getattr(result, f.name))
              for f in dataclasses.fields(result)}
    np.savez_compressed(p, meta=np.array(json.dumps(meta, default=float)), **arrays)
    return p if p.suffix == '.npz' else p.with_suffix(p.suffix + '.npz')
