"""Load the built docs site in headless Chromium: no console errors, images load,
internal links resolve, nothing overflows the page at 1280 px, and the search
finds the env page. A screenshot of every page is kept in ``SHOTS`` (CI keeps
them as artefacts).

Needs the built site (``sphinx-build -W --keep-going -b html docs docs/_build/html``),
a ``chromium`` binary (Debian: ``apt-get install -y chromium``) and the
``websocket-client`` package; skips with the reason when one is missing. Chromium
is driven over the Chrome DevTools Protocol (CDP) on one websocket, no driver.
"""

from __future__ import annotations

import base64
import functools
import http.server
import json
import os
import re
import shutil
import socket
import subprocess
import tempfile
import threading
import time
import urllib.error
import urllib.parse
import urllib.request
from html.parser import HTMLParser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SITE = Path(os.environ.get("SEGSWARM_DOCS_HTML", ROOT / "docs" / "_build" / "html"))
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--remote-allow-origins=*",
]
# Pages a reader reaches from the navigation; genindex/py-modindex come with them.
SKIP_PAGES = {"genindex.html", "py-modindex.html", "search.html"}
TIMEOUT = 30.0
WIDTH, HEIGHT = 1280, 900
SHOTS = Path(os.environ.get("SEGSWARM_DOCS_SHOTS", SITE.parent / "screenshots"))
# Elements of the content column that stick out of it, unless a scrolling (or
# clipping) box between them and the column holds them; and how far the whole
# page is wider than the window.
OVERFLOW_JS = """
(() => {
  const col = document.querySelector('.content') || document.body;
  const limit = col.getBoundingClientRect().right + 1;
  const held = el => {
    for (let p = el.parentElement; p && p !== col; p = p.parentElement) {
      const o = getComputedStyle(p).overflowX;
      if (o !== 'visible' && p.getBoundingClientRect().right <= limit) return true;
    }
    return false;
  };
  const bad = [];
  for (const el of col.querySelectorAll('*')) {
    const r = el.getBoundingClientRect();
    if (r.width > 0 && r.right > limit && !held(el)) {
      bad.push(`${el.tagName.toLowerCase()}.${el.className}: ` +
               `${(el.textContent || '').trim().slice(0, 50)}`);
    }
  }
  return [document.documentElement.scrollWidth - window.innerWidth, bad.slice(0, 5)];
})()
"""


def _chromium() -> str | None:
    env = os.environ.get("CHROMIUM")
    if env:
        return env
    names = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
    return next((p for p in map(shutil.which, names) if p), None)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class CDP:
    """A minimal CDP client: one browser websocket, flattened target sessions."""

    def __init__(self, ws_url: str) -> None:
        import websocket

        self.ws = websocket.create_connection(ws_url, timeout=TIMEOUT)
        self.next_id = 0
        self.events: list[dict] = []

    def send(self, method: str, session: str | None = None, **params) -> dict:
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params}
        if session:
            msg["sessionId"] = session
        self.ws.send(json.dumps(msg))
        while True:
            reply = json.loads(self.ws.recv())
            if reply.get("id") == self.next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def wait_event(self, method: str, session: str, timeout: float = TIMEOUT) -> dict:
        deadline = time.monotonic() + timeout
        seen = 0
        while time.monotonic() < deadline:
            for ev in self.events[seen:]:
                if ev.get("method") == method and ev.get("sessionId") == session:
                    return ev
            seen = len(self.events)
            self.ws.settimeout(max(deadline - time.monotonic(), 0.1))
            try:
                self.events.append(json.loads(self.ws.recv()))
            except Exception:  # a timeout (or a closed socket) ends the wait
                break
        raise TimeoutError(f"no {method} within {timeout}s")

    def evaluate(self, session: str, expression: str):
        result = self.send(
            "Runtime.evaluate",
            session,
            expression=expression,
            returnByValue=True,
            awaitPromise=True,
        )
        if "exceptionDetails" in result:
            raise RuntimeError(f"{expression!r}: {result['exceptionDetails']}")
        return result["result"].get("value")

    def close(self) -> None:
        self.ws.close()


@pytest.fixture(scope="module")
def site_url():
    if not (SITE / "index.html").is_file():
        pytest.skip(f"docs not built: no {SITE / 'index.html'} (run sphinx-build)")
    handler = functools.partial(_QuietHandler, directory=str(SITE))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/"
    server.shutdown()
    server.server_close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format, *args):
        pass


