"""Headless Chromium for the tests that look at pages: the DOM after scripts ran, screenshots, and
the addresses the page requested (Chromium's net log), with every host name unresolvable so that
nothing outside 127.0.0.1 can be reached."""

from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def chromium() -> str:
    """The browser's path; skips the test (saying how to install one) when there is none."""
    for name in NAMES:
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("headless Chromium not found (Debian: apt-get install chromium)")


def _run(url: str, action: list[str], netlog: Path | None, window: str, budget_ms: int) -> str:
    with tempfile.TemporaryDirectory() as profile:
        args = [
            chromium(),
            "--headless",
            "--no-sandbox",  # tests run as root in containers
            "--disable-gpu",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",  # offline but for this machine
            f"--user-data-dir={profile}",
            f"--window-size={window}",
            f"--virtual-time-budget={budget_ms}",
            *([f"--log-net-log={netlog}", "--net-log-capture-mode=Default"] if netlog else []),
            *action,
            url,
        ]
        result = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    return result.stdout


def dump_dom(url: str, netlog: Path | None = None, window: str = "1400,1000", budget_ms: int = 20000) -> str:
    """The page's DOM after its scripts ran for ``budget_ms`` of virtual time."""
    return _run(url, ["--dump-dom"], netlog, window, budget_ms)


def screenshot(url: str, path: Path, window: str = "1400,1000", budget_ms: int = 20000) -> None:
    _run(url, [f"--screenshot={path}"], None, window, budget_ms)
    assert path.stat().st_size > 0


def requested_urls(netlog: Path) -> set[str]:
    """Every URL Chromium requested, from its net log."""
    data = json.loads(netlog.read_text())
    urls = set()
    for event in data.get("events", []):
        params = event.get("params") or {}
        for key in ("url", "original_url"):
            if isinstance(params.get(key), str):
                urls.add(params[key])
    return urls
