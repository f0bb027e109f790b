# SPDX-License-Identifier: Apache-2.0
"""The demo hardware-path session through the experiment runner, as real processes.

virtual_driver (remapped to hand_target) -> wheel_emulator -CAN-> can_bridge -> vehicle,
and the force feedback back; the bag must show a human-steered trial with fresh input.
"""

from __future__ import annotations

import numpy as np
import pytest
from ros_helpers import PARAMS, new_domain_id

from driver_sim.experiment.runner import ExperimentRunner
from driver_sim.experiment.session import load_session
from driver_sim.io.bag import iter_raw, typestore
from driver_sim.io.trial_data import load_trial

pytestmark = pytest.mark.ros


def test_demo_hardware_path_session_drives_a_trial_through_can(tmp_path):
    session = load_session(PARAMS / 'experiments' / 'demo_hardware_path.yaml')
    outcomes = ExperimentRunner(session, tmp_path, domain_id=new_domain_id()).run()
    assert len(outcomes) == 1
    data = load_trial(outcomes[0].bag_path)
    vs, steer = data.stream('vehicle_state'), data.stream('steer_cmd')
    duration = outcomes[0].trial.duration_s
    # real-time smoke bounds a loaded 2-core machine meets: half the nominal rates, and the
    # wheel's input fresh most of the time (the rates: bench/can_latency.py)
    assert vs['tick'].size > 0.5 * duration * 500
    assert not vs['steer_input_stale'][0]       # the trial started on a live wheel
    assert np.mean(vs['steer_input_stale']) < 0.2               # the wheel kept up
    assert np.all(steer['source'] == 0)                         # SOURCE_HUMAN: via CAN
    # steer_cmd is best effort (the newest matters): at load 11 on 2 cores the recorder
    # kept ~100 Hz of the bridge's 500 Hz; every frame is forwarded (test_can_bridge_node)
    assert steer['time_s'].size > 0.1 * duration * 500
    assert np.max(np.diff(steer['time_s'])) < 0.5               # through the whole trial
    assert np.sqrt(np.mean(vs['steer_wheel_angle_rad'] ** 2)) > 0.01   # someone steered
    hands = data.stream('driver_internals')                      # the hands' driver
    assert hands['time_s'].size > 0.5 * duration * 20
    assert data.metadata.node_parameters['wheel_emulator']['hand_mode'] == 'track'
    ts = typestore()
    lost = [int(kv.value) for topic, typ, _, raw in iter_raw(outcomes[0].bag_path)
            if topic == '/diagnostics'
            for s in ts.deserialize_cdr(raw, typ).status if s.name == 'can_bridge'
            for kv in s.values if kv.key == 'frames_lost']
    assert lost and lost[-1] == 0
