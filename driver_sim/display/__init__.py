# SPDX-License-Identifier: Apache-2.0
"""What the subject sees, hears and drives with, without ROS: scene, camera, speedometer,
sound (speed tone and lane buzzer), desk input (mouse and keyboard) and game wheels."""
