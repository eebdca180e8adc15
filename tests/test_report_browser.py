"""The margin report's HTML opened in a real headless browser (Debian's chromium).

Chromium is driven through its DevTools protocol over ``--remote-debugging-pipe``
(JSON messages on file descriptors 3 and 4, NUL-terminated), so no Python package
is needed. The page is checked as loaded: ``document.readyState`` complete, every
``<img>`` decoded with a natural width > 0, no console error, no uncaught
exception, no error log entry (failed loads, blocked content) and no request
other than the file itself and inline ``data:`` URLs.

The test skips, saying why, only where chromium is not installed; ``.ci/run``
installs it where it can.
"""

from __future__ import annotations

import fcntl
import json
import os
import select
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from auvblocks.report import margin_report, write_report

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--remote-debugging-pipe",
)

#: Resolves to [{width, height, decoded, error}] for every <img>, after decoding.
IMAGES_JS = """
Promise.all([...document.images].map(img => img.decode().then(
    () => ({width: img.naturalWidth, height: img.naturalHeight, decoded: true}),
    err => ({width: img.naturalWidth, height: img.naturalHeight, decoded: false,
             error: String(err)}))))
"""


def _chromium() -> str | None:
    for name in ("chromium", "/usr/bin/chromium"):
        path = shutil.which(name)
        if path:
            return path
    return None


class DevTools:
    """A chromium process and its DevTools protocol pipe."""

    def __init__(self, exe: str, profile: Path, timeout: float = 60.0) -> None:
        self.timeout = timeout
        self.events: list[dict] = []
        self._id = 0
        self._buf = b""
        to_chrome_r, self._to_chrome = os.pipe()
        self._from_chrome, from_chrome_w = os.pipe()

        def child_fds() -> None:  # the protocol's fds: 3 reads commands, 4 writes replies
            a = fcntl.fcntl(to_chrome_r, fcntl.F_DUPFD, 10)
            b = fcntl.fcntl(from_chrome_w, fcntl.F_DUPFD, 10)
            os.dup2(a, 3)
            os.dup2(b, 4)

        self.proc = subprocess.Popen(
            [exe, *FLAGS, f"--user-data-dir={profile}", "about:blank"],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            close_fds=False,
            preexec_fn=child_fds,
        )
        os.close(to_chrome_r)
        os.close(from_chrome_w)

    def _read_message(self, deadline: float) -> dict:
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([self._from_chrome], [], [], max(left, 0.0))
            if not ready:
                raise TimeoutError("no reply from chromium's DevTools pipe")
            chunk = os.read(self._from_chrome, 1 << 16)
            if not chunk:
                raise RuntimeError("chromium closed its DevTools pipe")
            self._buf += chunk
        raw, self._buf = self._buf.split(b"\0", 1)
        return json.loads(raw)

    def send(self, method: str, params: dict | None = None, session: str | None = None) -> dict:
        """Send one command and wait for its reply, keeping the events that arrive."""
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._to_chrome, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + self.timeout
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def wait_for(self, method: str) -> dict:
        """Wait for an event (or return one already received)."""
        deadline = time.monotonic() + self.timeout
        while True:
            for ev in self.events:
                if ev.get("method") == method:
                    return ev
            self.events.append(self._read_message(deadline))

    def close(self) -> None:
        try:
            self.send("Browser.close")
        except (RuntimeError, TimeoutError, OSError):
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._to_chrome)
        os.close(self._from_chrome)


def open_page(exe: str, url: str, profile: Path) -> dict:
    """Load ``url`` in a fresh headless chromium; return what the checks need."""
    dt = DevTools(exe, profile)
    try:
        target = dt.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = dt.send("Target.attachToTarget", {"targetId": target, "flatten": True})[
            "sessionId"
        ]
        for domain in ("Page", "Runtime", "Log", "Network"):
            dt.send(f"{domain}.enable", session=session)
        dt.send("Page.navigate", {"url": url}, session=session)
        dt.wait_for("Page.loadEventFired")

        def evaluate(expr: str):
            res = dt.send(
                "Runtime.evaluate",
                {"expression": expr, "awaitPromise": True, "returnByValue": True},
                session=session,
            )
            return res["result"].get("value")

        page = {
            "ready": evaluate("document.readyState"),
            "title": evaluate("document.title"),
            "images": evaluate(IMAGES_JS),
        }
        dt.send("Runtime.evaluate", {"expression": "0"}, session=session)  # flush events
    finally:
        dt.close()
    page["errors"] = _errors(dt.events)
    page["requests"] = [
        e["params"]["request"]["url"]
        for e in dt.events
        if e.get("method") == "Network.requestWillBeSent"
    ]
    return page


def _errors(events: list[dict]) -> list[str]:
    out = []
    for e in events:
        method, p = e.get("method"), e.get("params", {})
        if method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            out.append("console: " + " ".join(str(a.get("value")) for a in p.get("args", [])))
        elif method == "Runtime.exceptionThrown":
            d = p["exceptionDetails"]
            out.append(
                f"exception: {d.get('text', '')} {d.get('exception', {}).get('description', '')}"
            )
        elif method == "Log.entryAdded" and p["entry"].get("level") == "error":
            out.append(f"log ({p['entry'].get('source')}): {p['entry'].get('text')}")
    return out


@pytest.fixture(scope="module")
def chromium() -> str:
    exe = _chromium()
    if exe is None:
        pytest.skip(
            "chromium is not installed (Debian: apt-get install -y chromium; .ci/run installs "
            "it where apt-get can): the margin report's browser test cannot run"
        )
    return exe


def test_margin_report_in_browser(chromium, tmp_path):
    report = margin_report(speeds=(0.0,), faults=(0,), loops=("tauc_Z", "tauc_M", "tauc_Z,tauc_M"))
    paths = write_report(report, tmp_path / "report")
    html = paths["html"]
    for p in list(paths.values()):
        if p.suffix == ".png":
            p.unlink()  # the page must not need the image files beside it
    page = open_page(chromium, html.as_uri(), tmp_path / "profile")
    assert page["ready"] == "complete" and page["title"] == "Linear margin report"
    assert len(page["images"]) == 2, page["images"]  # Bode and Nyquist at hover
    for im in page["images"]:
        assert im["decoded"] and im["width"] > 0 and im["height"] > 0, im
    assert page["errors"] == []
    assert {u.split(":", 1)[0] for u in page["requests"]} <= {"file", "data"}, page["requests"]


def test_harness_sees_broken_images_and_console_errors(chromium, tmp_path):
    """The checks above can fail: a page with a broken image and a console error."""
    bad = tmp_path / "bad.html"
    bad.write_text(
        "<!DOCTYPE html><html><head><title>bad</title></head><body>"
        "<img src='data:image/png;base64,AAAA'><script>console.error('boom')</script>"
        "</body></html>",
        encoding="utf-8",
    )
    page = open_page(chromium, bad.as_uri(), tmp_path / "profile")
    assert page["ready"] == "complete"
    assert [im["decoded"] for im in page["images"]] == [False]
    assert page["images"][0]["width"] == 0
    assert any("boom" in e for e in page["errors"]), page["errors"]
