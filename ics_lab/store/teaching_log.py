"""A person's teaching session as data: ``teaching.jsonl``, one JSON object a line.

The first line is the header::

    {"format": "ics-lab teaching session", "version": 1, "task": "wall_follow",
     "task_options": {...}, "seed": 0, "robot": "robot0", "robot_index": 0,
     "teacher": "keyboard", "started": "2025-...Z", "control_dt": 0.1,
     "bits": [bit names], "actions": [action names]}

then one line per step of the person's robot, in the state its action was chosen in::

    {"time": 12.031, "problem": 1, "step": 17, "sim_time": 1.7, "mode": "teaching",
     "learning": true, "readings": {"ir": [...]}, "bits": "0100...", "action": 2,
     "action_name": "veer_right", "chosen_by": "teacher", "alarm": null}

``time`` is wall-clock seconds since the session started, ``mode`` is ``teaching`` (the
person drove and the step was taught), ``driving`` (the person drove with learning off:
executed, not taught) or ``autonomous`` (the robot acted from its rules: the person let
go, or a trigger or budget other than teach's own refused the teaching); ``readings``
are the raw readings of the observation, every one but camera images (a recording,
``--record``, keeps those); ``bits`` the condition bits as a string of 0 and 1. Lines
``{"event": "pause", "time": ...}`` mark the person's commands (pause, resume, learning
off/on, save), and the last line ``{"end": {...}}`` closes a session that ended
normally. Plain data, never pickle: reading a session someone sent you runs no code of
theirs.

While the session runs it is written to ``.teaching.jsonl.partial`` beside the final
name (flushed every problem and every command), and moved into place when the session
ends, however it ends; a partial file that a killed process left can be read too.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from datetime import datetime, UTC
from pathlib import Path
from typing import IO, Any

import numpy as np

from ics_lab.errors import FileFormatError, IcsLabError
from ics_lab.files import free_space

FORMAT = "ics-lab teaching session"
VERSION = 1
FILE = "teaching.jsonl"
PARTIAL = f".{FILE}.partial"  # the session while it is written (and what a killed process leaves)
MODES = ("teaching", "driving", "autonomous")


def now_text() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds").replace("+00:00", "Z")


def _readings(observation: dict[str, Any]) -> dict[str, Any]:
    """The raw readings worth keeping: every array of the observation but the bits and images."""
    out = {}
    for key, value in observation.items():
        if key == "bits":
            continue
        array = np.asarray(value)
        if array.ndim >= 2 or array.size > 256:  # a camera image: in the recording, not here
            continue
        out[key] = array.tolist()
    return out


class TeachingLog:
    """Writes one session (see the module docstring); ``close(reason)`` ends it and moves it into place."""

    def __init__(self, path: str | Path, header: dict[str, Any]) -> None:
        self.path = Path(path)
        self.partial = self.path.with_name(f".{self.path.name}.partial")  # PARTIAL for FILE
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh: IO[str] | None = open(self.partial, "w", encoding="utf-8")  # noqa: SIM115 - closed by close()
        self.steps = 0
        self.taught = 0
        self._write({"format": FORMAT, "version": VERSION, "started": now_text(), **header})
        self._fh.flush()

    def _write(self, obj: dict[str, Any]) -> None:
        try:
            self._fh.write(json.dumps(obj, separators=(",", ":"), allow_nan=False) + "\n")
        except OSError as exc:
            raise self._failed(exc) from None

    def _failed(self, exc: OSError) -> IcsLabError:
        """A write of the session that failed (a full disk): an error naming the file and the free space."""
        free = free_space(self.partial.parent)
        return IcsLabError(f"{self.partial}: cannot write the teaching session ({exc.strerror or exc}){free}; the "
                           "steps written before are in that file: free some space, and teach into another --out")

    def step(self, time: float, problem: int, step: int, sim_time: float, mode: str, learning: bool,
             observation: dict[str, Any], action: int, action_name: str, chosen_by: str, alarm: str | None) -> None:
        bits = "".join("1" if b else "0" for b in np.asarray(observation["bits"]).tolist())
        self._write({"time": round(time, 4), "problem": problem, "step": step, "sim_time": round(sim_time, 6),
                     "mode": mode, "learning": learning, "readings": _readings(observation), "bits": bits,
                     "action": int(action), "action_name": action_name, "chosen_by": chosen_by, "alarm": alarm})
        self.steps += 1
        self.taught += mode == "teaching"

    def event(self, time: float, name: str) -> None:
        self._write({"event": name, "time": round(time, 4)})
        self.flush()

    def flush(self) -> None:
        if self._fh is not None:
            try:
                self._fh.flush()
            except OSError as exc:
                raise self._failed(exc) from None

    def close(self, reason: str) -> Path:
        """End the session (``reason``: quit, episodes done, an error) and move it to its name."""
        if self._fh is None:
            return self.path
        self._write({"end": {"ended": now_text(), "reason": reason, "steps": self.steps, "taught": self.taught}})
        try:
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()
            self._fh = None
            os.replace(self.partial, self.path)
        except OSError as exc:
            raise self._failed(exc) from None
        return self.path


@dataclass
class TeachingSession:
    """A session read back: its header, its steps (dicts, as written) and how it ended (None: cut short)."""

    path: Path
    header: dict[str, Any]
    steps: list[dict[str, Any]] = field(default_factory=list)
    end: dict[str, Any] | None = None

    @property
    def bit_names(self) -> list[str]:
        return list(self.header["bits"])

    @property
    def action_names(self) -> list[str]:
        return list(self.header["actions"])

    def taught(self) -> list[dict[str, Any]]:
        """The taught steps, in order."""
        return [s for s in self.steps if s["mode"] == "teaching"]


def _number(x: object) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _bad(path: Path, line: int, what: str) -> FileFormatError:
    return FileFormatError(f"{path}: line {line}: {what}; give a {FILE} written by ics-lab teach")


def session_file(path: str | Path) -> Path:
    """The session file that ``path`` names: the file itself, or a folder's ``teaching.jsonl``
    (its partial file when the process that wrote it was killed)."""
    path = Path(path)
    if path.is_dir():
        found = path / FILE
        if not found.is_file() and (path / PARTIAL).is_file():
            found = path / PARTIAL  # a session whose process was killed
        path = found
    return path


def is_session(path: Path) -> bool:
    """Whether ``path`` is a file that starts with a teaching session's header (written by ics-lab teach)."""
    try:
        with open(path, encoding="utf-8") as fh:
            header = json.loads(fh.readline())
    except (OSError, ValueError):
        return False
    return isinstance(header, dict) and header.get("format") == FORMAT


