# SPDX-License-Identifier: Apache-2.0
"""STYLE R9 for driver_sim.identification: public names have numpydoc docstrings.

The same rules as ``test/test_docstrings.py`` applies to core: a docstring, every
parameter named in ``Parameters`` (``Attributes`` for a dataclass), a ``Returns`` section
for functions that return something.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import pytest

import driver_sim.identification

MODULES = sorted(f'driver_sim.identification.{m.name}'
                 for m in pkgutil.iter_modules(driver_sim.identification.__path__))


def _public_objects():
    for mod_name in MODULES:
        mod = importlib.import_module(mod_name)
        assert hasattr(mod, '__all__'), mod_name
        for name in mod.__all__:
            obj = getattr(mod, name)
            if callable(obj) and getattr(obj, '__module__', mod_name) == mod_name:
                yield pytest.param(obj, id=f'{mod_name}.{name}')


def _section(doc: str, title: str) -> str | None:
    m = re.search(rf'^{title}\n-{{{len(title)}}}\n(.*?)(?=^\w[\w ]*\n-{{3,}}\n|\Z)', doc,
                  flags=re.M | re.S)
    return None if m is None else m.group(1)


def _names(section: str) -> set[str]:
    names: set[str] = set()
    for line in section.splitlines():
        m = re.match(r'^(\*{0,2}[A-Za-z_][\w, *]*?)\s*(?::|$)', line)
        if m:
            names.update(n.strip().lstrip('*') for n in m.group(1).split(','))
    return names


@pytest.mark.parametrize('obj', list(_public_objects()))
def test_public_identification_names_have_numpydoc_docstrings(obj):
    doc = inspect.getdoc(obj)
    assert doc and doc.strip()
    params = [p.name for p in inspect.signature(obj).parameters.values()
              if p.name not in ('self', 'cls') and p.kind not in (p.VAR_POSITIONAL,
                                                                 p.VAR_KEYWORD)]
    section = _section(doc, 'Parameters')
    if inspect.isclass(obj) and section is None:
        section = _section(doc, 'Attributes')
    if params:
        assert section is not None, f'no Parameters section for {params}'
        assert set(params) <= _names(section)
    if not inspect.isclass(obj):
        ret = inspect.signature(obj).return_annotation
        assert ret is not inspect.Signature.empty
        if ret not in (None, 'None'):
            assert _section(doc, 'Returns') is not None
