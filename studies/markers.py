"""The one marker syntax of the docs: generated text sits between
``<!--gen:KEY-->`` and ``<!--/gen-->``.

- A **table** (or any block) has its markers on lines of their own::

      <!--gen:faults.table-->
      | fault | when | ... |
      <!--/gen-->

- A **value** a sentence quotes sits inline: ``tracks with an RMS error of
  <!--gen:reproduction.pfc_rms-->0.019<!--/gen--> m``.

``KEY`` is ``STUDY.NAME``: ``STUDY`` is the module of this package that
writes it (``python -m studies --write STUDY``), ``NAME`` one of its outputs.
Markdown renders neither marker, so the page reads as plain text; nothing
outside the markers is generated, and nothing inside them is edited by hand.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MARKER = re.compile(r"<!--gen:([a-z0-9_][a-z0-9_.-]*)-->(.*?)<!--/gen-->", re.S)
# What a marker must not contain: another marker (they do not nest).
_OPEN = re.compile(r"<!--gen:")
# Code, where the marker syntax is shown rather than used: fenced blocks and
# inline code spans.
_CODE = re.compile(r"^```.*?^```|`[^`\n]*`", re.S | re.M)


def _in_code(text: str) -> list[tuple[int, int]]:
    return [m.span() for m in _CODE.finditer(text)]


def _outside(spans: list[tuple[int, int]], at: int) -> bool:
    return not any(a <= at < b for a, b in spans)


def pages() -> list[Path]:
    """Every Markdown file that may hold markers: the README, BENCHMARKS.md,
    ARCHITECTURE.md and ``docs/**/*.md``."""
    top = [ROOT / n for n in ("README.md", "BENCHMARKS.md", "ARCHITECTURE.md")]
    return [p for p in top if p.exists()] + sorted((ROOT / "docs").rglob("*.md"))


@dataclass(frozen=True)
class Marked:
    """One marker of a page: its key, its text (a block's without the line
    breaks after the opening and before the closing marker), whether it is
    a block, and the line it starts on."""

    key: str
    text: str
    block: bool
    line: int


def find(text: str, where: str = "") -> list[Marked]:
    """Every marker of ``text``, in order; a malformed one (a block whose
    closing marker is not on a line of its own, an opening marker inside
    another) raises ``ValueError`` naming ``where`` and the line."""
    out = []
    code = _in_code(text)
    for m in MARKER.finditer(text):
        if not _outside(code, m.start()):
            continue
        body = m.group(2)
        line = text.count("\n", 0, m.start()) + 1
        if _OPEN.search(body):
            raise ValueError(f"{where}:{line}: marker {m.group(1)!r} is not closed before the next")
        block = body.startswith("\n")
        if block:
            if not body.endswith("\n") or len(body) < 2:
                raise ValueError(
                    f"{where}:{line}: block {m.group(1)!r}: <!--/gen--> must start a line"
                )
            body = body[1:-1]
        out.append(Marked(m.group(1), body, block, line))
    opened = sum(_outside(code, m.start()) for m in _OPEN.finditer(text))
    if opened != len(out):
        raise ValueError(f"{where}: {opened - len(out)} <!--gen:...--> marker(s) never closed")
    return out


def read(path: Path) -> dict[str, str]:
    """The generated texts of ``path``, by key (a key twice must quote the
    same text)."""
    out: dict[str, str] = {}
    for m in find(path.read_text(encoding="utf-8"), _rel(path)):
        if out.setdefault(m.key, m.text) != m.text:
            raise ValueError(f"{_rel(path)}:{m.line}: {m.key!r} quoted twice with different text")
    return out


def fill(text: str, values: dict[str, str]) -> str:
    """``text`` with the body of every marker whose key is in ``values``
    replaced by it (the other markers kept); a block's value is written on
    lines of its own."""

    code = _in_code(text)

    def one(m: re.Match[str]) -> str:
        key, body = m.group(1), m.group(2)
        if key not in values or not _outside(code, m.start()):
            return m.group(0)
        value = values[key]
        if body.startswith("\n"):
            value = f"\n{block_text(value)}\n"
        elif "\n" in value:
            raise ValueError(f"{key}: a multi-line value in an inline marker")
        return f"<!--gen:{key}-->{value}<!--/gen-->"

    return MARKER.sub(one, text)


def block_text(value: str) -> str:
    """A block's text as :func:`find` reads it back: without one final line
    break (tables are written with or without it)."""
    return value[:-1] if value.endswith("\n") else value


def between(page: str, key: str) -> str:
    """The generated text of ``key`` in ``docs/<page>`` (or a root file such
    as ``README.md``); ``KeyError`` if it has none."""
    path = ROOT / page if (ROOT / page).exists() else ROOT / "docs" / page
    texts = read(path)
    if key not in texts:
        raise KeyError(f"{_rel(path)} has no <!--gen:{key}--> marker")
    return texts[key]


def unmarked_numbers(text: str, allowed: list[str]) -> list[str]:
    """The numbers of ``text``'s prose that no marker produced: outside
    markers, code and headings, after removing equation, figure, section and
    item references and the phrases in ``allowed`` (the inputs the docs
    quote: parameters, options, targets). Each is returned with its context."""
    code = _in_code(text)
    text = MARKER.sub(lambda m: " " if _outside(code, m.start()) else m.group(0), text)
    text = re.sub(r"```.*?```", " ", text, flags=re.S)
    text = re.sub(r"`[^`]*`", " ", text)
    text = re.sub(r"^#.*$", " ", text, flags=re.M)
    text = re.sub(r"\]\([^)]*\)", "]", text)  # link targets
    text = re.sub(r"\(\d+\)|\b(Fig|Figs|section|item|items|Table)\.? ?\d+(\(\w\))?", " ", text)
    text = re.sub(r"\(\d+\)-\(\d+\)|\d+\)-\(\d+|\(\d+\)", " ", text)
    text = re.sub(r"\| \d+ \|", "|", " ".join(text.split()))  # table row numbers
    for phrase in sorted(allowed, key=len, reverse=True):
        text = text.replace(phrase, " ")
    out = []
    for mt in re.finditer(r"\d", text):
        out.append(text[max(0, mt.start() - 30) : mt.end() + 30].replace("\n", " "))
    return out


def _rel(path: Path) -> str:
    try:
        return str(path.relative_to(ROOT))
    except ValueError:
        return str(path)
