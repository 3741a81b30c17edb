"""The system's headless Chromium for the live page (the browser tests and
``benchmarks/web_live.py``): Debian's package, driven by playwright, never a downloaded
browser (``playwright install`` is not used)."""

from __future__ import annotations

CHROMIUM = "/usr/bin/chromium"  # apt-get install chromium (make chromium)
CHROMIUM_ARGS = (
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
)
