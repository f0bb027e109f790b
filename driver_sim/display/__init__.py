# SPDX-License-Identifier: Apache-2.0
"""The subject's view (thesis sections 2.1.2, 2.1.3, 2.1.5): scene, camera, speedometer.

ROS-free, like core: `scene` builds the road world from a core Road as arrays, `camera`
puts the driver's eye where a vehicle state says, `speedometer` draws the dial, `frame_tag`
stamps each frame, `screens` says what to show between trials, `timing` summarises frame
timing. `engine` is the thin Panda3D layer that draws them (imported only by who renders).
"""
