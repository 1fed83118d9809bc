"""Griffe extension of the API pages (mkdocs.yml, mkdocstrings ``extensions``):
the docstrings are numpydoc, written to read well in ``help()``; on the site

- a Sphinx role (``:class:`~twmr.SimResult```, ``:func:``, ``:meth:``,
  ``:mod:``, ``:data:``, ``:attr:``) is shown as the code it names (``~``:
  its last component), not as raw text;
- a default computed from the core's tables (``_D["gravity"]`` in
  ``twmr.params``) is shown as its value;
- the options a controller takes as ``**options`` (documented as parameters)
  are shown with the core's default (``twmr._core.option_schema``), not as
  "required"; another keyword a function takes through ``**kwargs`` as
  "optional".
"""

from __future__ import annotations

import re
from typing import Any

import griffe

ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|data|attr|obj|exc|const):`(~?)([^`]+)`")


def _role(m: re.Match[str]) -> str:
    target = m.group(2).strip()
    if target.endswith("()"):
        target = target[:-2]
    shown = target.rsplit(".", 1)[-1] if m.group(1) else target
    return f"`{shown}`"


def plain_roles(text: str) -> str:
    """``text`` with every Sphinx role replaced by inline code."""
    return ROLE.sub(_role, text)


def _defaults() -> dict[str, Any]:
    from twmr import _core

    return dict(_core.default_params())


def _option_defaults() -> dict[str, dict[str, Any]]:
    """``{class name: {option: default}}`` of every controller kind."""
    from twmr import _core, kinds

    out = {}
    for name in kinds.NAMES:
        schema = _core.option_schema(name)
        out[kinds.get(name).cls.__name__] = {row[0]: row[2] for row in schema}
    return out


def _shown(value: Any) -> str:
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, float) and value == float("inf"):
        return "inf"
    return repr(value)


class TwmrDocs(griffe.Extension):
    def __init__(self) -> None:
        super().__init__()
        self._params = _defaults()
        self._options = _option_defaults()

    def on_instance(self, *, obj: griffe.Object, **_: Any) -> None:
        if obj.docstring is not None:
            obj.docstring.value = plain_roles(obj.docstring.value)

    def on_attribute_instance(self, *, attr: griffe.Attribute, **_: Any) -> None:
        m = re.fullmatch(r"_D\[['\"](\w+)['\"]\]", str(attr.value or ""))
        if m and m.group(1) in self._params:
            attr.value = _shown(self._params[m.group(1)])

    def on_package(self, *, pkg: griffe.Module, **_: Any) -> None:
        if pkg.name == "twmr":
            self._fill(pkg, set())

    def _fill(self, obj: griffe.Object | griffe.Alias, seen: set[str]) -> None:
        if obj.is_alias or obj.path in seen:
            return
        seen.add(obj.path)
        if isinstance(obj, (griffe.Class, griffe.Function)):
            self._defaults_of(obj)
        for member in obj.members.values():
            if not member.is_alias:
                self._fill(member, seen)

    def _defaults_of(self, obj: griffe.Class | griffe.Function) -> None:
        if obj.docstring is None:
            return
        function = obj if isinstance(obj, griffe.Function) else obj.members.get("__init__")
        params = getattr(function, "parameters", None)
        kwargs = params is not None and any(
            p.kind is griffe.ParameterKind.var_keyword for p in params
        )
        options = self._options.get(obj.name, {}) if isinstance(obj, griffe.Class) else {}
        if not kwargs and not options:
            # Nothing to fill; and parsing now would cache the sections
            # before griffe has written a dataclass's __init__ (its defaults).
            return
        for section in obj.docstring.parsed:
            if section.kind is not griffe.DocstringSectionKind.parameters:
                continue
            for p in section.value:
                if p.value is not None:
                    continue
                if p.name in options:
                    p.value = _shown(options[p.name])
                elif kwargs and (params is None or p.name not in params):
                    p.value = "optional"
