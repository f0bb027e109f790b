# SPDX-License-Identifier: Apache-2.0
"""Model prediction delta': timing semantics pinned against the simulated driver."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from id_sim import simulate
from numpy.testing import assert_allclose, assert_array_equal
from scipy import signal

from driver_sim.core.driver_model import DRIVER_MODELS, DriverParams
from driver_sim.core.nms import NmsParams, nms_lead_state_space
from driver_sim.core.vehicle_model import discretize_zoh
from driver_sim.errors import ConfigError
from driver_sim.identification.data import from_simulation
from driver_sim.identification.prediction import nms_filter, predict_steer

NMS_MODELS = ('G_V', 'G_VI', 'G_VII', 'G_VIII')


@pytest.mark.parametrize('model', list(DRIVER_MODELS))
@pytest.mark.parametrize('coupling', ['held', 'continuous'])
def test_true_parameters_reproduce_the_noise_free_steer_exactly(model, coupling):
    sim = simulate(model, coupling=coupling)
    dp = DriverParams(model)
    data = from_simulation(sim, skip_s=10.0, nms=dp.nms if dp.has_nms else None)
    pred = predict_steer(data, dp, delay_s=0.2,
                         nms_states='true' if dp.has_nms else 'measured')
    nd = 4 if model == 'G_IV' else 0
    assert pred.start_index == 4 + nd
    k = pred.start_index
    scale = np.max(np.abs(data.steer_wheel_angle_rad))
    assert_allclose(pred.steer_wheel_angle_rad[k:], data.steer_wheel_angle_rad[k:],
                    rtol=0, atol=1e-10 * scale)
    assert np.all(np.isnan(pred.steer_wheel_angle_rad[:k]))
    # u'(k) is the simulated controller output itself (eq. 3.16 on measured inputs)
    ok = np.isfinite(pred.lqr_output_rad)
    assert_allclose(pred.lqr_output_rad[ok], sim.lqr_output_rad[200:][ok], rtol=0,
                    atol=1e-10 * scale)


@pytest.mark.parametrize('model', ['G_VI', 'G_VII'])
def test_measured_nms_states_are_an_approximation(model):
    sim = simulate(model)
    data = from_simulation(sim, skip_s=10.0)
    pred = predict_steer(data, DriverParams(model), delay_s=0.2, nms_states='measured')
    k = pred.start_index
    err = pred.steer_wheel_angle_rad[k:] - data.steer_wheel_angle_rad[k:]
    rms = np.sqrt(np.mean(data.steer_wheel_angle_rad ** 2))
    assert 1e-4 * rms < np.sqrt(np.mean(err ** 2)) < 0.1 * rms


@pytest.mark.parametrize('model', ['G_I', 'G_IV', 'G_VI'])
def test_the_prediction_uses_only_steer_strictly_before_t(model):
    sim = simulate(model)
    data = from_simulation(sim, skip_s=10.0)
    dp = DriverParams(model)
    base = predict_steer(data, dp, delay_s=0.2).steer_wheel_angle_rad
    j = 300
    steer = np.array(data.steer_wheel_angle_rad)
    steer[j] += 1.0
    bumped = dataclasses.replace(data, steer_wheel_angle_rad=steer)
    moved = predict_steer(bumped, dp, delay_s=0.2).steer_wheel_angle_rad
    assert_array_equal(moved[:j + 1], base[:j + 1])
    if model == 'G_IV':
        assert not np.allclose(moved[j + 1:], base[j + 1:])   # the register reads it


def test_nms_filter_is_the_zoh_state_space():
    nms = NmsParams(freq_hz=1.3, damping=0.5)
    A, B, C, D = nms_lead_state_space(nms)
    Ad, Bd = discretize_zoh(A, B, 0.05)
    u = np.random.default_rng(1).standard_normal(200)
    x0 = np.array([0.3, -1.0])
    _, y_ref, _ = signal.dlsim((Ad, Bd, C, D, 0.05), u, x0=x0)
    f = nms_filter(nms, 0.05)
    y, _ = signal.lfilter(f.b, f.a, u, zi=f.initial_conditions(x0))
    assert_allclose(y, y_ref[:, 0], atol=1e-12)


def test_true_nms_states_need_simulated_data():
    data = from_simulation(simulate('G_VII'), skip_s=10.0)
    with pytest.raises(ConfigError, match="nms_states='true' needs IdentificationData"):
        predict_steer(data, DriverParams('G_VII'), delay_s=0.2, nms_states='true')


def test_preview_length_must_match_the_model():
    data = from_simulation(simulate('G_I'), skip_s=10.0)
    short = DriverParams('G_I', preview_time_s=2.0)
    with pytest.raises(ConfigError, match='the data hold a preview of 80 intervals'):
        predict_steer(data, short, delay_s=0.2)


def test_delay_longer_than_the_trial_is_refused():
    data = from_simulation(simulate('G_I'), skip_s=39.5)
    with pytest.raises(ConfigError, match=r'the trial has 10 samples but the delay \(10 steps\)'):
        predict_steer(data, DriverParams('G_I'), delay_s=0.5)
    with pytest.raises(ConfigError, match='delay_s'):
        predict_steer(data, DriverParams('G_I'), delay_s=0.07)
