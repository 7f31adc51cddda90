"""Opening a recording in the rerun viewer that ships with rerun-sdk, with analytics off."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from ics_lab.errors import FileFormatError, IcsLabError


def rerun_binary() -> str:
    beside = Path(sys.executable).with_name("rerun")  # installed into the same environment as ics-lab
    found = str(beside) if beside.is_file() else shutil.which("rerun")
    if not found:
        raise IcsLabError("the rerun viewer is not installed: pip install 'rerun-sdk>=0.41' (scripts/setup does)")
    return found


def view(run: str | Path, dry_run: bool = False) -> list[str]:
    """Open ``run`` (a run folder or an .rrd file); returns the viewer command."""
    path = Path(run)
    if path.is_dir():
        path = path / "run.rrd"
    if not path.is_file():
        if (path.parent / "sweep.json").is_file():
            raise FileFormatError(f"{path.parent}: a comparison's folder; view one of its runs, "
                                  f"{path.parent}/runs/NAME (recorded with ics-lab compare ... --record first)")
        raise FileFormatError(f"{path}: no recording there; make one with ics-lab run TASK ... --record --out DIR")
    binary = rerun_binary()
    command = [binary, str(path)]
    if dry_run:
        print(" ".join(command))
        return command
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    subprocess.run([binary, "analytics", "disable"], env=env, capture_output=True, check=False)
    subprocess.run(command, env=env, check=False)
    return command
