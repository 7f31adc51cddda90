"""A person teaching with a gamepad (read through pygame's SDL joystick layer).

- The left stick drives: outside the dead zone its direction picks the action whose wheel
  command points that way (up: forward, up-left: veer left, left: spin left, down: back,
  ...; on Woods2 the compass move nearest to it); inside the dead zone the person lets go.
  The d-pad drives the same way.
- Buttons (the SDL numbering of an Xbox-style pad): A (0) forward, B (1) back, LB (4) spin
  left, RB (5) spin right; Start (7) pauses and resumes, Y (3) turns learning off and on,
  X (2) saves the population, Back (6) quits (saving).
- A proximity alarm rumbles the pad (where it can rumble; the status line says when it
  cannot).

"Still pressing" is the device's own state: a stick outside the dead zone or a button held
down, read once a step. pygame is imported only when the pad is opened (``pip install
'ics-lab[gamepad]'``); it is read with SDL's dummy video driver, without a window. Tests
set ``device`` to a stand-in with pygame's Joystick methods (get_axis, get_button, get_hat,
their counts, rumble).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ics_lab.errors import ConfigError, SetupError
from ics_lab.options import OptionSpec
from ics_lab.teacher import PersonTeacher

if TYPE_CHECKING:
    from ics_lab.task import Task

# the stick's direction (degrees, 0 = right, 90 = up) of each action a task may have
DIRECTIONS = {"forward": 90, "veer_left": 135, "spin_left": 180, "back": 270, "spin_right": 0, "veer_right": 45,
              "N": 90, "NE": 45, "E": 0, "SE": 315, "S": 270, "SW": 225, "W": 180, "NW": 135}
A, B, X, Y, LB, RB, BACK, START = range(8)
BUTTON_ACTIONS = {A: ("forward", "N"), B: ("back", "S"), LB: ("spin_left", "W"), RB: ("spin_right", "E")}
BUTTON_COMMANDS = {START: "pause", Y: "learning", X: "save", BACK: "quit"}
RUMBLE = (0.5, 1.0, 250)  # low and high frequency strength, milliseconds


def open_joystick(index: int) -> tuple[Any, Callable[[], None]]:
    """Pad ``index`` through pygame, and the function that reads the devices (SDL's event
    pump), headless: SDL's dummy video driver, joystick events without a focused window."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    os.environ.setdefault("SDL_JOYSTICK_ALLOW_BACKGROUND_EVENTS", "1")
    try:
        import pygame
    except ImportError:
        raise SetupError("--teacher gamepad reads the pad through pygame, which is not installed: "
                         "pip install 'ics-lab[gamepad]' (scripts/setup installs it)") from None
    try:
        pygame.display.init()  # the event pump, which reads the pads, needs a video driver (dummy: no window)
        pygame.joystick.init()
    except pygame.error as exc:
        raise SetupError(f"--teacher gamepad: SDL could not start ({exc}); try SDL_VIDEODRIVER=dummy") from None
    count = pygame.joystick.get_count()
    if count == 0:
        raise SetupError("--teacher gamepad: no gamepad found (SDL sees no joystick); plug one in and run again, "
                         "or teach with --teacher keyboard")
    if index >= count:
        raise SetupError(f"teacher gamepad:pad={index}: SDL sees {count} gamepad(s), numbered 0..{count - 1}; "
                         "pick one of them")
    pad = pygame.joystick.Joystick(index)
    pad.init()
    return pad, pygame.event.pump


def _count(device: Any, method: str) -> int:
    getter = getattr(device, method, None)
    return int(getter()) if getter is not None else 0


class GamepadTeacher(PersonTeacher):
    """A person with a gamepad; see the module docstring for the controls."""

    name = "gamepad"
    summary = "a person with a gamepad (ics-lab teach): the stick drives, the pad rumbles near obstacles"
    sees = "sensors"
    params = {
        "dead_zone": OptionSpec(float, 0.3, "stick deflection (0..1) below which the person lets go"),
        "pad": OptionSpec(int, 0, "which pad, when several are plugged in (0: the first)"),
    }

    def __init__(self, task: Task, rng: np.random.Generator, robot: int = 0, **params: Any) -> None:
        super().__init__(task, rng, robot, **params)
        if not 0.0 <= self.dead_zone < 1.0:
            raise ConfigError(f"teacher gamepad: dead_zone={self.dead_zone} is out of range; give a deflection in [0, 1)")
        if self.pad < 0:
            raise ConfigError(f"teacher gamepad: pad={self.pad} is invalid; give 0 for the first pad")
        names = task.robots[robot].action_names
        self.directions = {names.index(n): math.radians(d) for n, d in DIRECTIONS.items() if n in names}
        if not self.directions:
            raise ConfigError(f"teacher gamepad: task {task.name!r} has no action the stick drives "
                              f"({', '.join(names)}); teach it with another teacher")
        self.buttons = {}
        for button, wanted in BUTTON_ACTIONS.items():
            for n in wanted:
                if n in names:
                    self.buttons[button] = names.index(n)
                    break
        self.pump: Callable[[], None] = lambda: None
        self.rumbles = True  # until the pad says it cannot
        self._held: int | None = None
        self._pressed: set[int] = set()

    def open(self) -> None:
        if self.device is None:
            self.device, self.pump = open_joystick(self.pad)
        else:  # a stand-in reads its own state when pumped
            self.pump = getattr(self.device, "pump", self.pump)

    def close(self) -> None:
        pad = self.device
        if pad is not None and hasattr(pad, "stop_rumble"):
            try:
                pad.stop_rumble()
            except Exception:  # noqa: BLE001 - a pad pulled out: nothing to stop
                pass

    def _direction(self, x: float, y: float) -> int | None:
        if math.hypot(x, y) <= self.dead_zone:
            return None
        angle = math.atan2(y, x)
        return min(self.directions, key=lambda a: abs(math.atan2(math.sin(angle - self.directions[a]),
                                                                  math.cos(angle - self.directions[a]))))

    def poll(self) -> list[str]:
        pad = self.device
        if pad is None:
            return []
        self.pump()
        pressed = {b for b in range(_count(pad, "get_numbuttons")) if pad.get_button(b)}
        commands = [BUTTON_COMMANDS[b] for b in sorted(pressed - self._pressed) if b in BUTTON_COMMANDS]
        self._pressed = pressed
        held = None
        if _count(pad, "get_numaxes") >= 2:
            held = self._direction(float(pad.get_axis(0)), -float(pad.get_axis(1)))  # SDL: down is +y
        if held is None and _count(pad, "get_numhats") >= 1:
            hx, hy = pad.get_hat(0)
            held = self._direction(float(hx), float(hy)) if (hx or hy) else None
        if held is None:
            held = next((self.buttons[b] for b in sorted(pressed) if b in self.buttons), None)
        self._held = held
        return commands

    def held(self) -> int | None:
        return self._held

    def alert(self, text: str) -> None:
        pad = self.device
        if pad is None or not self.rumbles:
            return
        try:
            ok = pad.rumble(*RUMBLE)
        except Exception:  # noqa: BLE001 - pygame raises for pads without rumble on some platforms
            ok = False
        if ok is False:
            self.rumbles = False

    def keys(self) -> str:
        return (f"gamepad: left stick or d-pad drives (dead zone {self.dead_zone:.2f}), A forward, B back, LB/RB spin; "
                "Start pause, Y learning on/off, X save, Back quit (saves)")
