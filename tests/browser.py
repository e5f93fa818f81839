"""A page in a real browser: headless Chromium driven over its DevTools protocol on a pipe.

Why this way: Chromium's ``--remote-debugging-pipe`` speaks the DevTools protocol (JSON
messages ended by a NUL byte) on file descriptors 3 and 4, so the standard library drives it:
no websocket client, no Playwright and its own browser download (which this machine cannot
fetch), no driver binary. ``--screenshot`` and ``--dump-dom`` alone cannot say whether an image
failed to load or an element sticks out of the window; the protocol's ``Runtime.evaluate``
asks the rendered page, after its load event, and ``Page.captureScreenshot`` takes the whole
page.

:func:`check_page` opens a file, waits for the load event, and returns what it found: every
``<img>`` that did not load (``complete`` and a ``naturalWidth``), the document's width against
the window's (horizontal overflow of the page) and every element whose box ends right of the
window outside a box that scrolls sideways by design, and writes the full-page screenshot.
Debian's ``chromium`` package (``.ci/run`` installs it); the tests that need it skip with the
reason where it is missing and ``CI`` is unset, and fail in CI.
"""
from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import pytest

#: flags for a quiet, offline, reproducible headless browser
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-extensions", "--disable-default-apps", "--mute-audio",
         "--hide-scrollbars", "--remote-debugging-pipe")

#: runs in the page after its load event: what did not load, what sticks out
_CHECK = r"""(() => {
  const vw = document.documentElement.clientWidth;
  const images = Array.from(document.images).map(i => ({
      src: i.getAttribute('src'), ok: i.complete && i.naturalWidth > 0,
      width: i.naturalWidth, shown: i.getBoundingClientRect().width}));
  const inScroller = el => { for (let p = el.parentElement; p; p = p.parentElement) {
      const s = getComputedStyle(p);
      if ((s.overflowX === 'auto' || s.overflowX === 'scroll') && p !== document.body &&
          p !== document.documentElement) return true; } return false; };
  const wide = [];
  for (const el of document.body.querySelectorAll('*')) {
    const r = el.getBoundingClientRect();
    if (r.width > 0 && r.right > vw + 1 && !inScroller(el))
      wide.push(el.tagName.toLowerCase() + (el.className ? '.' + el.className : '') +
                ' right=' + Math.round(r.right));
  }
  return {viewport: vw, scrollWidth: document.documentElement.scrollWidth,
          height: document.documentElement.scrollHeight, images, wide: wide.slice(0, 20),
          links: Array.from(document.links).map(a => a.getAttribute('href')),
          scripts: document.scripts.length, title: document.title};
})()"""


def chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def need_chromium() -> str:
    """The browser's path; skip the test where it is missing (fail under CI)."""
    path = chromium()
    if path is None:
        if os.environ.get("CI"):
            pytest.fail("Debian's `chromium` is not installed (.ci/run installs it)")
        pytest.skip("no `chromium` on this machine (apt-get install chromium)")
    return path


class _Pipe:
    def __init__(self, proc, write_fd: int, read_fd: int):
        self.proc, self.w, self.r = proc, write_fd, read_fd
        self.buf = b""
        self.next_id = 0
        self.events: list[dict] = []

    def send(self, method: str, timeout: float = 60.0, **params) -> dict:
        self.next_id += 1
        mid = self.next_id
        os.write(self.w, json.dumps({"id": mid, "method": method, "params": params}).encode()
                 + b"\0")
        while True:
            msg = self.read(timeout)
            if msg.get("id") == mid:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            self.events.append(msg)

    def read(self, timeout: float) -> dict:
        end = time.monotonic() + timeout
        while b"\0" not in self.buf:
            if time.monotonic() > end:
                raise TimeoutError("Chromium did not answer in time")
            import select
            ready, _, _ = select.select([self.r], [], [], 0.5)
            if ready:
                chunk = os.read(self.r, 1 << 20)
                if not chunk:
                    raise RuntimeError(f"Chromium closed its pipe (exit {self.proc.poll()})")
                self.buf += chunk
        raw, self.buf = self.buf.split(b"\0", 1)
        return json.loads(raw)

    def wait_event(self, method: str, timeout: float = 60.0) -> dict:
        for i, e in enumerate(self.events):
            if e.get("method") == method:
                return self.events.pop(i)
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            msg = self.read(end - time.monotonic())
            if msg.get("method") == method:
                return msg
            self.events.append(msg)
        raise TimeoutError(f"no {method} within {timeout} s")


