# SPDX-License-Identifier: Apache-2.0
"""Recorded trials -> analysis inputs and results, without ROS.

The room between the bag reader (``driver_sim.io``) and the numerics (``driver_sim.core``,
``driver_sim.identification``): it takes a loaded trial apart into what an analysis needs.

* `trial_identification`: a fixed-speed trial -> ``IdentificationData`` (chapter 4, 5.1.2).
* `trial_curves`: a free-speed trial -> one ``CurveObservation`` per curve (section 2.2).
"""
