# SPDX-License-Identifier: Apache-2.0
"""The simulator's steering wheel and pedals on a CAN bus, without ROS.

``protocol``: a DBC file plus a role mapping (``params/can/*.yaml``) -> SI values and back.
``watchdog``: timeouts, rolling counters and frame rates of a frame stream.
``torque_limiter``: magnitude and slew limits of the torque sent to the motor.
``link``: a python-can bus with its own receive thread, send retries and reopening.
``periodic``: a drift-free fixed-rate thread (the 500 Hz loops).
``bridge``: the host side (can_bridge); ``device`` + ``emulator``: an emulated wheel.
``fault_injection``: a virtual bus that can be unplugged or made to fail, for drills.
"""
