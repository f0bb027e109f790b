# SPDX-License-Identifier: Apache-2.0
"""The display node's human input and sound wiring (nodes.display_io, convert.human_input):
desk events injected into the publisher give steer_cmd (source HUMAN) and pedals on the
graph, read back by another participant; parameters are declared from the dataclasses."""

from __future__ import annotations

import math
from typing import Any

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message

from driver_sim.display.desk_input import DeskEvent, InputSample
from driver_sim.errors import ConfigError
from driver_sim.io.bag import typestore
from driver_sim.nodes import convert
from driver_sim.nodes.common import qos_profile
from driver_sim.nodes.display_io import desk_input, sound_output
from driver_sim.topics import topic
from driver_sim_msgs.msg import Pedals, SteerCommand

pytestmark = pytest.mark.ros


def _wire(msg: Any) -> Any:
    return deserialize_message(serialize_message(msg), type(msg))


@pytest.mark.parametrize('stale', [False, True])
def test_human_input_gives_the_messages_the_can_bridge_sends(stale):
    sample = InputSample(1.0, 0.25, -1.5, 0.4, 0.1, stale)
    steer, pedals = convert.human_input(sample, stamp_msg=convert.stamp(12.5))
    steer, pedals = _wire(steer), _wire(pedals)
    assert steer.source == SteerCommand.SOURCE_HUMAN
    assert (steer.steer_wheel_angle_rad, steer.steer_wheel_rate_radps, steer.stale) == \
        (0.25, -1.5, stale)
    assert (pedals.throttle_ratio, pedals.brake_ratio, pedals.stale) == (0.4, 0.1, stale)
    assert convert.seconds(steer.header.stamp) == convert.seconds(pedals.header.stamp) == 12.5
    off = typestore().deserialize_cdr(serialize_message(pedals), 'driver_sim_msgs/msg/Pedals')
    assert off.stale == stale and off.throttle_ratio == 0.4


def test_desk_events_reach_the_graph_as_steer_cmd_and_pedals(probe):
    steer = probe.collect(SteerCommand, 'steer_cmd', qos_profile(topic('steer_cmd').qos,
                                                                 'realtime'))
    pedals = probe.collect(Pedals, 'pedals', qos_profile(topic('pedals').qos, 'realtime'))
    node = Node('driver_display', context=probe.context, parameter_overrides=[
        Parameter('desk.max_steer_rad', value=2.0), Parameter('desk.rate_hz', value=150.0)])
    desk = desk_input(node)
    try:
        assert desk.input.params.max_steer_rad == 2.0
        assert node.get_parameter('desk.throttle_buttons').value == 'arrow_up w mouse1'
        assert 'rad' in node.describe_parameter('desk.max_steer_rad').description
        desk.on_frame([DeskEvent.pointer(200.0, 800.0), DeskEvent.press('w')])
        desk.start()
        probe.spin_until(lambda: any(m.steer_wheel_angle_rad == pytest.approx(1.0)
                                     for m in steer), 30.0, 'steer_cmd of the pointer')
        probe.spin_until(lambda: any(m.throttle_ratio > 0.1 for m in pedals), 30.0,
                         'the throttle rising')
        desk.on_frame([DeskEvent.pointer(600.0, 800.0), DeskEvent.release('w'),
                       DeskEvent.press('s')])
        probe.spin_until(lambda: steer[-1].steer_wheel_angle_rad == pytest.approx(-1.0)
                         and pedals[-1].brake_ratio > 0.1, 30.0, 'the pointer right, brake')
    finally:
        desk.close()
        node.destroy_node()
    assert all(m.source == SteerCommand.SOURCE_HUMAN for m in steer)
    assert not any(m.stale for m in steer[:5])
    t = [convert.seconds(m.header.stamp) for m in steer]
    assert all(b >= a for a, b in zip(t, t[1:]))
    assert pedals[-1].throttle_ratio < max(m.throttle_ratio for m in pedals)  # released


