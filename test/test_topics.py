# SPDX-License-Identifier: Apache-2.0
"""The topic table (no ROS): the bag reader's types are the table's, and all decode."""

from __future__ import annotations

import pytest

from driver_sim.errors import ConfigError
from driver_sim.io.bag import TOPIC_TYPES, typestore
from driver_sim.topics import (
    QOS_CLASSES,
    RECORDED_TOPICS,
    TOPICS,
    QosSpec,
    Topic,
    bag_name,
    qos_spec,
    table_name,
    topic,
)


def test_the_bag_reader_knows_exactly_the_recorded_topics_with_the_tables_types():
    assert list(TOPIC_TYPES) == list(RECORDED_TOPICS)
    assert all(TOPIC_TYPES[n] == TOPICS[n].type for n in RECORDED_TOPICS)
    assert {'trial', 'road', 'vehicle_state', 'lateral_error', 'steer_cmd'} <= set(TOPIC_TYPES)
    assert 'step_ack' not in TOPIC_TYPES and '/clock' not in TOPIC_TYPES


def test_every_type_in_the_table_is_known_to_the_offline_typestore():
    store = typestore()
    missing = [t.type for t in TOPICS.values() if t.type not in store.types]
    assert not missing


def test_road_and_trial_events_are_latched_and_the_streams_are_streams():
    assert {n for n, t in TOPICS.items() if t.qos == 'latched'} == {
        'trial', 'road', 'road_markers', 'road_path'}
    assert TOPICS['step_ack'].qos == 'ack'
    assert all(TOPICS[n].qos == 'stream' for n in (
        'vehicle_state', 'vehicle_state_sampled', 'steer_cmd', 'pedals', 'torque_demand',
        'lateral_error', 'driver_internals', 'wheel_state', 'frame_timing'))
    assert all(t.qos in QOS_CLASSES and t.rate for t in TOPICS.values())


def test_unknown_topics_and_qos_classes_are_errors_naming_them():
    with pytest.raises(ConfigError, match=r"unknown topic 'vehicle_sate'; known: trial, road"):
        topic('vehicle_sate')
    with pytest.raises(ConfigError, match=r"QoS class must be one of .*, got 'fast'"):
        Topic('x', 'std_msgs/msg/Empty', 'fast', 'never')


def test_the_nodes_that_wait_for_matched_streams_are_the_tables():
    from driver_sim.topics import MATCHING_NODES

    assert MATCHING_NODES == ('driver_identifier', 'lateral_error_monitor', 'recorder',
                              'vehicle_dynamics', 'virtual_driver')


def test_the_qos_numbers_of_each_class_and_mode():
    """The profiles the nodes create and the bags record as offered (one table)."""
    assert qos_spec('stream', 'realtime') == QosSpec('best_effort', 'volatile', 200)
    assert qos_spec('stream', 'accelerated') == QosSpec('reliable', 'volatile', 2000)
    for mode in ('realtime', 'accelerated'):
        assert qos_spec('latched', mode) == QosSpec('reliable', 'transient_local', 1)
        assert qos_spec('ack', mode) == QosSpec('reliable', 'transient_local', 100)
        assert qos_spec('default', mode) == QosSpec('reliable', 'volatile', 10)
    with pytest.raises(ConfigError, match="unknown QoS class 'bulk'"):
        qos_spec('bulk', 'realtime')
    with pytest.raises(ConfigError, match="clock mode must be realtime or accelerated"):
        qos_spec('stream', 'offline')


def test_bag_names_are_absolute_and_map_back_to_the_table():
    for name in TOPICS:
        assert bag_name(name).startswith('/') and table_name(bag_name(name)) == name
        assert table_name(name) == name                    # older bags: relative names
    assert bag_name('/diagnostics') == '/diagnostics'
    assert table_name('/some/other') == '/some/other'
