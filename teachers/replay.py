"""Replaying a person's teaching session (``ics-lab teach`` wrote it) to a new learner.

``replay:runs/me/teaching.jsonl`` (or the folder) gives, whenever the robot's condition
bits are bits the person taught in, the action the person taught there: the one taught
most often in those bits, the first taught of them on a tie. Elsewhere it says None, and
the learner acts on its own. The session's task and actions must be the robot's; its
bits may come from another encoder setting of the same sensors (other IR thresholds or
sensors): the recorded raw readings are then encoded with the task's encoder, so the
advice follows the situation, not the old bits (camera bits cannot be re-encoded: the
session keeps no images). It sees what the person saw: the robot's sensors.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ics_lab.errors import ConfigError, IcsLabError
from ics_lab.options import OptionSpec
from ics_lab.teacher import Teacher, View

if TYPE_CHECKING:
    from ics_lab.task import Task


class ReplayTeacher(Teacher):
    """A recorded session's advice; see the module docstring."""

    name = "replay"
    summary = "a person's recorded teaching session (ics-lab teach): their action wherever the same bits come up"
    sees = "sensors"
    unattended = "it needs a session file (replay:FILE); tests/test_teach.py checks it on sessions it records"
    params = {"session": OptionSpec(str, None, "the teaching.jsonl that ics-lab teach --out DIR wrote (or DIR)")}

    @classmethod
    def input_files(cls, params: dict[str, Any]) -> dict[str, Path]:
        """The session file (a folder's teaching.jsonl), as the teacher reads it."""
        from ics_lab.store.teaching_log import session_file

        path = session_file(params["session"]) if params.get("session") else None
        return {"session": path} if path is not None and path.is_file() else {}

    def __init__(self, task: Task, rng: np.random.Generator, robot: int = 0, **params: Any) -> None:
        super().__init__(task, rng, robot, **params)
        from ics_lab.store.teaching_log import read_session

        if not self.session:
            raise ConfigError("teacher replay needs a session file: replay:runs/NAME/teaching.jsonl (written by "
                              "ics-lab teach --out runs/NAME)")
        try:
            recorded = read_session(self.session)
        except IcsLabError as exc:
            raise ConfigError(f"teacher replay: {exc}") from None
        where = f"teacher replay: {recorded.path}"
        if recorded.header["task"] != task.name:
            raise ConfigError(f"{where} was taught on task {recorded.header['task']!r}, not {task.name!r}: replay it "
                              f"on {recorded.header['task']}")
        me = task.robots[robot]
        if list(me.action_names) != recorded.action_names:
            raise ConfigError(f"{where}: its actions ({', '.join(recorded.action_names)}) are not {me.name}'s "
                              f"({', '.join(me.action_names)}); replay it on a robot of the same actions")
        encode = None
        if list(me.bit_names) != recorded.bit_names:
            encoder = getattr(task, "encoder", None)
            if encoder is None or getattr(encoder, "needs_camera", True) or \
                    not all("ir" in s.get("readings", {}) for s in recorded.taught()):
                raise ConfigError(f"{where}: it was taught with {len(recorded.bit_names)} other condition bits "
                                  f"({', '.join(recorded.bit_names[:3])}, ...) than {me.name}'s "
                                  f"{me.n_bits}, and they cannot be made again from its readings (only IR "
                                  "encoders can): replay it with the encoder options it was taught with")
            if list(encoder.names) != list(me.bit_names):  # bits the readings do not give (memory=turn)
                extra = [n for n in me.bit_names if n not in encoder.names]
                raise ConfigError(f"{where}: it was taught with {len(recorded.bit_names)} condition bits, and "
                                  f"{me.name}'s {me.n_bits} include {', '.join(extra) or 'others'}, which its "
                                  "readings do not give: replay it with the task options it was taught with "
                                  "(memory=none, say)")
            encode = encoder.encode
        counts: dict[bytes, dict[int, int]] = {}
        first: dict[bytes, dict[int, int]] = {}
        for order, step in enumerate(recorded.taught()):
            if encode is None:
                key = step["bits"].encode()
            else:
                bits = encode(np.asarray(step["readings"]["ir"], dtype=np.float64))
                key = "".join("1" if b else "0" for b in bits.tolist()).encode()
            counts.setdefault(key, {})
            counts[key][step["action"]] = counts[key].get(step["action"], 0) + 1
            first.setdefault(key, {}).setdefault(step["action"], order)
        self.advice = {key: max(c, key=lambda a: (c[a], -first[key][a])) for key, c in counts.items()}

    def advise(self, view: View) -> int | None:
        key = (np.asarray(view.bits, dtype=np.uint8) + ord("0")).tobytes()
        return self.advice.get(key)
