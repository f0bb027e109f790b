# SPDX-License-Identifier: Apache-2.0
"""Read a trial's bag into arrays, with no ROS (rosbags + the packaged .msg definitions)."""

from __future__ import annotations

import collections
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from driver_sim.core.road import Road
from driver_sim.errors import BagFormatError
from driver_sim.io.bag import iter_raw, read_bag_metadata, typestore
from driver_sim.trial_info import TrialInfo

__all__ = ['TrialData', 'compact_row', 'iter_messages', 'load_trial', 'streams_from_rows']

FloatArray = npt.NDArray[np.float64]

_FIELDS: dict[str, tuple[str, ...]] = {
    'vehicle_state': ('tick', 'x_m', 'y_m', 'yaw_rad', 'lateral_velocity_mps', 'yaw_rate_radps',
                      'speed_mps', 'steer_wheel_angle_rad', 'throttle', 'steer_input_stale'),
    'steer_cmd': ('source', 'steer_wheel_angle_rad', 'steer_wheel_rate_radps', 'stale'),
    'lateral_error': ('s_m', 'lateral_error_m', 'heading_error_rad', 'lane_width_m',
                      'lane_departure', 'warmup'),
    'driver_internals': ('s_p0_m', 'lqr_output_rad', 'nms_input_rad', 'noise_rad',
                         'steer_wheel_angle_rad', 'design_speed_mps', 'preview_spacing_m'),
    'pedals': ('throttle_ratio', 'brake_ratio'),
    'torque_demand': ('column_torque_nm',),
    'frame_timing': ('trial_index', 'frame', 'state_stamp_s', 'state_tick', 'state_age_s',
                     'extrapolation_s', 'frame_interval_s', 'render_s'),
}


@dataclass(frozen=True)
class TrialData:
    """A trial as arrays; each stream is a dict field name -> (n,) array plus ``time_s``.

    Attributes
    ----------
    path : Path
        The bag.
    metadata : TrialInfo
        The recorder's trial metadata (session, subject, speed, width, driver truth, ...);
        all defaults if the bag has none.
    road : Road or None
        The road driven.
    streams : dict
        topic -> {field -> array}; ``driver_internals`` also has ``preview_offsets_m``
        (n, n_p + 1).
    message_counts : dict
        topic -> number of messages.
    """

    path: Path
    metadata: TrialInfo
    road: Road | None
    streams: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    message_counts: dict[str, int] = field(default_factory=dict)

    def stream(self, topic: str) -> dict[str, np.ndarray]:
        """The arrays of `topic`, or BagFormatError naming what is missing."""
        s = self.streams.get(topic)
        if not s or s['time_s'].size == 0:
            have = ', '.join(t for t, c in self.message_counts.items() if c) or 'none'
            raise BagFormatError(f'{self.path} has no {topic} messages (topics with data: '
                                 f'{have})')
        return s


def load_trial(path: str | Path, *, topics: tuple[str, ...] | None = None) -> TrialData:
    """Read a trial bag written by the recorder (or ``driver-sim simulate --out``).

    Parameters
    ----------
    path : str or Path
        Bag directory.
    topics : tuple of str, optional
        Only these streams (default: all known).

    Returns
    -------
    TrialData
        Arrays per stream, the road and the trial metadata.

    Raises
    ------
    BagFormatError
        If the bag is missing, truncated or corrupt (the message says to salvage it).
    """
    p = Path(path)
    meta = read_bag_metadata(p)
    wanted = set(topics or _FIELDS) | {'road', 'trial'}
    rows: dict[str, list[tuple[float, Any]]] = {t: [] for t in wanted}
    counts: dict[str, int] = {}
    road_msg = None
    for topic, stamp, msg in iter_messages(p, wanted, counts=counts):
        if topic == 'road':
            road_msg = msg
        else:
            rows[topic].append((stamp, msg))
    road = Road.from_message(road_msg) if road_msg is not None else None
    return TrialData(p, meta.trial or TrialInfo(), road, streams_from_rows(rows), counts)


def iter_messages(path: str | Path, topics: set[str] | None = None, *,
                  counts: dict[str, int] | None = None) -> Iterator[tuple[str, float, Any]]:
    """(topic, stamp [s], message) of a bag's `topics` (default all), decoded by rosbags,
    in storage order; the stamp is the header's (the log time if there is no header).

    `counts`, if given, is filled with the number of messages of every topic, read or not.

    Raises
    ------
    BagFormatError
        If the bag cannot be read (the message says to salvage it).
    """
    store = typestore()
    try:
        for topic, msgtype, t_ns, raw in iter_raw(path):
            if counts is not None:
                counts[topic] = counts.get(topic, 0) + 1
            if topics is not None and topic not in topics:
                continue
            msg = store.deserialize_cdr(raw, msgtype)
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 \
                if hasattr(msg, 'header') else t_ns * 1e-9
            yield topic, stamp, msg
    except BagFormatError:
        raise
    except Exception as err:   # rosbags raises many types on damaged files
        raise BagFormatError(f'{path} cannot be read ({type(err).__name__}: {err}); if the '
                             f'recorder was killed, run `driver-sim bag salvage {path}`') from err


_ROW_TYPES: dict[str, Any] = {}


def compact_row(topic: str, msg: Any) -> Any:
    """The fields of `msg` that `streams_from_rows` reads, as a small named tuple (a buffer
    of many messages keeps these, not the messages: a real-time trial has 500 states/s)."""
    cls = _ROW_TYPES.get(topic)
    if cls is None:
        names = _FIELDS[topic] + (('preview_offsets_m',) if topic == 'driver_internals' else ())
        cls = _ROW_TYPES[topic] = collections.namedtuple(f'{topic}_row', names)
    return cls(*(getattr(msg, f) for f in cls._fields))


def streams_from_rows(rows: dict[str, list[tuple[float, Any]]]) -> dict[str, dict[str, Any]]:
    """topic -> {field -> array} of (stamp [s], message) rows, sorted by stamp.

    The one conversion from messages to a trial's arrays: `load_trial` gives it the
    messages of a bag (rosbags), the online identifier (`driver_sim.online`) the rclpy
    messages it received, so both identify from the same arrays. Topics `TrialData`
    does not know are left out.
    """
    streams = {}
    for topic, items in rows.items():
        if topic not in _FIELDS:
            continue
        items = sorted(items, key=lambda r: r[0])
        cols = {'time_s': np.array([r[0] for r in items], dtype=float)}
        for name in _FIELDS[topic]:
            cols[name] = np.array([getattr(r[1], name) for r in items])
        if topic == 'driver_internals':
            cols['preview_offsets_m'] = np.array([np.asarray(r[1].preview_offsets_m)
                                                  for r in items])
        streams[topic] = cols
    return streams
