# SPDX-License-Identifier: Apache-2.0
"""Online driver modelling: identification while the trial runs (no ROS here)."""
