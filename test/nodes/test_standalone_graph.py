# SPDX-License-Identifier: Apache-2.0
"""The graph the launch file starts (`experiment.standalone`), run as real processes.

No runner: the road server publishes the trial's road at start, the vehicle starts on it,
the virtual driver steers, the recorder records until it is stopped (Ctrl-C of a launch).
"""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from ros_helpers import PARAMS

from driver_sim.experiment.processes import ProcessGroup, isolated_env
from driver_sim.experiment.standalone import standalone_graph
from driver_sim.io.bag_paths import find_bags
from driver_sim.io.road_spec import build_road
from driver_sim.io.trial_data import load_trial

pytestmark = pytest.mark.ros


def _recorded(diags: list, topic: str) -> int:
    n = 0
    for msg in diags:
        for s in msg.status:
            if s.name == 'recorder':
                n = max([n] + [int(kv.value) for kv in s.values
                               if kv.key == f'messages_{topic}'])
    return n


@pytest.mark.parametrize('clock', ['accelerated', 'realtime'])
def test_the_launch_graph_drives_and_records_without_a_runner(clock, domain_id, probe,
                                                             tmp_path):
    graph = standalone_graph(session=str(PARAMS / 'experiments' / 'demo.yaml'), trial='1',
                             clock=clock, out_dir=str(tmp_path / 'bags'))
    diags = probe.collect(DiagnosticArray, '/diagnostics', 50)
    group = ProcessGroup(isolated_env(domain_id, tmp_path / 'ros'), tmp_path / 'logs')
    try:
        for exe, args in graph.commands:
            group.start(exe, args)
        probe.spin_until(lambda: (group.check(), _recorded(diags, 'steer_cmd') >= 40)[1],
                         90.0, 'the recorder to record 40 steering commands (2 s)')
    finally:
        codes = group.stop()                     # SIGINT, as Ctrl-C of a launch
    assert all(c == 0 for c in codes.values()), codes
    (bag,) = find_bags([tmp_path / 'bags']).bags
    data = load_trial(bag)
    vs = data.stream('vehicle_state')
    assert vs['time_s'].size >= 200 and np.all(np.diff(vs['time_s']) > 0)
    trial = graph.session.trials[0]
    assert np.all(vs['speed_mps'] == trial.speed_mps) and trial.speed_mps == 25.0
    assert data.stream('steer_cmd')['time_s'].size >= 40
    assert trial.road.seed == 102 and data.road is not None      # demo.yaml's track 2
    np.testing.assert_allclose(data.road.heading_rad, build_road(trial.road).heading_rad)
