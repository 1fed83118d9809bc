"""What the tests that check a docs page against a fresh run share: loading
the script that writes the page's tables, and reading a table between its
markers."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parent.parent


def script(name: str) -> ModuleType:
    """``scripts/<name>.py`` as a module."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def between(page: str, marker: str) -> str:
    """The text of ``docs/<page>`` between ``<!-- marker: begin -->`` and
    ``<!-- marker: end -->``."""
    doc = (ROOT / "docs" / page).read_text(encoding="utf-8")
    begin, end = re.escape(f"<!-- {marker}: begin -->"), re.escape(f"<!-- {marker}: end -->")
    m = re.search(rf"{begin}\n(.*?)\n{end}", doc, re.S)
    assert m is not None, f"docs/{page}: no {marker!r} markers"
    return m.group(1)
