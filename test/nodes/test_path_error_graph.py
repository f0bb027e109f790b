# SPDX-License-Identifier: Apache-2.0
"""The path-error speed-choice driver through the graph (issue 14, items 2 and 3).

A session of two free-speed trials on one 180-degree curve: the virtual driver chooses
the curve's speed from its predicted path error, learns from the curve, and chooses
again in the second trial with that experience, which it also writes to its experience
file. The recorded drives are the core's `simulate_free_speed` with the experience carried
from drive to drive, exactly.
"""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import numpy as np
import pytest
from ros_helpers import PARAMS, new_domain_id

from driver_sim.core.free_speed import simulate_free_speed
from driver_sim.core.path_error_speed import PathErrorExperience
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


def _speed_choice(tmp: Path) -> Path:
    """The shipped path-error speed choice, pessimistic (prior x 2), with a file."""
    text = (PARAMS / 'drivers' / 'speed_choice_path_error.yaml').read_text()
    text = text.replace('prior_scale: 1.0', 'prior_scale: 2.0')
    text = text.replace("experience_file: ''", f"experience_file: '{tmp / 'exp.json'}'")
    path = tmp / 'speed_choice.yaml'
    path.write_text(text)
    return path


@pytest.fixture(scope='module')
def learning_run(tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp('path_error')
    session = tmp / 'session.yaml'
    trial = ('{track: %d, speed_mps: 0.0, width_m: 2.8, '
             'road: {kind: curve_180, radius_m: 94.0, straight_m: 300.0}}')
    session.write_text(textwrap.dedent(f"""\
        session: path_error_learning
        steering: virtual
        clock_mode: accelerated
        driver: {PARAMS / 'drivers' / 'typical.yaml'}
        speed_choice: {_speed_choice(tmp)}
        vehicle: {PARAMS / 'vehicle.yaml'}
        warmup_s: 0.0
        initial_speed_mps: 20.0
        trials:
          - {trial % 1}
          - {trial % 2}
        """))
    outcomes = ExperimentRunner(load_session(session), tmp / 'out',
                                domain_id=new_domain_id()).run()
    return tmp, outcomes


def test_the_graph_learns_across_trials_as_the_core_does_to_the_bit(learning_run):
    tmp, outcomes = learning_run
    assert len(outcomes) == 2
    vdp, extra = virtual_driver_from_mapping(params_for(PARAMS / 'drivers' / 'typical.yaml'),
                                             source='typical')
    sc = speed_choice_from_mapping(params_for(tmp / 'speed_choice.yaml')['speed_choice'],
                                   source='sc')
    assert sc is not None and sc.model == 'path_error' and sc.path_error.prior_scale == 2.0
    vehicle = vehicle_from_mapping(params_for(PARAMS / 'vehicle.yaml'), source='vehicle')
    exp = PathErrorExperience.for_choice(sc.path_error)
    chosen = []
    for k, outcome in enumerate(outcomes):
        data = load_trial(outcome.bag_path)
        sim = simulate_free_speed(data.road, vdp, sc, vehicle=vehicle, substeps=25,
                                  rng=np.random.default_rng([extra['seed'], k]),
                                  experience=exp)
        steer = data.stream('steer_cmd')['steer_wheel_angle_rad']
        assert steer.size == sim.time_s.size > 300
        np.testing.assert_array_equal(steer, sim.steer_wheel_angle_rad)
        np.testing.assert_array_equal(data.stream('pedals')['throttle_ratio'],
                                      sim.throttle_ratio)
        assert data.metadata.speed_choice['model'] == 'path_error'
        chosen.append(float(sim.chosen_curve_speeds_mps[0]))
    assert exp.curves == 2
    # the pessimist learnt that its error is smaller than it feared, and went faster
    assert chosen[1] > chosen[0]
    saved = json.loads((tmp / 'exp.json').read_text())
    assert saved == json.loads(json.dumps(exp.to_dict()))
