# SPDX-License-Identifier: Apache-2.0
"""Rebuild a readable bag from what a killed recorder left (MCAP or sqlite3).

A SIGKILLed recorder leaves no metadata.yaml and, for MCAP, no summary section. Its
flushes (``io.bag.BagWriter.flush``) leave complete chunks (MCAP) or committed rows
(sqlite3) on disk: this module reads those — MCAP with the independent ``mcap`` stream
reader until the first truncated record, sqlite3 through the ``topics``,
``message_definitions`` and ``messages`` tables — and writes them to a *new* bag with
rosbags. The original is never modified.
"""

from __future__ import annotations

import dataclasses
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from driver_sim.errors import BagFormatError, ConfigError
from driver_sim.io.bag import TRIAL_METADATA_KEY
from driver_sim.trial_info import TrialInfo

__all__ = ['SalvageReport', 'salvage_bag']


@dataclass(frozen=True, slots=True)
class SalvageReport:
    """What salvage recovered.

    Attributes
    ----------
    source : Path
        The damaged bag.
    output : Path
        The new, readable bag.
    messages : int
        Messages recovered.
    per_topic : dict
        topic -> messages recovered.
    truncated : bool
        The source ended in an incomplete record (some tail data was lost).
    last_time_ns : int
        Log time of the last recovered message.
    """

    source: Path
    output: Path
    messages: int
    per_topic: dict[str, int]
    truncated: bool
    last_time_ns: int


def _storage_file(bag: Path) -> tuple[str, Path]:
    for ext, kind in (('.mcap', 'mcap'), ('.db3', 'sqlite3')):
        files = sorted(bag.glob(f'*{ext}'))
        if files:
            return kind, files[0]
    raise BagFormatError(f'{bag} holds no .mcap or .db3 file; nothing to salvage')


def _read_mcap(path: Path) -> tuple[dict[int, Any], dict[int, Any], list[Any], bool]:
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    schemas: dict[int, Any] = {}
    channels: dict[int, Any] = {}
    messages: list[Any] = []
    truncated = False
    with path.open('rb') as f:
        try:
            for rec in StreamReader(f, validate_crcs=True).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    messages.append(rec)
        except (McapError, EOFError, ValueError, OSError) as err:
            truncated = True
            if not messages and not channels:
                raise BagFormatError(f'{path} has no complete MCAP record to recover '
                                     f'({type(err).__name__}: {err})') from err
    return schemas, channels, messages, truncated


def salvage_bag(bag: str | Path, out: str | Path | None = None) -> SalvageReport:
    """Recover the messages of a bag that was not closed.

    Parameters
    ----------
    bag : str or Path
        The damaged bag directory.
    out : str or Path, optional
        Where to write the new bag (default ``<bag>_salvaged``); must not exist.

    Returns
    -------
    SalvageReport
        Counts per topic and whether data was cut off.

    Raises
    ------
    BagFormatError
        If nothing can be read.
    ConfigError
        If `out` exists already.
    """
    src = Path(bag)
    if not src.is_dir():
        raise BagFormatError(f'{src} is not a bag directory')
    dst = Path(out) if out is not None else src.with_name(src.name + '_salvaged')
    if dst.exists():
        raise ConfigError(f'{dst} exists already, not overwriting; pass another --out')
    kind, path = _storage_file(src)
    store = get_typestore(Stores.ROS2_JAZZY)
    conns: list[tuple[str, str, str]] = []      # (topic, type, msgdef) per source id
    rows: list[tuple[int, int, bytes]] = []     # (source id, t_ns, data)
    truncated = False
    if kind == 'mcap':
        schemas, channels, messages, truncated = _read_mcap(path)
        index = {}
        for cid, ch in channels.items():
            sch = schemas.get(ch.schema_id)
            if sch is None:
                continue
            index[cid] = len(conns)
            conns.append((ch.topic, sch.name, sch.data.decode()))
        rows = [(index[m.channel_id], m.log_time, m.data) for m in messages
                if m.channel_id in index]
    else:
        db = sqlite3.connect(f'file:{path}?mode=ro', uri=True)
        try:
            defs = {r[0]: r[1] for r in db.execute(
                'SELECT topic_type, encoded_message_definition FROM message_definitions')}
            index = {}
            for tid, name, mtype in db.execute('SELECT id, name, type FROM topics'):
                index[tid] = len(conns)
                conns.append((name, mtype, defs.get(mtype, '')))
            rows = [(index[t], ts, bytes(d)) for t, ts, d in db.execute(
                'SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp')]
        except sqlite3.DatabaseError as err:
            raise BagFormatError(f'{path} is not a readable rosbag2 sqlite3 file ({err})') \
                from err
        finally:
            db.close()
    for _, mtype, msgdef in conns:
        if msgdef:
            store.register(get_types_from_msg(msgdef, mtype))
    writer = Writer(dst, version=9, storage_plugin=StoragePlugin.MCAP if kind == 'mcap'
                    else StoragePlugin.SQLITE3)
    writer.open()
    out_conns = [writer.add_connection(t, mt, typestore=store) for t, mt, _ in conns]
    per_topic: dict[str, int] = {}
    trial: TrialInfo | None = None
    for i, t_ns, data in sorted(rows, key=lambda r: r[1]):
        writer.write(out_conns[i], t_ns, data)
        topic = conns[i][0]
        per_topic[topic] = per_topic.get(topic, 0) + 1
        if topic == 'trial' and trial is None:
            msg = store.deserialize_cdr(data, conns[i][1])
            try:
                trial = TrialInfo.from_event(
                    msg.metadata_json, session=msg.session, trial_index=msg.trial_index,
                    event=msg.event, speed_mps=msg.speed_mps, warmup_s=msg.warmup_s,
                    start_time_s=msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
                    source=f'{src} trial event')
            except ConfigError as err:
                raise BagFormatError(str(err)) from err
    if trial is not None:
        trial = dataclasses.replace(trial, salvaged_from=str(src))
        writer.set_custom_data(TRIAL_METADATA_KEY, trial.to_json())
    writer.close()
    last = max((r[1] for r in rows), default=0)
    return SalvageReport(src, dst, len(rows), per_topic, truncated, last)
