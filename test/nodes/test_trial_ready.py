# SPDX-License-Identifier: Apache-2.0
"""The monitor and the virtual driver acknowledge a trial only with its road and its start.

The road (road_server) and the start event (runner) come on two topics from two writers,
in either order; the vehicle starts on the acknowledgements, so a node that acknowledged on
the road alone could see the trial's first states before its warm-up and speed.
"""

from __future__ import annotations

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.duration import Duration
from ros_helpers import PARAMS

from driver_sim.core.road_generators import straight_road
from driver_sim.nodes import convert
from driver_sim.nodes.common import ACK_QOS, ACK_TOPIC, LATCHED_QOS
from driver_sim.trial_info import TrialInfo
from driver_sim_msgs.msg import Road, StepAck, TrialEvent

pytestmark = pytest.mark.ros
NODES = ('lateral_error_monitor', 'virtual_driver')


def _reports(diags: list[DiagnosticArray], name: str) -> int:
    return sum(1 for a in diags for st in a.status if st.name == name)


def _message(diags: list[DiagnosticArray], name: str) -> str | None:
    msgs = [st.message for a in diags for st in a.status if st.name == name]
    return msgs[-1] if msgs else None


def test_ready_needs_both_the_road_and_the_start_event(nodes, probe):
    acks = probe.collect(StepAck, ACK_TOPIC, ACK_QOS)
    diags = probe.collect(DiagnosticArray, '/diagnostics', 50)
    vehicle = ('--params-file', str(PARAMS / 'vehicle.yaml'))
    nodes.start('lateral_error_monitor', *vehicle, '-p', 'clock_mode:=accelerated')
    nodes.start('virtual_driver', *vehicle, '--params-file',
                str(PARAMS / 'drivers' / 'typical.yaml'), '-p', 'clock_mode:=accelerated')
    road = probe.node.create_publisher(Road, 'road', LATCHED_QOS)
    road.publish(convert.road_msg(straight_road(500.0, 3.5), trial_index=4,
                                  vehicle_width_m=2.0, t_s=0.0))
    up = lambda: {s.name for a in diags for s in a.status} >= set(NODES)  # noqa: E731
    probe.spin_until(up, 30.0, 'both nodes up')
    # the road is theirs: both readers acknowledged it, the monitor reports its trial, and
    # each node has sent two more reports (from the executor that handles the road) since
    probe.spin_until(lambda: road.get_subscription_count() >= 2, 30.0, 'both on the road')
    assert road.wait_for_all_acked(Duration(seconds=30))
    seen = {n: _reports(diags, n) for n in NODES}
    probe.spin_until(lambda: all(_reports(diags, n) >= seen[n] + 2 for n in NODES)
                     and _message(diags, 'lateral_error_monitor') == 'trial 4', 30.0,
                     'both nodes past the road')
    ready = lambda: {a.node_name for a in acks if a.status == 'ready'  # noqa: E731
                     and a.trial_index == 4}
    assert ready() == set()
    trial = probe.node.create_publisher(TrialEvent, 'trial', LATCHED_QOS)
    trial.publish(convert.trial_event(TrialInfo(session='s', trial_index=4, speed_mps=20.0,
                                                warmup_s=2.0), event='start'))
    probe.spin_until(lambda: ready() == set(NODES), 10.0, 'both ready for trial 4')
    assert sum(a.status == 'ready' for a in acks) == 2            # once each
