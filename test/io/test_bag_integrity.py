# SPDX-License-Identifier: Apache-2.0
"""Corruption is detected, never decoded into wrong values, and salvage survives any of it."""

from __future__ import annotations

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.stream_reader import CRCValidationError
from test_bag import STATE, state_cdr

from driver_sim.errors import BagFormatError
from driver_sim.io.bag import BagWriter
from driver_sim.io.bag_salvage import salvage_bag
from driver_sim.io.trial_data import load_trial

CHUNK_MESSAGES = 500
N = 3000


@pytest.fixture
def bag(tmp_path):
    """A closed bag of N states in N / CHUNK_MESSAGES chunks (a flush closes a chunk)."""
    w = BagWriter(tmp_path / 'b', {'vehicle_state': STATE})
    for k in range(N):
        w.write('vehicle_state', k * 1_000_000, state_cdr(k))
        if (k + 1) % CHUNK_MESSAGES == 0:
            w.flush()
    w.close()
    return tmp_path / 'b'


def _storage(bag):
    return next(bag.glob('*.mcap'))


def _chunk_offsets(path):
    """Offsets of the chunk records, walking the file record by record (opcode, length)."""
    data = path.read_bytes()
    offsets, i = [], 8
    while i + 9 <= len(data) and data[i] != 0x0F:     # up to the data end record
        if data[i] == 0x06:
            offsets.append(i)
        i += 9 + int.from_bytes(data[i + 1:i + 9], 'little')
    return offsets


def _damage(path, offset, payload):
    data = bytearray(path.read_bytes())
    data[offset:offset + len(payload)] = payload
    path.write_bytes(bytes(data))


def test_a_flipped_bit_is_detected_by_every_reader(bag):
    path = _storage(bag)
    third = _chunk_offsets(path)[2]
    data = bytearray(path.read_bytes())
    data[third + 200] ^= 0x04            # inside the third chunk's messages
    path.write_bytes(bytes(data))
    with pytest.raises(BagFormatError, match='checksum'):
        load_trial(bag)
    with path.open('rb') as f, pytest.raises(CRCValidationError):
        list(make_reader(f, validate_crcs=True).iter_messages())


def test_salvage_skips_a_corrupt_chunk_and_keeps_every_other(bag):
    path = _storage(bag)
    third = _chunk_offsets(path)[2]
    data = bytearray(path.read_bytes())
    data[third + 200] ^= 0x04
    path.write_bytes(bytes(data))
    report = salvage_bag(bag)
    ticks = load_trial(report.output).stream('vehicle_state')['tick']
    lost = set(range(2 * CHUNK_MESSAGES, 3 * CHUNK_MESSAGES))
    assert ticks.tolist() == [k for k in range(N) if k not in lost]
    assert any(s.offset == third and 'crc' in s.reason.lower() for s in report.skipped)


@pytest.mark.parametrize('seed', range(12))
def test_salvage_survives_a_burst_of_garbage_anywhere(bag, seed):
    """16 random bytes at a random place (the header, a chunk, the summary): salvage either
    recovers every message outside the damaged chunk, in order, or says it can recover
    nothing; it never dies of the damage (it once did with OverflowError)."""
    rng = np.random.default_rng(seed)
    path = _storage(bag)
    size = path.stat().st_size
    offset = int(rng.integers(0, size - 16))
    _damage(path, offset, rng.integers(0, 256, 16, dtype=np.uint8).tobytes())
    try:
        report = salvage_bag(bag)
    except BagFormatError as err:
        assert 'no intact MCAP record' in str(err)
        return
    ticks = load_trial(report.output).stream('vehicle_state')['tick']
    assert ticks.tolist() == sorted(set(ticks.tolist()))      # in order, no duplicates
    assert set(ticks.tolist()) <= set(range(N))
    starts = _chunk_offsets(path)
    hit = [i for i, s in enumerate(starts) if s <= offset < (starts + [size])[i + 1]]
    if hit and hit[0] < len(starts) - 1:   # one chunk damaged: only its messages may go
        k = hit[0]
        assert set(range(N)) - set(ticks.tolist()) <= set(
            range(k * CHUNK_MESSAGES, (k + 1) * CHUNK_MESSAGES))


def test_salvage_of_pure_garbage_says_so(tmp_path):
    (tmp_path / 'g').mkdir()
    (tmp_path / 'g' / 'g.mcap').write_bytes(bytes(range(256)) * 64)
    with pytest.raises(BagFormatError, match='no intact MCAP record'):
        salvage_bag(tmp_path / 'g')


def test_salvage_of_a_sqlite_bag_killed_mid_transaction_recovers_it_from_a_copy(tmp_path):
    """A writer killed inside a transaction leaves a hot journal: a read-only open of the
    file fails ("attempt to write a readonly database", seen after a SIGKILLed recorder);
    salvage rolls the journal back on a copy and leaves the original as it found it."""
    import shutil
    import sqlite3

    w = BagWriter(tmp_path / 'src', {'vehicle_state': STATE}, storage='sqlite3')
    for k in range(100):
        w.write('vehicle_state', k * 1_000_000, state_cdr(k))
    w.close()
    (db3,) = (tmp_path / 'src').glob('*.db3')
    killed = tmp_path / 'killed'
    killed.mkdir()
    db = sqlite3.connect(db3)
    db.execute('PRAGMA cache_size = 1')      # the changed pages spill into the file
    db.execute('BEGIN')
    db.execute('DELETE FROM messages')       # uncommitted: the journal holds the old pages
    for f in db3.parent.iterdir():           # the files as a SIGKILL would leave them
        shutil.copyfile(f, killed / f.name)
    db.rollback()
    db.close()
    journal = killed / f'{db3.name}-journal'
    assert journal.exists()
    before = {f.name: f.read_bytes() for f in killed.iterdir()}
    with pytest.raises(sqlite3.OperationalError, match='readonly'):
        ro = sqlite3.connect(f'file:{killed / db3.name}?mode=ro', uri=True)
        try:
            ro.execute('SELECT COUNT(*) FROM messages').fetchone()
        finally:
            ro.close()
    report = salvage_bag(killed, tmp_path / 'out')
    assert report.per_topic == {'vehicle_state': 100}
    assert {f.name: f.read_bytes() for f in killed.iterdir()} == before   # untouched
