"""Check the built documentation site (``mkdocs build`` writes ``site/``).

    python scripts/check_site.py site                        # links only
    python scripts/check_site.py site --browser --shots DIR  # and a look in Chromium

**Links**: every ``href`` and ``src`` of every page (``a``, ``img``,
``link``, ``script``, ``source``) that points into the site must name a file
that exists, and a ``#fragment`` an element of that page with that ``id``.
Links out of the site (``https:``, ``mailto:``) are not fetched.

**Browser** (``--browser``): headless Chromium (Debian's ``chromium``, or
``$CHROMIUM``) opens the home page, the tutorial and one API page from a
local HTTP server, through the DevTools protocol on a pipe (no driver, no
package). Each page must load every image (``complete`` with a natural
width) and log no error to the console (``console.error``, an uncaught
exception, a failed request); a screenshot of each goes to ``--shots``.

Exits 1 with one line per problem.
"""

from __future__ import annotations

import argparse
import base64
import contextlib
import functools
import html.parser
import http.server
import json
import os
import posixpath
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import urllib.parse
from collections.abc import Iterator
from pathlib import Path
from typing import Any

PAGES = ("index.html", "tutorial/index.html", "api/simulation/index.html")


class _Page(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.links: list[tuple[str, str]] = []
        self.ids: set[str] = set()

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = {k: v for k, v in attrs if v is not None}
        for key in ("id", "name"):
            if key in a and (key == "id" or tag == "a"):
                self.ids.add(a[key])
        for key in ("href", "src"):
            if key in a and tag in ("a", "img", "link", "script", "source", "iframe"):
                self.links.append((tag, a[key]))


@functools.cache
def _parse(path: Path) -> _Page:
    p = _Page()
    p.feed(path.read_text(encoding="utf-8", errors="replace"))
    return p


def _resolve(site: Path, page: Path, target: str) -> tuple[Path | None, str]:
    """The file a link of ``page`` names (None: outside the site) and its fragment."""
    url = urllib.parse.urlsplit(target)
    if url.scheme or url.netloc or target.startswith("//"):
        return None, ""
    path = urllib.parse.unquote(url.path)
    if not path:
        return page, url.fragment
    base = "" if path.startswith("/") else posixpath.dirname(page.relative_to(site).as_posix())
    rel = posixpath.normpath(posixpath.join(base, path.lstrip("/")))
    file = site / rel
    if path.endswith("/") or file.is_dir():
        file = file / "index.html"
    return file, url.fragment


def check_links(site: Path) -> list[str]:
    """Every broken link of the site, as ``page: tag target (why)``."""
    problems = []
    for page in sorted(site.rglob("*.html")):
        for tag, target in _parse(page).links:
            if target.startswith(("mailto:", "data:", "javascript:")):
                continue
            file, fragment = _resolve(site, page, target)
            if file is None:
                continue
            where = f"{page.relative_to(site)}: <{tag}> {target}"
            try:
                file.relative_to(site)
            except ValueError:
                problems.append(f"{where} (leaves the site)")
                continue
            if not file.is_file():
                problems.append(f"{where} (no such file)")
            elif fragment and file.suffix == ".html" and fragment not in _parse(file).ids:
                problems.append(f"{where} (no id {fragment!r} on that page)")
    return problems


# --- the browser --------------------------------------------------------


def chromium() -> str | None:
    """The Chromium executable: ``$CHROMIUM``, or ``chromium`` on the PATH."""
    env = os.environ.get("CHROMIUM")
    if env:
        return env
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


@contextlib.contextmanager
def serve(root: Path) -> Iterator[str]:
    """``root`` on a local HTTP server; yields its base URL."""

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args: Any) -> None:
            pass

    handler = functools.partial(Quiet, directory=str(root))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()


class DevTools:
    """Chromium driven through the DevTools protocol on a pipe
    (``--remote-debugging-pipe``: JSON messages separated by NUL bytes,
    commands on the browser's fd 3, replies and events on its fd 4)."""

    def __init__(self, exe: str, timeout: float = 60.0) -> None:
        self.timeout = timeout
        self._profile = tempfile.mkdtemp(prefix="twmr-chromium-")
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()
        args = [
            exe,
            "--headless=new",
            "--remote-debugging-pipe",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            "--no-first-run",
            "--no-default-browser-check",
            f"--user-data-dir={self._profile}",
            "--window-size=1280,900",
            "about:blank",
        ]

        def fds() -> None:
            # The browser reads fd 3 and writes fd 4; copy both ends above
            # them first, so that neither dup2 overwrites the other's source.
            r, w = os.dup(to_browser_r), os.dup(from_browser_w)
            os.dup2(r, 3)
            os.dup2(w, 4)

        # close_fds=False: the child closes fds above 2 after preexec_fn
        # otherwise, and 3 and 4 with them.
        self._proc = subprocess.Popen(
            args,
            preexec_fn=fds,
            close_fds=False,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        os.close(to_browser_r)
        os.close(from_browser_w)
        self._buf = b""
        self._id = 0
        self.events: list[dict[str, Any]] = []

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.send("Browser.close")
        try:
            self._proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        for fd in (self._to_browser, self._from_browser):
            with contextlib.suppress(OSError):
                os.close(fd)
        shutil.rmtree(self._profile, ignore_errors=True)

    def _read(self, deadline: float) -> dict[str, Any]:
        import select

        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no reply from Chromium")
            ready, _, _ = select.select([self._from_browser], [], [], left)
            if ready:
                chunk = os.read(self._from_browser, 1 << 16)
                if not chunk:
                    raise RuntimeError("Chromium closed the DevTools pipe")
                self._buf += chunk
        msg, self._buf = self._buf.split(b"\0", 1)
        return json.loads(msg)  # type: ignore[no-any-return]

    def send(self, method: str, session: str | None = None, **params: Any) -> dict[str, Any]:
        self._id += 1
        msg: dict[str, Any] = {"id": self._id, "method": method, "params": params}
        if session:
            msg["sessionId"] = session
        os.write(self._to_browser, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + self.timeout
        while True:
            reply = self._read(deadline)
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})  # type: ignore[no-any-return]
            self.events.append(reply)

    def wait_for(self, method: str, session: str) -> None:
        deadline = time.monotonic() + self.timeout
        while True:
            for i, e in enumerate(self.events):
                if e.get("method") == method and e.get("sessionId") == session:
                    del self.events[i]
                    return
            self.events.append(self._read(deadline))


