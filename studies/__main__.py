"""``python -m studies --check|--write|--list [STUDY | STUDY.PART ...]``."""

from __future__ import annotations

import argparse
import difflib
import importlib.util
import sys
import time
from pathlib import Path

from studies import STUDIES, Part, load, markers


def _select(names: list[str]) -> list[tuple[str, Part]]:
    chosen: list[tuple[str, Part]] = []
    for name in names or list(STUDIES):
        study, _, part = name.partition(".")
        try:
            ps = load(study).PARTS
        except KeyError as e:
            sys.exit(f"studies: {e.args[0]}")
        picked = [p for p in ps if not part or p.name == part]
        if not picked:
            known = ", ".join(p.name for p in ps)
            sys.exit(f"studies: {study} has no part {part!r} (one of {known})")
        chosen += [(study, p) for p in picked]
    return chosen


def _owner(key: str) -> tuple[str, Part] | None:
    study, _, name = key.partition(".")
    if study not in STUDIES:
        return None
    for p in load(study).PARTS:
        if p.owns(name):
            return study, p
    return None


def coverage(found: dict[str, list[tuple[Path, markers.Marked]]]) -> list[str]:
    """The markers of the docs that no part of a study writes."""
    return [
        f"{markers._rel(path)}:{m.line}: no study writes {key!r}"
        for key, where in sorted(found.items())
        if _owner(key) is None
        for path, m in where
    ]


def _scan() -> tuple[dict[str, list[tuple[Path, markers.Marked]]], dict[Path, str]]:
    found: dict[str, list[tuple[Path, markers.Marked]]] = {}
    texts: dict[Path, str] = {}
    for path in markers.pages():
        text = path.read_text(encoding="utf-8")
        texts[path] = text
        try:
            ms = markers.find(text, markers._rel(path))
        except ValueError as e:
            sys.exit(f"studies: {e}")
        for m in ms:
            found.setdefault(m.key, []).append((path, m))
    return found, texts


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m studies",
        description="Rerun the studies behind the docs' generated tables and quoted numbers.",
    )
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="compare a fresh run with the docs")
    mode.add_argument("--write", action="store_true", help="rewrite the docs from a fresh run")
    mode.add_argument("--list", action="store_true", help="list the studies and their parts")
    ap.add_argument("names", nargs="*", metavar="STUDY[.PART]", help="default: every study")
    ap.add_argument(
        "--figures",
        type=Path,
        nargs="?",
        const=markers.ROOT / "docs" / "figures",
        help="also draw the studies' figures (into docs/figures, or this directory)",
    )
    ap.add_argument(
        "--max-seconds",
        type=float,
        metavar="S",
        help="only the parts that take about S seconds or less",
    )
    args = ap.parse_args(argv)
    found, texts = _scan()
    problems = coverage(found)
    chosen = _select(args.names)
    if args.max_seconds is not None:
        chosen = [(s, p) for s, p in chosen if p.seconds <= args.max_seconds]
    if args.list:
        for study, p in chosen:
            keys = sorted(k for k in found if _owner(k) == (study, p))
            pages = sorted({markers._rel(path) for k in keys for path, _ in found[k]})
            extra = " (measured by scripts/bench.sh)" if p.measured else ""
            needs = f", needs {', '.join(p.needs)}" if p.needs else ""
            print(f"{study}.{p.name}: about {p.seconds:g} s{needs}{extra}")
            print(f"    {len(keys)} marker(s) in {', '.join(pages) or 'no page'}")
        return 0
    fresh: dict[str, str] = {}
    skipped: list[str] = []
    differ = 0
    if args.figures is not None:
        args.figures.mkdir(parents=True, exist_ok=True)
    for study, p in chosen:
        tag = f"{study}.{p.name}"
        ours = sorted(k for k in found if _owner(k) == (study, p))
        if p.measured:
            skipped.append(f"{tag}: measured (scripts/bench.sh), {len(ours)} marker(s) kept")
            continue
        missing = [m for m in p.needs if importlib.util.find_spec(m) is None]
        if missing:
            skipped.append(f"{tag}: needs {', '.join(missing)}, {len(ours)} marker(s) kept")
            continue
        t0 = time.perf_counter()
        print(f"{tag} ...", end=" ", flush=True)
        values = {f"{study}.{k}": v for k, v in p.make(args.figures).items()}
        for key in values:
            if not p.owns(key.partition(".")[2]):
                problems.append(f"{tag} wrote {key!r}, which is not among its keys {p.keys}")
            elif key not in found:
                problems.append(f"{tag} wrote {key!r}, which no page quotes")
        for key in ours:
            if key not in values:
                problems.append(f"{tag} did not write {key!r}, which a page quotes")
        changed = []
        for key, value in values.items():
            for path, m in found.get(key, []):
                if p.mask(m.text) != p.mask(markers.block_text(value) if m.block else value):
                    changed.append((key, path, m, value))
        fresh.update(values)
        took = time.perf_counter() - t0
        print(f"{len(values)} text(s), {len(changed)} differ ({took:.0f} s)", flush=True)
        if args.check:
            for key, path, m, value in changed:
                differ += 1
                where = f"{markers._rel(path)}:{m.line} {key}"
                new = markers.block_text(value) if m.block else value
                diff = difflib.unified_diff(
                    m.text.splitlines(), new.splitlines(), f"{where} (docs)", "fresh", lineterm=""
                )
                one = f"--- {where}: docs {m.text!r}, fresh {new!r}"
                print("\n".join(diff) if m.block else one)
    if args.write:
        for path, text in texts.items():
            new = markers.fill(text, fresh)
            if new != text:
                path.write_text(new, encoding="utf-8")
                print(f"rewrote {markers._rel(path)}")
    for line in skipped:
        print(f"skipped {line}")
    for line in problems:
        print(f"error: {line}", file=sys.stderr)
    if args.check and differ:
        print(f"{differ} generated text(s) differ from a fresh run", file=sys.stderr)
    return 1 if problems or (args.check and differ) else 0


if __name__ == "__main__":
    sys.exit(main())
