# SPDX-License-Identifier: Apache-2.0
"""The display node's sound and human input: parameter groups and publishers (thin).

Parameters (from the dataclasses of ``driver_sim.display``): ``sound.*`` (SoundParams),
``audio``, ``audio_block_s``, ``audio_device`` (AudioOutputParams), ``desk.*`` (DeskParams)
and ``joystick.*`` (JoystickParams). A human input source publishes ``steer_cmd``
(SteerCommand, source HUMAN) and ``pedals`` (Pedals) from its sampling thread at its
``rate_hz``, stamped with the node's clock when sampled, ``stale`` passed on, as the CAN
bridge does for the wheel: the vehicle's arbitration takes whichever human source runs.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node

from driver_sim.display.audio import SoundParams, SoundSynth
from driver_sim.display.audio_output import AudioOutput, AudioOutputParams
from driver_sim.display.desk_input import DeskInputPublisher, DeskParams, InputSample
from driver_sim.display.joystick import (
    JoystickInput,
    JoystickMapping,
    JoystickParams,
    default_mapping_path,
    parse_joystick_mapping,
)
from driver_sim.display.session_io import DisplaySession, InputParams
from driver_sim.display.view import DriverView
from driver_sim.io.mapping_file import read_mapping
from driver_sim.nodes import convert
from driver_sim.nodes.common import declare_group, publisher, subscription
from driver_sim.nodes.display_params import AUDIO, DESK, INPUT, JOYSTICK, SOUND
from driver_sim_msgs.msg import LateralError

__all__ = ['AUDIO', 'DESK', 'INPUT', 'JOYSTICK', 'SOUND', 'DisplaySound',
           'HumanInputPublishers', 'desk_input', 'display_session', 'joystick_input',
           'joystick_mapping', 'sound_output']

# The parameter groups live in nodes.display_params (no rclpy: the node schema reads them).

class HumanInputPublishers:
    """Publish each InputSample as steer_cmd (source HUMAN) and pedals (any thread).

    Parameters
    ----------
    node : Node
        The node the publishers belong to (real-time QoS: a human drives in real time).
    """

    def __init__(self, node: Node) -> None:
        self._node = node
        self._steer = publisher(node, 'steer_cmd', 'realtime')
        self._pedals = publisher(node, 'pedals', 'realtime')

    def __call__(self, sample: InputSample) -> None:
        steer, pedals = convert.human_input(sample,
                                            stamp_msg=self._node.get_clock().now().to_msg())
        self._steer.publish(steer)
        self._pedals.publish(pedals)


def desk_input(node: Node, params: DeskParams | None = None) -> DeskInputPublisher:
    """Declare ``desk.*`` (unless `params` were declared already) and build desk mode
    publishing on `node` (call its ``start``)."""
    p: DeskParams = params if params is not None else declare_group(node, DESK)
    return DeskInputPublisher(p, HumanInputPublishers(node))


def joystick_mapping(path: str = '') -> JoystickMapping:
    """Read and check a joystick mapping file ('': the shipped params/joystick_g29.yaml)."""
    doc, source = read_mapping(path or default_mapping_path(), what='joystick mapping',
                               parameter='joystick.mapping_file')
    return parse_joystick_mapping(doc, source)


def joystick_input(node: Node, params: JoystickParams | None = None) -> JoystickInput:
    """Declare ``joystick.*`` (unless `params` were declared already) and build the game
    wheel publishing on `node` (``start``)."""
    p: JoystickParams = params if params is not None else declare_group(node, JOYSTICK)
    return JoystickInput(joystick_mapping(p.mapping_file), p.rate_hz,
                         HumanInputPublishers(node), on_warning=node.get_logger().warning)


def sound_output(node: Node) -> tuple[SoundSynth, AudioOutput]:
    """Declare ``sound.*`` and ``audio*``; the synth (feed it ``set_state``) and its output.

    Call the output's ``start``: without a device it logs one warning and stays silent.
    """
    sound: SoundParams = declare_group(node, SOUND)
    audio: AudioOutputParams = declare_group(node, AUDIO)
    synth = SoundSynth(sound)
    return synth, AudioOutput(synth, audio, on_warning=node.get_logger().warning)


class DisplaySound:
    """The display node's sound: the tone follows the frames' vehicle state, the buzzer
    the ``lateral_error`` topic's ``lane_departure`` (subscribed here, newest only, so its
    onset does not wait for a frame).

    Parameters
    ----------
    node : Node
        The display node (``sound.*`` and ``audio*`` are declared on it).
    clock_mode : str, optional
        QoS mode of the subscription (a human drives in real time).

    Notes
    -----
    Add `frame_hook` to the node's frame hooks: it takes ``record.state.speed_mps`` of
    each presented frame. Call `close` when the node stops.
    """

    def __init__(self, node: Node, clock_mode: str = 'realtime') -> None:
        self.synth, self.output = sound_output(node)
        subscription(node, 'lateral_error', self._on_lateral_error, clock_mode,
                     newest_only=True)
        self.output.start()

    def _on_lateral_error(self, msg: LateralError) -> None:
        self.synth.set_state(out_of_lane=msg.lane_departure)

    def frame_hook(self, _node: Node, record: object) -> None:
        """After each frame: the speed of the state it showed (if any)."""
        state = getattr(record, 'state', None)
        if state is not None:
            self.synth.set_state(speed_mps=state.speed_mps)

    def close(self) -> None:
        """Stop the sound (idempotent)."""
        self.output.close()

    def diagnostics(self) -> dict[str, object]:
        """The output's counters for /diagnostics."""
        return self.output.diagnostics()


def display_session(node: Node, view: DriverView, engine: Any) -> tuple[DisplaySession,
                                                                         list[Any]]:
    """Declare ``input``, ``desk_script``, ``sound.*``, ``audio*``, ``desk.*`` and
    ``joystick.*``; start sound (`DisplaySound`) and the input; the session
    logic and what to close on the way out (each with ``close`` and ``diagnostics``).

    ``input: can`` publishes no ``steer_cmd`` (the CAN bridge does); ``desk`` takes the
    window's events, or a `desk_script`'s; every input watches Esc and the close button.
    """
    from driver_sim.display.desk_script import parse_desk_script
    from driver_sim.display.window_events import WindowEvents

    inp: InputParams = declare_group(node, INPUT)
    desk_params: DeskParams = declare_group(node, DESK)     # both declared always (the
    stick_params: JoystickParams = declare_group(node, JOYSTICK)   # schema); one is used
    sound = DisplaySound(node)
    closers: list[Any] = [sound]
    desk = None
    buttons: tuple[str, ...] = ()
    if inp.input == 'desk':
        desk = desk_input(node, desk_params)
        buttons = desk.input.params.buttons
        closers.append(desk)
    elif inp.input == 'joystick':
        closers.append(joystick_input(node, stick_params))
    events: Any = None
    if inp.desk_script:
        doc, source = read_mapping(inp.desk_script, what='desk script',
                                   parameter='desk_script')
        events = parse_desk_script(doc, source, width_px=view.params.width_px,
                                   max_steer_rad=desk.input.params.max_steer_rad if desk
                                   else 1.0)
    elif engine is not None:
        events = WindowEvents(engine, buttons)
    for c in closers[1:]:
        c.start()                   # (the sound started itself)
    return DisplaySession(view, sound=sound, desk=desk, events=events), closers
