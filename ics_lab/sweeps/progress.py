"""A sweep's progress line on stderr: runs done, running and left, elapsed time and an
estimate of the rest.

On a terminal it is one line that redraws (tqdm: it fits the terminal's width and
estimates the time left from a smoothed rate of finished runs); in a log file it is a
plain line per finished run, so that the log reads in order.
"""

from __future__ import annotations

import io
import sys
from typing import TextIO

from tqdm import tqdm

FORMAT = "runs: {n_fmt}/{total_fmt} done{postfix}; {elapsed} elapsed, about {remaining} to go"


class Progress:
    """Counts a sweep's runs: ``started()`` when a run goes to a worker, ``finished(ok)`` when it ends."""

    def __init__(self, total: int, kept: int, stream: TextIO | None = None, quiet: bool = False) -> None:
        self.total = total
        self.done = kept  # runs finished before this sweep count as done
        self.running = 0
        self.failed = 0
        self.stream = stream or sys.stderr
        self.quiet = quiet
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        sink = self.stream if self.tty and not quiet else io.StringIO()  # off a terminal, the lines are ours
        self._bar = tqdm(total=total, initial=kept, file=sink, bar_format=FORMAT, dynamic_ncols=True,
                         leave=True, smoothing=0.3, mininterval=0.5)
        self._update_postfix()

    def _update_postfix(self) -> None:
        left = self.total - self.done - self.running
        text = f"{self.running} running, {left} left" + (f", {self.failed} failed" if self.failed else "")
        self._bar.set_postfix_str(text, refresh=self.tty)

    def started(self) -> None:
        self.running += 1
        self._update_postfix()

    def finished(self, ok: bool) -> None:
        self.running -= 1
        self.done += 1
        self.failed += 0 if ok else 1
        self._update_postfix()
        self._bar.update(1)
        if not self.tty and not self.quiet:
            print(self.line(), file=self.stream, flush=True)

    def line(self) -> str:
        """The progress line as it reads now."""
        text = tqdm.format_meter(**{**self._bar.format_dict, "bar_format": FORMAT})
        return text if self.done < self.total else text.split(", about")[0]

    def close(self) -> None:
        self._bar.close()
