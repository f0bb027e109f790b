# SPDX-License-Identifier: Apache-2.0
"""Print the LQR preview controller of a driver model (Odhams 2006, ch. 3)."""

from __future__ import annotations

import argparse

import numpy as np

from driver_sim.cli.common import add_driver_arguments, driver_params_from, emit, load_vehicle
from driver_sim.core.lqr_driver import whole_steps
from driver_sim.core.lqr_preview import LQR_SOLVERS, driver_gains
from driver_sim.core.stability import closed_loop_stability

__all__ = ['add_arguments', 'run']


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``driver-sim gains``."""
    add_driver_arguments(p)
    p.add_argument('--speed-mps', type=float, default=20.0, help='forward speed U [m/s]')
    p.add_argument('--solver', choices=LQR_SOLVERS, default='structured',
                   help='Riccati solver (default %(default)s)')
    p.add_argument('--loop-delay-s', type=float, default=0.0,
                   help='delay tau in the loop for the stability verdict [s]')
    p.add_argument('--json', action='store_true', help='one JSON line')


def run(args: argparse.Namespace) -> int:
    """Compute and print the gains; returns the exit status."""
    params = driver_params_from(args)
    vehicle = load_vehicle(args.vehicle)
    gains = driver_gains(params, args.speed_mps, vehicle, solver=args.solver)
    delay_steps = whole_steps(args.loop_delay_s, params.sample_period_s, '--loop-delay-s')
    stab = closed_loop_stability(gains, loop_delay_steps=delay_steps, vehicle=vehicle)
    state = {f'k_{n}': float(k) for n, k in zip(gains.feedback_names, gains.feedback_gains)}
    data = {
        'model': params.model, 'speed_mps': args.speed_mps, 'q_y': params.q_y,
        'q_theta': params.q_theta, 'sample_period_s': params.sample_period_s,
        'preview_time_s': params.preview_time_s, 'solver': gains.solver,
        'state_gains': state,
        'preview_gains': gains.preview_gains, 'preview_times_s': gains.preview_times_s,
        'preview_gains_frame': 'vehicle (eq. 3.16), nearest first, rad/m',
        'ground_frame_gains': {'k_y': float(gains.ground_state_gains[gains.internal.y_index]),
                               'k_theta': float(
                                   gains.ground_state_gains[gains.internal.theta_index])},
        'driver_frame_residual': {'k_y': gains.residual_k_y, 'k_theta': gains.residual_k_theta,
                                  'relative': gains.relative_residual},
        'closed_loop': {'stable': stab.stable, 'spectral_radius': stab.spectral_radius,
                        'loop_delay_s': args.loop_delay_s},
    }
    kp = gains.preview_gains
    lines = [f'{params.model} at {args.speed_mps:g} m/s, q_y={params.q_y:g}, '
             f'q_theta={params.q_theta:g} ({gains.solver} solver)',
             'state gains: ' + (', '.join(f'{k}={v:.5g}' for k, v in state.items()) or 'none'),
             f'preview gains: {kp.size} points over {params.preview_time_s:g} s, '
             f'min {kp.min():.4g} at {gains.preview_times_s[np.argmin(kp)]:.2f} s, '
             f'max {kp.max():.4g} at {gains.preview_times_s[np.argmax(kp)]:.2f} s [rad/m]',
             f"driver-frame residual: k_y'={gains.residual_k_y:.3g} rad/m, "
             f"k_theta'={gains.residual_k_theta:.3g} rad/rad "
             f'({100 * gains.relative_residual:.1f}% of the ground-frame gains)',
             f"closed loop with tau={args.loop_delay_s:g} s: "
             f"{'stable' if stab.stable else 'UNSTABLE'} "
             f'(spectral radius {stab.spectral_radius:.4f})']
    emit(data, as_json=args.json, text='\n'.join(lines))
    return 0
