# SPDX-License-Identifier: Apache-2.0
"""Tests of the virtual driver: eq. 3.16, delay, noise, NMS; docs/design.md "Timing semantics"."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import signal

from driver_sim.core.driver_model import DriverParams
from driver_sim.core.lqr_driver import LqrPreviewDriver, VirtualDriverParams, whole_steps
from driver_sim.core.lqr_preview import driver_gains
from driver_sim.core.nms import nms_transfer
from driver_sim.core.noise import NoiseGenerator, NoiseParams
from driver_sim.errors import ConfigError, DriverSimWarning

pytestmark = pytest.mark.filterwarnings(f'ignore::{DriverSimWarning.__module__}.'
                                        f'{DriverSimWarning.__name__}')

U, T, NP = 20.0, 0.05, 80


def _driver(model: str = 'G_I', *, delay_s: float = 0.0, noise_source=None, gains=None,
            **kw) -> LqrPreviewDriver:
    params = VirtualDriverParams(driver=DriverParams(model), loop_delay_s=delay_s, **kw)
    return LqrPreviewDriver(params, U, noise_source=noise_source, gains=gains)


def _inputs(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return (0.1 * rng.standard_normal(n), 0.05 * rng.standard_normal(n),
            0.5 * rng.standard_normal((n, NP + 1)))


def _sequence(values):
    it = iter(values)
    return lambda: float(next(it))


def test_g_i_step_is_minus_feedback_and_preview_gains_dot_inputs():
    """Eq. 3.16 with the dlqr sign: delta = -(k_v v + k_omega omega + sum k_pi y_pi)."""
    drv = _driver('G_I')
    g = drv.gains
    v, om, yp = _inputs(1)
    step = drv.steer(v[0], om[0], yp[0])
    by_hand = -(g.feedback_gain('v') * v[0] + g.feedback_gain('omega') * om[0]
                + sum(g.preview_gains[i] * yp[0][i] for i in range(NP + 1)))
    assert_allclose(step.steer_wheel_angle_rad, by_hand, rtol=1e-12)
    assert step.lqr_output_rad == step.steer_wheel_angle_rad == step.held_input_rad
    assert (step.noise_rad, step.steer_offset_rad, step.saturated) == (0.0, 0.0, False)


@pytest.mark.parametrize('n_tau', [1, 4])
def test_loop_delay_delays_by_exactly_n_tau_samples(n_tau):
    """Section 3.4.3: a delay block shifts the steer by whole steps, u_d(k) = u(k - N_tau)."""
    drv = _driver('G_I', delay_s=n_tau * T)
    assert drv.params.loop_delay_steps == n_tau
    v, om, yp = _inputs(30)
    steps = [drv.steer(v[k], om[k], yp[k]) for k in range(30)]
    u = np.array([s.lqr_output_rad for s in steps])
    out = np.array([s.steer_wheel_angle_rad for s in steps])
    assert np.all(out[:n_tau] == 0.0)
    assert_allclose(out[n_tau:], u[:-n_tau], rtol=0)
    assert np.all(u != 0.0)
    drv.reset()
    assert drv.steer(v[0], om[0], yp[0]).steer_wheel_angle_rad == 0.0


@pytest.mark.parametrize('n_tau', [0, 2])
def test_g_iv_outputs_the_register_head_and_holds_the_measured_steer(n_tau):
    """docs/design.md, Timing semantics: delta(k) = delta_1(k); the register at k holds the
    measured steer [delta(k), ..., delta(k+Nd-1)]; delta(t) = u(t-Nd-N_tau) + eta(t-Nd)."""
    nd, n = 4, 40
    eta = 0.01 * np.random.default_rng(5).standard_normal(n)
    drv = _driver('G_IV', delay_s=n_tau * T, noise_source=_sequence(eta))
    g = drv.gains
    v, om, yp = _inputs(n, seed=1)
    steps = [drv.steer(v[k], om[k], yp[k]) for k in range(n)]
    delta = np.array([s.steer_wheel_angle_rad for s in steps])
    u = np.array([s.lqr_output_rad for s in steps])
    assert np.all(delta[:nd] == 0.0)
    for k in range(nd, n):
        u_old = u[k - nd - n_tau] if k >= nd + n_tau else 0.0   # the delay line starts at 0
        assert_allclose(delta[k], u_old + eta[k - nd], rtol=1e-14)
    # the register values fed back at k are the wheel angles of k .. k+Nd-1 (eq. 3.22)
    k_reg = np.array([g.feedback_gain(f'delta_{i + 1}') for i in range(nd)])
    for k in range(n - nd):
        expected = -(k_reg @ delta[k:k + nd] + g.feedback_gain('v') * v[k]
                     + g.feedback_gain('omega') * om[k] + g.preview_gains @ yp[k])
        assert_allclose(u[k], expected, rtol=1e-12)
    assert_allclose([s.noise_rad for s in steps], eta, rtol=0)


def test_saturation_clips_and_flags():
    drv = _driver('G_I', max_steer_rad=0.5)
    g = drv.gains
    big = -10.0 * g.preview_gains / np.dot(g.preview_gains, g.preview_gains)   # u = +10 rad
    step = drv.steer(0.0, 0.0, big)
    assert step.saturated
    assert step.steer_wheel_angle_rad == 0.5 and step.held_input_rad == 0.5
    assert_allclose(step.lqr_output_rad, 10.0, rtol=1e-12)     # the controller output is kept
    step = drv.steer(0.0, 0.0, -big)
    assert step.saturated and step.steer_wheel_angle_rad == -0.5
    assert not drv.steer(0.0, 0.0, 0.01 * big).saturated


def _unit_preview(gains) -> np.ndarray:
    """y_p with k_p . y_p = -1, so u = 1 when the feedback terms are zero."""
    k = gains.preview_gains
    return -k / np.dot(k, k)


@pytest.mark.parametrize('model', ['G_V', 'G_VI', 'G_VII', 'G_VIII'])
def test_held_nms_output_is_the_zoh_sampled_step_response_of_n_s(model):
    """Eq. 3.24 discretised by ZOH: a unit step u gives N(s)'s step response at t = kT.

    G_VI-G_VIII feed back their NMS states; the feedback gains are zeroed here so the
    controller output is a clean step.
    """
    p = DriverParams(model)
    g = driver_gains(p, U, warn=False)
    g = dataclasses.replace(g, feedback_gains=np.zeros_like(g.feedback_gains))
    drv = LqrPreviewDriver(VirtualDriverParams(driver=p), U, gains=g)
    yp = _unit_preview(g)
    wheel = np.array([drv.steer(0.0, 0.0, yp).steer_wheel_angle_rad for _ in range(60)])
    t = T * np.arange(60)
    _, y_ref, _ = signal.lsim(signal.lti(*nms_transfer(p.nms)), np.ones(60), t)
    assert_allclose(wheel, y_ref, rtol=1e-9, atol=1e-12)
    assert_allclose(wheel[0], (1.0 / 9.0) ** 2, rtol=1e-12)   # c_lead: the feedthrough
    assert_allclose(wheel[-1], 1.0, atol=1e-3)                # N(0) = 1


def test_g_v_output_is_n_of_the_held_controller_output():
    """G_V: delta(k) = N(q) u_d(k) (ZOH) for any controller output sequence."""
    drv = _driver('G_V')
    v, om, yp = _inputs(50, seed=2)
    steps = [drv.steer(v[k], om[k], yp[k]) for k in range(50)]
    u = np.array([s.lqr_output_rad for s in steps])
    t = T * np.arange(50)
    _, y_ref, _ = signal.lsim(signal.lti(*nms_transfer(drv.params.driver.nms)), u, t,
                              interp=False)
    assert_allclose([s.steer_wheel_angle_rad for s in steps], y_ref, rtol=1e-9, atol=1e-12)


def test_noise_enters_after_the_nms_for_g_v_and_at_its_input_for_g_vi():
    """thesis_readings, "Where driver noise enters": G_V delta = N u_d + eta,
    G_VI-G_VIII delta = N (u_d + eta). With zero controller output the difference shows."""
    eta = [0.3, -0.2, 0.1]
    g5 = _driver('G_V', noise_source=_sequence(eta))
    out5 = [g5.steer(0.0, 0.0, np.zeros(NP + 1)).steer_wheel_angle_rad for _ in eta]
    assert_allclose(out5, eta, rtol=1e-15)
    g6 = _driver('G_VI', noise_source=_sequence(eta))
    first = g6.steer(0.0, 0.0, np.zeros(NP + 1))
    assert_allclose(first.steer_wheel_angle_rad, (1.0 / 9.0) ** 2 * 0.3, rtol=1e-12)
    assert first.nms_input_rad == 0.3 and first.noise_rad == 0.3
    # the entry can be moved: G_VI with noise at the steer adds it after the NMS
    g6s = _driver('G_VI', noise_source=_sequence(eta), noise_entry='steer')
    assert_allclose(g6s.steer(0.0, 0.0, np.zeros(NP + 1)).steer_wheel_angle_rad, 0.3,
                    rtol=1e-15)


def test_nms_in_plant_hands_back_the_nms_input_and_the_offset():
    """Eq. 3.37 coupling: the plant runs the NMS; the driver returns delta_nms to hold."""
    eta = [0.05, 0.05]
    drv = LqrPreviewDriver(VirtualDriverParams(driver=DriverParams('G_V')), U,
                           noise_source=_sequence(eta), nms_in_plant=True)
    yp = _unit_preview(drv.gains)
    step = drv.steer(0.0, 0.0, yp, nms_state=[0.2, 1.0])
    assert_allclose(step.held_input_rad, 1.0, rtol=1e-12)
    assert step.steer_offset_rad == 0.05
    nms = drv.params.driver.nms
    r = nms.omega_n / nms.omega_cut
    lead = np.array([1 - r * r, 2 * (nms.lead_damping - nms.damping * r) / nms.omega_cut])
    assert_allclose(step.steer_wheel_angle_rad, lead @ [0.2, 1.0] + r * r * 1.0 + 0.05,
                    rtol=1e-12)
    with pytest.raises(ConfigError, match=r'nms_in_plant needs nms_state=\[delta, delta_dot\]'):
        drv.steer(0.0, 0.0, yp)


def test_noisy_driver_draws_from_a_noise_generator():
    params = VirtualDriverParams(driver=DriverParams('G_I'),
                                 noise=NoiseParams(rms_rad=np.deg2rad(10.0)))
    drv = LqrPreviewDriver(params, U, rng=np.random.default_rng(3))
    gen = NoiseGenerator(params.noise, T, np.random.default_rng(3))
    for _ in range(5):
        step = drv.steer(0.0, 0.0, np.zeros(NP + 1))
        assert_allclose(step.noise_rad, gen.next(), rtol=1e-15)
        assert step.steer_wheel_angle_rad == step.noise_rad
    with pytest.raises(ConfigError, match='a noisy driver needs rng'):
        LqrPreviewDriver(params, U)


@pytest.mark.parametrize(('kwargs', 'match'), [
    ({'noise_entry': 'wheel'}, "unknown noise_entry 'wheel'; valid: steer, nms_input"),
    ({'noise_entry': 'nms_input'}, r'noise_entry nms_input needs an NMS model \(G_V-G_VIII\), '
                                   'not G_I'),
    ({'loop_delay_s': 0.07}, r'loop_delay_s \(0\.07 s\) must be a whole number \(>= 0\) of '
                             r'sample periods \(0\.05 s\)'),
    ({'loop_delay_s': -0.05}, 'loop_delay_s'),
    ({'loop_delay_s': 4.0}, r'loop_delay_s \(4\.0\) must be shorter than the preview'),
    ({'max_steer_rad': 0.0}, 'max_steer_rad must be > 0'),
])
def test_virtual_driver_params_reject_bad_values(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        VirtualDriverParams(driver=DriverParams('G_I'), **kwargs)


def test_noise_entry_defaults_per_model():
    assert VirtualDriverParams(driver=DriverParams('G_V')).resolved_noise_entry == 'steer'
    assert VirtualDriverParams(driver=DriverParams('G_VIII')).resolved_noise_entry == \
        'nms_input'
    assert VirtualDriverParams(driver=DriverParams('G_VII'),
                               noise_entry='steer').resolved_noise_entry == 'steer'


def test_steer_rejects_bad_inputs():
    drv = _driver('G_I')
    with pytest.raises(ConfigError, match=r'preview_offsets_m must have 81 values, got '
                                          r'shape \(80,\)'):
        drv.steer(0.0, 0.0, np.zeros(80))
    bad = np.zeros(NP + 1)
    bad[[3, 7]] = np.nan
    with pytest.raises(ConfigError, match='driver inputs must be finite.* 2 non-finite'):
        drv.steer(0.0, 0.0, bad)
    with pytest.raises(ConfigError, match='v=nan'):
        drv.steer(float('nan'), 0.0, np.zeros(NP + 1))


def test_whole_steps():
    assert whole_steps(0.2, 0.05, 'x') == 4
    assert whole_steps(0.0, 0.05, 'x') == 0
    with pytest.raises(ConfigError, match=r'tau_s \(0\.11 s\) must be a whole number'):
        whole_steps(0.11, 0.05, 'tau_s')
