# SPDX-License-Identifier: Apache-2.0
"""Tests of Sharp's preview LQR, Odhams (2006) eqs. 3.6-3.16 and the gains of section 3.3.

Figure references are to the axes of Figures 3.15-3.20 ({q_y, q_theta} = {0.05, 5},
T_p = 4 s, T = 0.05 s, N_d = 4, omega_n = 1 Hz). The gains are for delta in radians of
steering-wheel angle with R2 = 1 (thesis_readings: "Units of delta and R2").
"""

from __future__ import annotations

import functools
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.linalg import solve_discrete_lyapunov

from driver_sim.core.driver_model import DriverParams, get_driver_model
from driver_sim.core.lqr_preview import (
    RESIDUAL_WARN_FRACTION,
    augmented_system,
    driver_gains,
    preview_lqr,
)
from driver_sim.errors import ConfigError, DriverSimWarning, ModelError

pytestmark = pytest.mark.filterwarnings(f'ignore::{DriverSimWarning.__module__}.'
                                        f'{DriverSimWarning.__name__}')

ALL_MODELS = ('G_I', 'G_II', 'G_III', 'G_IV', 'G_V', 'G_VI', 'G_VII', 'G_VIII')
WEIGHTS = ((0.05, 5.0), (0.1, 0.0), (0.002, 10.0), (0.01, 1.0))


@functools.cache
def _gains(model: str, speed: float, **kw):
    return driver_gains(DriverParams(model, **kw), speed, warn=False)


def _whole(g) -> np.ndarray:
    return np.concatenate((g.ground_state_gains, g.preview_gains))


def _preview_length_s(k: np.ndarray, T: float = 0.05, fraction: float = 0.05) -> float:
    """Time of the last preview gain with |k| >= `fraction` of the largest |k|."""
    a = np.abs(k)
    return float(np.flatnonzero(a >= fraction * a.max())[-1] * T)


