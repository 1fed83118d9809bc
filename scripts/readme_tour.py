"""Run the README's Python tour (and, with ``--cli``, its first commands) on
the installed twmr, as a new user would after ``pip install .``.

``--core-only`` first blocks every import that the core install does not
bring (anything outside the standard library and the distributions that
``twmr``'s non-optional requirements pull in), so a tour that needs an extra
fails here even when the extra happens to be installed. CI also runs this
script in a fresh virtualenv with a plain ``pip install .``.
"""

from __future__ import annotations

import argparse
import importlib.abc
import importlib.machinery
import importlib.metadata as md
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def tour(readme: Path = ROOT / "README.md") -> str:
    """The code of the README's "A short tour (Python)" block."""
    text = readme.read_text(encoding="utf-8")
    block = re.search(r"## A short tour \(Python\)\n\n```python\n(.*?)```", text, re.S)
    if block is None:
        raise SystemExit(f"{readme}: no 'A short tour (Python)' block")
    return block.group(1)


def _name(req: str) -> str:
    return re.split(r"[\s<>=!~;\[(]", req, maxsplit=1)[0].lower().replace("_", "-")


def core_modules() -> set[str]:
    """Top-level modules of twmr's core install: twmr and every distribution its
    non-optional requirements need, transitively (extras excluded)."""
    by_dist: dict[str, set[str]] = {}
    for module, dists in md.packages_distributions().items():
        for d in dists:
            by_dist.setdefault(d.lower().replace("_", "-"), set()).add(module)
    seen: set[str] = set()
    todo = ["twmr"]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        try:
            reqs = md.requires(name) or []
        except md.PackageNotFoundError:
            continue
        todo.extend(_name(r) for r in reqs if "extra ==" not in r)
    mods = {"twmr"}
    for d in seen:
        mods |= by_dist.get(d, set())
    return mods


class _Blocker(importlib.abc.MetaPathFinder):
    def __init__(self, allowed: set[str]) -> None:
        self.allowed = allowed
        self.blocked: set[str] = set()

    def find_spec(self, fullname: str, path: Any, target: Any = None) -> None:
        top = fullname.partition(".")[0]
        if top in self.allowed or top in sys.stdlib_module_names or top.startswith("_"):
            return None
        self.blocked.add(top)
        raise ModuleNotFoundError(f"{top} is not part of twmr's core install", name=fullname)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--core-only", action="store_true", help="block imports of extras")
    ap.add_argument("--cli", action="store_true", help="also run `twmr sweep` on the example")
    args = ap.parse_args()
    if args.core_only:
        sys.meta_path.insert(0, _Blocker(core_modules()))
    import matplotlib

    matplotlib.use("Agg")
    exec(compile(tour(), "README tour", "exec"), {"__name__": "__readme__"})
    print("README tour: ok")
    if args.cli:
        with tempfile.TemporaryDirectory() as tmp:
            cmd = [sys.executable, "-m", "twmr", "sweep", str(ROOT / "examples" / "sweep.toml")]
            cmd += ["--samples", "4", "--workers", "1", "--quiet", "--store"]
            cmd += [str(Path(tmp) / "sweep.csv"), "--plot", str(Path(tmp) / "sweep.png")]
            subprocess.run(cmd, check=True)
        print("twmr sweep: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
