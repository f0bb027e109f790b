# SPDX-License-Identifier: Apache-2.0
"""A node is ready for a trial only with both its road and its start event (no ROS)."""

from __future__ import annotations

import pytest

from driver_sim.sim.trial_readiness import TrialReadiness
from driver_sim.trial_info import TrialInfo


@pytest.mark.parametrize('road_first', [True, False])
def test_ready_once_when_both_are_in_whatever_their_order(road_first):
    r = TrialReadiness()
    info = TrialInfo(trial_index=3, warmup_s=2.0, speed_mps=20.0)
    first = r.on_road(3) if road_first else r.on_start(info)
    assert first is False and not r.complete
    assert r.info(3) == (None if road_first else info)
    assert (r.on_start(info) if road_first else r.on_road(3)) is True
    assert r.complete and r.info(3) is not None and r.info(3).warmup_s == 2.0
    assert r.on_road(3) is False and r.on_start(info) is False      # announced once


def test_a_new_trial_replaces_the_old_one():
    r = TrialReadiness()
    r.on_road(0)
    r.on_start(TrialInfo(trial_index=0, warmup_s=2.0))
    assert r.on_road(1) is False and not r.complete     # trial 0's start is not trial 1's
    assert r.info(1) is None and r.info(0) is None
    assert r.on_start(TrialInfo(trial_index=1, warmup_s=1.5)) is True
    assert r.info(1) is not None and r.info(1).warmup_s == 1.5


# -- matched streams ---------------------------------------------------------------------
RUN = ('vehicle_dynamics', 'virtual_driver', 'lateral_error_monitor', 'recorder',
       'experiment_runner')


def test_each_node_needs_the_streams_the_table_gives_it_within_the_run():
    from driver_sim.topics import matched_streams

    monitor = matched_streams('lateral_error_monitor', RUN)
    assert monitor.readers == {'vehicle_state': ('vehicle_dynamics',)}
    assert monitor.writers == {'lateral_error': ('recorder',)}
    vehicle = matched_streams('vehicle_dynamics', RUN)
    assert vehicle.writers['vehicle_state_sampled'] == ('virtual_driver', 'experiment_runner')
    assert vehicle.readers == {'steer_cmd': ('virtual_driver',), 'pedals': ('virtual_driver',)}
    recorder = matched_streams('recorder', RUN)
    assert set(recorder.readers) == {'vehicle_state', 'steer_cmd', 'pedals', 'torque_demand',
                                     'lateral_error', 'driver_internals', 'vehicle_pose'}
    assert not recorder.writers
    # nodes absent from the run are not waited for; standalone nothing is
    no_driver = matched_streams('vehicle_dynamics', ('vehicle_dynamics', 'recorder'))
    assert not no_driver.readers and set(no_driver.writers) == {
        'vehicle_state', 'torque_demand', 'vehicle_pose'}
    assert not matched_streams('recorder', ())


def _view(matched: int, *nodes: str):
    from driver_sim.sim.trial_readiness import EndpointView
    return EndpointView(matched, tuple(nodes))


def test_a_stream_is_matched_only_when_the_count_covers_every_listed_endpoint():
    from driver_sim.sim.trial_readiness import unmatched_streams
    from driver_sim.topics import matched_streams

    needs = matched_streams('lateral_error_monitor', RUN)
    reader = {'vehicle_state': _view(1, 'vehicle_dynamics')}
    assert unmatched_streams(needs, reader, {'lateral_error': _view(1, 'recorder')}) == ()
    # the recorder is not yet in the graph: an extra subscriber's match does not count
    (missing,) = unmatched_streams(needs, reader, {'lateral_error': _view(1, 'echo')})
    assert missing.startswith('lateral_error to recorder') and 'not discovered' in missing
    # both listed, only one matched (maybe the extra one): not yet
    (missing,) = unmatched_streams(needs, reader,
                                   {'lateral_error': _view(1, 'recorder', 'echo')})
    assert '1 of 2 matched' in missing
    assert unmatched_streams(needs, reader,
                             {'lateral_error': _view(2, 'recorder', 'echo')}) == ()
    # the reader side is checked the same way, and a missing endpoint is unmatched
    assert unmatched_streams(needs, {'vehicle_state': _view(0, 'vehicle_dynamics')},
                             {'lateral_error': _view(1, 'recorder')}) == (
        'vehicle_state from vehicle_dynamics (0 of 1 matched)',)
    assert unmatched_streams(needs, {}, {'lateral_error': _view(1, 'recorder')}) == (
        'vehicle_state from vehicle_dynamics (no endpoint)',)


def test_a_human_run_waits_for_its_steering_source_whichever_node_it_is():
    """Real time: the recorder's bag must have the human's steer_cmd from the trial's start
    (a desk session's bag once had it only from 1.68 s, after a 1 s warm-up, and could not
    be identified). The source is one of the virtual driver, the CAN bridge and the
    display's desk/joystick input; with ``input: can`` the display publishes no steer_cmd,
    so any one of those in the run suffices, but one must be discovered and matched."""
    from driver_sim.sim.trial_readiness import unmatched_streams
    from driver_sim.topics import MATCHING_NODES, matched_streams

    assert 'driver_display' not in MATCHING_NODES and 'can_bridge' not in MATCHING_NODES
    desk = ('vehicle_dynamics', 'lateral_error_monitor', 'recorder', 'driver_display',
            'experiment_runner')
    recorder = matched_streams('recorder', desk)
    assert recorder.readers['steer_cmd'] == ('driver_display',)
    assert recorder.readers['frame_timing'] == ('driver_display',)
    assert 'wheel_state' not in recorder.readers             # no CAN bridge in a desk run
    seen = {name: _view(1, *nodes) for name, nodes in recorder.readers.items()}
    assert unmatched_streams(recorder, seen, {}) == ()
    late = {**seen, 'steer_cmd': _view(0)}                  # the display not yet discovered
    assert unmatched_streams(recorder, late, {}) == (
        'steer_cmd from driver_display (driver_display not discovered)',)
    # input: can -- the bridge is the source; the display (also in the run) publishes none
    can = matched_streams('recorder', (*desk, 'can_bridge'))
    assert can.readers['steer_cmd'] == ('can_bridge', 'driver_display')
    assert can.readers['wheel_state'] == ('can_bridge',)
    seen = {name: _view(len(nodes), *nodes) for name, nodes in can.readers.items()}
    seen['steer_cmd'] = seen['pedals'] = _view(1, 'can_bridge')
    assert unmatched_streams(can, seen, {}) == ()
    seen['steer_cmd'] = _view(0)                            # neither discovered yet: wait
    (missing,) = unmatched_streams(can, seen, {})
    assert missing.startswith('steer_cmd from can_bridge, driver_display (can_bridge, '
                              'driver_display not discovered)')
    seen['steer_cmd'] = _view(0, 'can_bridge')               # discovered, not matched
    assert '0 of 1 matched' in unmatched_streams(can, seen, {})[0]
    # the vehicle waits for the source too; the writers' side is unchanged (all listed)
    vehicle = matched_streams('vehicle_dynamics', desk)
    assert vehicle.readers['steer_cmd'] == ('driver_display',)
    assert vehicle.writers['vehicle_state'] == ('lateral_error_monitor', 'recorder')
