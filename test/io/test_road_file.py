# SPDX-License-Identifier: Apache-2.0
"""Road files: exact round trips and errors that name the line and column."""

from __future__ import annotations

import numpy as np
import pytest

from driver_sim.core.road_generators import chapter2_experiment, random_road
from driver_sim.errors import RoadError
from driver_sim.io.road_file import MAGIC, read_road, write_road


def test_random_road_round_trips_exactly(tmp_path):
    road = random_road(1000.0, rng=np.random.default_rng(4)).with_metadata(seed=4)
    back = read_road(write_road(road, tmp_path / 'r.road.csv'))
    np.testing.assert_array_equal(back.s_m, road.s_m)
    np.testing.assert_array_equal(back.heading_rad, road.heading_rad)
    np.testing.assert_array_equal(back.x_m, road.x_m)
    assert back.metadata['seed'] == 4 and back.name == 'random_psd'


def test_chapter2_widths_and_curve_table_survive(tmp_path):
    road = chapter2_experiment(rng=np.random.default_rng(1))
    back = read_road(write_road(road, tmp_path / 'c.road.csv'))
    np.testing.assert_array_equal(back.width_m, road.width_m)
    assert back.metadata['curves'] == road.metadata['curves']


def _write(tmp_path, body: str):
    p = tmp_path / 'bad.road.csv'
    p.write_text(f'{MAGIC}\n# name: x\ns_m,heading_rad,width_m\n' + body)
    return p


def test_nan_in_a_road_file_names_line_and_column(tmp_path):
    p = _write(tmp_path, '0.0,0.0,3.5\n4.0,nan,3.5\n8.0,0.1,3.5\n')
    with pytest.raises(RoadError, match='line 5: heading_rad is nan; every value must be '
                                        'finite'):
        read_road(p)


def test_text_in_a_number_column_is_reported(tmp_path):
    with pytest.raises(RoadError, match=r"line 4: s_m 'zero' is not a number"):
        read_road(_write(tmp_path, 'zero,0.0,3.5\n4.0,0.0,3.5\n'))


def test_decreasing_distance_is_reported_by_the_road(tmp_path):
    with pytest.raises(RoadError, match='s_m must increase strictly'):
        read_road(_write(tmp_path, '0.0,0.0,3.5\n4.0,0.0,3.5\n2.0,0.0,3.5\n'))


def test_a_file_without_the_header_is_not_a_road(tmp_path):
    p = tmp_path / 'x.csv'
    p.write_text('s_m,heading_rad,width_m\n0,0,3\n')
    with pytest.raises(RoadError, match='is not a driver_sim road file'):
        read_road(p)


def test_missing_file(tmp_path):
    with pytest.raises(RoadError, match='does not exist'):
        read_road(tmp_path / 'nope.csv')
