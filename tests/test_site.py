"""The documentation site's checks can fail: the link check of the built site
and the look in headless Chromium (scripts/check_site.py, run by CI after
``mkdocs build --strict``), the hook that maps the README's links onto the
site, and the API pages' rendering of Sphinx roles and defaults."""

from __future__ import annotations

import importlib.util
import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _load(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


check_site = _load(ROOT / "scripts" / "check_site.py", "check_site")
hooks = _load(ROOT / "docs" / "hooks.py", "twmr_docs_hooks")

PNG = (ROOT / "docs" / "figures" / "fig7_position.png").read_bytes()


def _site(tmp_path: Path, body: str) -> Path:
    site = tmp_path / "site"
    (site / "a").mkdir(parents=True)
    (site / "fig.png").write_bytes(PNG)
    (site / "a" / "index.html").write_text(
        '<html><body><h2 id="there">x</h2><img src="../fig.png"></body></html>', "utf-8"
    )
    (site / "index.html").write_text(
        f'<html><head><link rel="icon" href="fig.png"></head><body>{body}</body></html>', "utf-8"
    )
    return site


def test_link_check_passes_a_good_site_and_names_each_broken_link(tmp_path):
    good = (
        '<a href="a/">a</a> <a href="a/#there">t</a> <img src="fig.png"> <a href="https://x.org">'
    )
    check_site._parse.cache_clear()
    assert check_site.check_links(_site(tmp_path / "good", good)) == []
    bad = '<a href="b/">b</a> <a href="a/#nowhere">t</a> <img src="nofig.png"> <a href="#top">'
    check_site._parse.cache_clear()
    problems = check_site.check_links(_site(tmp_path / "bad", bad))
    assert len(problems) == 4, problems
    assert "index.html: <a> b/ (no such file)" in problems
    assert "index.html: <img> nofig.png (no such file)" in problems
    assert "index.html: <a> a/#nowhere (no id 'nowhere' on that page)" in problems


@pytest.mark.skipif(check_site.chromium() is None, reason="no Chromium (apt-get install chromium)")
def test_the_browser_sees_broken_images_and_console_errors(tmp_path):
    site = _site(tmp_path, '<img src="fig.png"><img src="a/../fig.png">')
    shots = tmp_path / "shots"
    assert check_site.look(site, ("index.html",), shots, check_site.chromium()) == []
    assert (shots / "index.png").read_bytes()[:4] == b"\x89PNG"
    (site / "index.html").write_text(
        '<html><head><link rel="icon" href="fig.png"></head><body><img src="gone.png">'
        '<script>console.error("boom")</script>'
        "<script>undefined_function()</script></body></html>",
        "utf-8",
    )
    problems = check_site.look(site, ("index.html",), shots, check_site.chromium())
    text = "\n".join(problems)
    assert "image did not load" in text and "gone.png" in text
    assert "console.error: boom" in text
    assert "undefined_function" in text


def test_the_readme_links_map_onto_the_site():
    # The home page is the README: its links to docs/ become site pages, the
    # root files their pages (with the anchor), any other repository file its
    # path as code (it is not on the site).
    text = (
        "[m](docs/model.md) [b](BENCHMARKS.md#on-the-robot) ![f](docs/figures/fig7_position.png) "
        "[`examples/c/paper.c`](examples/c/paper.c) [the wrapper](examples/c/raii.cpp) "
        "[a](ARCHITECTURE.md#studies) [w](https://example.org)"
    )
    assert hooks.rewrite(text, "") == (
        "[m](model.md) [b](benchmarks.md#on-the-robot) ![f](figures/fig7_position.png) "
        "`examples/c/paper.c` the wrapper (repository file `examples/c/raii.cpp`) "
        "[a](architecture.md#studies) [w](https://example.org)"
    )
    # From a docs page, and from one a level down.
    assert hooks.rewrite("[r](../README.md) [e](../examples/a.toml)", "docs") == (
        "[r](index.md) e (repository file `examples/a.toml`)"
    )
    assert hooks.rewrite("[x](../model.md#k) [r](../../ARCHITECTURE.md)", "docs/api") == (
        "[x](../model.md#k) [r](../architecture.md)"
    )


def test_the_api_pages_show_roles_as_code_and_real_defaults():
    griffe = pytest.importorskip("griffe")
    ext = _load(ROOT / "docs" / "griffe_twmr.py", "twmr_griffe")
    assert ext.plain_roles("see :class:`~twmr.result.SimResult` and :func:`twmr.simulate()`") == (
        "see `SimResult` and `twmr.simulate`"
    )
    assert ext.ROLE.search(":meth:`x.y` :data:`Z` :mod:`twmr.batch`")
    loader = griffe.GriffeLoader(
        extensions=griffe.load_extensions(ext.TwmrDocs),
        search_paths=[str(ROOT / "python")],
        docstring_parser=griffe.Parser.numpy,
    )
    twmr = loader.load("twmr")
    loader.resolve_aliases(implicit=False, external=False)
    gravity = twmr["params.RobotParams"].members["gravity"]
    assert str(gravity.value) == "9.81"
    pfc = twmr["controllers.PfcController"]
    assert ":class:`" not in pfc.docstring.value and ":class:`" in (
        ROOT / "python" / "twmr" / "controllers.py"
    ).read_text(encoding="utf-8")
    params = {
        p.name: p.value
        for s in pfc.docstring.parsed
        if s.kind is griffe.DocstringSectionKind.parameters
        for p in s.value
    }
    # The defaults the core's table gives (not a hand-written copy).
    from twmr._rust import core

    defaults = {row[0]: row[2] for row in core.option_schema("pfc")}
    assert params["n_h"] == str(defaults["n_h"]) and params["t_clrt"] == str(defaults["t_clrt"])


@pytest.mark.skipif(shutil.which("mkdocs") is None, reason="the docs extra is not installed")
def test_mkdocs_config_keeps_the_build_strict():
    text = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    assert "strict: true" in text and "cache: false" in text
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    build = [line for line in ci if line.strip().startswith("mkdocs build")]
    assert build and all("--strict" in line and "--quiet" not in line for line in build)
