"""What a robot can be told to follow in greedy episodes: a policy, as an object.

- ``RandomActions``: a uniformly random action at every step.
- ``TeacherAdvice``: a teacher's advice (a parsed teacher spec), random where it gives none.
- ``SavedPopulation``: the greedy policy of a population file or a run folder (each robot of a
  several-robot run its own population).
- ``RuleSet``: the greedy policy of a rule table's rules, mapped by bit and action name onto
  every robot.

The learners (the last two) act where no rule matches by what their coverer suggests. ``read_policy``
is the one reader of a user's text (a command's ``--policy``): ``random``, a path, or a teacher spec.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ics_lab.errors import ConfigError, UnknownNameError
from ics_lab.ics.session import Session
from ics_lab.mining.rules import RuleTable
from ics_lab.plugins import TeacherSpec, parse_teacher
from ics_lab.runs.driver import Policy
from ics_lab.store.populations import is_rule_table, load_population, load_rules, population_path
from ics_lab.task import Task
from ics_lab.xcs import XCS


class PolicySource:
    """A policy every robot of a task can follow; ``label`` names it in tables."""

    label: str

    def controllers(self, task: Task, rng: np.random.Generator, keep_states: bool = False) -> list:
        """One controller per robot of ``task`` for the driver, drawing from ``rng``."""
        raise NotImplementedError


@dataclass(frozen=True)
class RandomActions(PolicySource):
    label: str = "random"

    def controllers(self, task: Task, rng: np.random.Generator, keep_states: bool = False) -> list:
        return [Policy(None, rng, robot.n_actions, keep_states=keep_states) for robot in task.robots]


@dataclass(frozen=True)
class TeacherAdvice(PolicySource):
    teacher: TeacherSpec

    @property
    def label(self) -> str:
        return self.teacher.text

    def controllers(self, task: Task, rng: np.random.Generator, keep_states: bool = False) -> list:
        return [Policy(self.teacher.build(task, rng, robot=i), rng, robot.n_actions, keep_states=keep_states)
                for i, robot in enumerate(task.robots)]


class _Learned(PolicySource):
    """A policy of learned rules: a greedy learner per robot, in a session without a teacher."""

    def learner(self, task: Task, robot: int) -> XCS:
        raise NotImplementedError

    def controllers(self, task: Task, rng: np.random.Generator, keep_states: bool = False) -> list:
        sessions = []
        for i in range(task.n_robots):
            xcs = self.learner(task, i)
            xcs.rng = rng
            sessions.append(Session(xcs))
        return sessions


@dataclass(frozen=True)
class SavedPopulation(_Learned):
    path: str

    @property
    def label(self) -> str:
        return self.path

    def learner(self, task: Task, robot: int) -> XCS:
        """The saved population that fits robot ``robot`` of the task (a run folder of several
        robots: that robot's)."""
        spec = task.robots[robot]
        file = population_path(self.path, spec.name if Path(self.path).is_dir() and task.n_robots > 1 else None)
        xcs = load_population(file)
        if xcs.n_bits != spec.n_bits or xcs.n_actions != spec.n_actions:
            raise ConfigError(f"{file}: a population for {xcs.n_bits} bits and {xcs.n_actions} actions, but "
                              f"{spec.name} of task {task.name!r} with these options has {spec.n_bits} bits and "
                              f"{spec.n_actions} actions; use the task and encoder options it was trained with")
        return xcs


@dataclass(frozen=True)
class RuleSet(_Learned):
    table: RuleTable
    name: str = ""  # how the table is named in tables (default: where it was read from)

    @property
    def label(self) -> str:
        return self.name or str(self.table.source)

    def learner(self, task: Task, robot: int) -> XCS:
        from ics_lab.populations.rules import learner_for

        spec = task.robots[robot]
        try:
            return learner_for(self.table, spec.bit_names, spec.action_names, f"{spec.name} of task {task.name!r}")
        except ConfigError as exc:
            raise ConfigError(f"{self.label}: {exc}") from None


def read_policy(text: str | PolicySource) -> PolicySource:
    """The policy a user's text names: ``random``; a population (``.npz``), a run folder or a rule
    table (by its contents); else a teacher spec (``wall_follower``, ``noisy:rate=0.2``)."""
    if isinstance(text, PolicySource):
        return text
    if text == "random":
        return RandomActions()
    if text.endswith(".npz") or Path(text).is_dir():
        return SavedPopulation(text)
    if is_rule_table(text):
        return RuleSet(load_rules(text), name=text)
    try:
        return TeacherAdvice(parse_teacher(text))
    except UnknownNameError as exc:
        raise UnknownNameError(f"{exc} (a population is a .npz file or a run folder)") from None
