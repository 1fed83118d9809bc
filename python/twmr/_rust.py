"""The Rust extension :mod:`twmr._core`, as the package's modules import it.

Every module of twmr reaches the extension through this one, as
``from twmr._rust import core as _core``. The reason is the import graph that
import-linter checks (``[tool.importlinter]`` in ``pyproject.toml``): its
reader (grimp) cannot read a compiled module, and records
``from twmr import _core`` as an import of the package ``twmr`` itself, hence
of everything ``twmr/__init__.py`` imports, which would make every layer seem
to import every other. The extension imports no Python module of twmr, so it
is below every layer, and leaving its edges out of the graph hides nothing.
mypy reads the extension's stub ``_core.pyi`` through the ``TYPE_CHECKING``
import.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from twmr import _core as core
else:
    core = importlib.import_module("twmr._core")

__all__ = ["core"]
