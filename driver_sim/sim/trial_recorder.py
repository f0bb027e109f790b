# SPDX-License-Identifier: Apache-2.0
"""One bag per trial: open, write raw CDR at its header stamp, flush, close. No ROS."""

from __future__ import annotations

import dataclasses
import re
import struct
from pathlib import Path

from driver_sim.io.bag import TRIAL_METADATA_KEY, BagWriter
from driver_sim.trial_info import TrialInfo

__all__ = ['TrialRecorder', 'header_stamp_ns', 'trial_index_after_header']


def header_stamp_ns(raw: bytes | memoryview) -> int | None:
    """The ``header.stamp`` of a CDR message that starts with a std_msgs/Header.

    (Also a rosgraph_msgs/Clock's time: it has the same leading Time.)
    """
    if len(raw) < 12:
        return None
    little = raw[1] == 1
    sec, nsec = struct.unpack_from('<iI' if little else '>iI', raw, 4)
    return sec * 1_000_000_000 + nsec


def trial_index_after_header(raw: bytes | memoryview) -> int | None:
    """The uint32 right after the Header (``trial_index`` of Road and VehicleState)."""
    if len(raw) < 20:
        return None
    fmt = '<I' if raw[1] == 1 else '>I'
    (n,) = struct.unpack_from(fmt, raw, 12)          # frame_id length incl. NUL
    off = 16 + n
    off += (-(off - 4)) % 4                          # CDR aligns relative to byte 4
    if off + 4 > len(raw):
        return None
    return int(struct.unpack_from(fmt, raw, off)[0])


def _slug(text: str) -> str:
    return re.sub(r'[^A-Za-z0-9_.-]+', '_', text).strip('_') or 'session'


class TrialRecorder:
    """Bags of a session's trials under `out_dir`.

    Parameters
    ----------
    out_dir : str or Path
        Root directory; each trial goes to ``out_dir/<session>/trial_NN_track_MM``.
    topics : dict
        topic -> type to record.
    storage : {'mcap', 'sqlite3'}
        Storage plugin.
    clock_mode : {'realtime', 'accelerated'}
        The run's (the streams' offered QoS in the bag).
    compression : {'zstd', 'none'}
        MCAP chunk compression (`io.bag.BagWriter`).
    flush_sim_period_s : float, optional
        Also flush whenever a topic's newest stamp is this far (simulated time) past that
        topic's newest stamp at the last flush: a SIGKILL then loses less than this much
        simulated time of any topic, however fast an accelerated session runs and however
        the streams interleave (the recorder node flushes on wall time as well).
    """

    def __init__(self, out_dir: str | Path, topics: dict[str, str], *,
                 storage: str = 'mcap', flush_sim_period_s: float = 1.0,
                 clock_mode: str = 'realtime', compression: str = 'zstd') -> None:
        self.out_dir, self.topics, self.storage = Path(out_dir), dict(topics), storage
        self.clock_mode, self.compression = clock_mode, compression
        self._flush_sim_ns = int(round(flush_sim_period_s * 1e9))
        self._flushed_ns: dict[str, int] = {}
        self.bag: BagWriter | None = None
        self.trial = TrialInfo()
        self.bags_closed: list[Path] = []
        self._last_road: tuple[int, bytes] | None = None
        self.last_ns: dict[str, int] = {}

    def open(self, trial: TrialInfo) -> Path:
        """Close any open bag and start the bag of `trial` (its metadata is recorded)."""
        self.close()
        session = _slug(trial.session or 'standalone')
        name = f'trial_{trial.trial_index:02d}'
        if trial.track is not None:
            name += f'_track_{trial.track:02d}'
        path = self.out_dir / session / name
        n = 1
        while path.exists():
            n += 1
            path = self.out_dir / session / f'{name}_{n}'
        path.parent.mkdir(parents=True, exist_ok=True)
        self.bag = BagWriter(path, self.topics, storage=self.storage,
                             custom_data={TRIAL_METADATA_KEY: trial.to_json()},
                             clock_mode=self.clock_mode, compression=self.compression)
        self.trial = trial
        self.last_ns = {}
        self._flushed_ns = {}
        if self._last_road and self._last_road[0] == trial.trial_index:
            self.write('road', self._last_road[1])
        return path

    def write(self, topic: str, raw: bytes | memoryview, *, fallback_ns: int = 0) -> None:
        """Record `raw` on `topic` at its header stamp (or `fallback_ns`)."""
        if topic == 'road':
            idx = trial_index_after_header(raw)
            if idx is not None:
                self._last_road = (idx, bytes(raw))
        if self.bag is None or topic not in self.topics:
            return
        t = header_stamp_ns(raw)
        if t is None or t == 0:
            t = fallback_ns or max(self.last_ns.values(), default=0)
        self.bag.write(topic, t, raw)
        self.last_ns[topic] = t
        if t - self._flushed_ns.setdefault(topic, t) >= self._flush_sim_ns:
            self.flush()

    def flush(self) -> None:
        """Make what is written survive a kill."""
        if self.bag is not None:
            self.bag.flush()
            self._flushed_ns = dict(self.last_ns)

    def close(self, end: TrialInfo | None = None, *, failed: bool = False) -> Path | None:
        """Finish the open bag, if any; returns where it is.

        A finished trial's bag goes to its name; with `failed` (the trial did not end: a
        crash, an interrupted run, a write error) it stays under ``<name>.partial`` for
        salvage, so a re-run finds the name free (`io.bag.BagWriter`). `end`: the trial's
        end event; its ``outcome`` and ``abort_reason`` go into the bag's trial metadata
        (``aborted`` when the subject ended the session: the bag is finished and kept).
        """
        if self.bag is None:
            return None
        bag, self.bag = self.bag, None
        if end is not None and end.outcome:
            self.trial = dataclasses.replace(self.trial, outcome=end.outcome,
                                             abort_reason=end.abort_reason)
            bag.set_custom_data(TRIAL_METADATA_KEY, self.trial.to_json())
        try:
            path = bag.close(failed=failed)
        except OSError:
            if not failed:
                raise
            return bag.partial_path     # a full disk: the flushed data is all there is
        if not failed:
            self.bags_closed.append(path)
        return path
