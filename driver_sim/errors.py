# SPDX-License-Identifier: Apache-2.0
"""Exceptions and warnings raised by driver_sim.

The tree::

    DriverSimError
    ├── ConfigError(DriverSimError, ValueError)          bad parameter, YAML key, CLI flag
    ├── ModelError(DriverSimError, ValueError)           a model cannot be built as asked
    ├── RoadError(DriverSimError, ValueError)            a road is malformed or too short
    ├── BagFormatError(DriverSimError, ValueError)       a bag is corrupt or lacks a topic
    ├── IdentificationError(DriverSimError, RuntimeError)  an identification produced no result
    ├── HardwareError(DriverSimError, RuntimeError)      a device or bus failed
    ├── ExperimentError(DriverSimError, RuntimeError)    a session could not be completed
    └── NodeCrashedError(DriverSimError, RuntimeError)   a node process exited while needed

    DriverSimWarning(UserWarning)                        a result exists but is doubtful

Every message names what was wrong, the offending value and what to do about it.
"""

from __future__ import annotations

__all__ = [
    'BagFormatError',
    'ConfigError',
    'DriverSimError',
    'DriverSimWarning',
    'ExperimentError',
    'HardwareError',
    'IdentificationError',
    'ModelError',
    'NodeCrashedError',
    'RoadError',
]


class DriverSimError(Exception):
    """Base class of every error raised on purpose by driver_sim."""


class ConfigError(DriverSimError, ValueError):
    """A parameter, YAML key or command-line value is missing or out of range."""


class ModelError(DriverSimError, ValueError):
    """A driver or vehicle model cannot be built with the values given."""


class RoadError(DriverSimError, ValueError):
    """A road is malformed (non-finite values, too short, unsorted distances)."""


class BagFormatError(DriverSimError, ValueError):
    """A bag cannot be read, or lacks a topic or field that is needed."""


class IdentificationError(DriverSimError, RuntimeError):
    """An identification could not produce any result."""


class HardwareError(DriverSimError, RuntimeError):
    """A CAN bus or device failed in a way the caller must handle."""


class ExperimentError(DriverSimError, RuntimeError):
    """A session could not be completed (the runner wraps the error that stopped it)."""


class NodeCrashedError(DriverSimError, RuntimeError):
    """A node process exited while it was needed."""


class DriverSimWarning(UserWarning):
    """A result was produced but is doubtful (e.g. hit a bound, did not converge)."""
