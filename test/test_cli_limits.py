# SPDX-License-Identifier: Apache-2.0
"""Inputs too large or of the wrong kind are refused by name before anything allocates."""

from __future__ import annotations

import time

import pytest

from driver_sim.cli import main


@pytest.mark.parametrize('duration', ['1e6', '1e20'])
def test_a_run_too_long_for_memory_is_refused_at_once(duration, capsys):
    t0 = time.monotonic()
    assert main(['simulate', '--duration-s', duration]) == 2
    err = capsys.readouterr().err
    assert f'--duration-s {float(duration):g} is too large for this machine' in err
    assert 'at most about' in err and 'GiB' in err
    assert time.monotonic() - t0 < 10.0     # nothing was generated (it once took 3 GB)


@pytest.mark.parametrize('duration', ['nan', '-5', 'inf'])
def test_a_duration_that_is_not_a_positive_number_is_refused(duration, capsys):
    assert main(['simulate', '--duration-s', duration]) == 2
    assert '--duration-s must be a finite number > 0' in capsys.readouterr().err


def test_a_binary_road_file_is_named_not_a_unicode_traceback(tmp_path, capsys):
    road = tmp_path / 'road.csv'
    road.write_bytes(b'\x00\x01\xff\xfe' * 64)
    assert main(['simulate', '--road', 'file', '--road-file', str(road)]) == 2
    err = capsys.readouterr().err
    assert 'is not a driver_sim road file (binary data' in err and 'driver-sim road' in err
