# SPDX-License-Identifier: Apache-2.0
"""Tests of the internal models G_I...G_VIII of Odhams (2006) section 3.2 (eqs. 3.18-3.26)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from driver_sim.core.driver_model import DRIVER_MODELS, DriverParams, get_driver_model
from driver_sim.core.nms import NmsParams, nms_simple_state_space
from driver_sim.core.vehicle_model import (
    DEFAULT_VEHICLE,
    TABLE_A61_VEHICLE,
    bicycle_matrices,
    discretize_zoh,
    steady_yaw_rate_gain,
)
from driver_sim.errors import ConfigError

U, T = 20.0, 0.05
ALL_MODELS = ('G_I', 'G_II', 'G_III', 'G_IV', 'G_V', 'G_VI', 'G_VII', 'G_VIII')


def _internal(model: str, speed: float = U, vehicle=DEFAULT_VEHICLE, **kw):
    params = DriverParams(model, **kw)
    return get_driver_model(model).internal_model(speed, params, vehicle)


def test_registry_holds_the_eight_models_in_thesis_order():
    assert tuple(DRIVER_MODELS) == ALL_MODELS
    assert [m for m in ALL_MODELS if get_driver_model(m).has_nms] == ['G_V', 'G_VI', 'G_VII',
                                                                      'G_VIII']


@pytest.mark.parametrize(('alias', 'name'), [('g_i', 'G_I'), ('GIV', 'G_IV'), (' G-VII ', 'G_VII'),
                                             ('g_viii', 'G_VIII')])
def test_model_names_are_normalised(alias, name):
    assert get_driver_model(alias).name == name
    assert DriverParams(alias).model == name


def test_unknown_model_lists_the_valid_names():
    with pytest.raises(ConfigError, match=r"unknown driver model 'G_IX'; valid models: "
                                          r'G_I, G_II, G_III, G_IV, G_V, G_VI, G_VII, G_VIII'):
        DriverParams('G_IX')


def test_section_3_3_defaults():
    """Section 3.3: {q_y, q_theta} = {0.05, 5}, T_p = 4 s at T = 0.05 s (80 points), N_d = 4,
    omega_n = 1 Hz, xi = 0.707 for G_V and 0.45 for G_VI-G_VIII."""
    p = DriverParams()
    assert (p.model, p.q_y, p.q_theta, p.preview_time_s, p.sample_period_s) == (
        'G_I', 0.05, 5.0, 4.0, 0.05)
    assert p.preview_points == 80 and p.delay_states == 4 and p.steer_weight == 1.0
    assert DriverParams('G_V').nms == NmsParams(freq_hz=1.0, damping=0.707)
    for m in ('G_VI', 'G_VII', 'G_VIII'):
        assert DriverParams(m).nms == NmsParams(freq_hz=1.0, damping=0.45)
    assert DriverParams('G_VI', nms_damping=0.3, nms_freq_hz=2.0).nms.damping == 0.3
    assert p.replace(q_y=0.1).q_y == 0.1 and p.q_y == 0.05


def test_noise_entry_and_identified_parameters_per_model():
    """thesis_readings: noise after the NMS for G_V, at the NMS input for G_VI-G_VIII;
    section 4.2.6 / 3.2.6: which parameters are identified."""
    entries = {m: get_driver_model(m).default_noise_entry for m in ALL_MODELS}
    assert entries == {'G_I': 'steer', 'G_II': 'steer', 'G_III': 'steer', 'G_IV': 'steer',
                       'G_V': 'steer', 'G_VI': 'nms_input', 'G_VII': 'nms_input',
                       'G_VIII': 'nms_input'}
    assert get_driver_model('G_V').identified == ('q_y', 'q_theta', 'nms_freq_hz')
    assert get_driver_model('G_VI').identified == ('q_y', 'q_theta', 'nms_freq_hz',
                                                   'nms_damping')
    assert get_driver_model('G_VII').identified == ('q_y', 'q_theta', 'nms_freq_hz')
    assert get_driver_model('G_VIII').identified == ('q_y', 'q_theta', 'nms_damping')


def test_g_i_is_the_zoh_bicycle_model():
    """Section 3.2.1: eq. 3.4/3.5 discretised by c2d at T."""
    im = _internal('G_I')
    Ad, Bd = discretize_zoh(*bicycle_matrices(U), T)
    assert_allclose(im.Ad, Ad, rtol=0)
    assert_allclose(im.Bd, Bd, rtol=0)
    assert im.state_names == ('v', 'omega', 'y', 'theta')
    assert (im.y_index, im.theta_index) == (2, 3)
    assert im.feedback_names == ('v', 'omega')


def test_g_ii_is_a_point_mass_with_k1_minus_b2_over_a22():
    """Eqs. 3.18-3.20: y' = U theta, theta' = k1 delta; ZOH gives closed forms.

    k1 = -B2/A22 (thesis_readings): equal to the 2DOF steady yaw gain U/(L K_sw) only for
    the neutral-steer Table A.6.1 vehicle.
    """
    A, B = bicycle_matrices(U)
    k1 = -B[1, 0] / A[1, 1]
    im = _internal('G_II')
    assert_allclose(im.Ad, [[1.0, U * T], [0.0, 1.0]], rtol=1e-14)
    assert_allclose(im.Bd[:, 0], [U * k1 * T ** 2 / 2, k1 * T], rtol=1e-12)
    assert im.state_names == ('y', 'theta') and im.feedback_names == ()
    neutral = _internal('G_II', vehicle=TABLE_A61_VEHICLE)
    p = TABLE_A61_VEHICLE
    assert_allclose(neutral.Bd[1, 0] / T, U / (p.wheelbase_m * p.steering_ratio), rtol=1e-12)
    assert_allclose(neutral.Bd[1, 0] / T, steady_yaw_rate_gain(U, p), rtol=1e-12)
    assert not np.isclose(im.Bd[1, 0] / T, steady_yaw_rate_gain(U), rtol=1e-3)


def test_g_iii_is_the_1dof_yaw_model():
    """Eq. 3.21: omega' = A22 omega + B2 delta, y' = U theta, theta' = omega (no sideslip)."""
    A, B = bicycle_matrices(U)
    im = _internal('G_III')
    Ac = np.array([[A[1, 1], 0, 0], [0, 0, U], [1, 0, 0]])
    Ad, Bd = discretize_zoh(Ac, [[B[1, 0]], [0.0], [0.0]], T)
    assert_allclose(im.Ad, Ad, rtol=1e-14, atol=1e-16)
    assert_allclose(im.Bd, Bd, rtol=1e-14)
    assert im.feedback_names == ('omega',)


