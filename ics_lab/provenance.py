"""What a result was computed with: the package version, a fingerprint of the code, and the
versions of the libraries its numbers depend on.

Every run writes this into its run.json; a resumed sweep compares it with the code that
is running, and redoes the runs another code computed, so one table never mixes the
numbers of two versions of the learner.

The fingerprint is a SHA-256 over the source of the installed package (its Python files,
the shipped tasks, teachers and models), in path order, and over the source of any
plug-in module a run loaded from outside the package. Editing any of them (even a
comment) makes another fingerprint: it cannot tell a change of numbers from a change of
wording, so it says "other code" whenever the code is not byte for byte the same.

The modules that only read finished runs (``READERS``: the command line, the summaries,
statistics and plots of a sweep) are left out, since no run imports them (a test runs a
sweep and checks it), so that a new statistic or help text does not redo a sweep's runs.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import inspect
import platform
import socket
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

import ics_lab

SOURCE_SUFFIXES = (".py", ".xml", ".txt")
LIBRARIES = ("numpy", "mujoco", "dm-control")  # the numbers of a seed depend on these


PACKAGES = ("ics_lab", "ics_lab.tasks", "ics_lab.teachers", "ics_lab.models")
# Modules that read finished runs and that no run imports: not part of the fingerprint.
READERS = (*(f"ics_lab/cli/{name}.py" for name in ("__init__", "__main__", "arguments", "listing", "populations",
                                                    "report", "running", "sweeping")),
           "ics_lab/sweeps/compare.py", "ics_lab/analysis/summary.py",
           "ics_lab/analysis/stats.py", "ics_lab/analysis/plots.py", "ics_lab/analysis/pictures.py")


def _package_files() -> dict[Path, str]:
    """Every source file of the package (and of its plug-in folders, wherever an editable
    install keeps them): resolved path -> a stable name."""
    files: dict[Path, str] = {}
    for package in PACKAGES:
        spec = importlib.util.find_spec(package)
        for location in (spec.submodule_search_locations or []) if spec else []:
            root = Path(location).resolve()
            for path in root.rglob("*"):
                if path.suffix in SOURCE_SUFFIXES and "__pycache__" not in path.parts and path.is_file():
                    files.setdefault(path.resolve(), f"{package}/{path.relative_to(root).as_posix()}")
    return files


def _fingerprinted_files() -> dict[Path, str]:
    """The package's source files but the READERS."""
    return {path: name for path, name in _package_files().items() if name not in READERS}


@functools.cache
def package_fingerprint() -> str:
    """SHA-256 (hex, first 16 digits) of the package's source files (but the READERS)."""
    digest = hashlib.sha256()
    for path, name in sorted(_fingerprinted_files().items(), key=lambda item: item[1]):
        digest.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def code_fingerprint(*objects: object) -> str:
    """The package's fingerprint, extended by the source files of ``objects`` (task and
    teacher classes, or the paths of their files) that live outside the package."""
    inside = _package_files()
    extra = []
    for obj in objects:
        try:
            source = (obj if isinstance(obj, Path) else Path(inspect.getsourcefile(obj) or "")).resolve()
        except TypeError:
            continue
        if source.is_file() and source not in inside:
            extra.append(source)
    if not extra:
        return package_fingerprint()
    digest = hashlib.sha256(package_fingerprint().encode())
    for path in sorted(set(extra)):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def provenance(*objects: object) -> dict[str, Any]:
    """What run.json records under "computed_with"."""
    libraries = {}
    for name in LIBRARIES:
        try:
            libraries[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            libraries[name] = None
    return {"ics_lab_version": ics_lab.__version__, "code": code_fingerprint(*objects),
            "python": platform.python_version(), **libraries}


def computed_on() -> dict[str, Any]:
    """Where a run is computed (run.json's "computed_on"): the host's name and, in a Ray task,
    the id and address of the Ray node, so a sweep on a cluster says which node ran each run
    (two nodes on one machine have one host name but two node ids)."""
    where: dict[str, Any] = {"host": socket.gethostname()}
    ray = sys.modules.get("ray")  # only a process that runs Ray has it imported
    if ray is not None and ray.is_initialized():
        where["ray_node"] = ray.get_runtime_context().get_node_id()
        where["address"] = ray.util.get_node_ip_address()
    return where


def difference(held: dict[str, Any] | None, here: dict[str, Any]) -> str:
    """How the provenance of a result differs from this code's, in words ("" if it does not)."""
    if not isinstance(held, dict):
        return "it records no provenance (an older ics-lab)"
    for key in ("ics_lab_version", "code", *LIBRARIES):  # the Python version is recorded, not compared
        if held.get(key) != here.get(key):
            name = {"ics_lab_version": "ics-lab", "code": "code fingerprint"}.get(key, key)
            return f"{name} {held.get(key)} there, {here.get(key)} here"
    held_inputs, inputs = held.get("inputs") or {}, here.get("inputs") or {}
    for option in sorted(set(held_inputs) | set(inputs)):
        if held_inputs.get(option) != inputs.get(option):
            if option.startswith("teacher."):
                what = f"teacher parameter {option.removeprefix('teacher.')}"
            elif option == "init_rules" or option.startswith("init_rules."):
                what = "--init-rules" + (f" of {option.removeprefix('init_rules.')}" if "." in option else "")
            else:
                what = f"task option {option}"
            return f"the file of {what} was {held_inputs.get(option)} there, {inputs.get(option)} here"
    return ""
