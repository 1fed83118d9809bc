"""MkDocs hook (mkdocs.yml `hooks:`): the home page is the README, and the
benchmarks and architecture pages BENCHMARKS.md and ARCHITECTURE.md, read
from the repository root at build time so that the site never holds a stale
copy. Their links are rewritten from the root's point of view to the site's:
``docs/x.md`` to ``x.md``, the three root files to their pages, and a link to
any other file of the repository (``examples/c/paper.c``), which is not on
the site, to its path as code. A docs page's link out of ``docs/``
(``../examples/a.toml``) is treated the same way.
"""

from __future__ import annotations

import posixpath
import re
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
# Site page -> the repository file it is built from.
SOURCES = {
    "index.md": "README.md",
    "benchmarks.md": "BENCHMARKS.md",
    "architecture.md": "ARCHITECTURE.md",
}
PAGE_OF = {source: page for page, source in SOURCES.items()}
# A Markdown link or image: [text](target) or ![alt](target).
LINK = re.compile(r"(!?)\[([^\]]*)\]\(([^)\s]+)\)")


def site_target(target: str, base: str) -> str | None:
    """Where a link to ``target``, written in a file of directory ``base``
    (``""``: the repository root, ``"docs"``, ``"docs/api"``), points on the
    site; None if the file is not on the site."""
    if re.match(r"^[a-z]+:|^#|^/", target):
        return target
    path, hash_, anchor = target.partition("#")
    full = posixpath.normpath(posixpath.join(base, path))
    suffix = hash_ + anchor
    if full in PAGE_OF:
        page = PAGE_OF[full]
    elif full.startswith("docs/"):
        page = full[len("docs/") :]
    else:
        return None
    # Relative to the page's own directory on the site.
    here = base[len("docs/") :] if base.startswith("docs/") else ""
    return posixpath.relpath(page, here or ".") + suffix


def rewrite(markdown: str, base: str) -> str:
    def one(m: re.Match[str]) -> str:
        bang, text, target = m.groups()
        new = site_target(target, base)
        if new is not None:
            return f"{bang}[{text}]({new})"
        path = posixpath.normpath(posixpath.join(base, target.partition("#")[0]))
        code = f"`{path}`"
        if text.strip("`") in ("", path, target):
            return code
        return f"{text} (repository file {code})"

    return LINK.sub(one, markdown)


def on_page_markdown(markdown: str, page: Any, **_: Any) -> str:
    source = SOURCES.get(page.file.src_uri)
    if source is None:
        return rewrite(markdown, posixpath.dirname(f"docs/{page.file.src_uri}"))
    return rewrite((ROOT / source).read_text(encoding="utf-8"), "")
