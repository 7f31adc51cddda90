"""The output folders and their protocol: what the workbench writes where, how it
recognises a folder as its own, and what it may delete.

A **run folder** (``ics-lab run --out DIR``, and each ``runs/NAME`` of a sweep) holds
``results.parquet``/``.csv``, ``population.npz`` (``population-ROBOT.npz`` per robot in a
run of several), ``run.rrd`` when recorded, ``error.txt`` for a failed run of a sweep,
``teaching.jsonl`` when a person taught the run (``ics-lab teach``; while it runs, and
after a kill, ``.teaching.jsonl.partial``), ``snapshots/K/`` (the populations after
problem K, with ``--snapshots``; written while the run goes on, removed if it fails), and
``run.json``, written last: its presence
marks a finished run, and it says what the run was computed with (``computed_with``:
version and code fingerprint, see ``ics_lab.provenance``).

A **sweep folder** (``ics-lab compare``/``reproduce --out DIR``) holds ``sweep.json``
(what the sweep is, written first), ``runs/``, and the comparison's tables and plots.

The rules:

- The workbench replaces or deletes only files of the names it writes (the lists
  below), and only in a folder it recognised as its own: a ``run.json`` or
  ``results.parquet`` that it wrote (they carry its marks), a teaching session (its
  header says so: a session whose process was killed before the run's files were
  written), or a ``sweep.json``.
  Anything else in the folder is left alone. A folder that holds files of these names
  but is not recognised is refused, ``--force`` or not: nothing there is touched.
- One process at a time works in a folder (``ics_lab.files.FolderLock``).
- ``run.json`` and the tables are written durably (fsync), so a power loss leaves a
  finished run complete or not marked finished, never marked but empty.
"""

from __future__ import annotations

import contextlib
import json
import shutil
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from ics_lab.errors import ConfigError
from ics_lab.store.teaching_log import FILE as SESSION_FILE, PARTIAL as SESSION_PARTIAL, is_session
from ics_lab.files import atomic_path, cannot_write, not_a_folder, write_text_atomic
from ics_lab.provenance import difference


SESSION_FILES = (SESSION_FILE, SESSION_PARTIAL)  # a person's teaching session (ics-lab teach)
RUN_FILES = ("results.parquet", "results.csv", "run.rrd", "error.txt", *SESSION_FILES, "run.json")  # and population*.npz
SWEEP_FILES = ("results.parquet", "results.csv", "summary.parquet", "summary.csv", "tests.parquet", "tests.csv",
               "curves.png", "effort.png", "steps.png", "system_error.png")  # the last two: reproduce's
SNAPSHOTS = "snapshots"  # the folder of a run's population snapshots: snapshots/K/population*.npz
MARKERS = ("results.parquet", "run.json")  # files that show a folder holds a run's results
SCRATCH = ".scratch"  # local workers compute their runs here; cleared when a sweep starts
SWEEP_FORMAT = 1


def is_run_file(name: str) -> bool:
    """Whether ``name`` is a file the workbench writes into a run folder (or a write of one cut short)."""
    if name.startswith(".") and name.endswith(".tmp"):  # atomic_path's: .NAME.XXXXXXXX.tmp
        name = name[1:].rsplit(".", 2)[0]
    return name in RUN_FILES or (name.startswith("population") and name.endswith(".npz"))


def _run_json_is_ours(path: Path) -> bool:
    try:
        meta = json.loads(path.read_text())
    except (OSError, ValueError):
        return False
    return isinstance(meta, dict) and "ics_lab_version" in meta and "spec" in meta


def _table_is_ours(path: Path) -> bool:
    try:
        return b"ics_lab_schema" in (pq.read_schema(path).metadata or {})
    except Exception:  # noqa: BLE001 - pyarrow raises several kinds for a file that is not Parquet
        return False


def run_folder_is_ours(folder: Path) -> bool:
    """Whether ``folder`` holds a run that the workbench wrote (finished, or cut short after
    its table was written, or a teaching session cut short before it was)."""
    return _run_json_is_ours(folder / "run.json") or _table_is_ours(folder / "results.parquet") or \
        any(is_session(folder / name) for name in SESSION_FILES)


def _sweep_json(folder: Path) -> dict | None:
    try:
        held = json.loads((folder / "sweep.json").read_text())
    except (OSError, ValueError):
        return None
    return held if isinstance(held, dict) and {"format", "task", "teachers"} <= set(held) else None


def _ours_present(folder: Path, names: tuple[str, ...]) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name in names or is_run_file(p.name) or
                  (p.name == SNAPSHOTS and p.is_dir())) if folder.is_dir() else []


def _check_folder(out: Path) -> None:
    error = not_a_folder(out, "--out")
    if error:
        raise error


def _populations(folder: Path) -> set[str]:
    """The population files a run folder's run.json names, and population.npz (a one-robot run's)."""
    names = {"population.npz"}
    try:
        robots = json.loads((folder / "run.json").read_text()).get("robots", [])
        names |= {r["population"] for r in robots if isinstance(r, dict) and isinstance(r.get("population"), str)}
    except (OSError, ValueError, AttributeError, TypeError):
        pass
    return names