def test_bad_desk_parameters_stop_the_node_with_the_name(probe):
    node = Node('driver_display_bad', context=probe.context,
                parameter_overrides=[Parameter('desk.rate_hz', value=50.0)])
    try:
        with pytest.raises(ConfigError, match="parameter 'desk.rate_hz'.*out of range"):
            desk_input(node)
    finally:
        node.destroy_node()


def test_sound_parameters_are_declared_and_audio_none_is_silent_without_warning(probe):
    node = Node('driver_display_sound', context=probe.context, parameter_overrides=[
        Parameter('audio', value='none'), Parameter('sound.hz_per_mps', value=8.0)])
    try:
        synth, out = sound_output(node)
        assert synth.params.hz_per_mps == 8.0
        assert node.get_parameter('sound.base_hz').value == 60.0
        assert out.start() is False and out.active is False
        synth.set_state(speed_mps=20.0)
        assert math.isfinite(float(synth.render(480).sum()))
    finally:
        node.destroy_node()


def test_the_display_parameter_groups_check_files_as_the_others_do():
    from driver_sim.nodes.display_io import AUDIO, DESK, JOYSTICK, SOUND
    for group in (SOUND, AUDIO, DESK, JOYSTICK):
        for p in group.params:
            assert p.meta.unit == '' or f'[{p.meta.unit}]' in p.description
    assert SOUND.load({'hz_per_mps': 8.0}, source='f.yaml').hz_per_mps == 8.0
    with pytest.raises(ConfigError, match='unknown key\\(s\\) volume; valid keys: '
                                          'sample_rate_hz, base_hz'):
        SOUND.load({'volume': 1.0}, source='f.yaml')
    with pytest.raises(ConfigError, match='base_hz must be a float, got 60; write 60.0'):
        SOUND.load({'base_hz': 60}, source='f.yaml')
    with pytest.raises(ConfigError, match='audio must be one of on, none'):
        AUDIO.load({'audio': 'loud'}, source='f.yaml')
    assert DESK.load({}, source='f.yaml').rate_hz == 200.0


def test_the_joystick_input_reads_its_mapping_file_by_parameter(probe, tmp_path):
    from driver_sim.nodes.display_io import joystick_input, joystick_mapping
    assert joystick_mapping().device == 'G29'
    node = Node('driver_display_joy', context=probe.context, parameter_overrides=[
        Parameter('joystick.mapping_file', value=str(tmp_path / 'missing.yaml'))])
    try:
        with pytest.raises(ConfigError, match='give joystick.mapping_file an existing YAML'):
            joystick_input(node)
    finally:
        node.destroy_node()
    node = Node('driver_display_joy2', context=probe.context)
    try:
        joy = joystick_input(node)
        assert joy.mapping.device == 'G29' and joy.sampler.period_s == pytest.approx(0.005)
    finally:
        node.destroy_node()


def test_display_sound_follows_frames_and_the_lateral_error_topic(probe):
    from types import SimpleNamespace

    from driver_sim.display.audio import tone_hz
    from driver_sim.nodes.common import publisher
    from driver_sim.nodes.display_io import DisplaySound
    from driver_sim_msgs.msg import LateralError

    node = Node('driver_display_snd', context=probe.context,
                parameter_overrides=[Parameter('audio', value='none')])
    probe.executor.add_node(node)
    pub = publisher(probe.node, 'lateral_error', 'realtime')
    sound = DisplaySound(node)
    try:
        sound.frame_hook(node, SimpleNamespace(state=SimpleNamespace(speed_mps=30.0)))
        sound.frame_hook(node, SimpleNamespace(state=None))     # a frame with no state yet
        assert sound.synth._target_hz == pytest.approx(tone_hz(sound.synth.params, 30.0))

        def buzzing_after(flag: bool) -> bool:
            pub.publish(LateralError(lane_departure=flag))
            sound.synth.render(480)
            return sound.synth.buzzing == flag

        probe.spin_until(lambda: buzzing_after(True), 30.0, 'the buzzer on')
        probe.spin_until(lambda: buzzing_after(False), 30.0, 'the buzzer off')
    finally:
        sound.close()
        probe.executor.remove_node(node)
        node.destroy_node()
