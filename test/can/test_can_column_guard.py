# SPDX-License-Identifier: Apache-2.0
"""The column guard (a passivity observer): exact energies, and the vehicle's spring/damper
closed over an injected loop delay, integrated frame by frame without a clock."""

from __future__ import annotations

import collections
from collections.abc import Callable

import numpy as np
import pytest

from driver_sim.can.bridge import BridgeParams
from driver_sim.can.column_guard import ColumnGuard
from driver_sim.can.emulator import ColumnParams, HandParams, WheelEmulator
from driver_sim.core.steering_column import column_torque_nm
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE
from driver_sim.errors import ConfigError

T_MAX = 15.0            # the bridge's max_torque_nm
FRAME_S = 0.002         # 500 Hz
DEFAULT_ENERGY_J = BridgeParams().guard_energy_j


def test_work_the_motor_does_beyond_a_passive_spring_trips_it_exactly():
    g = ColumnGuard(0.5, T_MAX)
    g.on_wheel(0.0, 0.0)
    for k in range(1, 60):              # 1 N m pushing the column from rest, 0.01 rad a frame
        tripped = g.on_wheel(0.01 * k, 1.0)
        assert g.generated_j == pytest.approx(0.01 * k)       # W(0, t) - T_max |delta(0)|
        if tripped:
            break
    assert k == 51 and g.tripped and g.trips == 1
    assert not g.on_wheel(0.6, 1.0)      # once per trip
    assert g.tripped
    g.arm()
    assert not g.tripped and g.trips == 1 and g.peak_generated_j == 0.0


@pytest.mark.parametrize('stiffness', [0.5, DEFAULT_VEHICLE.column_stiffness_nm_per_rad, 15.0])
def test_a_spring_giving_back_what_it_holds_never_trips_it_whatever_its_stiffness(stiffness):
    g = ColumnGuard(1e-3, T_MAX)
    d0 = min(1.0, T_MAX / stiffness)     # pushed out by the hand, held, let go
    angles = np.concatenate([np.linspace(0.0, d0, 200), np.full(500, d0),
                             np.linspace(d0, 0.0, 50)])
    for a in angles:
        g.on_wheel(float(a), -stiffness * float(a))
    assert not g.tripped and g.peak_generated_j == 0.0
    assert g._work == pytest.approx(0.0, abs=0.05 * stiffness * d0**2)   # all given back


def _delayed_loop(delay_s: float, hand: HandParams, *, duration_s: float = 6.0,
                  target: Callable[[float], float] | None = None) -> dict[str, float]:
    """The vehicle's -(K_col d + lambda_col d') returned to the emulated column `delay_s`
    later, saturated as the bridge does; the guard sees every frame and cuts the motor."""
    em = WheelEmulator(ColumnParams(), hand)
    guard = ColumnGuard(DEFAULT_ENERGY_J, T_MAX)
    line = collections.deque([0.0] * round(delay_s / FRAME_S))
    out = {'trip_s': np.inf, 'max_angle_rad': 0.0, 'max_frame_step_rad': 0.0}
    for k in range(round(duration_s / FRAME_S)):
        if target is not None:
            em.set_target(target(k * FRAME_S))
        line.append(float(np.clip(column_torque_nm(em.angle_rad, em.rate_radps), -T_MAX, T_MAX)))
        torque = 0.0 if guard.tripped else line.popleft()
        before = em.angle_rad
        em.step(FRAME_S, torque)
        out['max_frame_step_rad'] = max(out['max_frame_step_rad'], abs(em.angle_rad - before))
        if guard.on_wheel(em.angle_rad, torque):
            out['trip_s'] = em.t_s
        if not guard.tripped:
            out['max_angle_rad'] = max(out['max_angle_rad'], abs(em.angle_rad))
    out['peak_j'] = guard.peak_generated_j
    return out


HANDS = {
    'torque step 0.5 N m': (HandParams(mode='torque', amplitude=0.5, start_s=0.5), None),
    'torque sine 3 N m 2 Hz': (HandParams(mode='torque', profile='sine', amplitude=3.0,
                                          frequency_hz=2.0), None),
    'angle sine 1 rad 1 Hz': (HandParams(mode='angle', profile='sine', amplitude=1.0,
                                         frequency_hz=1.0), None),
    'held at 2 rad, let go': (HandParams(mode='track'), lambda t: 2.0 if t < 2.0 else 0.0),
}


@pytest.mark.parametrize('hand', HANDS)
@pytest.mark.parametrize('delay_s', [0.0, 0.01, 0.02])
def test_the_force_feedback_over_a_short_delay_never_trips_it(hand, delay_s):
    params, target = HANDS[hand]
    out = _delayed_loop(delay_s, params, target=target)
    assert out['trip_s'] == np.inf
    assert out['peak_j'] < 0.5 * DEFAULT_ENERGY_J


@pytest.mark.parametrize('hand', HANDS)
@pytest.mark.parametrize('delay_s', [0.06, 0.15, 0.4])
def test_a_loop_delayed_beyond_lambda_over_k_is_cut_once_it_pumped_energy_in(hand, delay_s):
    """tau > lambda_col / K_col = 50 ms: the delayed spring/damper pumps energy into the
    column; the guard cuts the motor after 0.25 J of it (and at most a frame's work)."""
    assert delay_s > (DEFAULT_VEHICLE.column_damping_nms_per_rad
                      / DEFAULT_VEHICLE.column_stiffness_nm_per_rad)
    params, target = HANDS[hand]
    out = _delayed_loop(delay_s, params, target=target)
    assert out['trip_s'] < 4.0
    assert DEFAULT_ENERGY_J < out['peak_j'] <= DEFAULT_ENERGY_J + T_MAX * out['max_frame_step_rad']


@pytest.mark.parametrize('delay_s', [0.06, 0.15])
def test_the_step_tests_runaway_is_cut_near_centre(delay_s):
    """The runaway of issue 9 (0.5 N m hand step, column to -5.5 rad): cut within 0.7 rad of
    centre, where the step alone would hold it at 0.11 rad; end stops at 7.9 rad."""
    out = _delayed_loop(delay_s, HANDS['torque step 0.5 N m'][0])
    assert out['trip_s'] < 2.0 and out['max_angle_rad'] < 0.7


def test_the_guard_names_a_bad_threshold():
    with pytest.raises(ConfigError, match='guard_energy_j'):
        BridgeParams(guard_energy_j=0.0)
    with pytest.raises(ConfigError, match='guard_energy_j'):
        ColumnGuard(-1.0, T_MAX)
    with pytest.raises(ConfigError, match='max_torque_nm'):
        ColumnGuard(1.0, float('inf'))
