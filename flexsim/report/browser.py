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
from typing import Mapping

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
