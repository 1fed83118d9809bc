"""What the tests that check a docs page against a fresh run share: the study
that writes the page's generated texts (the ``studies`` package at the
repository root), and reading a generated text back from its markers."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from studies import markers  # noqa: E402


def study(name: str) -> ModuleType:
    """``studies.<name>``, the module that writes a page's tables."""
    return importlib.import_module(f"studies.{name}")


def between(page: str, key: str) -> str:
    """The generated text of ``<!--gen:key-->`` in ``docs/<page>`` (a table
    without the line breaks around it)."""
    return markers.between(page, key)
