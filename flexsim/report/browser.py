"""Open a page in headless Chromium, offline, and read back what it drew and requested.

For the report's tests and ``benchmarks/report.py``; the reports themselves need no browser.
Chromium runs with networking blocked twice over (every host name resolves to nothing, and
every request goes to a proxy on a dead local port) and writes a NetLog; a request the *page*
made is one whose network isolation key is the page's ``file://`` site (the browser's own
background requests carry other keys). Console messages come from Chromium's log on stderr.
The page's probe (:mod:`flexsim.report.page`) reports, in ``<body>`` data attributes, what it
drew and which errors it saw; ``--dump-dom`` prints the DOM after ``--virtual-time-budget``.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from flexsim.errors import FlexsimError

#: Names of the Chromium executable, tried in order (Debian's package installs ``chromium``).
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")

_OFFLINE = ("--host-resolver-rules=MAP * ~NOTFOUND", "--proxy-server=127.0.0.1:9",
            "--disable-background-networking", "--disable-component-update", "--no-first-run",
            "--disable-sync", "--disable-default-apps", "--disable-extensions")
_GL = ("--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--ignore-gpu-blocklist")


class BrowserError(FlexsimError):
    """No Chromium, or it failed to load the page."""


@dataclass(frozen=True)
class PageLoad:
    """What a page did in the browser.

    Attributes
    ----------
    attributes
        The data attributes of ``<body>`` (``ready``, ``plots``, ``frames``, ``errors``,
        ``resources``, ``load-ms``, ...).
    errors
        Texts of the errors the page's probe saw (uncaught exceptions, ``console.error``).
    console
        Every console message in Chromium's log (its log prefix does not tell the level; the
        probe's ``errors`` hold the page's errors).
    requests
        URLs (not ``file:``, ``data:``, ``blob:``) the page asked the network for.
    wall_time
        Seconds from starting Chromium to its exit.
    dom
        The serialized DOM.
    """

    attributes: Mapping[str, str]
    errors: tuple[str, ...]
    console: tuple[str, ...]
    requests: tuple[str, ...]
    wall_time: float
    dom: str = field(repr=False, default="")


def find_chromium() -> str | None:
    """Path of a Chromium executable (``$FLEXSIM_CHROMIUM`` first), or None."""
    env = os.environ.get("FLEXSIM_CHROMIUM")
    if env:
        return env
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def _chromium(exe: str | None) -> str:
    exe = exe or find_chromium()
    if exe is None:
        raise BrowserError("no Chromium found (tried " + ", ".join(CHROMIUM_NAMES) +
                           "; Debian: apt-get install chromium; or set FLEXSIM_CHROMIUM)")
    return exe


#: Window size [px] of both the DOM dump and the screenshot, so that element positions the
#: page reports match the screenshot's pixels.
WINDOW = (1280, 1600)


def _base_args(exe: str, profile: str, budget_ms: int, window: tuple[int, int] = WINDOW) -> list[str]:
    args = [exe, "--headless", f"--user-data-dir={profile}", f"--virtual-time-budget={int(budget_ms)}",
            f"--window-size={int(window[0])},{int(window[1])}", "--hide-scrollbars", "--mute-audio",
            *_OFFLINE, *_GL]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        args.append("--no-sandbox")  # Chromium refuses to run as root with its sandbox
    return args


def _run(args: list[str], timeout: float) -> tuple[subprocess.CompletedProcess, float]:
    start = time.perf_counter()
    try:
        proc = subprocess.run(args, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        raise BrowserError(f"Chromium did not finish within {timeout:g} s: {' '.join(args[-1:])}") from None
    return proc, time.perf_counter() - start


def page_requests(netlog: str | Path) -> tuple[str, ...]:
    """URLs the page (top-level site ``file://``) requested, from a Chromium NetLog."""
    try:
        data = json.loads(Path(netlog).read_text(encoding="utf-8", errors="replace"))
    except (OSError, ValueError) as exc:
        raise BrowserError(f"{netlog}: cannot read Chromium's NetLog ({exc})") from None
    types = data.get("constants", {}).get("logEventTypes", {})
    start = types.get("URL_REQUEST_START_JOB")
    urls = []
    for event in data.get("events", []):
        params = event.get("params") or {}
        url = str(params.get("url", ""))
        if event.get("type") != start or re.match(r"(file|data|blob|chrome|about):", url):
            continue
        if "file://" in str(params.get("network_isolation_key", "")):
            urls.append(url)
    return tuple(dict.fromkeys(urls))


def load_page(page: str | Path, *, budget_ms: int = 60000, timeout: float = 240.0,
              exe: str | None = None, fragment: str = "") -> PageLoad:
    """Open ``page`` in headless Chromium, offline, and report what it did.

    Parameters
    ----------
    page
        The HTML file.
    budget_ms
        Chromium's ``--virtual-time-budget`` [ms]: how long the page may run (virtual time
        runs ahead whenever the page is idle).
    timeout
        Wall-clock limit [s] of the Chromium process.
    exe
        Chromium executable (default: :func:`find_chromium`).
    fragment
        Appended to the page's address after ``#`` (a report opens every folded group of
        figures at ``open-all``).

    Raises
    ------
    BrowserError
        No Chromium, it timed out or printed no DOM.
    """
    exe = _chromium(exe)
    page = Path(page).resolve()
    if not page.is_file():
        raise BrowserError(f"{page}: no such page")
    with tempfile.TemporaryDirectory(prefix="flexsim-chromium-") as tmp:
        netlog = Path(tmp) / "netlog.json"
        args = _base_args(exe, str(Path(tmp) / "profile"), budget_ms) + [
            "--enable-logging=stderr", "--log-level=0", f"--log-net-log={netlog}", "--dump-dom", page.as_uri() + (f"#{fragment}" if fragment else "")]
        proc, wall = _run(args, timeout)
        if "<body" not in proc.stdout:
            raise BrowserError(f"Chromium printed no DOM for {page} (exit {proc.returncode}): "
                               f"{proc.stderr.strip()[-800:]}")
        requests = page_requests(netlog) if netlog.is_file() else ()
    dom = proc.stdout
    tag = re.search(r"<body([^>]*)>", dom)
    attributes = dict(re.findall(r'data-([a-z0-9-]+)="([^"]*)"', tag.group(1))) if tag else {}
    probe = re.search(r'<pre id="flexsim-errors">(.*?)</pre>', dom, re.S)
    errors = tuple(line for line in (probe.group(1).splitlines() if probe else []) if line.strip())
    console = tuple(line for line in proc.stderr.splitlines() if ":CONSOLE" in line)
    return PageLoad(attributes, errors, console, requests, wall, dom)


def screenshot(page: str | Path, png: str | Path, *, window: tuple[int, int] = WINDOW,
               budget_ms: int = 60000, timeout: float = 240.0, exe: str | None = None) -> Path:
    """A PNG of the top ``window`` (width, height) pixels of ``page`` in headless Chromium, offline."""
    exe = _chromium(exe)
    page = Path(page).resolve()
    png = Path(png).resolve()
    with tempfile.TemporaryDirectory(prefix="flexsim-chromium-") as tmp:
        args = _base_args(exe, str(Path(tmp) / "profile"), budget_ms, window) + [
            f"--screenshot={png}", page.as_uri()]
        proc, _ = _run(args, timeout)
    if not png.is_file():
        raise BrowserError(f"Chromium wrote no screenshot of {page} (exit {proc.returncode}): "
                           f"{proc.stderr.strip()[-800:]}")
    return png


@dataclass(frozen=True)
class RealTimeLoad:
    """A page opened in real time (no virtual time) through the DevTools protocol.

    Attributes
    ----------
    attributes
        The data attributes of ``<body>`` once the page reported ``ready`` (``first-ms`` and
        ``load-ms`` are then real milliseconds of the page's own clock).
    start_s
        Seconds from starting Chromium until it answered (browser start-up).
    ready_s
        Seconds from the navigation command to ``ready``, measured outside the browser.
    value
        What the ``evaluate`` expression returned once the page was ready (JSON-like), or None.
    """

    attributes: Mapping[str, str]
    start_s: float
    ready_s: float
    value: Any = None


class _Pipe:
    """The DevTools protocol over Chromium's ``--remote-debugging-pipe``: JSON messages
    ended by a NUL byte, written to the browser's fd 3, read from its fd 4."""

    def __init__(self, to_browser: int, from_browser: int):
        self.w, self.r = to_browser, from_browser
        self.buf = b""
        self.next_id = 0

    def call(self, method: str, params: dict | None = None, session: str | None = None,
             timeout: float = 60.0) -> dict:
        import select

        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self.w, json.dumps(msg).encode() + b"\0")
        end = time.perf_counter() + timeout
        while True:
            while b"\0" in self.buf:
                raw, self.buf = self.buf.split(b"\0", 1)
                reply = json.loads(raw)
                if reply.get("id") == self.next_id:
                    if "error" in reply:
                        raise BrowserError(f"Chromium refused {method}: {reply['error']}")
                    return reply.get("result", {})
            left = end - time.perf_counter()
            if left <= 0 or not select.select([self.r], [], [], left)[0]:
                raise BrowserError(f"Chromium did not answer {method} within {timeout:g} s")
            chunk = os.read(self.r, 1 << 20)
            if not chunk:
                raise BrowserError(f"Chromium closed its DevTools pipe during {method}")
            self.buf += chunk


