# SPDX-License-Identifier: Apache-2.0
"""Derived-model validation (section 6.3.2): the identified driver re-driven in closed loop
reproduces a virtual subject's recording within the seed-to-seed spread; a wrong one does
not. Real bags (rosbags), the offline identification's own rows."""

from __future__ import annotations

import numpy as np
import pytest

from driver_sim.core.closed_loop import simulate_closed_loop
from driver_sim.core.conventions import rad
from driver_sim.core.driver_model import DriverParams
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.noise import NoiseParams
from driver_sim.core.road_generators import RandomRoadParams, random_road
from driver_sim.errors import ConfigError
from driver_sim.io.simulation_file import write_simulation_bag
from driver_sim.io.trial_data import load_trial
from driver_sim.offline.batch import make_jobs, run_job
from driver_sim.offline.rerun import CRITERION, RERUN_STATISTICS, rerun_fit

#: The typical driver of Table 5.4 (G_I {0.140, 19.4}, tau 0.2 s, 7.24 deg coloured noise).
TYPICAL = VirtualDriverParams(DriverParams('G_I', q_y=0.14, q_theta=19.4), loop_delay_s=0.2,
                              noise=NoiseParams(rms_rad=rad(7.24), colour='M'))


@pytest.fixture(scope='module')
def fitted(tmp_path_factory):
    road = random_road(20.0 * 130.0, RandomRoadParams(cutoff_cycles_per_m=0.1),
                       rng=np.random.default_rng(11)).with_metadata(seed=11)
    sim = simulate_closed_loop(road, TYPICAL, speed_mps=20.0, duration_s=120.0,
                               rng=np.random.default_rng(12))
    bag = write_simulation_bag(sim, road, TYPICAL, tmp_path_factory.mktemp('r') / 'trial',
                               metadata={'width_m': 2.5})
    [row] = run_job(make_jobs([bag], ['G_I'], [0.2], sweep=False)[0])
    assert row['status'] in ('ok', 'flagged'), row.get('message')
    return row, load_trial(bag)


def test_the_identified_typical_driver_reproduces_its_recording(fitted):
    row, trial = fitted
    r = rerun_fit(row, trial, seeds=10)
    assert r.verdict == 'pass', r.outside
    for name in RERUN_STATISTICS:
        mean, sd = r.spread(name)
        assert abs(r.recorded[name] - mean) <= 2 * sd, name
        assert sd > 0.0                      # the seeds differ
    assert r.spectrum_inside >= 0.8
    assert r.freqs_hz.shape == r.recorded_psd.shape == r.band_low.shape
    assert r.row()['verdict'] == 'pass' and 'mean +- 2 SD' in CRITERION
    # reproducible from the seed
    again = rerun_fit(row, trial, seeds=10)
    assert again.reruns == r.reruns


def test_a_wrong_driver_is_doubted_and_says_what_fell_outside(fitted):
    row, trial = fitted
    wrong = {**row, 'q_y': row['q_y'] * 30.0}          # a far stiffer path controller
    r = rerun_fit(wrong, trial, seeds=6)
    assert r.verdict == 'doubt'
    assert r.outside and any('p95_lateral_error_m' in o or 'rms_steer_deg' in o
                             for o in r.outside)


def test_bad_requests_name_what_is_wrong(fitted):
    row, trial = fitted
    with pytest.raises(ConfigError, match='seeds must be an integer >= 2'):
        rerun_fit(row, trial, seeds=1)
    with pytest.raises(ConfigError, match='has no estimate'):
        rerun_fit({**row, 'status': 'error', 'q_y': None}, trial)
