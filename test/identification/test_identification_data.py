# SPDX-License-Identifier: Apache-2.0
"""IdentificationData: construction from a simulation, validation, immutability."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from id_sim import simulate
from numpy.testing import assert_allclose, assert_array_equal

from driver_sim.core.driver_model import DriverParams
from driver_sim.errors import ConfigError
from driver_sim.identification.data import IdentificationData, from_simulation


def _arrays(n: int = 50, cols: int = 81) -> dict[str, np.ndarray]:
    return {'steer_wheel_angle_rad': np.zeros(n), 'steer_wheel_rate_radps': np.zeros(n),
            'lateral_velocity_mps': np.zeros(n), 'yaw_rate_radps': np.zeros(n),
            'preview_offsets_m': np.zeros((n, cols))}


def test_from_simulation_drops_the_warm_up_and_keeps_the_rows_aligned():
    sim = simulate('G_I')
    data = from_simulation(sim, skip_s=10.0)
    k0 = 200
    assert data.n_samples == sim.time_s.shape[0] - k0
    assert_array_equal(data.steer_wheel_angle_rad, sim.steer_wheel_angle_rad[k0:])
    assert_array_equal(data.preview_offsets_m, sim.preview_offsets_m[k0:])
    assert data.preview_points == 80
    assert data.nms_states is None
    assert data.metadata['skip_s'] == 10.0 and data.metadata['source'] == 'simulation'


def test_from_simulation_rebuilds_the_internal_nms_states():
    sim = simulate('G_VI')
    dp = DriverParams('G_VI')
    data = from_simulation(sim, skip_s=0.0, nms=dp.nms)
    assert data.nms_states is not None and data.nms_states.shape == (data.n_samples, 2)
    assert_array_equal(data.nms_states[0], [0.0, 0.0])   # the driver starts from rest
    # the wheel angle is the lead output C x + D u of those states (eq. 3.35)
    from driver_sim.core.nms import nms_lead_state_space
    _, _, C, D = nms_lead_state_space(dp.nms)
    wheel = data.nms_states @ C[0] + D[0, 0] * sim.nms_input_rad
    assert_allclose(wheel, sim.steer_wheel_angle_rad, atol=1e-12)


def test_data_are_read_only_private_copies_and_pickle():
    arrays = _arrays()
    data = IdentificationData(**arrays, speed_mps=20.0, sample_period_s=0.05)
    arrays['steer_wheel_angle_rad'][0] = 1.0
    assert data.steer_wheel_angle_rad[0] == 0.0
    with pytest.raises(ValueError, match='read-only'):
        data.steer_wheel_angle_rad[0] = 2.0
    back = pickle.loads(pickle.dumps(data))
    assert_array_equal(back.preview_offsets_m, data.preview_offsets_m)


def test_mismatched_lengths_name_the_signal():
    arrays = _arrays()
    arrays['yaw_rate_radps'] = np.zeros(49)
    with pytest.raises(ConfigError, match='yaw_rate_radps has 49 samples but '
                                          'steer_wheel_angle_rad has 50'):
        IdentificationData(**arrays, speed_mps=20.0, sample_period_s=0.05)


def test_preview_shape_and_non_finite_values_are_refused():
    arrays = _arrays()
    arrays['preview_offsets_m'] = np.zeros((50,))
    with pytest.raises(ConfigError, match=r'preview_offsets_m must have shape \(n, n_p \+ 1\)'):
        IdentificationData(**arrays, speed_mps=20.0, sample_period_s=0.05)
    arrays = _arrays()
    arrays['lateral_velocity_mps'][3] = np.nan
    with pytest.raises(ConfigError, match='lateral_velocity_mps has 1 non-finite'):
        IdentificationData(**arrays, speed_mps=20.0, sample_period_s=0.05)


def test_bad_scalars_are_refused():
    with pytest.raises(ConfigError, match='speed_mps must be finite and > 0'):
        IdentificationData(**_arrays(), speed_mps=0.0, sample_period_s=0.05)
    with pytest.raises(ConfigError, match=r'sample_period_s must be in \(0, 0.5\]'):
        IdentificationData(**_arrays(), speed_mps=20.0, sample_period_s=1.0)
    with pytest.raises(ConfigError, match=r'nms_states must have shape \(50, 2\)'):
        IdentificationData(**_arrays(), speed_mps=20.0, sample_period_s=0.05,
                           nms_states=np.zeros((50, 3)))


def test_skip_longer_than_the_run_is_refused():
    with pytest.raises(ConfigError, match='leaves no samples of a 40.0 s run'):
        from_simulation(simulate('G_I'), skip_s=40.0)