def _deletable(name: str, populations: set[str]) -> bool:
    """A run file the workbench may delete: one of its names, a population its run.json names,
    or a write of either cut short (a population-NAME.npz it cannot tell its own stays)."""
    if name.startswith(".") and name.endswith(".tmp"):
        return is_run_file(name)
    return name in RUN_FILES or name in populations


def clear_run_folder(folder: Path, keep: tuple[str, ...] = ()) -> None:
    """Delete the run files of ``folder`` (run.json last of all to be read, first to go: the
    run is then no longer marked finished), but the names in ``keep``; leaves every other
    file. Removes the folder if that leaves it empty."""
    if not folder.is_dir():
        return
    populations = _populations(folder)
    (folder / "run.json").unlink(missing_ok=True)
    for path in folder.iterdir():
        if path.is_file() and _deletable(path.name, populations) and path.name not in keep:
            path.unlink()
    if SNAPSHOTS not in keep:
        clear_snapshots(folder)
    try:
        folder.rmdir()
    except OSError:  # not empty: a file of someone else's stays, and so does the folder
        pass


def clear_snapshots(folder: Path) -> None:
    """Delete a run folder's population snapshots (``snapshots/K/population*.npz``, and writes of
    them cut short); a file of another name stays, and so do the folders that hold it."""
    root = folder / SNAPSHOTS
    if not root.is_dir():
        return
    for sub in root.iterdir():
        if sub.is_dir() and sub.name.isdigit():
            for path in sub.iterdir():
                if path.is_file() and is_run_file(path.name) and path.name.endswith((".npz", ".tmp")):
                    path.unlink()
            with contextlib.suppress(OSError):
                sub.rmdir()
    with contextlib.suppress(OSError):
        root.rmdir()


def snapshot_name(problem: int, problems: int) -> str:
    """The folder name of the snapshot after ``problem`` of a run of ``problems``: the number,
    zero-padded to the width of ``problems``, so that the folders sort in problem order."""
    return f"{problem:0{len(str(problems))}d}"


def _session_found(out: Path) -> str:
    """What a folder's teaching session says of itself, for the refusal to overwrite it: how
    long it was and how it ended (a hang-up, a quit), or that it was cut off unsaved."""
    from ics_lab.errors import IcsLabError
    from ics_lab.store.teaching_log import read_session

    if (out / SESSION_FILE).is_file():
        try:
            session = read_session(out / SESSION_FILE)
        except IcsLabError:
            return f": a teaching session ({SESSION_FILE}) that does not read as one"
        taught = sum(1 for step in session.steps if step.get("mode") == "teaching")
        ended = (session.end or {}).get("reason", "not recorded")
        return f": a teaching session of {len(session.steps)} steps, {taught} taught, saved; it ended: {ended}"
    if (out / SESSION_PARTIAL).is_file():
        try:  # a step's line is the one with a mode (the header and the events have none)
            steps = sum(1 for line in (out / SESSION_PARTIAL).read_bytes().splitlines() if b'"mode":' in line)
        except OSError:
            steps = 0
        return f": a teaching session cut off before it was saved ({steps} steps written; the process was killed)"
    return ""


def claim_run_folder(out: Path, overwrite: bool) -> None:
    """Make sure ``out`` can take a run's files without losing anything; creates the folder.

    A folder holding results is refused unless ``overwrite``; with it, only a folder
    recognised as a run's is taken (its run files are replaced when the run ends).
    """
    out = Path(out)
    _check_folder(out)
    present = _ours_present(out, RUN_FILES)
    if present:
        if _sweep_json(out) is not None:
            raise ConfigError(f"--out {out}: holds a sweep (sweep.json); a run needs its own folder: pass another")
        ours = run_folder_is_ours(out)
        if not ours:
            raise ConfigError(f"--out {out}: holds {present[0]} but no run.json or results table that ics-lab wrote, "
                              "so it is not recognised as a run's folder; nothing there was touched: pass another "
                              "folder, or remove those files")
        if not overwrite:
            held = [m for m in MARKERS if (out / m).exists()] or present
            raise ConfigError(f"--out {out}: already holds results ({held[0]}){_session_found(out)}; pass another "
                              "folder, or --force to replace them")
        clear_run_folder(out)  # replaced: the old run's files go now, so no mix of two runs is left
        out.mkdir(parents=True, exist_ok=True)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".ics-lab-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise cannot_write(out, "--out", exc) from None


