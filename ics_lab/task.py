"""The task contract: a dm_env-style environment whose observations and actions are per robot.

A task file in ``tasks/`` subclasses ``Task`` and is found by its ``name``.
``reset()`` and ``step(actions)`` return ``dm_env.TimeStep``s whose observation
is a tuple with one ``Observation`` per robot and whose reward is a tuple with
one reward per robot. A problem that ends because its goal was reached has
discount 0; one cut at the step limit ends with discount 1 (truncation), as in
dm_env.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import Any, ClassVar

import dm_env
import numpy as np

from ics_lab.options import OptionSpec


@dataclass(frozen=True)
class Observation:
    """What one robot senses: its condition bits, and the raw readings they came from."""

    bits: np.ndarray
    readings: Any = None


class Task(abc.ABC):
    """Base of every task; see the module docstring for the contract."""

    name: ClassVar[str]
    summary: ClassVar[str] = ""
    default_teacher: ClassVar[str] = "none"  # the scripted teacher that noisy/sparse variants wrap
    options: ClassVar[dict[str, OptionSpec]] = {}
    n_robots: int = 1
    n_actions: int
    action_names: tuple[str, ...]
    bit_names: tuple[str, ...]
    max_steps: int
    xcs_defaults: ClassVar[dict[str, Any]] = {}  # XCS parameters suited to the task
    summary_metrics: ClassVar[tuple[str, ...]] = ("steps", "system_error")  # the first is the main one
    lower_is_better: ClassVar[frozenset[str]] = frozenset({"steps", "system_error", "collisions"})
    baselines: ClassVar[tuple[str, ...]] = ()  # policies `ics-lab run` evaluates beside the learner

    @abc.abstractmethod
    def reset(self) -> dm_env.TimeStep:
        """Start a new problem."""

    @abc.abstractmethod
    def step(self, actions: tuple[int, ...]) -> dm_env.TimeStep:
        """Apply one action per robot."""

    def world(self, robot: int = 0) -> Any:
        """What a teacher that sees the world may look at (None if the task offers nothing)."""
        return None

    def problem_metrics(self) -> dict[str, float]:
        """Task-specific figures of the problem just ended (one row of the results table)."""
        return {}

    # -- for the display (the recorder only reads these) --------------------------------

    has_camera: ClassVar[bool] = False

    def layout(self) -> dict[str, list]:
        """Static geometry: ``segments`` (x0, y0, x1, y1), ``circles`` (x, y, r), ``cells`` (x, y, kind),
        and for the robots ``robot_radius`` and ``ray_reach`` (needed where ``rays`` gives rays)."""
        return {}

    def pose(self, robot: int = 0) -> tuple[float, float, float] | None:
        return None

    def rays(self, robot: int = 0):
        """IR rays for the display, or None: (starts, directions, lengths), each ray's start
        point and unit direction in the world, (n, 3), and the length it reads, (n,); with
        ``layout()["ray_reach"]``, the length of a ray that sees nothing. The arrays may be
        views of the simulation state, valid until the next step: a recorder copies them."""
        return None

    def image(self, robot: int = 0) -> np.ndarray | None:
        return None

    def alarm(self, robot: int = 0) -> str | None:
        """A proximity alarm (the seed's joystick vibration), or None."""
        return None

    @property
    def n_bits(self) -> int:
        return len(self.bit_names)
