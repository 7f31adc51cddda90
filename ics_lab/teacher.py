"""The teacher contract: ``advise(view) -> action | None``.

A teacher file in ``teachers/`` subclasses ``Teacher`` and is found by its
``name``. ``None`` means "no advice now" (a human who pressed nothing). A teacher
declares what it sees: ``"sensors"`` (only what the robot senses: teaching based
on sensor information) or ``"world"`` (overlooking the arena: teaching based on
observation); a sensors teacher's view has ``world=None``.

A teacher teaches one robot of the task (``self.robot``, its index). ``observe(view)``
is called at every step, whether or not advice is asked for then. It has a
lifecycle: ``open()`` before the first problem and ``close()`` after the last (or
``with teacher:``), so that a teacher that reads a device (a keyboard, a gamepad)
can take it and release it cleanly, whatever ends the run.

A ``PersonTeacher`` is a person at a device (the keyboard, a gamepad): ``poll()``
reads the device once a step (what is held, and commands such as pause or quit),
``advise`` gives the action held, and ``alert`` tells the person of a proximity alarm
(a terminal bell, a rumble). ``unattended`` says why a teacher cannot be run by the
conformance checks (a person, or a file it needs); empty for teachers that can.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ics_lab.errors import ConfigError
from ics_lab.options import OptionSpec

if TYPE_CHECKING:  # the ICS uses teachers without importing the task contract
    from ics_lab.task import Task


@dataclass(frozen=True, slots=True)
class View:
    """What a teacher is shown at one step: the robot's condition bits and its whole
    observation (the raw readings: ``observation["ir"]``, ...), the world for a teacher
    that sees it, the step within the problem, and the task's proximity alarm now
    (the seed's joystick vibration; None when nothing is near)."""

    robot: int
    bits: np.ndarray
    observation: dict[str, Any]
    world: Any  # None for teachers that see only the sensors
    step: int  # step within the current problem
    alarm: str | None = None


class Teacher(abc.ABC):
    """Base of every teacher.

    Subclasses set ``name``, ``sees`` and ``params`` (name -> OptionSpec, in the
    order positional values fill them: ``noisy:0.2`` sets the first parameter).
    """

    name: ClassVar[str]
    summary: ClassVar[str] = ""
    sees: ClassVar[str] = "sensors"  # wrappers (noisy, sparse, ...) take their base's at construction
    wraps: ClassVar[bool] = False  # True for teachers that wrap another one
    params: ClassVar[dict[str, OptionSpec]] = {}
    teaches: ClassVar[bool] = True  # False for the teacher that never says anything
    # Why tests/test_conformance.py cannot ask this teacher for advice on its own (it needs a
    # person at a device, or a file); empty: it can, and is checked there.
    unattended: ClassVar[str] = ""

    @classmethod
    def input_files(cls, params: dict[str, Any]) -> dict[str, Path]:
        """The files the teacher of these parameters reads, by parameter name: a run's
        provenance holds their digests, so that a resumed sweep computes again the runs of a
        file that changed. By default, every text parameter that names an existing file."""
        return {key: Path(value) for key, value in params.items()
                if isinstance(value, str) and value and Path(value).is_file()}

    def __init__(self, task: Task, rng: np.random.Generator, robot: int = 0, **params: Any) -> None:
        self.task = task
        self.rng = rng
        self.robot = robot
        self.spec = ""  # the text this teacher was made from, set by the registry
        for key, spec in self.params.items():
            value = params.get(key, spec.default)
            if spec.choices and value not in spec.choices:  # a spec's text is checked when parsed; this, when built
                raise ConfigError(f"teacher {self.name}: {key}={value!r} is unknown; use "
                                  f"{' or '.join(map(str, spec.choices))}")
            setattr(self, key, value)

    @property
    def n_actions(self) -> int:
        """The number of actions of the robot this teacher teaches."""
        return self.task.robots[self.robot].n_actions

    def open(self) -> None:
        """Called once before the first problem: take a device, start a thread."""

    def close(self) -> None:
        """Called once after the last problem (also when the run fails): release what open() took."""

    def __enter__(self) -> Teacher:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def reset(self) -> None:
        """Called at the start of every problem."""

    def observe(self, view: View) -> None:
        """Called at every step of every problem, before ``advise`` (which is called only when
        advice is asked for): a teacher that answers for what it saw earlier (``delayed``)
        keeps the views here. By default it keeps nothing."""

    @abc.abstractmethod
    def advise(self, view: View) -> int | None:
        """The action the teacher would take now, or None for no advice."""


# The commands a person gives through a device, besides driving (PersonTeacher.poll).
COMMANDS = ("pause", "learning", "save", "quit", "faster", "slower", "help")


class PersonTeacher(Teacher):
    """A person teaching through a device, in real time (``ics-lab teach``).

    ``poll()`` is called once a step, before the step's advice: it reads the device and
    returns the commands given since the last poll (names from ``COMMANDS``); ``advise``
    gives the action the person holds now (None: the person lets go, and the robot acts
    from its rules). ``device`` is what is read: None until ``open()`` takes the real one,
    or a stand-in set before ``open()`` (tests). ``alert(text)`` tells the person of a
    proximity alarm at once (a bell, a rumble); ``keys`` lists the controls, for help.
    """

    unattended = "a person at a device teaches it; tests/test_teach.py drives it with stand-in devices"
    device: Any = None

    def poll(self) -> list[str]:
        return []

    def held(self) -> int | None:
        """The action the person holds now (as of the last poll), or None."""
        return None

    def advise(self, view: View) -> int | None:
        return self.held()

    def alert(self, text: str) -> None:
        """A proximity alarm now: tell the person (a bell, a rumble)."""

    def keys(self) -> str:
        """The controls, one line."""
        return ""
