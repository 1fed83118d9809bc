"""Rewriting a generated table of a docs page between its markers.

A table sits between ``<!-- MARKER: begin -->`` and ``<!-- MARKER: end -->``
lines; the tests read it back with ``tests/_docs.py``'s ``between``.
"""

from __future__ import annotations

import re
import sys


def replace_between(text: str, marker: str, body: str, where: str) -> str:
    """``text`` with the lines between ``marker``'s begin and end lines
    replaced by ``body``; exits naming ``where`` if the markers are missing."""
    begin = re.escape(f"<!-- {marker}: begin -->")
    end = re.escape(f"<!-- {marker}: end -->")
    pat = re.compile(rf"({begin}\n).*?(\n{end})", re.S)
    if not pat.search(text):
        sys.exit(f"{where}: no markers for {marker!r}")
    return pat.sub(lambda m: m.group(1) + body + m.group(2), text)
