"""MkDocs hook (mkdocs.yml `hooks:`): the home page is the README and the
benchmarks page BENCHMARKS.md, read from the repository root at build time so
that the site never holds a stale copy; their links are rewritten from the
root's point of view (``docs/x.md``) to the site's (``x.md``)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SOURCES = {"index.md": "README.md", "benchmarks.md": "BENCHMARKS.md"}


# A link out of docs/ (`[x](../examples/a.toml)`): the file is in the
# repository, not on the site, so the site shows its path instead.
OUTSIDE = re.compile(r"\[([^\]]*)\]\(\.\./([^)]+)\)")


def on_page_markdown(markdown: str, page: Any, **_: Any) -> str:
    source = SOURCES.get(page.file.src_uri)
    if source is None:
        return OUTSIDE.sub(lambda m: f"{m.group(1)} (repository file `{m.group(2)}`)", markdown)
    text = (ROOT / source).read_text(encoding="utf-8")
    text = re.sub(r"\]\(docs/", "](", text)
    return text.replace("](BENCHMARKS.md)", "](benchmarks.md)")
