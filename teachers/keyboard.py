"""A person teaching at the keyboard, in the terminal that runs ``ics-lab teach``.

Driving keys are mapped to the task's actions by name (a key whose action the task lacks
does nothing): ``w`` or up: forward, ``s`` or down: back, ``a`` or left: spin left, ``d`` or
right: spin right, ``q``/``e``: veer left/right; on Woods2 the compass moves (``w a s d`` and
the arrows N W S E, ``q e z c`` NW NE SW SE). Commands: space lets go at once, ``p`` pauses
and resumes, ``l`` turns learning off and on, ``v`` saves the population now, ``x`` quits
(saving; so does Ctrl-C), ``+``/``-`` run faster/slower, ``h`` shows the keys.

**Still pressing.** A terminal sends a key when it is pressed and then, while it is held,
the terminal's auto-repeat sends it again (after a delay of about 0.25-0.6 s, then some
30 times a second); it never says that a key was let go. So a driving key counts as held
until ``delay`` seconds pass without it coming again, and, once its repeats have begun,
until ``repeat`` seconds pass without the next one: the robot stops being taught about
0.1 s after the key is let go, and a single tap drives it for up to ``delay`` seconds
(space lets go at once). Another driving key takes over at once. Both times are wall
clock seconds, whatever the speed factor.
"""

from __future__ import annotations

import os
import select
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ics_lab.errors import ConfigError, SetupError
from ics_lab.options import OptionSpec
from ics_lab.teacher import PersonTeacher

if TYPE_CHECKING:
    from ics_lab.task import Task

# key -> action name, in order of preference where a key could mean several
DRIVE_KEYS: dict[str, tuple[str, ...]] = {
    "w": ("forward", "N"), "up": ("forward", "N"),
    "s": ("back", "S"), "down": ("back", "S"),
    "a": ("spin_left", "W"), "left": ("spin_left", "W"),
    "d": ("spin_right", "E"), "right": ("spin_right", "E"),
    "q": ("veer_left", "NW"), "e": ("veer_right", "NE"),
    "z": ("SW",), "c": ("SE",),
}
COMMAND_KEYS = {"p": "pause", "l": "learning", "v": "save", "x": "quit", "+": "faster", "=": "faster",
                "-": "slower", "h": "help", "?": "help"}
ESCAPES = {b"\x1b[A": "up", b"\x1b[B": "down", b"\x1b[C": "right", b"\x1b[D": "left",
           b"\x1bOA": "up", b"\x1bOB": "down", b"\x1bOC": "right", b"\x1bOD": "left"}


def parse_keys(data: bytes) -> list[str]:
    """The keys in bytes read from a terminal: arrows by name, space as "space", letters
    lower-cased, other escape sequences and control bytes left out."""
    keys: list[str] = []
    i = 0
    while i < len(data):
        if data[i] == 0x1b:
            seq = data[i:i + 3]
            if seq in ESCAPES:
                keys.append(ESCAPES[seq])
                i += 3
                continue
            j = i + 1  # another sequence (a function key): skip to its final byte
            if j < len(data) and data[j:j + 1] in (b"[", b"O"):
                j += 1
                while j < len(data) and not 0x40 <= data[j] <= 0x7e:
                    j += 1
                j += 1
            i = j
            continue
        ch = chr(data[i])
        if ch == " ":
            keys.append("space")
        elif ch.isprintable():
            keys.append(ch.lower())
        i += 1
    return keys