IMAGES = """(() => Array.from(document.images).map(i =>
  [i.currentSrc || i.src, i.complete && i.naturalWidth > 0]))()"""


def _errors(events: list[dict[str, Any]], session: str) -> list[str]:
    out = []
    for e in events:
        if e.get("sessionId") != session:
            continue
        p = e.get("params", {})
        if e.get("method") == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            text = " ".join(str(a.get("value", a.get("description", ""))) for a in p["args"])
            out.append(f"console.{p['type']}: {text}")
        elif e.get("method") == "Runtime.exceptionThrown":
            d = p.get("exceptionDetails", {})
            out.append(f"uncaught: {d.get('exception', {}).get('description', d.get('text'))}")
        elif e.get("method") == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
            entry = p["entry"]
            out.append(f"{entry.get('source')}: {entry.get('text')} {entry.get('url', '')}".strip())
    return out


def look(site: Path, pages: tuple[str, ...], shots: Path, exe: str) -> list[str]:
    """Open each page in headless Chromium: the problems (images that did not
    load, console errors); a screenshot of each into ``shots``."""
    shots.mkdir(parents=True, exist_ok=True)
    problems = []
    browser = DevTools(exe)
    try:
        with serve(site) as base:
            for page in pages:
                target = browser.send("Target.createTarget", url="about:blank")["targetId"]
                session = browser.send("Target.attachToTarget", targetId=target, flatten=True)[
                    "sessionId"
                ]
                for domain in ("Page", "Runtime", "Log"):
                    browser.send(f"{domain}.enable", session)
                browser.send("Page.navigate", session, url=base + page)
                browser.wait_for("Page.loadEventFired", session)
                # Let late requests (fonts, lazy images) settle.
                browser.send("Runtime.evaluate", session, expression="1", awaitPromise=True)
                time.sleep(1.0)
                shown = browser.send(
                    "Runtime.evaluate", session, expression=IMAGES, returnByValue=True
                )["result"]["value"]
                for src, ok in shown:
                    if not ok:
                        problems.append(f"{page}: image did not load: {src[:120]}")
                if not shown and page.startswith("tutorial"):
                    problems.append(f"{page}: no image at all")
                browser.send("Runtime.evaluate", session, expression="1")
                problems += [f"{page}: {e}" for e in _errors(browser.events, session)]
                png = browser.send("Page.captureScreenshot", session, format="png")["data"]
                name = page.replace("/", "_").replace("index.html", "index").strip("_")
                (shots / f"{name or 'index'}.png").write_bytes(base64.b64decode(png))
                print(f"{page}: {len(shown)} image(s) loaded, screenshot {name}.png")
                browser.send("Target.closeTarget", targetId=target)
    finally:
        browser.close()
    return problems


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("site", type=Path, help="the built site (mkdocs build's site/)")
    ap.add_argument("--browser", action="store_true", help="also look at pages in Chromium")
    ap.add_argument("--shots", type=Path, default=Path("site-shots"), help="screenshot directory")
    ap.add_argument("--page", action="append", help=f"pages to open (default {', '.join(PAGES)})")
    args = ap.parse_args(argv)
    if not (args.site / "index.html").is_file():
        print(f"{args.site}: no index.html (build the site first)", file=sys.stderr)
        return 1
    problems = check_links(args.site)
    n = sum(len(_parse(p).links) for p in args.site.rglob("*.html"))
    print(f"links: {n} checked in {len(list(args.site.rglob('*.html')))} pages")
    if args.browser:
        exe = chromium()
        if exe is None:
            print("no Chromium: install Debian's chromium or set CHROMIUM", file=sys.stderr)
            return 1
        problems += look(args.site, tuple(args.page or PAGES), args.shots, exe)
    for p in problems:
        print(p, file=sys.stderr)
    print(f"{len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
