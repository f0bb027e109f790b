# SPDX-License-Identifier: Apache-2.0
"""Tests of closed-loop stability, Odhams (2006) sections 3.4.3-3.4.7 (Figures 3.25-3.33)."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from numpy.testing import assert_allclose

from driver_sim.core.driver_model import DriverParams
from driver_sim.core.lqr_driver import LqrPreviewDriver, VirtualDriverParams
from driver_sim.core.lqr_preview import driver_gains
from driver_sim.core.nms import nms_lead_state_space
from driver_sim.core.preview import preview_offsets
from driver_sim.core.road_generators import straight_road
from driver_sim.core.stability import closed_loop_matrix, closed_loop_stability
from driver_sim.core.vehicle_dynamics import VehicleIntegrator, initial_state
from driver_sim.errors import ConfigError, DriverSimWarning

pytestmark = pytest.mark.filterwarnings(f'ignore::{DriverSimWarning.__module__}.'
                                        f'{DriverSimWarning.__name__}')

TAU_STEPS = 4   # tau = 0.2 s at T = 0.05 s (section 3.4)


@functools.cache
def _gains(model: str, speed: float):
    return driver_gains(DriverParams(model), speed, warn=False)


@pytest.mark.parametrize('coupling', ['continuous', 'held'])
def test_g_v_with_0_2_s_delay_is_unstable_at_50_mps_only(coupling):
    """Section 3.4.6: "When delay tau = 0.2 s is introduced, the closed loop is unstable"
    at 50 m/s; at 20 m/s the steer is "very oscillatory" but bounded (rho = 0.986)."""
    fast = closed_loop_stability(_gains('G_V', 50.0), loop_delay_steps=TAU_STEPS,
                                 nms_coupling=coupling)
    assert not fast.stable and fast.spectral_radius > 1.02
    slow = closed_loop_stability(_gains('G_V', 20.0), loop_delay_steps=TAU_STEPS,
                                 nms_coupling=coupling)
    assert slow.stable and slow.spectral_radius > 0.98     # lightly damped
    assert (slow.loop_delay_steps, slow.nms_coupling) == (TAU_STEPS, coupling)
    # without the delay G_V is stable at 50 m/s ("oscillatory steering ... even without delay")
    assert closed_loop_stability(_gains('G_V', 50.0), nms_coupling=coupling).stable


@pytest.mark.parametrize('speed', [20.0, 50.0])
@pytest.mark.parametrize('delay', [0, TAU_STEPS])
def test_g_i_is_stable_with_and_without_delay(speed, delay):
    """Section 3.4: G_I, the baseline, keeps control at both speeds with tau = 0 and 0.2 s."""
    s = closed_loop_stability(_gains('G_I', speed), loop_delay_steps=delay)
    assert s.stable and s.spectral_radius < 0.97


@pytest.mark.parametrize('model', ['G_III', 'G_IV', 'G_VI', 'G_VII', 'G_VIII'])
def test_other_models_keep_control_with_delay(model):
    """Sections 3.4.4, 3.4.5, 3.4.7: G_III ("able to keep control of the vehicle even with
    delay"), G_IV and the NMS models G_VI-G_VIII are stable with tau = 0.2 s."""
    for speed in (20.0, 50.0):
        assert closed_loop_stability(_gains(model, speed), loop_delay_steps=TAU_STEPS).stable


def test_g_ii_with_delay_is_the_least_damped_of_g_i_to_g_iv_at_50_mps():
    """Section 3.4.3 says G_II with tau = 0.2 s at 50 m/s is unstable. With the
    thesis_readings k1 = -B2/A22 (exact only for a neutral-steer vehicle) the loop here is
    marginally stable (rho = 0.996): instability is not asserted, only that G_II is the
    least damped of G_I..G_IV and within 1 % of the unit circle."""
    rho = {m: closed_loop_stability(_gains(m, 50.0), loop_delay_steps=TAU_STEPS)
           .spectral_radius for m in ('G_I', 'G_II', 'G_III', 'G_IV')}
    assert max(rho, key=rho.get) == 'G_II'
    assert rho['G_II'] > 0.99
    # without delay it is clearly stable
    assert closed_loop_stability(_gains('G_II', 50.0)).spectral_radius < 0.97


def _simulate_linearised(gains, delay: int, coupling: str, n: int, y0: float):
    """Straight road, small initial offset: the real driver, integrator and preview."""
    p = gains.params
    U = gains.speed_mps
    in_plant = p.has_nms and coupling == 'continuous'
    drv = LqrPreviewDriver(VirtualDriverParams(driver=p, loop_delay_s=delay * 0.05), U,
                           gains=gains, nms_in_plant=in_plant)
    filt = nms_lead_state_space(p.nms) if in_plant else None
    plant = VehicleIntegrator(step_s=0.05, speed_mps=U, steer_filter=filt)
    road = straight_road(5000.0, 3.5)
    state = initial_state(speed_mps=U, y_m=y0, filter_states=plant.filter_states)
    ys = []
    for _ in range(n):
        ys.append(state[1])
        pv = preview_offsets(road, state[0], state[1], state[2], speed_mps=U,
                             sample_period_s=0.05, preview_points=p.preview_points)
        step = drv.steer(state[3], state[4], pv.offsets_m,
                         nms_state=state[6:8] if in_plant else None)
        state = plant.step(state, step.held_input_rad, steer_offset=step.steer_offset_rad)
    return np.array(ys)


@pytest.mark.parametrize(('model', 'delay', 'coupling'), [
    ('G_I', 0, 'continuous'), ('G_II', TAU_STEPS, 'continuous'),
    ('G_IV', TAU_STEPS, 'continuous'), ('G_V', TAU_STEPS, 'continuous'),
    ('G_V', 2, 'held'), ('G_VII', TAU_STEPS, 'continuous'), ('G_VII', TAU_STEPS, 'held')])
def test_closed_loop_matrix_agrees_with_a_simulation(model, delay, coupling):
    """Iterating A_cl from a 1 cm offset reproduces the simulated lateral position.

    The simulation uses the nonlinear position (eq. 3.27) and preview (eq. 3.33); at 1 cm
    the second-order terms are ~1e-6 of the motion (achieved <= 6.7e-9 m over 8 s);
    asserted 1e-7 m.
    """
    gains = _gains(model, 20.0)
    y0, n = 0.01, 160
    A = closed_loop_matrix(gains, loop_delay_steps=delay, nms_coupling=coupling)
    z = np.zeros(A.shape[0])
    i_y = 4 if (gains.params.has_nms and coupling == 'continuous') else 2
    z[i_y] = y0
    ys = []
    for _ in range(n):
        ys.append(z[i_y])
        z = A @ z
    sim = _simulate_linearised(gains, delay, coupling, n, y0)
    assert np.max(np.abs(sim)) >= y0 and np.min(sim) < 0.5 * y0   # it does steer back
    assert_allclose(sim, ys, rtol=0, atol=1e-7)


def test_closed_loop_matrix_size_counts_delay_register_and_nms_states():
    assert closed_loop_matrix(_gains('G_I', 20.0)).shape == (4, 4)
    assert closed_loop_matrix(_gains('G_I', 20.0), loop_delay_steps=3).shape == (7, 7)
    assert closed_loop_matrix(_gains('G_IV', 20.0), loop_delay_steps=2).shape == (10, 10)
    assert closed_loop_matrix(_gains('G_VII', 20.0)).shape == (6, 6)
    assert closed_loop_matrix(_gains('G_VII', 20.0), nms_coupling='held').shape == (6, 6)


def test_bad_arguments_are_rejected():
    with pytest.raises(ConfigError, match="unknown nms_coupling 'sampled'; valid: continuous, "
                                          'held'):
        closed_loop_matrix(_gains('G_I', 20.0), nms_coupling='sampled')
    with pytest.raises(ConfigError, match='loop_delay_steps must be >= 0, got -1'):
        closed_loop_stability(_gains('G_I', 20.0), loop_delay_steps=-1)
