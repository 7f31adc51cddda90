"""The task contract: a ``dm_env.Environment`` with one observation, action and reward per robot.

A task file in ``tasks/`` subclasses ``Task`` and is found by its ``name``. Its
robots are described by ``robots`` (one ``Robot`` each: name, condition bit names,
action names, and optionally team and role); robots may differ.

- ``observation_spec()``: a tuple with one dict of array specs per robot. Every
  robot's observation has ``bits`` (its condition bits, uint8 0/1) and the raw
  readings they came from (``ir``, ``camera``, ``position``, ...).
- ``action_spec()``: a tuple with one ``DiscreteArray`` per robot.
- ``reward_spec()``: one float per robot, shape ``(n_robots,)``; ``discount_spec()``:
  a scalar in [0, 1], shared (a problem ends for every robot at once).
- ``reset()`` gives a FIRST TimeStep (no reward, no discount); ``step(actions)`` MID
  steps and a LAST one. A problem that ends because its goal was reached has
  discount 0; one cut at its step limit ends with discount 1 (truncation: the last
  state still has a value, so a learner may bootstrap from it; the driver hands that
  state to the learner, which bootstraps or forgets its last action set as
  ``XCSConfig.truncation`` says). ``step()`` on a fresh
  task, or after a LAST step, starts a new problem, as dm_env asks.

Subclasses implement ``_reset() -> observations`` and ``_step(actions) ->
(observations, rewards, end)`` with ``end`` None (the problem goes on), ``"goal"``
or ``"limit"``; the base class makes the TimeSteps and checks the actions.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from typing import Any, ClassVar
from collections.abc import Sequence

import dm_env
import numpy as np
from dm_env import specs

from ics_lab.errors import ConfigError, InputError
from ics_lab.options import OptionSpec

GOAL, LIMIT = "goal", "limit"  # the two ways a problem ends


@dataclass(frozen=True)
class Robot:
    """One robot of a task: its name (entity paths, table rows), what it senses and what it can do."""

    name: str
    bit_names: tuple[str, ...]
    action_names: tuple[str, ...]
    team: str = ""
    role: str = ""

    @property
    def n_bits(self) -> int:
        return len(self.bit_names)

    @property
    def n_actions(self) -> int:
        return len(self.action_names)


TEACHING_DEFAULTS = ("trigger", "teachings", "steps_per_teaching", "covering")  # what a task's teaching_defaults sets
# the robots' colours (RGB) in recordings and pictures, where a task's layout() gives none
ROBOT_COLOURS = ((70, 130, 200), (220, 90, 70), (80, 170, 90), (200, 160, 40), (150, 90, 190), (60, 170, 170))


class Task(dm_env.Environment):
    """Base of every task; see the module docstring for the contract."""

    name: ClassVar[str]
    summary: ClassVar[str] = ""
    default_teacher: ClassVar[str] = "none"  # the scripted teacher that noisy/sparse variants wrap
    options: ClassVar[dict[str, OptionSpec]] = {}
    xcs_defaults: ClassVar[dict[str, Any]] = {}  # XCS parameters suited to the task
    # Teaching options the task sets otherwise than the ICS components, for a run that names
    # none: "trigger" (the components' own is "paper"), "teachings" (50), "steps_per_teaching"
    # (3) and "covering" ("random"); a bare `ics-lab compare TASK` then runs the task's setting.
    teaching_defaults: ClassVar[dict[str, Any]] = {}  # keys among TEACHING_DEFAULTS
    summary_metrics: ClassVar[tuple[str, ...]] = ("steps", "system_error")  # the first is the main one
    lower_is_better: ClassVar[frozenset[str]] = frozenset({"steps", "system_error", "collisions"})
    baselines: ClassVar[tuple[str, ...]] = ()  # policies `ics-lab run` evaluates beside the learner
    # The column of the results table that summaries of a multi-robot run are split by:
    # "robot" (each robot on its own), "role" or "team" (robots of one role pooled), or a tuple
    # of columns (grouped by those that vary in the table).
    group_by: ClassVar[str | tuple[str, ...]] = "robot"
    # The option sets tests/test_conformance.py checks the task with (each a dict of option
    # values; {} is the defaults). Keep them short: a few dozen steps per problem.
    conformance_options: ClassVar[tuple[dict[str, Any], ...]] = ({},)
    robots: tuple[Robot, ...]
    max_steps: int
    control_dt: float = 1.0  # seconds of task time per step (the recorder's sim_time, --realtime's pace)

    _running = False  # a problem is in progress (reset() was called and no LAST came yet)
    _sizes: tuple[int, ...] | None = None  # each robot's number of actions, for checking actions

    @classmethod
    def robot_names(cls, **options: Any) -> tuple[str, ...]:
        """The names of the robots (``robots``) of this task built with ``options``, without
        building it: no world, no renderer (``ics-lab teach`` asks it to say who teaches whom).
        A task whose robots depend on its options overrides it; the conformance checks compare
        it with the built task's robots."""
        return ("robot0",)

    # -- what subclasses implement ------------------------------------------------------

    @abc.abstractmethod
    def _reset(self) -> tuple[dict[str, np.ndarray], ...]:
        """Start a new problem; one observation per robot."""

    @abc.abstractmethod
    def _step(self, actions: tuple[int, ...]) -> tuple[tuple[dict[str, np.ndarray], ...], Sequence[float], str | None]:
        """Apply one (checked) action per robot: (observations, rewards, end), end None, GOAL or LIMIT."""

    @abc.abstractmethod
    def observation_spec(self) -> tuple[dict[str, specs.Array], ...]:
        """One dict of array specs per robot, ``bits`` among them."""

    # -- dm_env ---------------------------------------------------------------------------

    @property
    def n_robots(self) -> int:
        return len(self.robots)

    def reset(self) -> dm_env.TimeStep:
        observations = self._reset()
        self._running = True
        return dm_env.TimeStep(dm_env.StepType.FIRST, None, None, observations)

    def step(self, actions: Sequence[int]) -> dm_env.TimeStep:
        if not self._running:
            return self.reset()
        observations, rewards, end = self._step(self._check(actions))
        reward = np.array(rewards, dtype=np.float64)
        if end is None:
            return dm_env.TimeStep(dm_env.StepType.MID, reward, 1.0, observations)
        self._running = False
        return dm_env.TimeStep(dm_env.StepType.LAST, reward, 0.0 if end == GOAL else 1.0, observations)

    def _check(self, actions: Sequence[int]) -> tuple[int, ...]:
        sizes = self._sizes
        if sizes is None:  # the robots' action counts, once (robots are set in the subclass's __init__)
            sizes = self._sizes = tuple(robot.n_actions for robot in self.robots)
        if len(actions) != len(sizes):
            raise InputError(f"task {self.name!r}: {len(actions)} actions for {len(sizes)} robots; "
                             "give one action per robot")
        for i, (action, size) in enumerate(zip(actions, sizes)):
            if not ((action.__class__ is int or isinstance(action, np.integer)) and 0 <= action < size):
                robot = self.robots[i]
                raise InputError(f"task {self.name!r}: action {action!r} of {robot.name} is out of range; "
                                 f"use an integer in 0..{robot.n_actions - 1}")
        return tuple(actions)

    def action_spec(self) -> tuple[specs.DiscreteArray, ...]:
        return tuple(specs.DiscreteArray(r.n_actions, name=f"{r.name}/action") for r in self.robots)

    def reward_spec(self) -> specs.Array:
        return specs.Array((self.n_robots,), np.float64, name="reward")

    def discount_spec(self) -> specs.BoundedArray:
        return specs.BoundedArray((), np.float64, 0.0, 1.0, name="discount")

    def bits_spec(self, robot: int) -> specs.BoundedArray:
        """The spec of a robot's condition bits (for ``observation_spec``)."""
        return specs.BoundedArray((self.robots[robot].n_bits,), np.uint8, 0, 1, name=f"{self.robots[robot].name}/bits")

    # -- for teachers, metrics and the results table --------------------------------------

    def world(self, robot: int = 0) -> Any:
        """What a teacher that sees the world may look at (None if the task offers nothing)."""
        return None

    def states(self, robot: int = 0) -> list[np.ndarray] | None:
        """Every input state the robot can meet, where the task can list them (a grid world: the
        bits sensed on each of its cells, so a state sensed on two cells is listed twice); None
        where it cannot (a robot's sensors: sample them instead)."""
        return None

    def problem_metrics(self, robot: int = 0) -> dict[str, float]:
        """Task-specific figures of the problem just ended, for one robot (its row of the results table)."""
        return {}

    # -- the scale of payoffs ---------------------------------------------------------

    def reward_scale(self, gamma: float) -> float | None:
        """The most a state can be worth to a learner that discounts by ``gamma``: the unit the
        system error is reported in, and the initial prediction of taught rules (unless
        ``--taught-prediction`` sets one). It depends on ``gamma`` where rewards recur (a
        reward r at every step is worth r / (1 - gamma)), not where the problem ends at its
        one reward. None (this default): the task declares no scale; the system error is
        then reported in reward units and taught rules start at the learner's p_I."""
        return None

    def checked_reward_scale(self, gamma: float) -> float | None:
        """``reward_scale(gamma)``, checked: None or a positive finite number, else a
        ConfigError that names the task and the fix."""
        method = getattr(type(self), "reward_scale", None)
        if not callable(method):  # the older contract: a class attribute holding a number
            raise ConfigError(
                f"task {self.name!r} ({type(self).__qualname__}): reward_scale is {method!r}, not a method; "
                "define it as a method of the learner's discount, def reward_scale(self, gamma): return ... "
                "(the most a state is worth at that gamma, e.g. the reward / (1 - gamma) for a reward "
                "paid at every step)")
        scale = self.reward_scale(gamma)
        if scale is None:
            return None
        if isinstance(scale, bool) or not isinstance(scale, (int, float, np.floating, np.integer)) or \
                not (math.isfinite(scale) and scale > 0):
            raise ConfigError(f"task {self.name!r} ({type(self).__qualname__}): reward_scale({gamma!r}) returned "
                              f"{scale!r}; return a positive finite number, or None for no scale")
        return float(scale)

    # -- for the display (the recorder only reads these) --------------------------------

    has_camera: ClassVar[bool] = False
    # What a step with a reward above 0 means, in a few words ("in the band, along the wall"):
    # a picture (ics-lab picture) colours a path by it. None: the reward says nothing so plain
    # (soccer's shaping), and each path is drawn in its robot's colour.
    rewarded_steps: ClassVar[str | None] = None

    def layout(self) -> dict[str, list]:
        """Static geometry: ``segments`` (x0, y0, x1, y1), ``circles`` (x, y, r), ``cells`` (x, y, kind),
        and for the robots ``robot_radius`` and ``ray_reach`` (needed where ``rays`` gives rays;
        optionally ``ray_levels``, the IR encoder's thresholds, by which the rays are coloured, and
        ``ray_band``, a band of ranges the task asks of one ray, as a dict of ``ray`` (its index),
        ``name``, ``low`` and ``high`` in metres: drawn on that ray and read out at each step);
        optionally ``robot_colours`` (one RGB 0-255 per robot, for its body, heading and path)
        and ``things`` (the colour, RGB 0-255, of each thing ``things`` names)."""
        return {}

    def things(self) -> dict[str, tuple[float, float, float]]:
        """Moving things that are not robots (a ball, robots the task drives itself), in the
        current state: name -> (x, y, radius) in the world, the same names at every step."""
        return {}

    def pose(self, robot: int = 0) -> tuple[float, float, float] | None:
        return None

    def rays(self, robot: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """IR rays for the display, or None: (starts, directions, lengths), each ray's start
        point and unit direction in the world, (n, 3), and the length it reads, (n,); with
        ``layout()["ray_reach"]``, the length of a ray that sees nothing. The arrays may be
        views of the simulation state, valid until the next step: a recorder copies them."""
        return None

    def image(self, robot: int = 0) -> np.ndarray | None:
        return None

    def alarm(self, robot: int = 0) -> str | None:
        """A proximity alarm (the seed's joystick vibration) in the current state, or None."""
        return None

    def close(self) -> None:
        """Release what the task holds (a renderer, a device)."""
