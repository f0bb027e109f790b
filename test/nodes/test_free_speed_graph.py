# SPDX-License-Identifier: Apache-2.0
"""Free-speed trials through the graph: the virtual driver on the pedals (chapter 2)."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import numpy as np
import pytest
from ros_helpers import PARAMS, new_domain_id

from driver_sim.cli import main
from driver_sim.core.free_speed import simulate_free_speed
from driver_sim.core.speed_models import surface_speed_mps
from driver_sim.experiment.runner import ExperimentRunner
from driver_sim.experiment.session import load_session
from driver_sim.io.params_file import (
    params_for,
    speed_choice_from_mapping,
    vehicle_from_mapping,
    virtual_driver_from_mapping,
)
from driver_sim.io.trial_data import load_trial

pytestmark = pytest.mark.ros

SPEED_CHOICE = PARAMS / 'drivers' / 'speed_choice_table_2_1.yaml'


def _session(tmp: Path, *, extra: str = '') -> Path:
    path = tmp / 'free_speed.yaml'
    path.write_text(textwrap.dedent(f"""\
        session: free_speed
        steering: virtual
        clock_mode: accelerated
        driver: {PARAMS / 'drivers' / 'typical.yaml'}
        speed_choice: {SPEED_CHOICE}
        vehicle: {PARAMS / 'vehicle.yaml'}
        warmup_s: 0.0
        initial_speed_mps: 20.0
        trials:
          - {{track: 1, speed_mps: 0.0, width_m: 3.2, {extra}
              road: {{kind: curve_180, radius_m: 94.0, straight_m: 300.0}}}}
        """))
    return path


@pytest.fixture(scope='module')
def free_run(tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp('free')
    session = load_session(_session(tmp))
    return ExperimentRunner(session, tmp / 'out', domain_id=new_domain_id()).run()[0]


def test_the_virtual_driver_drives_the_pedals_and_the_vehicle_answers(free_run):
    data = load_trial(free_run.bag_path)
    pedals, steer = data.stream('pedals'), data.stream('steer_cmd')
    assert pedals['time_s'].size == steer['time_s'].size > 300   # one per driver instant
    np.testing.assert_array_equal(pedals['time_s'], steer['time_s'])
    speed = data.stream('vehicle_state')['speed_mps']
    u_cc = float(surface_speed_mps(94.0, 3.2))                    # eq. 2.3, Table 2.1
    assert speed[0] == 20.0 and speed.max() > u_cc + 5.0           # sped up on the straight
    peak = int(np.argmax(speed[:speed.size // 2]))                # then slowed for the curve
    assert speed[peak:].min() < speed[peak] - 5.0 and pedals['throttle_ratio'].min() < 0.5
    assert data.metadata.speed_choice['a4_mps'] == 32.3
    assert data.road is not None and data.metadata.speed_mps == 0.0


def test_graph_matches_the_core_free_speed_drive_to_the_bit(free_run):
    """Lock-step waits for the steer and the pedals of each instant, the vehicle integrates
    RK4 at 2 ms like ``simulate_free_speed(substeps=25)``, and the node draws its noise
    from ``default_rng([seed, trial])``: so the recorded drive is the core's, exactly."""
    data = load_trial(free_run.bag_path)
    vdp, extra = virtual_driver_from_mapping(params_for(PARAMS / 'drivers' / 'typical.yaml'),
                                             source='typical')
    sc = speed_choice_from_mapping(params_for(SPEED_CHOICE)['speed_choice'], source='sc')
    vehicle = vehicle_from_mapping(params_for(PARAMS / 'vehicle.yaml'),
                                   source='vehicle.yaml')
    sim = simulate_free_speed(data.road, vdp, sc, rng=np.random.default_rng([extra['seed'], 0]),
                              substeps=25, vehicle=vehicle)
    steer = data.stream('steer_cmd')['steer_wheel_angle_rad']
    n = sim.time_s.size
    assert steer.size == n > 300           # the vehicle ends the trial where the core stops
    np.testing.assert_array_equal(steer, sim.steer_wheel_angle_rad)
    np.testing.assert_array_equal(data.stream('pedals')['throttle_ratio'], sim.throttle_ratio)
    vs = data.stream('vehicle_state')
    speed = vs['speed_mps'][::5]                                   # 100 Hz -> 20 Hz
    assert speed.size == n + 1             # and its last state is the end-of-road instant
    np.testing.assert_array_equal(speed[:n], sim.speed_mps)
    assert vs['tick'][-1] == 25 * n        # instant n: S_p0 within 1 m of the end


def test_speed_choice_command_reads_the_bag(free_run, capsys, tmp_path):
    csv_path = tmp_path / 'curves.csv'
    assert main(['speed-choice', str(free_run.bag_path), '--json', '--csv',
                 str(csv_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    (curve,) = out['curves']
    assert curve['radius_m'] == pytest.approx(94.0) and curve['width_m'] == 3.2
    assert curve['mean_speed_mps'] == pytest.approx(float(surface_speed_mps(94.0, 3.2)),
                                                    abs=1.0)
    assert out['fits']['surface'] == []          # one curve cannot fit eq. 2.3
    assert csv_path.read_text().splitlines()[0].startswith('bag,radius_m,width_m')


def test_a_free_speed_trial_ends_after_max_duration(tmp_path):
    """A driver who never reaches the end (here: stopped after 4 s) cannot hold the session."""
    session = load_session(_session(tmp_path, extra='max_duration_s: 4.0,'))
    outcome = ExperimentRunner(session, tmp_path / 'out', domain_id=new_domain_id()).run()[0]
    vs = load_trial(outcome.bag_path).stream('vehicle_state')
    assert vs['time_s'][-1] - vs['time_s'][0] == pytest.approx(4.0)  # whole driver periods
    assert vs['tick'][-1] == 2000               # 4 s at 500 Hz; the road needs ~25 s