@pytest.fixture(scope="module")
def browser():
    pytest.importorskip("websocket", reason="pip install websocket-client")
    binary = _chromium()
    if binary is None:
        pytest.skip("no chromium binary (apt-get install -y chromium)")
    port = _free_port()
    profile = tempfile.mkdtemp(prefix="segswarm-chromium-")
    proc = subprocess.Popen(
        [
            binary,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={profile}",
            f"--remote-debugging-port={port}",
            "about:blank",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + TIMEOUT
        while True:
            try:
                with urllib.request.urlopen(
                    f"http://127.0.0.1:{port}/json/version"
                ) as r:
                    ws_url = json.load(r)["webSocketDebuggerUrl"]
                break
            except OSError:
                if proc.poll() is not None or time.monotonic() > deadline:
                    pytest.fail(f"chromium did not start (exit code {proc.poll()})")
                time.sleep(0.2)
        cdp = CDP(ws_url)
        yield cdp
        cdp.close()
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
        shutil.rmtree(profile, ignore_errors=True)


def open_page(cdp: CDP, url: str) -> tuple[str, list[str]]:
    """Load ``url`` in a new tab; return its session and the errors it logged."""
    target = cdp.send("Target.createTarget", url="about:blank")["targetId"]
    session = cdp.send("Target.attachToTarget", targetId=target, flatten=True)[
        "sessionId"
    ]
    for domain in ("Page", "Runtime", "Log"):
        cdp.send(f"{domain}.enable", session)
    cdp.send(
        "Emulation.setDeviceMetricsOverride",
        session,
        width=WIDTH,
        height=HEIGHT,
        deviceScaleFactor=1,
        mobile=False,
    )
    start = len(cdp.events)
    cdp.send("Page.navigate", session, url=url)
    cdp.wait_event("Page.loadEventFired", session)
    time.sleep(0.3)  # let deferred scripts run and report
    cdp.send("Runtime.evaluate", session, expression="1")  # drain pending events
    errors = []
    for ev in cdp.events[start:]:
        if ev.get("sessionId") != session:
            continue
        params = ev.get("params", {})
        if ev.get("method") == "Runtime.exceptionThrown":
            errors.append(params["exceptionDetails"].get("text", "exception"))
        elif ev.get("method") == "Runtime.consoleAPICalled" and params.get("type") in (
            "error",
            "assert",
        ):
            errors.append(" ".join(str(a.get("value")) for a in params["args"]))
        elif (
            ev.get("method") == "Log.entryAdded" and params["entry"]["level"] == "error"
        ):
            entry = params["entry"]
            errors.append(f"{entry.get('text')} {entry.get('url', '')}")
    return session, errors


def close_page(cdp: CDP, session: str) -> None:
    cdp.send("Page.close", session)


class _Ids(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.ids: set[str] = set()

    def handle_starttag(self, tag, attrs):
        for key, value in attrs:
            if key in ("id", "name") and value:
                self.ids.add(value)


@functools.cache
def _ids_of(url: str) -> frozenset[str]:
    with urllib.request.urlopen(url) as r:
        parser = _Ids()
        parser.feed(r.read().decode("utf-8"))
    return frozenset(parser.ids)


PAGES = sorted(
    rel
    for rel in (p.relative_to(SITE).as_posix() for p in SITE.rglob("*.html"))
    if rel not in SKIP_PAGES and not rel.startswith("_")  # _static, _sources, ...
) or ["index.html"]


def test_site_has_the_pages(site_url):
    names = {p.name for p in SITE.glob("*.html")}
    assert {"index.html", "env.html", "config.html", "api.html", "cli.html"} <= names


@pytest.mark.parametrize("page", PAGES)
def test_page_renders(site_url, browser, page):
    url = site_url + page
    session, errors = open_page(browser, url)
    try:
        assert errors == [], f"{page}: console errors {errors}"
        title = browser.evaluate(session, "document.title")
        assert "segswarm" in title
        images = browser.evaluate(
            session,
            "Array.from(document.images)"
            ".map(i => [i.src, i.complete && i.naturalWidth > 0])",
        )
        broken = [src for src, ok in images if not ok]
        assert broken == [], f"{page}: images that did not load: {broken}"
        links = browser.evaluate(
            session,
            "Array.from(document.querySelectorAll('a[href]')).map(a => a.href)",
        )
        wider, sticking_out = browser.evaluate(session, OVERFLOW_JS)
        shot = browser.send("Page.captureScreenshot", session, format="png")
        SHOTS.mkdir(parents=True, exist_ok=True)
        name = page.removesuffix(".html").replace("/", "__") + ".png"
        (SHOTS / name).write_bytes(base64.b64decode(shot["data"]))
    finally:
        close_page(browser, session)
    assert wider <= 0, f"{page}: {wider} px wider than a {WIDTH} px window"
    assert sticking_out == [], f"{page}: overflows the content column: {sticking_out}"
    internal = {href for href in links if href.startswith(site_url)}
    assert internal, f"{page}: no internal links"
    bad = []
    for href in sorted(internal):
        target, _, fragment = href.partition("#")
        try:
            with urllib.request.urlopen(target) as r:
                ok = r.status == 200
        except urllib.error.HTTPError:
            ok = False
        if ok and fragment and target.endswith(".html"):
            ok = urllib.parse.unquote(fragment) in _ids_of(target)
        if not ok:
            bad.append(href)
    assert bad == [], f"{page}: internal links that do not resolve: {bad}"


def test_index_shows_the_crossing(site_url, browser):
    session, _ = open_page(browser, site_url + "index.html")
    try:
        sources = browser.evaluate(
            session,
            "Array.from(document.images).filter(i => i.naturalWidth > 0)"
            ".map(i => i.src)",
        )
    finally:
        close_page(browser, session)
    assert any(s.endswith("crossing.gif") for s in sources)
    assert any(s.endswith("crossing.png") for s in sources)


def test_search_finds_the_env_page(site_url, browser):
    session, errors = open_page(browser, site_url + "search.html?q=segregation")
    try:
        deadline = time.monotonic() + TIMEOUT
        hits: list[str] = []
        while time.monotonic() < deadline:
            hits = browser.evaluate(
                session,
                "Array.from(document.querySelectorAll('#search-results a'))"
                ".map(a => a.getAttribute('href'))",
            )
            if any(re.match(r"(\./)?env\.html", h or "") for h in hits):
                break
            time.sleep(0.2)
    finally:
        close_page(browser, session)
    assert errors == []
    assert any(re.match(r"(\./)?env\.html", h or "") for h in hits), hits


def test_the_overflow_check_sees_a_wide_element_but_not_a_scrolled_table(
    site_url, browser
):
    session, _ = open_page(browser, site_url + "performance.html")
    try:
        wider, bad = browser.evaluate(session, OVERFLOW_JS)
        assert wider <= 0 and bad == []
        browser.evaluate(
            session,
            "document.querySelector('.content article').insertAdjacentHTML("
            "'beforeend', '<p id=wide style=\"width:3000px\">wide</p>')",
        )
        wider, bad = browser.evaluate(session, OVERFLOW_JS)
        assert wider > 0 and any(b.startswith("p.: wide") for b in bad)
        # The same width inside a table wrapper scrolls there: not an overflow.
        browser.evaluate(
            session,
            "const w = document.querySelector('.table-wrapper');"
            "w.appendChild(document.getElementById('wide'));",
        )
        wider, bad = browser.evaluate(session, OVERFLOW_JS)
        assert wider <= 0 and bad == []
    finally:
        close_page(browser, session)


def test_the_episode_viewer_loads_plays_and_scrubs(site_url, browser):
    session, errors = open_page(browser, site_url + "baselines.html")
    try:
        deadline = time.monotonic() + TIMEOUT
        state: dict = {}
        query = (
            "Array.from(document.querySelectorAll('.segswarm-viewer'))"
            ".map(v => [v.dataset.src, v.dataset.ready, v.dataset.frame,"
            " v.dataset.error || ''])"
        )
        while time.monotonic() < deadline:
            state = {src: rest for src, *rest in browser.evaluate(session, query)}
            if state and all(r[0] == "1" for r in state.values()):
                break
            time.sleep(0.2)
        kinds = {src.rsplit("/", 1)[-1] for src in state}
        assert kinds == {f"{k}.json" for k in segswarm_outcomes()}, state
        assert all(r == ["1", "0", ""] for r in state.values()), state
        # Play the first: the frame advances; pause; scrub to the end.
        first = "document.querySelector('.segswarm-viewer')"
        browser.evaluate(session, f"{first}.querySelector('button').click()")
        time.sleep(1.0)
        browser.evaluate(session, f"{first}.querySelector('button').click()")
        played = int(browser.evaluate(session, f"{first}.dataset.frame"))
        assert played > 3
        last = browser.evaluate(
            session,
            f"(() => {{ const s = {first}.querySelector('input');"
            " s.value = s.max; s.dispatchEvent(new Event('input'));"
            f" return [Number(s.max), Number({first}.dataset.frame)]; }})()",
        )
        assert last[0] == last[1] > played
        # At the last frame the learner has finished: it is still ringed (dark
        # pixels on the circle of radius rad + 3 around its robot).
        ring = browser.evaluate(
            session,
            f"(() => {{ const v = {first}, doc = v.segswarmViewer.doc;"
            " const c = v.querySelector('canvas'), ctx = c.getContext('2d');"
            " const f = doc.frames[Number(v.dataset.frame)];"
            " const s = c.width / (2 * doc.extent), p = f.pos[doc.learners[0]];"
            " const x = (p[0] + doc.extent) * s, y = (doc.extent - p[1]) * s;"
            " const r = Math.max(2, doc.robot_radius * s) + 3; let n = 0;"
            " for (let k = 0; k < 64; k++) { const a = k / 64 * 2 * Math.PI;"
            " const d = ctx.getImageData(Math.round(x + r * Math.cos(a)),"
            " Math.round(y + r * Math.sin(a)), 1, 1).data;"
            " if (d[0] < 90 && d[1] < 90 && d[2] < 90) n++; }"
            " return [n, f.active[0]]; })()",
        )
        assert ring[1] is False and ring[0] > 40, ring
    finally:
        close_page(browser, session)
    assert errors == [], errors


def _hostile(doc: dict) -> list[tuple[object, str]]:
    """Recordings that must not be drawn: (the recording, what the error names)."""
    n_robots, frame = len(doc["groups"]), doc["frames"][0]
    return [
        ({**doc, "n_sectors": 3e9}, "n_sectors must be an integer in [1, 360]"),
        ({**doc, "n_sectors": 2.5}, "n_sectors must be an integer"),
        ({**doc, "extent": None}, "extent must be a number"),
        ({**doc, "frames": []}, "frames must be an array of 1 to"),
        (
            {**doc, "frames": [{**frame, "pos": frame["pos"][:-1]}]},
            f"frames[0].pos must be an array of {n_robots} items",
        ),
        (
            {**doc, "frames": [{**frame, "pos": [[0, "1"]] * n_robots}]},
            "frames[0].pos[0] must be a point",
        ),
        ({**doc, "groups": [*doc["groups"][:-1], 99]}, f"groups[{n_robots - 1}]"),
        ({**doc, "learners": [n_robots]}, "learners[0] must be a robot index"),
        ({**doc, "format": "other/1"}, "format must be"),
        ([1, 2], "the document must be a JSON object"),
    ]


# Shows a recording in a new viewer element (the page's Viewer class, from a
# blob URL); resolves to [ready, error, shown text, has a canvas] once it drew
# or refused.
_SHOW_JS = """
(async (doc) => {
  const V = document.querySelector('.segswarm-viewer').segswarmViewer.constructor;
  const el = document.createElement('div');
  const blob = new Blob([JSON.stringify(doc)], {type: 'application/json'});
  el.dataset.src = URL.createObjectURL(blob);
  document.body.append(el);
  new V(el);
  for (let i = 0; i < 250 && !el.dataset.ready && !el.dataset.error; i++) {
    await new Promise((done) => setTimeout(done, 20));
  }
  const out = [el.dataset.ready || '', el.dataset.error || '', el.textContent,
               el.querySelector('canvas') !== null];
  el.remove();
  return out;
})
"""


def test_the_episode_viewer_refuses_a_hostile_recording(site_url, browser):
    # A recording claiming 3e9 sensor sectors froze the page (a loop over
    # them per learner per frame); now every recording is checked first and
    # a bad one shows why, in the page, at once.
    doc = json.loads((SITE / "_static" / "episodes" / "success.json").read_text())
    session, errors = open_page(browser, site_url + "baselines.html")
    try:
        deadline = time.monotonic() + TIMEOUT
        ready = "document.querySelector('.segswarm-viewer').dataset.ready"
        while browser.evaluate(session, ready) != "1":
            assert time.monotonic() < deadline, "the page's viewers did not load"
            time.sleep(0.2)

        def show(recording):
            started = time.monotonic()
            out = browser.evaluate(session, f"{_SHOW_JS}({json.dumps(recording)})")
            return out, time.monotonic() - started

        (ready, error, _, canvas), _ = show(doc)
        assert (ready, error, canvas) == ("1", "", True)  # the harness draws
        for recording, names in _hostile(doc):
            (ready, error, text, canvas), took = show(recording)
            assert names in error, (names, error)
            assert ready == "" and not canvas and "episode viewer: blob:" in text
            assert error in text  # the reason is shown in the page
            assert took < 5.0, (names, took)
    finally:
        close_page(browser, session)
    assert errors == [], errors


def segswarm_outcomes() -> list[str]:
    """The outcomes an episode on the empty map can end with (the page's)."""
    from segswarm import OUTCOMES

    # "obstacle" needs a map with obstacles: the baselines page records the
    # default (empty) world.
    return [o for o in OUTCOMES if o not in ("running", "obstacle")]
