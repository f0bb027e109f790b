# SPDX-License-Identifier: Apache-2.0
"""rosbag2 files with rosbags: the topic table, a kill-tolerant writer and readers.

No ROS needed: the custom types are registered from the same ``.msg`` text rosidl builds
(``msg_defs/``, shipped inside the package as ``driver_sim/io/interfaces``), so bags decode
anywhere. Each bag embeds its message definitions (MCAP schemas / sqlite3
``message_definitions``), so other tools need no registration either.
"""

from __future__ import annotations

import dataclasses
import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from driver_sim.errors import BagFormatError, ConfigError
from driver_sim.io.bag_paths import PARTIAL_SUFFIX
from driver_sim.topics import RECORDED_TOPICS, TOPICS, bag_name, qos_spec, table_name
from driver_sim.trial_info import TrialInfo

__all__ = [
    'INTERFACE_PACKAGE',
    'STORAGES',
    'TOPIC_TYPES',
    'TRIAL_METADATA_KEY',
    'COMPRESSIONS',
    'BagWriter',
    'offered_qos',
    'partial_dir',
    'interface_dir',
    'TopicSpan',
    'read_bag_metadata',
    'topic_spans',
    'typestore',
]

INTERFACE_PACKAGE = 'driver_sim_msgs'
TRIAL_METADATA_KEY = 'driver_sim.trial'
STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
#: Chunk compression of MCAP bags (sqlite3 bags are not compressed).
COMPRESSIONS = ('zstd', 'none')
#: rmw's "infinite" duration (RMW_DURATION_INFINITE) as rosbag2 writes it in offered QoS.
_INFINITE = (9223372036, 854775807)

#: Every topic the recorder records, with its type (`driver_sim.topics`, in bag order).
TOPIC_TYPES: dict[str, str] = {name: TOPICS[name].type for name in RECORDED_TOPICS}


