"""The studies behind the docs: every generated table and every number a
sentence of the docs quotes comes from one of these modules.

    python -m studies --check            # rerun every study, compare with the docs
    python -m studies --write            # rerun them and rewrite the docs
    python -m studies --check sensing    # one study (or STUDY.PART)
    python -m studies --list             # the studies, their parts and their cost

Run from the repository root, with twmr installed. The docs mark what is
generated with ``<!--gen:STUDY.NAME-->...<!--/gen-->`` (:mod:`studies.markers`);
each study module lists its :class:`Part` s in ``PARTS``: what it writes,
what it needs, and about how long it takes. The library (``python/twmr``)
does not import this package; the tests do (``tests/_docs.py``).
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from fnmatch import fnmatchcase
from pathlib import Path
from types import ModuleType

# Every study, in the order ``--write`` runs them (cheap first).
STUDIES = (
    "model",
    "reproduction",
    "design",
    "sensing",
    "faults",
    "turning",
    "shaping",
    "traction",
    "baselines",
    "reliability",
    "identification",
    "slip",
    "mujoco",
    "comparison",
    "defaults",
    "sweep",
    "benchmarks",
)


@dataclass(frozen=True)
class Part:
    """One run of a study and the marked texts it writes.

    ``make(figures)`` returns ``{name: text}`` (names without the study's
    prefix; ``figures`` is the directory to draw the study's figures into,
    or None). ``keys`` are the names it writes (shell patterns allowed,
    ``chk_*``; ``!chk_*`` excludes). ``needs`` are optional modules without which it cannot run
    (then it is skipped and its markers kept). ``volatile`` is a regular
    expression of the machine-dependent figures (timings) that ``--check``
    does not compare; ``measured`` parts (benchmarks) are never rerun by
    this package, only checked for their markers.
    """

    name: str
    make: Callable[[Path | None], dict[str, str]]
    keys: tuple[str, ...]
    seconds: float = 10.0
    needs: tuple[str, ...] = ()
    volatile: str | None = None
    measured: bool = False
    about: str = field(default="", compare=False)

    def owns(self, name: str) -> bool:
        """Whether ``name`` is one of ``keys`` (a key ``!pattern`` excludes)."""
        keep = [k for k in self.keys if not k.startswith("!")]
        drop = [k[1:] for k in self.keys if k.startswith("!")]
        return any(fnmatchcase(name, k) for k in keep) and not any(
            fnmatchcase(name, k) for k in drop
        )

    def mask(self, text: str) -> str:
        """``text`` with the volatile figures replaced by ``#``."""
        return text if self.volatile is None else re.sub(self.volatile, "#", text)


def table(name: str, make: Callable[[], str], **kw: object) -> Part:
    """A part that writes one table, ``make()``."""
    return Part(name, lambda _figures: {name: make()}, (name,), **kw)  # type: ignore[arg-type]


def slug(name: str) -> str:
    """A marker name for a label: ``"25 kg body"`` -> ``"25-kg-body"``."""
    return re.sub(r"[^a-z0-9_]+", "-", name.lower()).strip("-")


def load(study: str) -> ModuleType:
    """``studies.<study>``; ``KeyError`` for a name that is not a study."""
    if study not in STUDIES:
        raise KeyError(f"no study {study!r} (one of {', '.join(STUDIES)})")
    return importlib.import_module(f"studies.{study}")


def parts(study: str) -> tuple[Part, ...]:
    return tuple(load(study).PARTS)
