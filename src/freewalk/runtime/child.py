"""Helper processes of the session (the bag writer, the localiser) and interrupts."""

from __future__ import annotations

import signal
import subprocess
import threading
from typing import Any


def spawn_ignoring_signals(argv: list[str], **popen: Any) -> subprocess.Popen[bytes]:
    """Start a child with SIGINT and SIGTERM ignored from its first instruction.

    Ctrl-C and SIGTERM reach the whole process group; a helper must end when the session
    closes its pipe, never mid-record or with a traceback of its own.  An ignored
    disposition survives exec and Python keeps it, so even a Ctrl-C while the child is
    still importing cannot interrupt it; the parent's handlers are put back at once.
    """
    popen.setdefault("stdin", subprocess.PIPE)
    if threading.current_thread() is not threading.main_thread():
        return subprocess.Popen(argv, **popen)
    sigs = (signal.SIGINT, signal.SIGTERM)
    old = {s: signal.signal(s, signal.SIG_IGN) for s in sigs}
    try:
        return subprocess.Popen(argv, **popen)
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
