# SPDX-License-Identifier: Apache-2.0
"""Unit, range and meaning of a parameter dataclass's fields, kept on the field (STYLE R22).

A field declared with `param` carries its default (as ``dataclasses.field`` would) and, in
``field.metadata``, its unit, a one-line doc and the range a parameter file or a ROS
parameter may take::

    sample_period_s: float = param(0.05, unit='s', doc='T of the discrete LQR',
                                   range=(0.001, 0.5))

`driver_sim.io.param_schema` reads these to declare ROS parameters, to load YAML and to
document both, so a default, unit or range is written only here. The metadata never changes
what the dataclass does: its own ``__post_init__`` checks stay the authority on validity.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ['ParamMeta', 'check_fields', 'param', 'param_meta']

#: Key of the ParamMeta in ``dataclasses.Field.metadata``.
_KEY = 'driver_sim.param'


@dataclass(frozen=True, slots=True)
class ParamMeta:
    """What a parameter means.

    Attributes
    ----------
    unit : str
        SI unit (``'s'``, ``'N m/rad'``); ``'-'`` for a dimensionless number, ``''`` for a
        name or a flag.
    doc : str
        One line: the symbol, what it does and where it comes from.
    range : (float, float) or None
        Inclusive bounds a parameter file or ROS parameter may give; None: unbounded
        (names, flags).
    choices : tuple of str
        Valid values of a string parameter (empty: any).
    """

    unit: str
    doc: str
    range: tuple[float, float] | None = None
    choices: tuple[str, ...] = ()


def param(default: Any = dataclasses.MISSING, *, unit: str, doc: str,
          range: tuple[float, float] | None = None,  # noqa: A002  (the metadata's name)
          choices: tuple[str, ...] = (),
          default_factory: Callable[[], Any] | None = None) -> Any:
    """A dataclass field with its default and its ParamMeta.

    Parameters
    ----------
    default : object, optional
        The default (as ``dataclasses.field(default=...)``).
    unit, doc : str
        See ParamMeta.
    range : (float, float), optional
        Inclusive bounds.
    choices : tuple of str, optional
        Valid string values.
    default_factory : callable, optional
        Instead of `default`, for mutable defaults.

    Returns
    -------
    dataclasses.Field
        To assign in the class body.
    """
    meta = {_KEY: ParamMeta(unit=unit, doc=doc, range=range, choices=tuple(choices))}
    if default_factory is not None:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def param_meta(f: dataclasses.Field[Any]) -> ParamMeta | None:
    """The ParamMeta of a dataclass field.

    Parameters
    ----------
    f : dataclasses.Field
        A field of a dataclass (``dataclasses.fields(cls)``).

    Returns
    -------
    ParamMeta or None
        None if the field was declared without `param`.
    """
    meta = f.metadata.get(_KEY)
    return meta if isinstance(meta, ParamMeta) else None


def check_fields(obj: Any, prefix: str = '') -> None:
    """Check every `param` field of the dataclass instance `obj` against its metadata.

    The one place a dataclass's own ``__post_init__`` applies the ranges and choices its
    fields declare, so the bounds a parameter file is checked against (`io.param_schema`)
    and those the object enforces in code are the same numbers.

    Parameters
    ----------
    obj : dataclass instance
        Its fields with a ParamMeta are checked.
    prefix : str, optional
        Put before a field's name in the message (``'speed_choice.'``).

    Raises
    ------
    ConfigError
        Naming the field, its value and the range or choices.
    """
    from driver_sim.errors import ConfigError

    for f in dataclasses.fields(obj):
        meta = param_meta(f)
        if meta is None:
            continue
        v = getattr(obj, f.name)
        if meta.choices and v not in meta.choices:
            raise ConfigError(f'unknown {prefix}{f.name} {v!r}; valid: '
                              f'{", ".join(meta.choices)}')
        if meta.range is not None and isinstance(v, (int, float)) and not isinstance(v, bool):
            lo, hi = meta.range
            if not (v == v and lo <= v <= hi):     # NaN fails too
                raise ConfigError(f'{prefix}{f.name} must be in [{lo:g}, {hi:g}] '
                                  f'{meta.unit}, got {v!r}')
