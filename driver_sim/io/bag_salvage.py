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
import io
import shutil
import sqlite3
import struct
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from driver_sim.errors import BagFormatError, ConfigError
from driver_sim.io.bag import TRIAL_METADATA_KEY
from driver_sim.io.bag_paths import is_partial
from driver_sim.topics import table_name
from driver_sim.trial_info import TrialInfo

__all__ = ['SalvageReport', 'SkippedRegion', 'salvage_bag']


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
    skipped : tuple of SkippedRegion
        Damaged parts of the source that were left out (empty for a clean kill).
    """

    source: Path
    output: Path
    messages: int
    per_topic: dict[str, int]
    truncated: bool
    last_time_ns: int
    skipped: tuple[SkippedRegion, ...] = ()


def _storage_file(bag: Path) -> tuple[str, Path]:
    for ext, kind in (('.mcap', 'mcap'), ('.db3', 'sqlite3')):
        files = sorted(f for f in bag.glob(f'*{ext}') if f.is_file())
        if files:
            return kind, files[0]
    raise BagFormatError(f'{bag} holds no .mcap or .db3 file; nothing to salvage')


_MAGIC = b'\x89MCAP0\r\n'
#: MCAP opcodes (spec): records the scan understands, and those it only steps over.
_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_DATA_END, _OP_FOOTER = 3, 4, 5, 6, 15, 2
_OP_MAX = 0x0F
_HEAD = 9          # opcode u8 + record length u64


def _frame(buf: memoryview, pos: int) -> tuple[int, int] | None:
    """(opcode, end) of a plausible record at `pos`, or None (unknown opcode, length past
    the end of the file: corrupt or truncated bytes)."""
    if pos + _HEAD > len(buf):
        return None
    op = buf[pos]
    (length,) = struct.unpack_from('<Q', buf, pos + 1)
    if not 1 <= op <= _OP_MAX or length > len(buf) - pos - _HEAD:
        return None
    return op, pos + _HEAD + length


def _chunk_records(body: memoryview) -> list[Any]:
    """The records in a chunk record's body; any damage (CRC mismatch included) raises."""
    from mcap.data_stream import ReadDataStream
    from mcap.records import Chunk
    from mcap.stream_reader import breakup_chunk

    chunk = Chunk.read(ReadDataStream(io.BytesIO(bytes(body))))
    return breakup_chunk(chunk, validate_crc=True)


def _resync(buf: memoryview, start: int) -> int | None:
    """The next offset >= `start` where an intact chunk record (or the data end) begins."""
    raw = buf.obj if isinstance(buf.obj, bytes) else bytes(buf)
    pos = start
    while True:
        nxt = [p for p in (raw.find(bytes([_OP_CHUNK]), pos), raw.find(bytes([_OP_DATA_END]),
                                                                        pos)) if p >= 0]
        if not nxt:
            return None
        pos = min(nxt)
        frame = _frame(buf, pos)
        if frame is not None:
            op, end = frame
            if op == _OP_DATA_END and end - pos == _HEAD + 4:
                return pos
            if op == _OP_CHUNK:
                try:
                    _chunk_records(buf[pos + _HEAD:end])
                    return pos
                except Exception:   # noqa: BLE001 - any failure: not a chunk start
                    pass
        pos += 1


@dataclass(frozen=True, slots=True)
class SkippedRegion:
    """Bytes of the source that salvage could not use.

    Attributes
    ----------
    offset : int
        Where they start in the storage file [bytes].
    length : int
        How many [bytes].
    reason : str
        Why (e.g. ``chunk: crc validation failed``, ``unreadable bytes``).
    """

    offset: int
    length: int
    reason: str


def _read_mcap(path: Path) -> tuple[dict[int, Any], dict[int, Any], list[Any],
                                    list[SkippedRegion], bool]:
    """Every intact record of an MCAP file, however damaged the rest.

    Records are framed by hand (opcode, length) with bounds checks, chunks decoded and
    CRC-checked by the ``mcap`` package; a damaged record or region is skipped and reported,
    and the scan resumes at the next intact chunk. Returns (schemas, channels, messages,
    skipped regions, truncated: the file ended inside a record or without a footer).
    """
    from mcap.data_stream import ReadDataStream
    from mcap.records import Channel, Message, Schema

    buf = memoryview(path.read_bytes())
    schemas: dict[int, Any] = {}
    channels: dict[int, Any] = {}
    messages: list[Any] = []
    skipped: list[SkippedRegion] = []
    pos = len(_MAGIC) if bytes(buf[:len(_MAGIC)]) == _MAGIC else 0
    if pos == 0:
        skipped.append(SkippedRegion(0, 0, 'no MCAP magic at the start'))
    footer = False

    def take(records: list[Any]) -> None:
        for rec in records:
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                channels[rec.id] = rec
            elif isinstance(rec, Message):
                messages.append(rec)

    while pos < len(buf):
        frame = _frame(buf, pos)
        if frame is None:
            nxt = _resync(buf, pos + 1)
            end = len(buf) if nxt is None else nxt
            skipped.append(SkippedRegion(pos, end - pos, 'unreadable bytes (no record frame)'))
            if nxt is None:
                break
            pos = nxt
            continue
        op, end = frame
        body = buf[pos + _HEAD:end]
        try:
            if op == _OP_CHUNK:
                take(_chunk_records(body))
            elif op in (_OP_SCHEMA, _OP_CHANNEL):
                cls = Schema if op == _OP_SCHEMA else Channel
                take([cls.read(ReadDataStream(io.BytesIO(bytes(body))))])
            elif op == _OP_MESSAGE:
                take([Message.read(ReadDataStream(io.BytesIO(bytes(body))), len(body))])
        except Exception as err:   # noqa: BLE001 - any damage: skip this record, say why
            name = {_OP_CHUNK: 'chunk', _OP_SCHEMA: 'schema', _OP_CHANNEL: 'channel',
                    _OP_MESSAGE: 'message'}[op]
            skipped.append(SkippedRegion(pos, end - pos, f'{name}: {type(err).__name__}: '
                                                         f'{err}'))
        pos = end
        if op == _OP_FOOTER:
            footer = True
            break
    known = {cid for cid, ch in channels.items() if ch.schema_id in schemas}
    orphans = [m for m in messages if m.channel_id not in known]
    if orphans:
        skipped.append(SkippedRegion(0, 0, f'{len(orphans)} messages of channels whose '
                                           'definition was lost'))
    if not messages and not channels:
        raise BagFormatError(f'{path} has no intact MCAP record to recover'
                             + (f' ({skipped[0].reason})' if skipped else ''))
    return schemas, channels, messages, skipped, not footer


