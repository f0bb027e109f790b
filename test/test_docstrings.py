# SPDX-License-Identifier: Apache-2.0
"""STYLE R9: every public name of driver_sim.core and .identification has numpydoc.

Checked with inspect only: a docstring, a ``Parameters`` section when a function takes
parameters (``Parameters`` or ``Attributes`` for a class whose constructor does) and a
``Returns`` section when a function returns something (annotation other than None).
Every parameter must be named in its section (``x_m, y_m : float`` counts for both).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
import types

import pytest

import driver_sim.core
import driver_sim.identification

MODULES = sorted(f'{pkg.__name__}.{m.name}'
                 for pkg in (driver_sim.core, driver_sim.identification)
                 for m in pkgutil.iter_modules(pkg.__path__))


def _public_objects():
    for mod_name in MODULES:
        mod = importlib.import_module(mod_name)
        for name in getattr(mod, '__all__', ()):
            obj = getattr(mod, name)
            if isinstance(obj, types.GenericAlias) or not callable(obj):
                continue          # constants and type aliases
            if getattr(obj, '__module__', mod_name) != mod_name:
                continue          # re-exported from elsewhere; checked there
            yield pytest.param(obj, id=f'{mod_name}.{name}')


def _section(doc: str, title: str) -> str | None:
    """Body of the numpydoc section `title`, or None."""
    m = re.search(rf'^{title}\n-{{{len(title)}}}\n(.*?)(?=^\w[\w ]*\n-{{3,}}\n|\Z)', doc,
                  flags=re.M | re.S)
    return None if m is None else m.group(1)


def _documented_names(section: str) -> set[str]:
    """Names on the unindented ``name, other : type`` lines of a section."""
    names: set[str] = set()
    for line in section.splitlines():
        m = re.match(r'^(\*{0,2}[A-Za-z_][\w, *]*?)\s*(?::|$)', line)
        if m:
            names.update(n.strip().lstrip('*') for n in m.group(1).split(','))
    return names


def _parameters(func) -> list[str]:
    sig = inspect.signature(func)
    return [p.name for p in sig.parameters.values()
            if p.name not in ('self', 'cls') and p.kind not in (p.VAR_POSITIONAL,
                                                               p.VAR_KEYWORD)]


def _problems(obj) -> list[str]:
    """What is wrong with the docstring of `obj` (empty when it is fine)."""
    doc = inspect.getdoc(obj)
    if not (doc and doc.strip()):
        return ['no docstring']
    out = []
    is_class = inspect.isclass(obj)
    if is_class and inspect.isabstract(obj) and '__init__' not in vars(obj):
        return out
    params = _parameters(obj)
    section = _section(doc, 'Parameters')
    if is_class and section is None:
        section = _section(doc, 'Attributes')
    if params:
        if section is None:
            out.append(f'no Parameters section for {params}')
        else:
            missing = set(params) - _documented_names(section)
            if missing:
                out.append(f'undocumented parameters {sorted(missing)}')
    if not is_class:
        ret = inspect.signature(obj).return_annotation
        if ret is inspect.Signature.empty:
            out.append('no return annotation')
        elif ret not in (None, 'None') and _section(doc, 'Returns') is None:
            out.append(f'no Returns section (returns {ret})')
    return out


@pytest.mark.parametrize('obj', list(_public_objects()))
def test_public_names_have_numpydoc_docstrings(obj):
    assert _problems(obj) == []


def test_the_check_finds_the_public_names():
    ids = [p.id for p in _public_objects()]
    assert 'driver_sim.core.road.Road' in ids
    assert 'driver_sim.core.lqr_preview.driver_gains' in ids
    assert 'driver_sim.core.vehicle_model.DEFAULT_VEHICLE' not in ids
    assert len(ids) > 40


def _one_liner(x_m: float, y_m: float) -> float:
    """Sum of x_m and y_m."""
    return x_m + y_m


def _half_documented(x_m: float, y_m: float) -> float:
    """Sum.

    Parameters
    ----------
    x_m : float
        First.

    Returns
    -------
    float
        The sum.
    """
    return x_m + y_m


def _no_returns(x_m: float, y_m: float) -> float:
    """Sum.

    Parameters
    ----------
    x_m, y_m : float
        Terms.
    """
    return x_m + y_m


def _fine(x_m: float, *, y_m: float = 0.0) -> None:
    """Nothing.

    Parameters
    ----------
    x_m : float
        First.
    y_m : float, optional
        Second.
    """


def test_the_check_flags_missing_sections_and_names():
    assert _problems(_one_liner) == ["no Parameters section for ['x_m', 'y_m']",
                                     'no Returns section (returns float)']
    assert _problems(_half_documented) == ["undocumented parameters ['y_m']"]
    assert _problems(_no_returns) == ['no Returns section (returns float)']
    assert _problems(_fine) == []