class Terminal:
    """The terminal's keys, read without waiting (cbreak mode: no echo, no line editing;
    Ctrl-C still interrupts), and its bell. ``open`` needs standard input to be a
    terminal; ``close`` gives the terminal back as it was."""

    def __init__(self, fd_in: int = 0, fd_out: int = 1) -> None:
        self.fd_in, self.fd_out = fd_in, fd_out
        self._saved: Any = None

    def open(self) -> None:
        if not os.isatty(self.fd_in):
            raise SetupError("--teacher keyboard reads keys from a terminal, and standard input is not one: run "
                             "ics-lab teach in a terminal (not through a pipe or in CI), or teach with "
                             "--teacher gamepad")
        import termios
        import tty

        self._saved = termios.tcgetattr(self.fd_in)
        tty.setcbreak(self.fd_in, termios.TCSANOW)

    def read(self) -> bytes:
        chunks = []
        while select.select([self.fd_in], [], [], 0)[0]:
            chunk = os.read(self.fd_in, 1024)
            if not chunk:  # the terminal went away
                break
            chunks.append(chunk)
        return b"".join(chunks)

    def bell(self) -> None:
        try:
            os.write(self.fd_out, b"\a")
        except OSError:
            pass

    def close(self) -> None:
        if self._saved is not None:
            import termios

            try:
                termios.tcsetattr(self.fd_in, termios.TCSADRAIN, self._saved)
            except (OSError, termios.error):
                pass
            self._saved = None


class KeyboardTeacher(PersonTeacher):
    """A person at the keyboard; see the module docstring for the keys and for when a key
    counts as held."""

    name = "keyboard"
    summary = "a person at the keyboard (ics-lab teach): arrows or WASD drive, the robot learns what you do"
    sees = "sensors"  # what the live view shows by default; --view world shows the arena from above
    params = {
        "delay": OptionSpec(float, 0.6, "seconds a key counts as held after its first press, until the "
                            "terminal's auto-repeat starts"),
        "repeat": OptionSpec(float, 0.15, "seconds a key counts as held after each auto-repeat"),
    }

    def __init__(self, task: Task, rng: np.random.Generator, robot: int = 0, **params: Any) -> None:
        super().__init__(task, rng, robot, **params)
        for key in ("delay", "repeat"):
            value = getattr(self, key)
            if not 0.0 < value <= 10.0:
                raise ConfigError(f"teacher keyboard: {key}={value} is out of range; give seconds in (0, 10]")
        names = task.robots[robot].action_names
        self.drive: dict[str, int] = {}
        for key, wanted in DRIVE_KEYS.items():
            for name in wanted:
                if name in names:
                    self.drive[key] = names.index(name)
                    break
        if not self.drive:
            raise ConfigError(f"teacher keyboard: task {task.name!r} has no action the keys drive "
                              f"({', '.join(names)}); teach it with another teacher")
        self.clock: Callable[[], float] = time.monotonic
        self._held: int | None = None
        self._key: str | None = None
        self._since = 0.0  # when the held key last came
        self._repeating = False

    def open(self) -> None:
        if self.device is None:
            self.device = Terminal()
        self.device.open()

    def close(self) -> None:
        if self.device is not None:
            self.device.close()

    def reset(self) -> None:
        pass  # a key held across the start of a problem stays held

    def poll(self) -> list[str]:
        commands: list[str] = []
        now = self.clock()
        for key in parse_keys(self.device.read() if self.device is not None else b""):
            if key in self.drive:
                self._repeating = key == self._key and self._held is not None
                self._held, self._key, self._since = self.drive[key], key, now
            elif key == "space":
                self._held = self._key = None
            elif key in COMMAND_KEYS:
                commands.append(COMMAND_KEYS[key])
        if self._held is not None and now - self._since > (self.repeat if self._repeating else self.delay):
            self._held = self._key = None
        return commands

    def held(self) -> int | None:
        return self._held

    def alert(self, text: str) -> None:
        if self.device is not None:
            self.device.bell()

    def keys(self) -> str:
        names = self.task.robots[self.robot].action_names
        by_action: dict[int, list[str]] = {}
        for key, action in self.drive.items():
            by_action.setdefault(action, []).append({"up": "↑", "down": "↓", "left": "←", "right": "→"}.get(key, key))
        drive = ", ".join(f"{'/'.join(keys)} {names[a]}" for a, keys in sorted(by_action.items()))
        return (f"keys: {drive}; space let go, p pause, l learning on/off, v save, x quit (saves), "
                "+/- faster/slower, h help")