@pytest.mark.parametrize('nd', [1, 4, 6])
def test_g_iv_drives_the_vehicle_with_the_lqr_output_delayed_nd_steps(nd):
    """Eq. 3.22: the LQR output enters delta_Nd and reaches the vehicle N_d steps later."""
    g4 = _internal('G_IV', delay_states=nd)
    g1 = _internal('G_I')
    assert g4.state_names == tuple(f'delta_{i + 1}' for i in range(nd)) + ('v', 'omega', 'y',
                                                                            'theta')
    assert g4.feedback_names[:nd] == tuple(f'delta_{i + 1}' for i in range(nd))
    u = np.random.default_rng(0).standard_normal(40)
    z4 = np.zeros(nd + 4)
    z1 = np.zeros(4)
    for k in range(40):
        assert_allclose(z4[nd:], z1, rtol=1e-12, atol=1e-15)
        z4 = g4.Ad @ z4 + g4.Bd[:, 0] * u[k]
        z1 = g1.Ad @ z1 + g1.Bd[:, 0] * (u[k - nd] if k >= nd else 0.0)
    assert _internal('G_IV', delay_states=0).state_names == g1.state_names


def test_g_v_internal_model_is_g_i():
    """Section 3.2.5: the G_V controller does not know its NMS."""
    assert_allclose(_internal('G_V').Ad, _internal('G_I').Ad, rtol=0)
    assert _internal('G_V').state_names == _internal('G_I').state_names


@pytest.mark.parametrize('model', ['G_VI', 'G_VII', 'G_VIII'])
def test_g_vi_to_viii_couple_the_simple_nms_to_the_vehicle(model):
    """Eqs. 3.25, 3.26: [delta, delta_dot] of N1 drive the bicycle model; ZOH at T."""
    im = _internal(model)
    An, Bn = nms_simple_state_space(NmsParams(freq_hz=1.0, damping=0.45))
    A, B = bicycle_matrices(U)
    Ac = np.zeros((6, 6))
    Ac[:2, :2], Ac[2:, 2:], Ac[2:, 0] = An, A, B[:, 0]
    Bc = np.zeros((6, 1))
    Bc[:2] = Bn
    Ad, Bd = discretize_zoh(Ac, Bc, T)
    assert_allclose(im.Ad, Ad, rtol=1e-13, atol=1e-15)
    assert_allclose(im.Bd, Bd, rtol=1e-13, atol=1e-15)
    assert im.feedback_names == ('delta', 'delta_dot', 'v', 'omega')
    assert (im.y_index, im.theta_index) == (4, 5)


@pytest.mark.parametrize(('kwargs', 'match'), [
    ({'q_y': -0.1}, 'q_y must be finite and >= 0, got -0.1'),
    ({'q_theta': np.nan}, 'q_theta must be finite and >= 0'),
    ({'sample_period_s': 0.0}, r'sample_period_s must be in \(0, 0\.5\], got 0\.0'),
    ({'sample_period_s': 0.6, 'preview_time_s': 6.0}, r'sample_period_s must be in \(0, 0\.5\]'),
    ({'preview_time_s': 0.0}, 'preview_time_s must be > 0'),
    ({'preview_time_s': 4.01}, r'preview_time_s \(4\.01\) must be a whole number \(>= 2\) of '
                               r'sample periods \(0\.05\)'),
    ({'preview_time_s': 0.05}, 'must be a whole number'),
    ({'delay_states': -1}, 'delay_states must be an integer >= 0'),
    ({'delay_states': 2.0}, 'delay_states must be an integer >= 0'),
    ({'steer_weight': 0.0}, 'steer_weight must be > 0'),
    ({'model': 'G_VI', 'nms_freq_hz': 0.0}, 'nms freq_hz must be finite and > 0'),
    ({'model': 'G_VII', 'nms_damping': -0.45}, 'nms damping must be finite and > 0'),
])
def test_driver_params_reject_bad_values(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        DriverParams(**kwargs)


def test_preview_must_be_longer_than_the_g_iv_delay():
    with pytest.raises(ConfigError, match=r'the preview \(0\.2 s, 4 steps\) must be longer '
                                          r'than the G_IV delay \(4 steps\)'):
        DriverParams('G_IV', preview_time_s=0.2, delay_states=4)
    assert DriverParams('G_I', preview_time_s=0.2, delay_states=4).preview_points == 4
    assert DriverParams('G_IV', preview_time_s=0.25, delay_states=4).preview_points == 5
