"""The studies package (``python -m studies``): every generated text of the
docs has a study that writes it, the one marker syntax reads and writes back
what it should, and ``--check`` fails on a figure that is not a fresh run's."""

from __future__ import annotations

import subprocess
import sys

import _docs
import pytest

import studies
from studies import __main__ as cli
from studies import markers

ROOT = _docs.ROOT


def _found() -> dict[str, list]:
    found: dict[str, list] = {}
    for path in markers.pages():
        for m in markers.find(path.read_text(encoding="utf-8"), str(path)):
            found.setdefault(m.key, []).append((path, m))
    return found


def test_every_marker_of_the_docs_has_a_study():
    found = _found()
    assert len(found) > 100  # tables and quoted values of a dozen pages
    assert cli.coverage(found) == []
    # And every part writes at least one marker of a page.
    for name in studies.STUDIES:
        for part in studies.parts(name):
            assert any(cli._owner(k) == (name, part) for k in found), f"{name}.{part.name}"


def test_coverage_names_a_marker_no_study_writes():
    found = {
        "nosuch.table": [(ROOT / "docs" / "x.md", markers.Marked("nosuch.table", "", True, 3))]
    }
    assert cli.coverage(found) == ["docs/x.md:3: no study writes 'nosuch.table'"]
    found = {"mujoco.nosuch": found["nosuch.table"]}  # a study, but no part of it
    assert len(cli.coverage(found)) == 1


def test_no_old_marker_syntax_is_left():
    for path in markers.pages():
        text = path.read_text(encoding="utf-8")
        for old in ("<!--v:", ":begin -->", ": begin -->"):
            assert old not in text, (path, old)


def test_markers_read_and_fill_round_trip():
    text = (
        "RMS <!--gen:a.rms-->0.019<!--/gen--> m.\n\n<!--gen:a.table-->\n| x |\n| 1 |\n<!--/gen-->\n"
    )
    found = markers.find(text)
    assert [(m.key, m.text, m.block) for m in found] == [
        ("a.rms", "0.019", False),
        ("a.table", "| x |\n| 1 |", True),
    ]
    new = markers.fill(text, {"a.rms": "0.020", "a.table": "| y |\n"})
    assert (
        new == "RMS <!--gen:a.rms-->0.020<!--/gen--> m.\n\n<!--gen:a.table-->\n| y |\n<!--/gen-->\n"
    )
    assert markers.fill(new, {"other": "x"}) == new
    with pytest.raises(ValueError, match="multi-line"):
        markers.fill(text, {"a.rms": "1\n2"})
    # The syntax shown in code is not a marker (ARCHITECTURE.md shows it).
    shown = "write `<!--gen:STUDY.NAME-->` and\n```\n<!--gen:a.b-->\n```\n"
    assert markers.find(shown) == [] and markers.fill(shown, {"a.b": "x"}) == shown


@pytest.mark.parametrize(
    "bad",
    [
        "<!--gen:a.x-->\n| x |<!--/gen-->",  # a block's end not on its own line
        "<!--gen:a.x-->1 <!--gen:a.y-->2<!--/gen-->",  # nested
        "text <!--gen:a.x-->1",  # never closed
    ],
)
def test_a_malformed_marker_is_an_error_naming_the_line(bad):
    with pytest.raises(ValueError, match="page.md"):
        markers.find("first line\n" + bad, "page.md")


def _page_with(tmp_path, monkeypatch, old: str, new: str):
    page = tmp_path / "model.md"
    text = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")
    assert old in text
    page.write_text(text.replace(old, new), encoding="utf-8")
    monkeypatch.setattr(markers, "pages", lambda: [page])
    return page


def test_check_fails_on_a_figure_that_is_not_a_fresh_runs(tmp_path, monkeypatch, capsys):
    good = "<!--gen:model.m33-->2.765<!--/gen-->"
    page = _page_with(tmp_path, monkeypatch, good, good)
    assert cli.main(["--check", "model"]) == 0
    _page_with(tmp_path, monkeypatch, good, "<!--gen:model.m33-->2.766<!--/gen-->")
    assert cli.main(["--check", "model"]) == 1
    out = capsys.readouterr()
    assert "model.m33: docs '2.766', fresh '2.765'" in out.out
    # --write puts the fresh figure back, and the check passes again.
    assert cli.main(["--write", "model"]) == 0
    assert good in page.read_text(encoding="utf-8")
    assert cli.main(["--check", "model"]) == 0


def test_check_fails_on_a_marker_no_run_writes(tmp_path, monkeypatch, capsys):
    _page_with(tmp_path, monkeypatch, "(SI units)", "(SI units, <!--gen:model.m55-->0<!--/gen-->)")
    assert cli.main(["--check", "model"]) == 1
    assert "did not write 'model.m55', which a page quotes" in capsys.readouterr().err


def test_the_command_runs_from_the_repository_root():
    out = subprocess.run(
        [sys.executable, "-m", "studies", "--list"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    ).stdout
    assert "reproduction.run: about" in out
    assert "benchmarks.criterion" in out and "measured by scripts/bench.sh" in out
