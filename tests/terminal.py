"""``ics-lab teach`` in a real pseudo-terminal, for the tests: keys written to it, the screen read from it."""

from __future__ import annotations

import os
import pty
import re
import select
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "RERUN_ANALYTICS": "0"}
ENV.pop("DISPLAY", None)
ENV.pop("WAYLAND_DISPLAY", None)


class Pty:
    """ics-lab teach in a pseudo-terminal: keys written to it, the screen read from it."""

    def __init__(self, args) -> None:
        master, slave = pty.openpty()
        self.master = master
        self.proc = subprocess.Popen([sys.executable, "-m", "ics_lab.cli", "teach", *args], stdin=slave, stdout=slave,
                                     stderr=slave, env=ENV, cwd=ROOT, start_new_session=True)
        os.close(slave)
        self.screen = b""

    def read(self, seconds: float = 0.05) -> None:
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            ready, _, _ = select.select([self.master], [], [], max(left, 0))
            if ready:
                try:
                    chunk = os.read(self.master, 65536)
                except OSError:  # the child closed the terminal
                    return
                if not chunk:
                    return
                self.screen += chunk
            if left <= 0:
                return

    def status(self) -> str:
        """The last status line drawn in full (each is drawn as CR, the line, erase to its end:
        a read may end in the middle of one, which is not shown yet)."""
        lines = re.split(r"[\r\n]", self.screen.decode(errors="replace"))
        shown = [line.removesuffix("\x1b[K") for line in lines if line.startswith("[") and line.endswith("\x1b[K")]
        return shown[-1] if shown else ""

    def finish(self, limit: float = 120.0) -> int:
        """Read the screen until the command exits (a terminal nobody reads can block its writes)."""
        deadline = time.monotonic() + limit
        while self.proc.poll() is None and time.monotonic() < deadline:
            self.read(0.05)
        self.read(0.2)
        assert self.proc.poll() is not None, "the command did not exit: " + self.screen.decode(errors="replace")[-2000:]
        return self.proc.returncode

    def until(self, condition, keys: bytes = b"", limit: float = 90.0) -> str:
        """Send ``keys`` every 50 ms (a held key's auto-repeat) until the status line meets ``condition``."""
        deadline = time.monotonic() + limit
        while time.monotonic() < deadline:
            if keys:
                os.write(self.master, keys)
            self.read(0.05)
            if condition(self.status()):
                return self.status()
            assert self.proc.poll() is None, self.screen.decode(errors="replace")[-2000:]
        raise AssertionError(f"the status line never got there: {self.status()!r}")

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        os.close(self.master)
