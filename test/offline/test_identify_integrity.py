# SPDX-License-Identifier: Apache-2.0
"""identify loses nothing: bag discovery, exit codes, the steer source, job identity, stores.

Each case here once went wrong silently (issue 10): a stray file made a directory one bag,
a batch whose every job failed exited 0, a bag without steer_cmd was fitted from the
applied angle with no note, two bags shared a job key, a read-only store failed after the
first fit. No ROS: bags come from the offline simulation (rosbags).
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from driver_sim.analysis.trial_identification import identification_data_from_trial
from driver_sim.cli import main
from driver_sim.cli.identify import EXIT_ALL_FAILED, EXIT_SOME_FAILED
from driver_sim.core.closed_loop import simulate_closed_loop
from driver_sim.core.conventions import rad
from driver_sim.core.driver_model import DriverParams
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.noise import NoiseParams
from driver_sim.core.road_generators import RandomRoadParams, random_road
from driver_sim.errors import BagFormatError, ConfigError
from driver_sim.io.bag import BagWriter, read_bag_metadata
from driver_sim.io.bag_paths import find_bags
from driver_sim.io.results_store import ResultsStore
from driver_sim.io.simulation_file import write_simulation_bag
from driver_sim.io.trial_data import load_trial
from driver_sim.offline.batch import bag_fingerprint, make_jobs
from driver_sim.topics import table_name

TRUTH = VirtualDriverParams(DriverParams('G_I', q_y=0.05, q_theta=5.0), loop_delay_s=0.2,
                            noise=NoiseParams(rms_rad=rad(2.0), colour='M'))


def _bag(path: Path, seed: int, duration_s: float = 40.0) -> Path:
    road = random_road(20.0 * (duration_s + 10.0), RandomRoadParams(cutoff_cycles_per_m=0.05),
                       rng=np.random.default_rng(seed)).with_metadata(seed=seed)
    sim = simulate_closed_loop(road, TRUTH, speed_mps=20.0, duration_s=duration_s,
                               rng=np.random.default_rng(seed + 100))
    return write_simulation_bag(sim, road, TRUTH, path, metadata={'trial_index': seed})


def _copy_without(bag: Path, out: Path, topic: str) -> Path:
    """The same trial with one topic left out (what a recorder missing it would write)."""
    meta = read_bag_metadata(bag)
    keep = {t: ty for t, ty in meta.topics.items() if t != topic}
    w = BagWriter(out, keep, custom_data=meta.custom_data)
    with Reader(bag) as r:
        for conn, t, raw in r.messages():
            if table_name(conn.topic) in keep:
                w.write(table_name(conn.topic), t, raw)
    w.close()
    return out


@pytest.fixture(scope='module')
def session_dir(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp('session')
    for seed in (1, 2, 3):
        _bag(root / f'trial_{seed:02d}', seed)
    return root


def test_a_stray_mcap_beside_bags_is_ignored_not_made_the_bag(session_dir, tmp_path):
    root = tmp_path / 's'
    shutil.copytree(session_dir, root)
    (root / 'x.mcap').write_bytes(b'not a bag')
    found = find_bags([root])
    assert [b.name for b in found.bags] == ['trial_01', 'trial_02', 'trial_03']
    assert found.ignored and found.ignored[0][0].name == 'x.mcap'


def test_a_bag_directory_named_x_mcap_is_a_bag(session_dir, tmp_path):
    bag = tmp_path / 'x.mcap'
    shutil.copytree(session_dir / 'trial_01', bag)
    assert find_bags([bag]).bags == [bag]
    assert find_bags([tmp_path]).bags == [bag]
    assert bag_fingerprint(bag) == bag_fingerprint(session_dir / 'trial_01')


def test_a_killed_recording_without_metadata_is_still_found(tmp_path, session_dir):
    bag = tmp_path / 'killed'
    bag.mkdir()
    shutil.copy(next((session_dir / 'trial_01').glob('*.mcap')), bag / 'killed.mcap')
    assert find_bags([tmp_path]).bags == [bag]


def test_a_file_named_instead_of_its_bag_directory_is_a_clear_error(session_dir):
    f = next((session_dir / 'trial_01').glob('*.mcap'))
    with pytest.raises(ConfigError, match='is a file; a rosbag2 bag is a directory'):
        find_bags([f])


def test_two_bags_of_one_size_have_different_job_keys(tmp_path):
    a = _bag(tmp_path / 'a', 4)
    b = tmp_path / 'b'
    shutil.copytree(a, b)
    fa = next(b.glob('*.mcap'))
    data = bytearray(fa.read_bytes())
    mid = len(data) // 2
    data[mid] ^= 0x01                # same size, same first and last MiB region sizes
    fa.write_bytes(bytes(data))
    ka = make_jobs([a], ['G_I'], [0.2], sweep=False)[0].keys()
    kb = make_jobs([b], ['G_I'], [0.2], sweep=False)[0].keys()
    assert ka != kb


def test_a_bag_without_steer_cmd_is_an_error_unless_allowed(session_dir, tmp_path):
    bag = _copy_without(session_dir / 'trial_01', tmp_path / 'nosteer', 'steer_cmd')
    with pytest.raises(BagFormatError, match='no steer_cmd.*--allow-applied-steer'):
        identification_data_from_trial(load_trial(bag))
    data = identification_data_from_trial(load_trial(bag), allow_applied_steer=True)
    assert data.metadata['steer_source'] == 'applied'
    store = tmp_path / 'r.sqlite'
    assert main(['identify', str(bag), '--store', str(store), '--workers', '1']) \
        == EXIT_ALL_FAILED
    assert main(['identify', str(bag), '--store', str(store), '--workers', '1',
                 '--allow-applied-steer', '--json']) == 0
    rows = list(ResultsStore(store, readonly=True).rows())
    allowed = [r for r in rows if r['status'] != 'error']
    assert len(allowed) == 1 and 'applied_steer' in allowed[0]['flags'].split(',')
    assert allowed[0]['status'] == 'flagged'
    (refused,) = [r for r in rows if r['status'] == 'error']
    # the bag read, so its error row names its trial though it could not be prepared
    assert 'no steer_cmd' in refused['message']
    assert refused['session'] == allowed[0]['session'] is not None


def test_exit_codes_say_whether_some_or_every_job_failed(session_dir, tmp_path, capsys):
    broken = tmp_path / 'broken'
    shutil.copytree(session_dir / 'trial_02', broken)
    (broken / 'metadata.yaml').write_text('not: [rosbag2')
    store = tmp_path / 'r.sqlite'
    code = main(['identify', str(session_dir / 'trial_01'), str(broken), '--store',
                 str(store), '--workers', '1'])
    assert code == EXIT_SOME_FAILED
    out = capsys.readouterr().out
    assert 'error' in out and 'broken' in out          # the failed job is named
    code = main(['identify', str(broken), '--store', str(tmp_path / 'r2.sqlite'),
                 '--workers', '1'])
    assert code == EXIT_ALL_FAILED
    capsys.readouterr()
    code = main(['identify', str(session_dir / 'trial_01'), '--store', str(store),
                 '--workers', '1', '--json'])
    assert code == 0 and json.loads(capsys.readouterr().out)['errors'] == 0


def test_results_show_of_a_missing_store_is_an_error_and_creates_nothing(tmp_path, capsys):
    store = tmp_path / 'typo.sqlite'
    assert main(['results', 'show', '--store', str(store)]) == 2
    assert 'does not exist' in capsys.readouterr().err
    assert not store.exists()


def _immutable(path: Path) -> bool:
    """Make `path` unwritable even for root (chattr +i); False where that is impossible."""
    return subprocess.run(['chattr', '+i', str(path)], capture_output=True).returncode == 0


def test_a_store_that_cannot_be_written_is_refused_before_any_fit(session_dir, tmp_path,
                                                                  capsys):
    store = tmp_path / 'ro.sqlite'
    ResultsStore(store).close()
    if not _immutable(store):
        pytest.skip('chattr +i is not available on this file system')
    try:
        code = main(['identify', str(session_dir / 'trial_01'), '--store', str(store),
                     '--workers', '1'])
        err = capsys.readouterr().err
    finally:
        subprocess.run(['chattr', '-i', str(store)], check=True)
    assert code == 2
    assert 'cannot be written' in err and 'nothing was fitted' in err
    assert list(ResultsStore(store, readonly=True).rows()) == []
