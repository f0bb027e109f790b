# SPDX-License-Identifier: Apache-2.0
"""Write an offline simulation: as a trial bag (the recorder's format) or as NPZ.

A bag written here has the topics and metadata the recorder writes for a virtual driver
(``trial``, ``road``, ``vehicle_state``, ``steer_cmd``, ``driver_internals``,
``lateral_error``, and ``pedals`` for a free-speed run), one message per driver sample,
serialized by rosbags without ROS. So synthetic and recorded trials go through one
identification (or speed-choice) path.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from driver_sim.core.closed_loop import SimulationResult
from driver_sim.core.free_speed import FreeSpeedResult
from driver_sim.core.lateral_error import lane_departure, lane_margin_m
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.road import Road
from driver_sim.core.trial_summary import counted_samples
from driver_sim.io.bag import TOPIC_TYPES, TRIAL_METADATA_KEY, BagWriter, typestore
from driver_sim.io.params_file import driver_mapping
from driver_sim.trial_info import TrialInfo

__all__ = ['write_simulation', 'write_simulation_bag']

_TOPICS = ('trial', 'road', 'vehicle_state', 'steer_cmd', 'driver_internals',
           'lateral_error')


def _stamp(types: Any, t: float) -> Any:
    ns = int(round(t * 1e9))
    return types['builtin_interfaces/msg/Time'](sec=ns // 1_000_000_000,
                                                nanosec=ns % 1_000_000_000)


def write_simulation_bag(result: SimulationResult | FreeSpeedResult, road: Road,
                         driver: VirtualDriverParams,
                         path: str | Path, *, metadata: dict[str, Any] | None = None,
                         vehicle_width_m: float = 2.0, warmup_s: float = 10.0,
                         storage: str = 'mcap', compression: str = 'zstd') -> Path:
    """Write `result` as a trial bag at `path` (a new directory).

    Parameters
    ----------
    result : SimulationResult or FreeSpeedResult
        The run; a free-speed run is recorded as a trial with ``speed_mps`` 0, its speeds
        and pedals per sample.
    road : Road
        Its road.
    driver : VirtualDriverParams
        The true driver (recorded as the trial's truth).
    path : str or Path
        Bag directory to create.
    metadata : dict, optional
        More trial metadata (seeds, session names): `TrialInfo` fields, which win over
        those of the simulation.
    vehicle_width_m : float, optional
        W_v, for the buzzer state.
    warmup_s : float, optional
        Warm-up recorded in the trial metadata (the identification drops it).
    storage : {'mcap', 'sqlite3'}
        Storage plugin.
    compression : {'zstd', 'none'}
        MCAP chunk compression.

    Returns
    -------
    Path
        The bag directory.
    """
    store = typestore()
    types = store.types
    t0 = float(result.time_s[0])
    free = isinstance(result, FreeSpeedResult)
    n = result.time_s.size
    speed = np.broadcast_to(np.asarray(result.speed_mps, dtype=float), (n,))
    design = result.design_speed_mps if free else speed
    trial_speed = 0.0 if free else float(result.speed_mps)
    truth = driver_mapping(driver, design_speed_mps=trial_speed)
    fields = {'session': 'simulation', 'trial_index': 0, 'track': 1, 'steering': 'virtual',
              'speed_mps': trial_speed, 'width_m': float(result.lane_width_m[0]),
              'warmup_s': warmup_s, 'start_time_s': t0,
              'duration_s': float(result.time_s[-1] - t0), 'clock_mode': 'offline',
              'driver': {'truth': truth}, 'road': {'name': road.name, **road.metadata},
              'road_seed': road.metadata.get('seed'), 'source': 'driver-sim simulate',
              **(metadata or {})}
    info = TrialInfo.from_dict(fields, source='write_simulation_bag metadata')
    topics = (*_TOPICS, 'pedals') if free else _TOPICS
    writer = BagWriter(path, {t: TOPIC_TYPES[t] for t in topics}, storage=storage,
                       custom_data={TRIAL_METADATA_KEY: info.to_json()},
                       clock_mode='accelerated',     # offline: every sample, reliable
                       compression=compression)

    def header(t: float) -> Any:
        return types['std_msgs/msg/Header'](stamp=_stamp(types, t), frame_id='map')

    def write(topic: str, t: float, msg: Any) -> None:
        writer.write(topic, int(round(t * 1e9)), store.serialize_cdr(msg, TOPIC_TYPES[topic]))

    with writer:     # a failure leaves the data under <path>.partial, path free
        write('trial', t0, types[TOPIC_TYPES['trial']](
            header=header(t0), session=info.session, trial_index=info.trial_index, event='start',
            speed_mps=info.speed_mps, warmup_s=info.warmup_s, metadata_json=info.to_json()))
        write('road', t0, types[TOPIC_TYPES['road']](
            header=header(t0), trial_index=0, name=road.name, x0_m=road.x0_m, y0_m=road.y0_m,
            s_m=road.s_m.copy(), heading_rad=road.heading_rad.copy(), width_m=road.width_m.copy(),
            vehicle_width_m=vehicle_width_m,
            metadata_json=json.dumps(road.metadata, default=float)))
        margin = lane_margin_m(result.lane_width_m, vehicle_width_m)
        throttle = ((result.throttle_ratio - result.brake_ratio).tolist() if free
                    else [0.0] * n)     # phi held over the step ending at each state
        out = lane_departure(result.lateral_error_m, result.lane_width_m, vehicle_width_m)
        warm = ~counted_samples(result.time_s, t0, warmup_s)
        period = result.sample_period_s
        for k, t in enumerate(result.time_s.tolist()):
            steer = float(result.steer_wheel_angle_rad[k])
            write('vehicle_state', t, types[TOPIC_TYPES['vehicle_state']](
                header=header(t), trial_index=0, tick=k, x_m=float(result.x_m[k]),
                y_m=float(result.y_m[k]), yaw_rad=float(result.yaw_rad[k]),
                lateral_velocity_mps=float(result.lateral_velocity_mps[k]),
                yaw_rate_radps=float(result.yaw_rate_radps[k]), speed_mps=float(speed[k]),
                longitudinal_accel_mps2=0.0,
                steer_wheel_angle_rad=float(result.steer_wheel_angle_rad[k - 1]) if k else 0.0,
                throttle=throttle[k - 1] if k else 0.0, steer_input_stale=False,
                trial_done=False))
            if free:
                write('pedals', t, types[TOPIC_TYPES['pedals']](
                    header=header(t), throttle_ratio=float(result.throttle_ratio[k]),
                    brake_ratio=float(result.brake_ratio[k]), stale=False))
            write('steer_cmd', t, types[TOPIC_TYPES['steer_cmd']](
                header=header(t), source=1, steer_wheel_angle_rad=steer,
                steer_wheel_rate_radps=float(result.steer_wheel_rate_radps[k]), stale=False))
            write('driver_internals', t, types[TOPIC_TYPES['driver_internals']](
                header=header(t), model=driver.driver.model, design_speed_mps=float(design[k]),
                preview_spacing_m=float(design[k]) * period, s_p0_m=float(result.s_p0_m[k]),
                preview_offsets_m=result.preview_offsets_m[k].copy(),
                lqr_output_rad=float(result.lqr_output_rad[k]),
                nms_input_rad=float(result.nms_input_rad[k]), noise_rad=float(result.noise_rad[k]),
                steer_wheel_angle_rad=steer, saturated=bool(result.saturated[k])))
            write('lateral_error', t, types[TOPIC_TYPES['lateral_error']](
                header=header(t), s_m=float(result.s_m[k]),
                lateral_error_m=float(result.lateral_error_m[k]),
                heading_error_rad=float(result.heading_error_rad[k]),
                lane_width_m=float(result.lane_width_m[k]), lane_margin_m=float(margin[k]),
                lane_departure=bool(out[k]), p95_lateral_error_m=0.0, p95_heading_error_rad=0.0,
                buzzer_time_s=0.0, warmup=bool(warm[k])))
    return Path(path)


def write_simulation(result: SimulationResult | FreeSpeedResult, road: Road,
                     driver: VirtualDriverParams, path: str | Path, *,
                     metadata: dict[str, Any] | None = None) -> Path:
    """Write `result` to `path`: a ``.npz`` file, or else a trial bag directory."""
    p = Path(path)
    if p.suffix != '.npz':
        return write_simulation_bag(result, road, driver, p, metadata=metadata)
    fixed = isinstance(result, SimulationResult)
    meta = {'driver': driver_mapping(driver, design_speed_mps=result.speed_mps if fixed
                                     else 0.0),
            'road': {'name': road.name, **road.metadata}, **(metadata or {})}
    arrays = {f.name: np.asarray(getattr(result, f.name))
              for f in dataclasses.fields(result)}
    np.savez_compressed(p, meta=np.array(json.dumps(meta, default=float)), **arrays)
    return p