def _high(*fds: int) -> list[int]:
    """The pipe's ends moved to descriptors ≥ 10, so that the child's dup2 onto 3 and 4 can
    never overwrite one before it is copied."""
    import fcntl

    out = []
    for fd in fds:
        out.append(fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10))
        os.close(fd)
    return out


def check_page(page: Path, screenshot: Path, width: int = 1280, height: int = 900) -> dict:
    """Render ``page`` (a file) in headless Chromium at ``width`` × ``height`` CSS pixels; write
    the full-page PNG to ``screenshot``; return the page's answers (see the module docstring)."""
    exe = need_chromium()
    profile = tempfile.mkdtemp(prefix="ocsim-chromium-")
    to_browser_r, to_browser_w = _high(*os.pipe())
    from_browser_r, from_browser_w = _high(*os.pipe())
    # the browser reads commands on fd 3 and writes answers on fd 4
    proc = subprocess.Popen(
        [exe, *FLAGS, f"--user-data-dir={profile}", f"--window-size={width},{height}",
         "about:blank"],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        pass_fds=(3, 4), preexec_fn=lambda: (os.dup2(to_browser_r, 3), os.dup2(from_browser_w, 4),
                                             None)[-1])
    os.close(to_browser_r)
    os.close(from_browser_w)
    pipe = _Pipe(proc, to_browser_w, from_browser_r)
    try:
        target = pipe.send("Target.createTarget", url="about:blank")["targetId"]
        session = pipe.send("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]

        def call(method, **params):
            pipe.next_id += 1
            mid = pipe.next_id
            os.write(pipe.w, json.dumps({"id": mid, "sessionId": session, "method": method,
                                         "params": params}).encode() + b"\0")
            while True:
                msg = pipe.read(60.0)
                if msg.get("id") == mid:
                    if "error" in msg:
                        raise RuntimeError(f"{method}: {msg['error']}")
                    return msg.get("result", {})
                pipe.events.append(msg)

        call("Page.enable")
        call("Emulation.setDeviceMetricsOverride", width=width, height=height,
             deviceScaleFactor=1, mobile=False)
        call("Page.navigate", url=Path(page).resolve().as_uri())
        pipe.wait_event("Page.loadEventFired")
        found = call("Runtime.evaluate", expression=_CHECK, returnByValue=True)["result"]["value"]
        shot = call("Page.captureScreenshot", format="png", captureBeyondViewport=True)
        screenshot = Path(screenshot)
        screenshot.parent.mkdir(parents=True, exist_ok=True)
        screenshot.write_bytes(base64.b64decode(shot["data"]))
        found["screenshot"] = str(screenshot)
        return found
    finally:
        try:
            pipe.send("Browser.close", timeout=10)
        except (RuntimeError, TimeoutError, OSError):
            pass
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        os.close(to_browser_w)
        os.close(from_browser_r)
        shutil.rmtree(profile, ignore_errors=True)


def assert_page_reads(page: Path, screenshot: Path, **kw) -> dict:
    """:func:`check_page`, then: every image loaded, nothing wider than the window, no script;
    prints where the screenshot is (``pytest -s`` or the report's captured output)."""
    found = check_page(page, screenshot, **kw)
    print(f"screenshot of {page.name}: {found['screenshot']}")
    broken = [i["src"] for i in found["images"] if not i["ok"]]
    assert not broken, f"{page}: images that did not load: {broken}"
    assert found["scrollWidth"] <= found["viewport"], (
        f"{page}: the page is {found['scrollWidth']} px wide in a {found['viewport']} px window; "
        f"too wide: {found['wide']}")
    assert not found["wide"], f"{page}: elements right of the window: {found['wide']}"
    assert found["scripts"] == 0, f"{page} holds {found['scripts']} script(s)"
    return found