def read_session(path: str | Path) -> TeachingSession:
    """Read a session file (or a folder holding ``teaching.jsonl``), checking every line."""
    path = session_file(path)
    try:
        with open(path, encoding="utf-8") as fh:
            lines = fh.read().splitlines()
    except FileNotFoundError:
        raise FileFormatError(f"{path}: no such teaching session; give the {FILE} (or the folder) that ics-lab "
                              "teach --out wrote") from None
    except UnicodeDecodeError:
        raise FileFormatError(f"{path}: not a teaching session (not text); give the {FILE} that ics-lab teach "
                              "wrote") from None
    except OSError as exc:
        raise FileFormatError(f"{path}: cannot read it ({exc.strerror}); check the path and its permissions") from None
    if not lines:
        raise FileFormatError(f"{path}: empty, not a teaching session; give the {FILE} that ics-lab teach wrote")
    try:
        header = json.loads(lines[0])
    except ValueError:
        header = None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise FileFormatError(f"{path}: not a teaching session (its first line is not an ics-lab teaching session "
                              f"header); give the {FILE} that ics-lab teach wrote")
    if header.get("version") != VERSION:
        raise FileFormatError(f"{path}: teaching session format version {header.get('version')!r}, this ics-lab reads "
                              f"version {VERSION}; use the ics-lab that wrote it")
    for key, kind in (("task", str), ("robot", str), ("bits", list), ("actions", list)):
        if not isinstance(header.get(key), kind):
            raise _bad(path, 1, f"the header has no {key}")
    session = TeachingSession(path, header)
    n_bits, n_actions = len(header["bits"]), len(header["actions"])
    for number, text in enumerate(lines[1:], start=2):
        if not text.strip():
            continue
        try:
            obj = json.loads(text)
        except ValueError:
            if number == len(lines):  # the last line of a killed process, cut mid-write
                break
            raise _bad(path, number, "not JSON") from None
        if not isinstance(obj, dict):
            raise _bad(path, number, "not a JSON object")
        if "end" in obj:
            session.end = obj["end"]
            break
        if "event" in obj:
            continue
        bits, action, mode = obj.get("bits"), obj.get("action"), obj.get("mode")
        if not (isinstance(bits, str) and len(bits) == n_bits and set(bits) <= {"0", "1"}):
            raise _bad(path, number, f"bits {bits!r} are not {n_bits} characters 0 or 1")
        if not (isinstance(action, int) and not isinstance(action, bool) and 0 <= action < n_actions):
            raise _bad(path, number, f"action {action!r} is not one of the {n_actions} actions")
        if mode not in MODES:
            raise _bad(path, number, f"mode {mode!r} is not one of {', '.join(MODES)}")
        readings = obj.get("readings", {})
        if not isinstance(readings, dict) or not all(
                all(_number(x) for x in v) if isinstance(v, list) else _number(v) for v in readings.values()):
            raise _bad(path, number, "readings are not numbers or lists of numbers")
        session.steps.append(obj)
    return session