def interface_dir() -> Path:
    """Directory holding ``msg/*.msg`` of driver_sim_msgs.

    Looks in the package (``driver_sim/io/interfaces``, put there by ``setup.py``), the
    source tree (``msg_defs/``), then ``$AMENT_PREFIX_PATH/share/driver_sim_msgs``.
    """
    here = Path(__file__).resolve().parent
    candidates = [here / 'interfaces', here.parent.parent / 'msg_defs']
    candidates += [Path(p) / 'share' / INTERFACE_PACKAGE
                   for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    for c in candidates:
        if (c / 'msg').is_dir() and any((c / 'msg').glob('*.msg')):
            return c
    raise ConfigError('cannot find the driver_sim_msgs .msg files (looked in '
                      f'{", ".join(map(str, candidates))}); reinstall driver_sim')


_STORE: Typestore | None = None


def typestore() -> Typestore:
    """The Jazzy typestore with driver_sim_msgs registered (built once)."""
    global _STORE
    if _STORE is None:
        store = get_typestore(Stores.ROS2_JAZZY)
        types: dict[str, Any] = {}
        for f in sorted((interface_dir() / 'msg').glob('*.msg')):
            types.update(get_types_from_msg(f.read_text(), f'{INTERFACE_PACKAGE}/msg/{f.stem}'))
        store.register(types)
        _STORE = store
    return _STORE


def offered_qos(topic: str, clock_mode: str) -> list[Any]:
    """The QoS a topic's publishers offer in `clock_mode` (the topic table's class), as
    rosbags records it: ``ros2 bag play`` then publishes ``road`` and ``trial`` transient
    local again, streams best effort (real time) or reliable (accelerated). Unknown: []."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    t = TOPICS.get(table_name(topic))
    if t is None:
        return []
    spec = qos_spec(t.qos, clock_mode)
    inf = QosTime(*_INFINITE)
    return [Qos(QosHistory.KEEP_LAST, spec.depth, QosReliability[spec.reliability.upper()],
                QosDurability[spec.durability.upper()], inf, inf, QosLiveliness.AUTOMATIC, inf,
                False)]


class BagWriter:
    """One rosbag2 (one trial), flushed often enough to survive SIGKILL.

    Topics are stored under their absolute graph names (``/vehicle_state``) with the QoS
    their publishers offer (`offered_qos`); MCAP chunks are zstd-compressed unless
    ``compression='none'``. `write` takes the table's names (``vehicle_state``).

    MCAP: rosbags buffers a whole 1 MiB chunk in memory, so `flush` closes the pending
    chunk and flushes the file; sqlite3: rosbags holds one transaction open, so `flush`
    commits. Both use rosbags internals (``Writer.storage``), pinned at 0.11.9 and tested
    by ``test/io/test_bag.py``. After a kill, ``driver-sim bag salvage`` rebuilds the bag.

    The bag is written under a temporary name in the same directory,
    ``<name>.partial/<name>``, and moved to `path` only by a successful `close`: a run
    that fails (a crash, a full disk, a kill, ``close(failed=True)``) leaves its data
    there for ``driver-sim bag salvage``, never at `path`, so the same command run again
    finds `path` free. (``<name>.partial.2`` and so on if an older one is there; partial
    directories are never deleted, and bag discovery skips them.)

    Parameters
    ----------
    path : str or Path
        Bag directory to create (must not exist).
    topics : dict
        topic -> message type (``TOPIC_TYPES`` entries).
    storage : {'mcap', 'sqlite3'}
        Storage plugin.
    custom_data : dict, optional
        Written to metadata.yaml ``custom_data`` (string values).
    clock_mode : {'realtime', 'accelerated'}
        The run's clock mode (the streams' offered QoS).
    compression : {'zstd', 'none'}
        MCAP chunk compression (sqlite3: ignored, never compressed).
    """

    def __init__(self, path: str | Path, topics: dict[str, str], *, storage: str = 'mcap',
                 custom_data: dict[str, str] | None = None, clock_mode: str = 'realtime',
                 compression: str = 'zstd') -> None:
        if storage not in STORAGES:
            raise ConfigError(f'unknown storage {storage!r}; valid: {", ".join(STORAGES)}')
        if compression not in COMPRESSIONS:
            raise ConfigError(f'unknown compression {compression!r}; valid: '
                              f'{", ".join(COMPRESSIONS)}')
        self.path, self.storage = Path(path), storage
        if self.path.exists():
            raise ConfigError(f'{self.path} exists already, not overwriting')
        #: Where the bag is while it is written (and stays if the run fails).
        self.partial_path = partial_dir(self.path) / self.path.name
        self.partial_path.parent.mkdir(parents=True)
        self._writer = Writer(self.partial_path, version=9, storage_plugin=STORAGES[storage])
        if storage == 'mcap' and compression == 'zstd':
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        for k, v in (custom_data or {}).items():
            self._writer.set_custom_data(k, v)
        self._writer.open()
        if storage == 'mcap':
            _write_chunk_crcs(self._writer.storage)
        store = typestore()
        self._conns = {t: self._writer.add_connection(
            bag_name(t), mt, typestore=store, offered_qos_profiles=offered_qos(t, clock_mode))
            for t, mt in topics.items()}
        self.message_count = 0

    def write(self, topic: str, t_ns: int, raw: bytes | memoryview) -> None:
        """Append serialized CDR `raw` on `topic` at log time `t_ns`."""
        self._writer.write(self._conns[topic], int(t_ns), raw)
        self.message_count += 1

    def set_custom_data(self, key: str, value: str) -> None:
        """Add to metadata.yaml custom_data (written on close)."""
        self._writer.set_custom_data(key, value)

    def flush(self) -> None:
        """Make everything written so far survive a SIGKILL of this process."""
        store = self._writer.storage
        if store is None:
            return
        if self.storage == 'mcap':
            if store.chunk.bio.tell():
                store.close_chunk()
            store.bio.flush()
        else:
            store.conn.commit()

    def close(self, *, failed: bool = False) -> Path:
        """Finish the bag (index, summary, metadata.yaml) and move it to `path`.

        Parameters
        ----------
        failed : bool, optional
            The run failed: finish the bag but leave it under its partial name.

        Returns
        -------
        Path
            Where the bag is now: `path`, or `partial_path` if `failed`.
        """
        if self._writer.storage is not None:
            self._writer.close()
        if failed or not self.partial_path.exists():
            return self.partial_path
        self.partial_path.rename(self.path)      # same directory: atomic
        self.partial_path.parent.rmdir()
        return self.path

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: object, *_: object) -> None:
        self.close(failed=exc_type is not None)


def partial_dir(path: str | Path) -> Path:
    """A free ``<name>.partial`` (``.partial.2``, ...) beside `path` for writing it."""
    p = Path(path)
    d, n = p.with_name(f'{p.name}{PARTIAL_SUFFIX}'), 1
    while d.exists():
        n += 1
        d = p.with_name(f'{p.name}{PARTIAL_SUFFIX}.{n}')
    return d


#: Offset of a chunk record's uncompressed_crc field from the record's start (MCAP spec:
#: opcode u8, record length u64, message_start_time u64, message_end_time u64,
#: uncompressed_size u64, then uncompressed_crc u32).
_CHUNK_CRC_OFFSET = 1 + 8 + 8 + 8 + 8


def _write_chunk_crcs(storage: Any) -> None:
    """Make rosbags' MCAP writer fill in each chunk's CRC-32 (it writes 0: "unchecked").

    With the CRC, a flipped bit in a chunk is detected by every reader (rosbags, the mcap
    package, ``driver-sim bag salvage``) instead of decoding silently into wrong values.
    The chunk's bytes are hashed before rosbags writes it, and the CRC field is patched in
    place afterwards; everything else rosbags writes is left as it is.
    """
    close_chunk = storage.close_chunk

    def close_chunk_with_crc() -> None:
        crc = zlib.crc32(storage.chunk.bio.getbuffer())
        start = storage.bio.tell()
        close_chunk()
        end = storage.bio.tell()
        storage.bio.seek(start + _CHUNK_CRC_OFFSET)
        storage.bio.write(struct.pack('<I', crc))
        storage.bio.seek(end)

    storage.close_chunk = close_chunk_with_crc


@dataclass(frozen=True, slots=True)
class BagMetadata:
    """What metadata.yaml says about a bag.

    Topics are keyed by the table's names (``vehicle_state``), as `iter_raw` yields them and
    `BagWriter.write` takes them; `stored` says how the bag names each.

    Attributes
    ----------
    topics : dict
        Topic -> type.
    counts : dict
        Topic -> its message count.
    qos : dict
        Topic -> its offered QoS profiles as stored (empty in older bags).
    stored : dict
        Topic -> its name in the bag (``/vehicle_state``; older bags: ``vehicle_state``).
    start_s, duration_s : float
        Log time of the first message and span to the last [s] (0 for an empty bag).
    """

    path: Path
    storage: str
    message_count: int
    topics: dict[str, str]
    custom_data: dict[str, str]
    counts: dict[str, int] = dataclasses.field(default_factory=dict)
    qos: dict[str, Any] = dataclasses.field(default_factory=dict)
    stored: dict[str, str] = dataclasses.field(default_factory=dict)
    start_s: float = 0.0
    duration_s: float = 0.0

    @property
    def trial(self) -> TrialInfo | None:
        """The trial metadata written by the recorder (None if there is none).

        Raises
        ------
        BagFormatError
            If it is not valid trial metadata (the message names the key).
        """
        text = self.custom_data.get(TRIAL_METADATA_KEY, '')
        if not text:
            return None
        try:
            return TrialInfo.from_json(text, source=f'{self.path} trial metadata')
        except ConfigError as err:
            raise BagFormatError(str(err)) from err


def read_bag_metadata(path: str | Path) -> BagMetadata:
    """Parse a bag's metadata.yaml.

    Raises
    ------
    BagFormatError
        If there is no readable metadata.yaml (a killed recorder: salvage the bag).
    """
    p = Path(path)
    meta = p / 'metadata.yaml'
    try:
        doc = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
    except FileNotFoundError:
        raise BagFormatError(f'{p} has no metadata.yaml: the recorder did not close it; run '
                             f'`driver-sim bag salvage {p}`') from None
    except (yaml.YAMLError, KeyError, TypeError) as err:
        raise BagFormatError(f'{meta} is not rosbag2 metadata ({err})') from err
    entries = {table_name(t['topic_metadata']['name']): t
               for t in doc.get('topics_with_message_count', []) or []}
    topics = {k: t['topic_metadata']['type'] for k, t in entries.items()}
    counts = {k: int(t.get('message_count', 0)) for k, t in entries.items()}
    stored = {k: t['topic_metadata']['name'] for k, t in entries.items()}
    qos = {}
    for k, t in entries.items():
        q = t['topic_metadata'].get('offered_qos_profiles') or []
        qos[k] = yaml.safe_load(q) if isinstance(q, str) else q
    count = int(doc.get('message_count', 0))
    start = int((doc.get('starting_time') or {}).get('nanoseconds_since_epoch', 0))
    span = int((doc.get('duration') or {}).get('nanoseconds', 0))
    return BagMetadata(p, doc.get('storage_identifier', ''), count, topics,
                       dict(doc.get('custom_data') or {}), counts, qos, stored,
                       start * 1e-9 if count else 0.0, span * 1e-9 if count else 0.0)


@dataclass(frozen=True, slots=True)
class TopicSpan:
    """Messages of one topic in a bag: how many, first and last log time [s]."""

    count: int
    first_s: float
    last_s: float

    @property
    def rate_hz(self) -> float:
        """Mean rate over the topic's own span (0 with fewer than two messages)."""
        span = self.last_s - self.first_s
        return (self.count - 1) / span if self.count > 1 and span > 0 else 0.0


def topic_spans(path: str | Path) -> dict[str, TopicSpan]:
    """Topic (the table's name) -> `TopicSpan`, from the messages' log times (nothing
    decoded)."""
    from rosbags.rosbag2 import Reader

    acc: dict[str, list[int]] = {}
    with Reader(Path(path)) as reader:
        for conn, t, _ in reader.messages():
            name = table_name(conn.topic)
            a = acc.get(name)
            if a is None:
                acc[name] = [1, t, t]
            else:
                a[0] += 1
                a[1], a[2] = min(a[1], t), max(a[2], t)
    return {k: TopicSpan(n, lo * 1e-9, hi * 1e-9) for k, (n, lo, hi) in acc.items()}


def iter_raw(path: str | Path) -> Iterator[tuple[str, str, int, bytes]]:
    """(topic, type, log time [ns], CDR bytes) of every message, in log-time order; topics
    by the table's names (``vehicle_state``, as older bags stored them too)."""
    from rosbags.rosbag2 import Reader

    with Reader(Path(path)) as reader:
        for conn, t, raw in reader.messages():
            yield table_name(conn.topic), conn.msgtype, t, raw
