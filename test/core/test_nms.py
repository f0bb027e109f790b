# SPDX-License-Identifier: Apache-2.0
"""Tests of the NMS filters N1(s), N(s): Odhams (2006) eqs. 3.23-3.25, 3.34-3.36."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from driver_sim.core.nms import (
    NmsParams,
    nms_lead_state_space,
    nms_simple_state_space,
    nms_transfer,
)
from driver_sim.errors import ConfigError

FREQS_HZ = np.logspace(-2, 2, 200)


def _ss_response(A, B, C, D, w):
    """C (j w I - A)^-1 B + D at each w."""
    eye = np.eye(A.shape[0])
    return np.array([(C @ np.linalg.solve(1j * x * eye - A, B) + D)[0, 0] for x in w])


@pytest.mark.parametrize(('freq', 'damping'), [(1.0, 0.707), (1.0, 0.45), (1.35, 0.59),
                                               (3.7, 0.2)])
def test_lead_state_space_equals_the_transfer_function_of_eq_3_24(freq, damping):
    """Eqs. 3.34-3.36 realise N(s) = (s^2/w_cut^2 + 2 xi_cut s/w_cut + 1) /
    (s^2/w_n^2 + 2 xi s/w_n + 1) of eq. 3.24 (section 3.4.6)."""
    nms = NmsParams(freq_hz=freq, damping=damping)
    A, B, C, D = nms_lead_state_space(nms)
    w = 2 * np.pi * FREQS_HZ
    num, den = nms_transfer(nms)
    expected = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    assert_allclose(_ss_response(A, B, C, D, w), expected, rtol=1e-10)
    # eq. 3.24 written out by hand
    wn, wc = 2 * np.pi * freq, 2 * np.pi * 9.0
    s = 1j * w
    by_hand = (s ** 2 / wc ** 2 + 2 * 0.707 * s / wc + 1) / (s ** 2 / wn ** 2
                                                            + 2 * damping * s / wn + 1)
    assert_allclose(expected, by_hand, rtol=1e-12)


def test_lead_coefficients_are_eq_3_36():
    """Eq. 3.36: a_lead = 1 - (w_n/w_cut)^2, b_lead = 2/w_cut (xi_cut - xi w_n/w_cut),
    c_lead = (w_n/w_cut)^2."""
    nms = NmsParams(freq_hz=1.35, damping=0.59, lead_freq_hz=9.0, lead_damping=0.707)
    _, _, C, D = nms_lead_state_space(nms)
    wn, wc = 2 * np.pi * 1.35, 2 * np.pi * 9.0
    assert_allclose(C[0], [1 - (wn / wc) ** 2, 2 / wc * (0.707 - 0.59 * wn / wc)], rtol=1e-14)
    assert_allclose(D[0, 0], (wn / wc) ** 2, rtol=1e-14)
    assert_allclose(D[0, 0], (1.35 / 9.0) ** 2, rtol=1e-14)


def test_simple_nms_is_eq_3_23_and_3_25():
    """N1(s) = 1 / (s^2/w_n^2 + 2 xi s/w_n + 1) with states [delta, delta_dot]."""
    nms = NmsParams(freq_hz=1.0, damping=0.45)
    A, B = nms_simple_state_space(nms)
    wn = 2 * np.pi
    assert_allclose(A, [[0.0, 1.0], [-wn ** 2, -2 * 0.45 * wn]], rtol=1e-15)
    assert_allclose(B, [[0.0], [wn ** 2]], rtol=1e-15)
    w = 2 * np.pi * FREQS_HZ
    got = _ss_response(A, B, np.array([[1.0, 0.0]]), np.zeros((1, 1)), w)
    assert_allclose(got, 1.0 / (-(w / wn) ** 2 + 2j * 0.45 * w / wn + 1.0), rtol=1e-10)


def test_nms_has_unit_dc_gain_and_the_lead_shapes_high_frequencies():
    nms = NmsParams()
    A, B, C, D = nms_lead_state_space(nms)
    dc = (C @ np.linalg.solve(-A, B) + D)[0, 0]
    assert_allclose(dc, 1.0, rtol=1e-14)
    num, den = nms_transfer(nms)
    assert_allclose(num[-1] / den[-1], 1.0, rtol=0)
    # at high frequency N -> (w_n / w_cut)^2 = c_lead, not 0 as N1 does
    hi = _ss_response(A, B, C, D, [2 * np.pi * 1e4])[0]
    assert_allclose(abs(hi), (1.0 / 9.0) ** 2, rtol=1e-4)


def test_nms_params_defaults_follow_section_3_3_and_3_2_5():
    nms = NmsParams()
    assert (nms.freq_hz, nms.damping, nms.lead_freq_hz, nms.lead_damping) == (1.0, 0.707,
                                                                              9.0, 0.707)
    assert_allclose([nms.omega_n, nms.omega_cut], [2 * np.pi, 18 * np.pi], rtol=1e-15)


@pytest.mark.parametrize('field', ['freq_hz', 'damping', 'lead_freq_hz', 'lead_damping'])
def test_nms_params_reject_non_positive_values(field):
    with pytest.raises(ConfigError, match=f'nms {field} must be finite and > 0, got 0.0'):
        NmsParams(**{field: 0.0})
