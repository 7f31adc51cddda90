"""The installs hold: the environment scripts/setup made is the lock's, package for package.

requirements-lock.txt holds the versions the whole suite last passed with (scripts/lock
writes it, after the suite passed in a new environment); scripts/setup installs them as pip
constraints. On the Python the lock was made with, ``pip freeze`` of the environment is the
lock, line for line.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# scripts/lock runs the suite in the environment it made, against the lock it is about to write
LOCK = Path(os.environ.get("ICS_LAB_LOCK_FILE") or ROOT / "requirements-lock.txt")


def _header(name: str) -> str:
    for line in LOCK.read_text().splitlines():
        if line.startswith(f"# {name}: "):
            return line.split(": ", 1)[1].strip()
    raise AssertionError(f"{LOCK.name} does not say which {name} it was made with")


def test_the_lock_says_how_it_was_made():
    assert _header("python").count(".") == 2 and _header("pip")[0].isdigit()
    assert _header("platform") and _header("made")
    pins = [line for line in LOCK.read_text().splitlines() if line and not line.startswith("#")]
    assert pins and all("==" in line for line in pins), "every line of the lock pins one version"
    names = [line.split("==")[0].lower().replace("_", "-") for line in pins]
    assert len(set(names)) == len(names)
    for needed in ("numpy", "mujoco", "dm-control", "rerun-sdk", "pytest", "mkdocs-material"):
        assert needed in names, f"the lock has no {needed}"


def test_the_environment_is_the_locks():
    made_with = ".".join(_header("python").split(".")[:2])
    here = ".".join(platform.python_version().split(".")[:2])
    if here != made_with:
        pytest.skip(f"the lock was made with Python {made_with}; this is {here}, which may need other packages")
    frozen = subprocess.run([sys.executable, "-m", "pip", "freeze", "--exclude-editable"], capture_output=True,
                            text=True, check=True).stdout.split()
    pinned = [line for line in LOCK.read_text().splitlines() if line and not line.startswith("#")]
    assert frozen == pinned, ("the environment is not the lock's: "
                              f"{sorted(set(frozen) ^ set(pinned))} (run scripts/setup, or scripts/lock to change the lock)")