def _read_sqlite(path: Path) -> tuple[list[tuple[str, str, str, str]],
                                      list[tuple[int, int, bytes]]]:
    """Connections and rows of a rosbag2 sqlite3 file, read from a copy.

    A writer killed mid-transaction leaves a hot journal (``-journal``/``-wal``) that sqlite
    must roll back or replay before it reads, which a read-only open cannot do ("attempt to
    write a readonly database"). The file and its journals are copied to a temporary
    directory and opened there: the recovery happens on the copy, the original is untouched.
    """
    conns: list[tuple[str, str, str, str]] = []
    with tempfile.TemporaryDirectory(prefix='driver_sim_salvage_') as tmp:
        copy = Path(tmp) / path.name
        for suffix in ('', '-journal', '-wal', '-shm'):
            part = path.with_name(path.name + suffix)
            if part.exists():
                shutil.copyfile(part, copy.with_name(copy.name + suffix))
        db = sqlite3.connect(copy)
        try:
            defs = {r[0]: r[1] for r in db.execute(
                'SELECT topic_type, encoded_message_definition FROM message_definitions')}
            index = {}
            for tid, name, mtype, qos in db.execute(
                    'SELECT id, name, type, offered_qos_profiles FROM topics'):
                index[tid] = len(conns)
                conns.append((name, mtype, defs.get(mtype, ''), qos or ''))
            rows = [(index[t], ts, bytes(d)) for t, ts, d in db.execute(
                'SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp')]
        except sqlite3.DatabaseError as err:
            raise BagFormatError(f'{path} is not a readable rosbag2 sqlite3 file ({err})') \
                from err
        finally:
            db.close()
    return conns, rows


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
        If nothing can be read (the message says why).
    ConfigError
        If `out` exists already.
    """
    src = Path(bag)
    if not src.exists():     # a failed run's bag: under <name>.partial (io.bag.BagWriter)
        left = sorted((d / src.name for d in src.parent.glob(f'{src.name}.partial*')
                       if is_partial(d) and (d / src.name).is_dir()),
                      key=lambda d: d.stat().st_mtime)
        src = left[-1] if left else src
    if not src.is_dir():
        raise BagFormatError(f'{src} is not a bag directory')
    beside = src.parent if not is_partial(src.parent) else src.parent.parent  # a failed run's
    dst = Path(out) if out is not None else beside / f'{src.name}_salvaged'
    if dst.exists():
        raise ConfigError(f'{dst} exists already, not overwriting; pass another --out')
    kind, path = _storage_file(src)
    store = get_typestore(Stores.ROS2_JAZZY)
    conns: list[tuple[str, str, str, str]] = []  # (topic, type, msgdef, QoS) per source id
    rows: list[tuple[int, int, bytes]] = []     # (source id, t_ns, data)
    truncated = False
    skipped: list[SkippedRegion] = []
    if kind == 'mcap':
        schemas, channels, messages, skipped, truncated = _read_mcap(path)
        index = {}
        for cid, ch in channels.items():
            sch = schemas.get(ch.schema_id)
            if sch is None:
                continue
            index[cid] = len(conns)
            conns.append((ch.topic, sch.name, sch.data.decode(),
                          ch.metadata.get('offered_qos_profiles', '')))
        rows = [(index[m.channel_id], m.log_time, m.data) for m in messages
                if m.channel_id in index]
    else:
        conns, rows = _read_sqlite(path)
    for _, mtype, msgdef, _ in conns:
        if msgdef:
            store.register(get_types_from_msg(msgdef, mtype))
    writer = Writer(dst, version=9, storage_plugin=StoragePlugin.MCAP if kind == 'mcap'
                    else StoragePlugin.SQLITE3)
    writer.open()
    out_conns = [writer.add_connection(t, mt, typestore=store,       # the QoS kept
                                       offered_qos_profiles=parse_qos(qos))
                 for t, mt, _, qos in conns]
    per_topic: dict[str, int] = {}
    trial: TrialInfo | None = None
    for i, t_ns, data in sorted(rows, key=lambda r: r[1]):
        writer.write(out_conns[i], t_ns, data)
        topic = table_name(conns[i][0])
        per_topic[topic] = per_topic.get(topic, 0) + 1
        if topic == 'trial' and trial is None:
            try:
                msg = store.deserialize_cdr(data, conns[i][1])
            except Exception as err:   # noqa: BLE001 - a damaged event (a bag without CRCs)
                skipped.append(SkippedRegion(0, 0, f'trial event undecodable ({err})'))
                continue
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
    return SalvageReport(src, dst, len(rows), per_topic, truncated, last, tuple(skipped))
