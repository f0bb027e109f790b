# SPDX-License-Identifier: Apache-2.0
"""The driver_display node's parameter groups, read off the ``driver_sim.display``
dataclasses with the machinery of ``io.param_schema`` (no rclpy: the schema of
``io.node_schema`` imports this lazily, as it does ``nodes.can_params``).

``display`` (DisplayParams: ``display``, ``width_px``, ...), ``input`` (InputParams:
``input``, ``desk_script``), ``sound.*`` (SoundParams), ``audio`` (AudioOutputParams:
``audio``, ``audio_block_s``, ``audio_device``), ``desk.*`` (DeskParams) and
``joystick.*`` (JoystickParams).
"""

from __future__ import annotations

from driver_sim.display.audio import SoundParams
from driver_sim.display.audio_output import AudioOutputParams
from driver_sim.display.desk_input import DeskParams
from driver_sim.display.joystick import JoystickParams
from driver_sim.display.params import DisplayParams
from driver_sim.display.session_io import InputParams
from driver_sim.io.param_schema import ParamGroup, fields_of

__all__ = ['AUDIO', 'DESK', 'DISPLAY', 'DISPLAY_GROUPS', 'INPUT', 'JOYSTICK', 'SOUND']

#: Every DisplayParams field is a parameter of the node.
DISPLAY = ParamGroup('display', fields_of(DisplayParams), lambda v: DisplayParams(**v))
#: Which human input the display runs (``input: can|desk|joystick``, ``desk_script``).
INPUT = ParamGroup('input', fields_of(InputParams), lambda v: InputParams(**v))
#: The speed tone and the lane buzzer (``sound.*``): builds a SoundParams.
SOUND = ParamGroup('sound', fields_of(SoundParams), lambda v: SoundParams(**v),
                   prefix='sound.')
#: Where the sound goes (``audio: on|none``, ``audio_block_s``, ``audio_device``).
AUDIO = ParamGroup('audio', fields_of(AudioOutputParams), lambda v: AudioOutputParams(**v))
#: Desk mode (``desk.*``): builds a DeskParams.
DESK = ParamGroup('desk', fields_of(DeskParams), lambda v: DeskParams(**v), prefix='desk.')
#: A game wheel or joystick (``joystick.*``): builds a JoystickParams.
JOYSTICK = ParamGroup('joystick', fields_of(JoystickParams), lambda v: JoystickParams(**v),
                      prefix='joystick.')
#: Every group the node declares (its schema in ``io.node_schema``).
DISPLAY_GROUPS = (DISPLAY, INPUT, SOUND, AUDIO, DESK, JOYSTICK)
