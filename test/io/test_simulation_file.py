# SPDX-License-Identifier: Apache-2.0
"""An offline simulation written as a trial bag carries what the graph's driver publishes."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal

from driver_sim.core.closed_loop import simulate_closed_loop
from driver_sim.core.driver_model import DriverParams
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.noise import NoiseParams
from driver_sim.core.road_generators import RandomRoadParams, random_road
from driver_sim.io.simulation_file import write_simulation_bag
from driver_sim.io.trial_data import load_trial

DRIVER = VirtualDriverParams(driver=DriverParams('G_VII'), loop_delay_s=0.2,
                             noise=NoiseParams(rms_rad=np.deg2rad(5.0)))


def test_the_bag_has_the_backward_rate_and_the_lateral_axis_crossing(tmp_path):
    road = random_road(700.0, RandomRoadParams(cutoff_cycles_per_m=0.05),
                       rng=np.random.default_rng(2))
    sim = simulate_closed_loop(road, DRIVER, speed_mps=20.0, duration_s=20.0,
                               rng=np.random.default_rng(3))
    data = load_trial(write_simulation_bag(sim, road, DRIVER, tmp_path / 'b'))
    cmd, internals = data.stream('steer_cmd'), data.stream('driver_internals')
    steer = sim.steer_wheel_angle_rad
    assert_array_equal(cmd['steer_wheel_angle_rad'], steer)
    assert_array_equal(cmd['steer_wheel_rate_radps'], np.diff(steer, prepend=0.0) / 0.05)
    # S_p0 (eq. 3.29) as the node publishes it, not the perpendicular foot s_m
    assert_array_equal(internals['s_p0_m'], sim.s_p0_m)
    assert np.max(np.abs(sim.s_p0_m - sim.s_m)) > 1e-3
    assert_allclose(sim.s_p0_m, sim.s_m, atol=0.5)


def test_a_write_that_fails_midway_leaves_the_name_free_for_the_rerun(tmp_path, monkeypatch):
    """A full disk half-way through (injected): nothing at the bag's name, the data kept
    under ``<name>.partial``, and the same write again succeeds (it said "exists already")."""
    import errno

    import pytest

    from driver_sim.io.bag import BagWriter
    from driver_sim.io.bag_paths import find_bags

    road = random_road(600.0, RandomRoadParams(cutoff_cycles_per_m=0.05),
                       rng=np.random.default_rng(2))
    sim = simulate_closed_loop(road, DRIVER, speed_mps=20.0, duration_s=10.0,
                               rng=np.random.default_rng(3))
    write = BagWriter.write
    calls = {'n': 0}

    def full_disk(self, topic, t_ns, raw):  # noqa: ANN001, ANN202
        calls['n'] += 1
        if calls['n'] > 300:
            raise OSError(errno.ENOSPC, 'No space left on device')
        write(self, topic, t_ns, raw)

    out = tmp_path / 'sim.mcap'           # what driver-sim simulate --out sim.mcap makes
    monkeypatch.setattr(BagWriter, 'write', full_disk)
    with pytest.raises(OSError, match='No space left'):
        write_simulation_bag(sim, road, DRIVER, out)
    assert not out.exists()
    left = tmp_path / 'sim.mcap.partial' / 'sim.mcap'
    assert (left / 'metadata.yaml').is_file()        # closed: salvageable or readable
    monkeypatch.setattr(BagWriter, 'write', write)
    again = write_simulation_bag(sim, road, DRIVER, out)
    assert again == out
    assert load_trial(out).stream('vehicle_state')['time_s'].size == sim.time_s.size
    assert find_bags([tmp_path]).bags == [out]       # the failed data is not taken for a bag