def load_page_real_time(page: str | Path, *, timeout: float = 120.0, exe: str | None = None,
                        fragment: str = "", poll_s: float = 0.02, evaluate: str | None = None) -> RealTimeLoad:
    """Open ``page`` in headless Chromium, offline, in real time (the DevTools protocol over a
    pipe; :func:`load_page` lets virtual time run ahead whenever the page is idle, so its
    page clock is not a user's), and wait until the page's probe reports ``ready``; then
    evaluate the JavaScript expression ``evaluate`` in the page, if given (its value, awaited if
    it is a promise, is the result's ``value``: e.g. a benchmark's timing of the 3D view).

    Raises
    ------
    BrowserError
        No Chromium, no DevTools answer, or the page not ready within ``timeout`` [s].
    """
    exe = _chromium(exe)
    page = Path(page).resolve()
    if not page.is_file():
        raise BrowserError(f"{page}: no such page")
    url = page.as_uri() + (f"#{fragment}" if fragment else "")
    # (the profile folder is removed while the browser's last processes may still exit)
    with tempfile.TemporaryDirectory(prefix="flexsim-chromium-", ignore_cleanup_errors=True) as tmp:
        args = [a for a in _base_args(exe, str(Path(tmp) / "profile"), 0)
                if not a.startswith("--virtual-time-budget")] + ["--remote-debugging-pipe", "about:blank"]
        to_r, to_w = os.pipe()      # the browser reads fd 3
        from_r, from_w = os.pipe()  # and writes fd 4

        def child_fds():  # (the child closes other descriptors after this: 3 and 4 are kept)
            w = os.dup(from_w)  # from_w may be 3 itself
            os.dup2(to_r, 3)
            os.dup2(w, 4)

        t0 = time.perf_counter()
        proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, pass_fds=(3, 4, to_r, from_w),
                                preexec_fn=child_fds, start_new_session=True)
        os.close(to_r)
        os.close(from_w)
        pipe = _Pipe(to_w, from_r)
        try:
            targets = pipe.call("Target.getTargets", timeout=timeout)["targetInfos"]
            start_s = time.perf_counter() - t0
            target = next(t["targetId"] for t in targets if t.get("type") == "page")
            session = pipe.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
            probe = ("document.body ? JSON.stringify(Object.assign({}, document.body.dataset)) : '{}'")
            t1 = time.perf_counter()
            pipe.call("Page.navigate", {"url": url}, session)
            while True:
                got = pipe.call("Runtime.evaluate", {"expression": probe, "returnByValue": True}, session)
                data = json.loads(got.get("result", {}).get("value", "{}") or "{}")
                if data.get("ready") == "1":
                    ready_s = time.perf_counter() - t1
                    break
                if time.perf_counter() - t1 > timeout:
                    raise BrowserError(f"{page}: not ready within {timeout:g} s of real time")
                time.sleep(poll_s)
            value = None
            if evaluate is not None:
                got = pipe.call("Runtime.evaluate", {"expression": evaluate, "returnByValue": True,
                                                     "awaitPromise": True}, session, timeout=timeout)
                if "exceptionDetails" in got:
                    raise BrowserError(f"{page}: the expression failed: {got['exceptionDetails']}")
                value = got.get("result", {}).get("value")
        finally:
            os.close(to_w)
            os.close(from_r)
            # the executable may be a wrapper script: end the browser's whole process group
            try:
                os.killpg(proc.pid, 9)
            except ProcessLookupError:
                pass
            proc.wait()
    # dataset's camelCase names as the data attributes load_page reads (firstMs -> first-ms)
    attributes = {re.sub(r"([A-Z])", lambda m: "-" + m.group(1).lower(), k): str(v) for k, v in data.items()}
    return RealTimeLoad(attributes, start_s, ready_s, value)
