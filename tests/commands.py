"""ics-lab commands in tests, run in this process through ``ics_lab.cli.main``.

A subprocess is for what only a process shows (a signal, a kill, what a fresh interpreter
imports, a terminal, the registry of another working folder); everything else is run here,
which spares the tests the interpreter's start and its imports.
"""

from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass

from ics_lab import cli


@dataclass(frozen=True)
class Completed:
    """What a command did, as ``subprocess.run`` reports it."""

    returncode: int
    stdout: str
    stderr: str


def command(*args: str) -> Completed:
    """``ics-lab ARGS`` in this process: its exit status and what it printed."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = cli.main(list(args))
        except SystemExit as exc:  # argparse's usage errors
            status = exc.code if isinstance(exc.code, int) else 2
    return Completed(status, out.getvalue(), err.getvalue())
