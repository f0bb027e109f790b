# SPDX-License-Identifier: Apache-2.0
"""What the subject sees, hears and drives with, without ROS (thesis 2.1.2-2.1.6).

`scene` builds the road world from a core Road as arrays, `camera` puts the driver's eye where
a vehicle state says, `speedometer` draws the dial, `frame_tag` stamps each frame, `screens`
says what to show between trials, `timing` summarises frame timing; `audio` synthesises the
speed tone and lane buzzer and `audio_output` plays them through SDL; `desk_input` (mouse and
keyboard) and `joystick` (game wheels) are the human inputs without a CAN wheel. `engine` is
the thin Panda3D layer that draws (imported only by who renders).
"""
