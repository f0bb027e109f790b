# SPDX-License-Identifier: Apache-2.0
"""A small YAML file holding one mapping (e.g. a joystick axis mapping), read strictly.

The ROS-free rooms that must not read files themselves (``display``) check the mapping's
keys; this only reads it, with errors that name the file and the parameter that gave it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from driver_sim.errors import ConfigError

__all__ = ['read_mapping']


def read_mapping(path: str | Path, *, what: str, parameter: str) -> tuple[dict[str, Any], str]:
    """The top-level mapping of YAML file `path`, and the file's name for messages.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What it is (``'joystick mapping'``), for messages.
    parameter : str
        The parameter that names such a file (``'joystick.mapping_file'``), for messages.

    Returns
    -------
    (dict, str)
        The mapping and ``str(path)``.

    Raises
    ------
    ConfigError
        If the file cannot be read, is not YAML or does not hold a mapping.
    """
    p = Path(path)
    try:
        doc = yaml.safe_load(p.read_text())
    except OSError as err:
        raise ConfigError(f'{what} {p}: cannot read it ({err.strerror}); give {parameter} '
                          'an existing YAML file') from err
    except yaml.YAMLError as err:
        raise ConfigError(f'{what} {p}: not valid YAML: {err}') from err
    if not isinstance(doc, dict):
        raise ConfigError(f'{what} {p}: must be a mapping of keys to values, got '
                          f'{type(doc).__name__}')
    return doc, str(p)
