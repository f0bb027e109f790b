# SPDX-License-Identifier: Apache-2.0
"""Simulate a virtual driver on a road, offline (Odhams 2006, sections 3.4, 4.2)."""

from __future__ import annotations

import argparse

import numpy as np

from driver_sim.cli.common import add_driver_arguments, driver_params_from, emit, load_vehicle
from driver_sim.cli.road import add_road_arguments, road_spec_from
from driver_sim.core.closed_loop import (
    NMS_COUPLINGS,
    SimulationResult,
    simulate_closed_loop,
    summarize,
)
from driver_sim.core.conventions import rad
from driver_sim.core.free_speed import FreeSpeedResult, simulate_free_speed
from driver_sim.core.lqr_driver import NOISE_ENTRIES, VirtualDriverParams
from driver_sim.core.noise import NOISE_COLOURS, NoiseParams
from driver_sim.errors import ConfigError
from driver_sim.io.memory import check_run_fits
from driver_sim.io.params_file import (
    params_for,
    speed_choice_from_mapping,
    virtual_driver_from_mapping,
)
from driver_sim.io.road_spec import build_road

__all__ = ['add_arguments', 'run', 'virtual_driver_from_args']


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``driver-sim simulate``."""
    add_driver_arguments(p)
    p.add_argument('--driver', metavar='YAML', default=None,
                   help='driver preset (params/drivers/*.yaml); replaces the model flags')
    add_road_arguments(p)
    p.add_argument('--speed-mps', type=float, default=20.0,
                   help='fixed speed U [m/s] (with --speed-choice: the start speed)')
    p.add_argument('--duration-s', type=float, default=100.0,
                   help='run length [s] (with --speed-choice: at most; the run ends at the '
                        "road's end)")
    p.add_argument('--speed-choice', metavar='YAML', default=None,
                   help='free speed: the driver chooses its speed and drives the pedals '
                        '(params/drivers/speed_choice_table_2_1.yaml; chapter 2)')
    p.add_argument('--delay-s', type=float, default=0.0, help='loop delay tau [s]')
    p.add_argument('--noise-deg', type=float, default=0.0,
                   help='driver noise RMS Xi(eta) [deg] (thesis base: 10)')
    p.add_argument('--noise-colour', choices=NOISE_COLOURS, default='M',
                   help='M (eq. 4.23) or white')
    p.add_argument('--noise-entry', choices=NOISE_ENTRIES, default=None,
                   help='where noise enters (default: the model\'s)')
    p.add_argument('--noise-seed', type=int, default=None,
                   help='noise seed (default: --seed + 1000)')
    p.add_argument('--nms-coupling', choices=NMS_COUPLINGS, default='continuous',
                   help='NMS in the plant (eq. 3.37) or held samples (the ROS graph)')
    p.add_argument('--substeps', type=int, default=1, help='vehicle steps per driver step')
    p.add_argument('--skip-s', type=float, default=0.0, help='warm-up left out of the summary')
    p.add_argument('--out', default=None,
                   help='write the time series: a .npz file, or a bag directory')
    p.add_argument('--json', action='store_true', help='one JSON line')


def virtual_driver_from_args(args: argparse.Namespace) -> VirtualDriverParams:
    """The driver of --driver or of the model/noise flags."""
    if args.driver:
        params, _ = virtual_driver_from_mapping(params_for(args.driver), source=args.driver)
        return params
    return VirtualDriverParams(
        driver=driver_params_from(args), loop_delay_s=args.delay_s,
        noise=NoiseParams(rms_rad=rad(args.noise_deg), colour=args.noise_colour),
        noise_entry=args.noise_entry)


def run(args: argparse.Namespace) -> int:
    """Simulate, summarise and optionally write the time series."""
    if not 0.0 < args.speed_mps < float('inf'):
        raise ConfigError(f'--speed-mps must be > 0, got {args.speed_mps!r}; the virtual '
                          'driver drives forwards at a fixed speed')
    if not 0.0 < args.duration_s < float('inf'):
        raise ConfigError(f'--duration-s must be a finite number > 0, got {args.duration_s!r}')
    vdp = virtual_driver_from_args(args)
    top_speed = args.speed_mps
    if args.speed_choice:
        top_speed = max(top_speed, 65.0)     # Appendix B: the car's top speed
    check_run_fits(duration_s=args.duration_s, sample_period_s=vdp.driver.sample_period_s,
                   road_length_m=top_speed * (args.duration_s + vdp.driver.preview_time_s),
                   flag=f'--duration-s {args.duration_s:g}')
    vehicle = load_vehicle(args.vehicle)
    seed = args.noise_seed if args.noise_seed is not None else args.seed + 1000
    rng = np.random.default_rng(seed)
    result: SimulationResult | FreeSpeedResult
    if args.speed_choice:
        sc = speed_choice_from_mapping(params_for(args.speed_choice).get('speed_choice'),
                                       source=args.speed_choice)
        if sc is None:
            raise ConfigError(f'{args.speed_choice} has no speed_choice: with enabled: true')
        need = sc.max_speed_mps * args.duration_s + 50.0
        road = build_road(road_spec_from(args, length_m=need))
        result = simulate_free_speed(road, vdp, sc, rng=rng, initial_speed_mps=args.speed_mps,
                                     max_duration_s=args.duration_s, vehicle=vehicle,
                                     substeps=max(args.substeps, 5))
        speed = float(np.mean(result.speed_mps))
    else:
        need = args.speed_mps * (args.duration_s + vdp.driver.preview_time_s) + 50.0
        road = build_road(road_spec_from(args, length_m=need))
        result = simulate_closed_loop(road, vdp, speed_mps=args.speed_mps,
                                      duration_s=args.duration_s, rng=rng, vehicle=vehicle,
                                      nms_coupling=args.nms_coupling, substeps=args.substeps)
        speed = args.speed_mps
    summary = summarize(result, vehicle_width_m=vehicle.vehicle_width_m, skip_s=args.skip_s)
    data = {'model': vdp.driver.model, 'q_y': vdp.driver.q_y, 'q_theta': vdp.driver.q_theta,
            'speed_mps': speed, 'free_speed': bool(args.speed_choice), 'road': road.name,
            'road_seed': args.seed, 'noise_seed': seed, **summary}
    if args.out:
        from driver_sim.io.simulation_file import write_simulation
        data['out'] = str(write_simulation(result, road, vdp, args.out,
                                           metadata={'road_seed': args.seed,
                                                     'noise_seed': seed}))
    text = (f"{vdp.driver.model} {{q_y={vdp.driver.q_y:g}, q_theta={vdp.driver.q_theta:g}}} "
            f"at {'a mean ' if args.speed_choice else ''}{speed:.4g} m/s on {road.name} "
            f"(seed {args.seed}), "
            f"{summary['duration_s']:.0f} s: RMS steer {summary['rms_steer_deg']:.2f} deg, "
            f"p95 |lateral error| {summary['p95_lateral_error_m']:.3f} m, "
            f"p95 |heading error| {summary['p95_heading_error_deg']:.2f} deg, "
            f"out of lane {summary['buzzer_time_s']:.1f} s")
    if args.out:
        text += f'\nwrote {data["out"]}'
    emit(data, as_json=args.json, text=text)
    return 0