@pytest.mark.parametrize('model', ALL_MODELS)
@pytest.mark.parametrize('speed', [20.0, 50.0])
@pytest.mark.parametrize(('q_y', 'q_theta'), WEIGHTS)
def test_structured_gains_match_dense_dare(model, speed, q_y, q_theta):
    """The structured solver equals scipy's DARE on the augmented system (eq. 3.8, dlqr)."""
    fast = _gains(model, speed, q_y=q_y, q_theta=q_theta)
    p = DriverParams(model, q_y=q_y, q_theta=q_theta)
    ref = driver_gains(p, speed, solver='dense', warn=False)
    k, k_ref = _whole(fast), _whole(ref)
    assert np.linalg.norm(k - k_ref) <= 1e-9 * np.linalg.norm(k_ref)
    assert fast.solver == 'structured' and ref.solver == 'dense'
    assert_allclose(fast.residual_k_theta, ref.residual_k_theta, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize(('model', 'speed'), [('G_I', 20.0), ('G_IV', 50.0), ('G_VI', 50.0),
                                              ('G_II', 20.0)])
def test_structured_solution_satisfies_the_full_dare(model, speed):
    """The structured K is the optimal gain of eqs. 3.8-3.14.

    P_K, the cost of K (Stein equation P = Acl' P Acl + Q + K' R K), must satisfy the
    DARE of the whole augmented system and give K back. Achieved: residual 1.2e-15 ..
    1.5e-14 of |P|, K recovered to 1.7e-13; asserted 1e-10 and 1e-9.
    """
    p = DriverParams(model)
    internal = get_driver_model(model).internal_model(speed, p)
    sol = preview_lqr(internal, q_y=p.q_y, q_theta=p.q_theta, speed_mps=speed,
                      sample_period_s=p.sample_period_s, preview_points=p.preview_points)
    A, B, Q = augmented_system(internal, q_y=p.q_y, q_theta=p.q_theta, speed_mps=speed,
                               sample_period_s=p.sample_period_s,
                               preview_points=p.preview_points)
    K = np.concatenate((sol.state_gains, sol.preview_gains))[None, :]
    R = np.array([[1.0]])
    Acl = A - B @ K
    assert np.max(np.abs(np.linalg.eigvals(Acl))) < 1.0
    P = solve_discrete_lyapunov(Acl.T, Q + K.T @ R @ K)
    S = R + B.T @ P @ B
    residual = A.T @ P @ A - P - A.T @ P @ B @ np.linalg.solve(S, B.T @ P @ A) + Q
    assert np.linalg.norm(residual) <= 1e-10 * np.linalg.norm(P)
    assert_allclose(np.linalg.solve(S, B.T @ P @ A), K, rtol=1e-9, atol=1e-12)
    n = internal.Ad.shape[0]
    assert_allclose(sol.riccati_vehicle, P[:n, :n], rtol=1e-9)


@pytest.mark.parametrize('model', ALL_MODELS)
@pytest.mark.parametrize(('q_y', 'q_theta'), ((0.05, 5.0), (0.2, 1e-4), (10.0, 100.0)))
def test_each_small_dare_solver_agrees_with_scipy_or_declines(model, q_y, q_theta):
    """The eigenvector and doubling solvers of the vehicle block (lqr_preview._small_dare)
    each give scipy's stabilising solution to 1e-10, or decline (None): the eigenvector
    one exactly when Ad is singular (G_IV's delay register)."""
    from scipy.linalg import solve_discrete_are

    from driver_sim.core import lqr_preview as lq

    p = DriverParams(model, q_y=q_y, q_theta=q_theta)
    internal = get_driver_model(model).internal_model(20.0, p)
    A, b = internal.Ad, internal.Bd[:, 0]
    q11 = lq._cost_columns(internal, q_y, q_theta, 20.0 * p.sample_period_s)[0]
    ref = solve_discrete_are(A, internal.Bd, q11, np.eye(1))
    eigen = lq._dare_eigen(A, b, q11, 1.0)
    singular = abs(np.linalg.det(A)) < 1e-12
    assert (eigen is None) == singular, (model, np.linalg.det(A))
    for P in (eigen, lq._dare_doubling(A, b, q11, 1.0)):
        if P is not None:
            assert lq._checked_dare(P, A, b, q11, 1.0)
            assert np.abs(P - ref).max() <= 1e-10 * np.abs(ref).max()
    assert_allclose(lq._small_dare(A, internal.Bd, q11, 1.0), ref, rtol=1e-9,
                    atol=1e-10 * np.abs(ref).max())


def test_a_dare_without_a_stabilising_solution_is_refused_by_every_solver():
    """An unstable mode the input cannot reach: neither fast solver passes the check, and
    scipy's QZ reports the failure as a ModelError naming the states."""
    from driver_sim.core import lqr_preview as lq
    from driver_sim.core.driver_model import InternalModel

    A = np.array([[1.2, 0.0], [0.0, 0.5]])
    b = np.array([0.0, 1.0])
    Q = np.eye(2)
    for solver in (lq._dare_eigen, lq._dare_doubling):
        P = solver(A, b, Q, 1.0)
        assert P is None or not lq._checked_dare(P, A, b, Q, 1.0)
    internal = InternalModel(A, b[:, None], ('y', 'theta'), 0, 1)
    with pytest.raises(ModelError, match='no stabilising solution'):
        preview_lqr(internal, q_y=1.0, q_theta=1.0, speed_mps=20.0, sample_period_s=0.05,
                    preview_points=10)


def test_augmented_system_is_eq_3_8_with_the_cost_of_eqs_3_12_to_3_14():
    p = DriverParams('G_I')
    internal = get_driver_model('G_I').internal_model(20.0, p)
    A, B, Q = augmented_system(internal, q_y=0.05, q_theta=5.0, speed_mps=20.0,
                               sample_period_s=0.05, preview_points=3)
    assert A.shape == (8, 8) and B.shape == (8, 1)
    assert_allclose(A[:4, :4], internal.Ad, rtol=0)
    assert_allclose(A[4:, 4:], np.eye(4, k=1), rtol=0)      # shift register D, eq. 3.7
    assert np.all(A[:4, 4:] == 0) and np.all(A[4:, :4] == 0) and np.all(B[4:] == 0)
    # eq. 3.13: C z = [y - y_r0, theta - (y_r1 - y_r0)/(U T)], U T = 1 m
    C = np.array([[0, 0, 1, 0, -1, 0, 0, 0], [0, 0, 0, 1, 1, -1, 0, 0]], dtype=float)
    assert_allclose(Q, C.T @ np.diag([0.05, 5.0]) @ C, rtol=1e-15)


def test_g_iv_preview_gains_are_g_i_gains_shifted_by_nd_steps():
    """Section 3.3.1, Figure 3.16: "identical gains to model G_I, but shifted forward by N_d"."""
    for speed in (20.0, 50.0):
        k1 = _gains('G_I', speed).preview_gains
        k4 = _gains('G_IV', speed).preview_gains
        assert_allclose(k4[4:], k1[:-4], rtol=1e-10, atol=1e-14)
        assert np.all(k4[:4] == 0.0)
        assert k1[0] == 0.0 and k1[1] != 0.0      # y_r0 is past: u(k) cannot affect it


def test_feedback_states_per_model():
    """Section 3.3.1 / Figure 3.17: G_II has no state gains, G_III only k_omega."""
    names = {m: _gains(m, 20.0).feedback_names for m in ALL_MODELS}
    assert names['G_I'] == names['G_V'] == ('v', 'omega')
    assert names['G_II'] == ()
    assert names['G_III'] == ('omega',)
    assert names['G_IV'] == ('delta_1', 'delta_2', 'delta_3', 'delta_4', 'v', 'omega')
    assert names['G_VI'] == names['G_VII'] == names['G_VIII'] == ('delta', 'delta_dot', 'v',
                                                                  'omega')
    g = _gains('G_II', 20.0)
    assert g.feedback_gains.shape == (0,)
    with pytest.raises(ConfigError, match="G_II has no state 'omega'; its feedback states "
                                          'are none'):
        g.feedback_gain('omega')


def test_g_v_gains_equal_g_i_and_g_vi_to_viii_equal_each_other():
    """Section 3.3.1: "V_G is not included as its controller is identical to that of G_I";
    VI and VIII "are identical to VII" for the same NMS parameters."""
    for speed in (20.0, 50.0):
        assert_allclose(_whole(_gains('G_V', speed)), _whole(_gains('G_I', speed)), rtol=0)
        ref = _whole(_gains('G_VII', speed))
        for m in ('G_VI', 'G_VIII'):
            assert_allclose(_whole(_gains(m, speed)), ref, rtol=0)
    # and they do depend on the NMS they assume
    other = _whole(_gains('G_VII', 20.0, nms_damping=0.7))
    assert not np.allclose(other, _whole(_gains('G_VII', 20.0)), rtol=1e-3)


def test_gains_at_20_mps_fall_inside_the_axes_of_figures_3_15_to_3_17():
    g1 = _gains('G_I', 20.0)
    # Figure 3.16 (G_I, G_IV, G_VII): -0.015 .. 0.03 rad/m
    for m in ('G_I', 'G_IV', 'G_VII'):
        k = _gains(m, 20.0).preview_gains
        assert k.min() >= -0.015 and k.max() <= 0.03, m
    # Figure 3.15: G_I near points steer the 'wrong' way (positive), far ones the right way
    assert g1.preview_gains[:10].max() > 0.0 and g1.preview_gains.min() < 0.0
    # Figure 3.17: k_omega in 0..0.8, k_v in 0..0.06 for G_I, G_IV, G_VII; G_III k_omega
    for m in ('G_I', 'G_IV', 'G_VII'):
        g = _gains(m, 20.0)
        assert 0.0 < g.feedback_gain('omega') < 0.8, m
        assert 0.0 < g.feedback_gain('v') < 0.06, m
    assert 0.0 < _gains('G_III', 20.0).feedback_gain('omega') < 0.8
    # Figure 3.17: G_IV delay gains in 0..0.2, increasing towards delta_1 (applied next)
    g4 = _gains('G_IV', 20.0)
    delay = [g4.feedback_gain(f'delta_{i}') for i in (1, 2, 3, 4)]
    assert all(0.0 < d < 0.2 for d in delay)
    assert delay[0] > delay[1] > delay[2] > delay[3]
    # Figure 3.17: G_VII k_delta and k_delta_dot in 0..0.5
    g7 = _gains('G_VII', 20.0)
    assert 0.0 < g7.feedback_gain('delta') < 0.5
    assert 0.0 < g7.feedback_gain('delta_dot') < 0.5
    # section 3.3.1: state gains of G_IV and G_VII "up to 20% higher" than G_I's
    for m in ('G_IV', 'G_VII'):
        ratio = _gains(m, 20.0).feedback_gain('omega') / g1.feedback_gain('omega')
        assert 1.0 < ratio < 1.25, m


def test_g_ii_has_a_single_large_near_point_below_0_1():
    """Figure 3.15 (20 m/s, axis to 0.1) and 3.18 (50 m/s, -0.04..0.1): the 'wrong way'
    steering of G_II is one large positive point next to the vehicle."""
    for speed, low in ((20.0, -0.02), (50.0, -0.04)):
        k = _gains('G_II', speed).preview_gains
        assert int(np.argmax(k)) == 1
        assert 0.05 < k.max() < 0.1
        assert k.min() >= low
        assert np.all(k[2:] < 0.2 * k.max())


def test_gains_at_50_mps_fall_inside_the_axes_of_figures_3_18_to_3_20():
    # Figure 3.19: G_I, G_IV, G_VII preview gains within -0.02..0.015
    for m in ('G_I', 'G_IV', 'G_VII'):
        k = _gains(m, 50.0).preview_gains
        assert k.min() >= -0.02 and k.max() <= 0.015, m
    # Figure 3.18: G_I..G_III within -0.04..0.1
    for m in ('G_I', 'G_II', 'G_III'):
        k = _gains(m, 50.0).preview_gains
        assert k.min() >= -0.04 and k.max() <= 0.1, m
    # Figure 3.20: k_omega 0..1.5, k_v 0..0.1, G_IV delay gains 0..0.3, G_VII NMS 0..0.8
    for m in ('G_I', 'G_IV', 'G_VII'):
        g = _gains(m, 50.0)
        assert 0.0 < g.feedback_gain('omega') < 1.5, m
        assert 0.0 < g.feedback_gain('v') < 0.1, m
    assert 0.0 < _gains('G_III', 50.0).feedback_gain('omega') < 1.5
    g4 = _gains('G_IV', 50.0)
    delay = [g4.feedback_gain(f'delta_{i}') for i in (1, 2, 3, 4)]
    assert all(0.0 < d < 0.3 for d in delay) and delay == sorted(delay, reverse=True)
    g7 = _gains('G_VII', 50.0)
    assert 0.0 < g7.feedback_gain('delta') < 0.8
    assert 0.0 < g7.feedback_gain('delta_dot') < 0.8


@pytest.mark.parametrize('model', ['G_I', 'G_IV', 'G_VII'])
def test_state_gains_roughly_double_from_20_to_50_mps(model):
    """Section 3.3.2, Figure 3.20 vs 3.17: k_v, k_omega "approximately twice the magnitude";
    the G_IV delay-state and G_VII NMS gains "also double"."""
    slow, fast = _gains(model, 20.0), _gains(model, 50.0)
    names = {'G_I': ('v', 'omega'), 'G_IV': ('v', 'omega', 'delta_1', 'delta_4'),
             'G_VII': ('v', 'omega', 'delta', 'delta_dot')}[model]
    for name in names:
        ratio = fast.feedback_gain(name) / slow.feedback_gain(name)
        assert 1.5 <= ratio <= 2.5, (name, ratio)


@pytest.mark.parametrize('model', ['G_I', 'G_II', 'G_III', 'G_IV', 'G_VII'])
def test_preview_gains_move_negative_at_50_mps(model):
    """Section 3.3.2: gains "shifted toward more negative gains" for all models, G_II too."""
    slow, fast = _gains(model, 20.0).preview_gains, _gains(model, 50.0).preview_gains
    assert fast.min() < slow.min()
    assert fast.max() < slow.max()


@pytest.mark.parametrize('model', ['G_I', 'G_III', 'G_IV', 'G_VII'])
def test_preview_length_in_time_is_shorter_at_50_mps(model):
    """Section 3.3.2: preview falls from "approximately 2.5 seconds at 20 m/s to
    approximately 2 seconds at 50 m/s" (last gain above 5 % of the largest)."""
    slow = _preview_length_s(_gains(model, 20.0).preview_gains)
    fast = _preview_length_s(_gains(model, 50.0).preview_gains)
    assert fast < slow
    if model == 'G_I':   # achieved 2.40 s and 1.70 s
        assert 2.0 <= slow <= 3.0 and 1.5 <= fast <= 2.5


def test_driver_frame_residual_is_reported_and_shrinks_with_preview_length():
    """Eq. 3.16 drops k_y' = k_y + sum k_ri and k_theta' = k_theta + U T sum i k_ri.

    thesis_readings: at 20 m/s with 4 s preview the gains have not quite decayed (8.9 %);
    at 50 m/s the residual is tiny (0.46 %). The residual oscillates with T_p (the gains
    ring) but its envelope falls: 8.9 % at 4 s, 0.22 % at 8 s, 6e-5 % at 16 s.
    """
    g = _gains('G_I', 20.0)
    k = g.ground_state_gains
    n = np.arange(g.preview_gains.size)
    assert_allclose(g.residual_k_y, k[2] + g.preview_gains.sum(), rtol=1e-12)
    assert_allclose(g.residual_k_theta, k[3] + 1.0 * (n * g.preview_gains).sum(), rtol=1e-12)
    assert 0.05 < g.relative_residual < 0.15
    assert _gains('G_I', 50.0).relative_residual < 0.01
    rel = [_gains('G_I', 20.0, preview_time_s=tp).relative_residual for tp in (4.0, 8.0, 16.0)]
    assert rel[0] > 10 * rel[1] > 100 * rel[2]
    assert_allclose(g.preview_times_s, 0.05 * n, rtol=1e-15)


def test_large_residual_warns():
    """RESIDUAL_WARN_FRACTION (5 %): a 1 s preview leaves two thirds of k_theta."""
    p = DriverParams('G_I', preview_time_s=1.0)
    with pytest.warns(DriverSimWarning, match=r"drops k_y'=.* the preview \(1\.0 s\) is too "
                                              'short .* lengthen preview_time_s'):
        g = driver_gains(p, 20.0)
    assert g.relative_residual > RESIDUAL_WARN_FRACTION
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        driver_gains(p, 20.0, warn=False)
        driver_gains(DriverParams('G_I'), 50.0)     # 0.46 %: no warning


@pytest.mark.parametrize('q_theta', [0.0, 5.0])
def test_zero_lateral_weight_raises_model_error(q_theta):
    """q_y = 0 leaves y undetectable: no stabilising DARE solution, whatever q_theta."""
    with pytest.raises(ModelError, match=r'q_y must be > 0 and q_theta >= 0, '
                                         rf'got q_y=0\.0, q_theta={q_theta}'):
        driver_gains(DriverParams('G_I', q_y=0.0, q_theta=q_theta), 20.0)


def test_an_overflowing_weight_is_a_model_error():
    """q_y = 1e308 overflows every solver: the fast ones decline (their checks see the
    non-finite values) and scipy's QZ reports it, as a ModelError, not a LinAlgError."""
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)    # scipy's own, inside its QZ
        with pytest.raises(ModelError, match='no stabilising solution'):
            driver_gains(DriverParams('G_I', q_y=1e308, q_theta=1.0), 20.0, warn=False)


def test_zero_heading_weight_is_allowed():
    g = driver_gains(DriverParams('G_I', q_y=0.05, q_theta=0.0), 20.0, warn=False)
    assert np.all(np.isfinite(g.preview_gains)) and g.feedback_gain('omega') > 0.0


def test_unknown_solver_lists_the_valid_ones():
    with pytest.raises(ConfigError, match="unknown LQR solver 'qz'; valid solvers: "
                                          'structured, dense'):
        driver_gains(DriverParams(), 20.0, solver='qz')


def test_bad_speed_is_rejected():
    with pytest.raises(ConfigError, match='speed_mps must be finite and > 0'):
        driver_gains(DriverParams(), 0.0)