def claim_sweep_folder(out: Path, identity: dict[str, Any], force: bool) -> None:
    """Make ``out`` the folder of the sweep whose ``identity`` (what its sweep.json holds) is
    given: new, or holding this same sweep (then it resumes).

    Another sweep's folder, or a run's, is refused before anything is written; with
    ``force`` a folder recognised as a sweep's or a run's is cleared of the files a sweep
    or a run writes first. A folder not recognised as the workbench's is refused
    whenever it holds a file of those names (``runs/`` included), ``force`` or not.
    """
    out = Path(out)
    _check_folder(out)
    identity = json.loads(json.dumps(identity))  # as it reads back from the file
    marker = out / "sweep.json"
    held = _sweep_json(out)
    present = _ours_present(out, (*SWEEP_FILES, "sweep.json", "runs"))
    if marker.exists() and held is None:
        raise ConfigError(f"{marker}: not a readable sweep description; nothing there was touched: pass another "
                          "--out, or move the folder away")
    if held is None and present and not run_folder_is_ours(out):
        raise ConfigError(f"--out {out}: holds {present[0]} but no sweep.json or run that ics-lab wrote, so it is not "
                          "recognised as a sweep's folder; nothing there was touched: pass another folder, or remove "
                          "those files")
    if not force:
        if held is not None:
            held.pop("ics_lab_version", None)  # a newer ics-lab may go on with an older sweep
            if held != identity:
                raise ConfigError(f"--out {out}: holds another sweep's results ({_difference(held, identity)}); "
                                  "pass another folder, or --force to replace them")
        elif present:
            raise ConfigError(f"--out {out}: already holds results that are not this sweep's ({present[0]}); pass "
                              "another folder, or --force to replace them")
    try:
        out.mkdir(parents=True, exist_ok=True)
        if force and present:
            for name in (*SWEEP_FILES, "sweep.json"):
                (out / name).unlink(missing_ok=True)
            clear_run_folder(out, keep=())  # the files of a single run, if it was one
            out.mkdir(exist_ok=True)
            for folder in sorted((out / "runs").glob("*")) if held is not None else []:
                clear_run_folder(folder)
            try:
                (out / "runs").rmdir()
            except OSError:
                pass
        shutil.rmtree(out / SCRATCH, ignore_errors=True)  # what a killed sweep was computing: only ours
        for leftover in out.glob("runs/*/.*.tmp"):  # a write cut short by a kill
            if is_run_file(leftover.name):
                leftover.unlink(missing_ok=True)
        if not marker.is_file():
            from ics_lab import __version__

            write_text_atomic(marker, json.dumps({"ics_lab_version": __version__, **identity}, indent=2) + "\n",
                              durable=True)
    except OSError as exc:
        raise cannot_write(out, "--out", exc) from None


def _difference(held: dict, wanted: dict) -> str:
    held = {k: v for k, v in held.items() if k != "ics_lab_version"}
    for key in wanted:
        if held.get(key) != wanted[key]:
            if isinstance(wanted[key], dict) and isinstance(held.get(key), dict):
                inner = [k for k in wanted[key] if held[key].get(k) != wanted[key][k]]
                if inner:
                    k = inner[0]
                    name = k if key == "base" else f"{key}.{k}"  # base: the options the runs share
                    return f"{name} is {held[key].get(k)!r} there, {wanted[key][k]!r} here"
            return f"{key} is {held.get(key)!r} there, {wanted[key]!r} here"
    return "its sweep.json differs"


def run_state(folder: Path, spec: dict[str, Any], record: bool, computed_with: dict[str, Any]) -> str:
    """"finished" if ``folder`` holds the complete files of exactly the run of ``spec`` (a run
    spec as data; ``record``: with its recording), computed by this code; "missing" if it does
    not hold them; else why its numbers are another code's."""
    try:
        meta = json.loads((folder / "run.json").read_text())
    except (OSError, ValueError):
        return "missing"
    if not isinstance(meta, dict) or meta.get("spec") != json.loads(json.dumps(spec)):
        return "missing"
    populations = [robot.get("population") for robot in meta.get("robots", []) if isinstance(robot, dict)]
    needed = ["results.parquet", *populations] + (["run.rrd"] if record else [])
    every = spec.get("snapshots", 0)
    if every:  # the last snapshot, written after the others
        last = spec["problems"] // every * every
        needed += [f"{SNAPSHOTS}/{snapshot_name(last, spec['problems'])}/{name}" for name in populations] if last else []
    if not populations or not all(populations) or not all((folder / name).is_file() for name in needed):
        return "missing"
    if not _table_is_ours(folder / "results.parquet"):  # damaged since: computed again
        return "missing"
    return difference(meta.get("computed_with"), computed_with) or "finished"


def store(folder: Path, files: dict[str, bytes]) -> None:
    """Write a run's files, each atomically and durably; run.json last, so that it marks a
    complete run. The run files of an earlier attempt that this one does not have go."""
    folder.mkdir(parents=True, exist_ok=True)
    clear_run_folder(folder, keep=tuple(files))
    folder.mkdir(parents=True, exist_ok=True)
    for name in sorted(files, key=lambda n: n == "run.json"):
        (folder / name).parent.mkdir(parents=True, exist_ok=True)  # snapshots/K/ of a run's snapshots
        with atomic_path(folder / name, durable=True) as tmp:
            Path(tmp).write_bytes(files[name])


def store_failure(folder: Path, error: str) -> None:
    """Mark a run failed: its run.json (if any) goes, error.txt says why."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "run.json").unlink(missing_ok=True)
    write_text_atomic(folder / "error.txt", error or "unknown error\n")

