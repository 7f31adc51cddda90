"""When to teach: pluggable triggers, and the teaching budget.

A trigger looks at the learner and the current input and says whether a
teaching should start now. A teaching then lasts up to ``steps_per_teaching``
steps (or to the end of the problem); while it lasts the teacher is asked at
every step, and a ``None`` from the teacher lets the learner act for that step.
The budget caps the number of teachings.

"Covering would occur" has two readings, and each is a trigger of its own:
- XCS's (``covering``, and the first branch of ``paper``): the match set advocates
  fewer than theta_mna distinct actions. With theta_mna = all actions (Woods2: 8),
  a state the learner has only been taught in never reaches it (a taught step
  inserts its rule instead of covering), so this holds at nearly every step of the
  teaching phase and ``paper``, ``covering`` and ``any`` teach alike.
- the paper's (``empty``): no classifier applies, the match set is empty. Once a
  state has a rule (taught or covered) it no longer triggers.
``paper_empty`` is the paper's timing with the second reading: teach where no
classifier of the match set is accurate, an empty match set included, so that the
accuracy branch decides wherever some rule applies.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ics_lab.errors import ConfigError, UnknownNameError, did_you_mean
from ics_lab.xcs import XCS


class Trigger:
    """Decides whether a teaching starts at this step."""

    name: ClassVar[str]

    def should_teach(self, xcs: XCS, bits: np.ndarray) -> bool:
        raise NotImplementedError


class PaperTiming(Trigger):
    """The paper's timing: teach when covering would happen (fewer than theta_mna actions
    advocated) or when no classifier in the match set is accurate enough (error below
    epsilon_0 after at least ``min_experience`` updates)."""

    name = "paper"

    def __init__(self, min_experience: int = 1) -> None:
        self.min_experience = min_experience

    def should_teach(self, xcs: XCS, bits: np.ndarray) -> bool:
        match_set = xcs.match_set(bits)
        if len(np.unique(xcs.pop.action[match_set])) < xcs.theta_mna:
            return True
        return not self.any_accurate(xcs, match_set)

    def any_accurate(self, xcs: XCS, match_set: np.ndarray) -> bool:
        """Whether a classifier of ``match_set`` is accurate: error below epsilon_0 after at
        least ``min_experience`` updates."""
        pop = xcs.pop
        accurate = (pop.error[match_set] < xcs.config.epsilon_0) & (pop.experience[match_set] >= self.min_experience)
        return bool(accurate.any())


class PaperEmpty(PaperTiming):
    """The paper's timing with its "covering would occur" read as the paper's "no applicable
    classifier": teach when the match set is empty or when no classifier in it is accurate
    (error below epsilon_0 after at least ``min_experience`` updates). An empty match set
    has no accurate classifier, so this is "no accurate classifier applies"; unlike
    ``paper``, its accuracy branch decides in every state some rule matches."""

    name = "paper_empty"

    def should_teach(self, xcs: XCS, bits: np.ndarray) -> bool:
        return not self.any_accurate(xcs, xcs.match_set(bits))


class AnyStep(Trigger):
    """The teacher may step in at any step (it says None when it has nothing to say)."""

    name = "any"

    def should_teach(self, xcs: XCS, bits: np.ndarray) -> bool:
        return True


class Covering(Trigger):
    """Teach only where XCS's covering would happen: the match set advocates fewer than
    theta_mna distinct actions (XCS's reading of "covering would occur")."""

    name = "covering"

    def should_teach(self, xcs: XCS, bits: np.ndarray) -> bool:
        match_set = xcs.match_set(bits)
        return len(np.unique(xcs.pop.action[match_set])) < xcs.theta_mna


class Empty(Trigger):
    """The paper's reading of "covering would occur": no applicable classifier, that is,
    the match set is empty (whatever theta_mna says)."""

    name = "empty"

    def should_teach(self, xcs: XCS, bits: np.ndarray) -> bool:
        return xcs.match_set(bits).size == 0


TRIGGERS: dict[str, type[Trigger]] = {cls.name: cls for cls in (PaperTiming, AnyStep, Covering, Empty, PaperEmpty)}


def make_trigger(name: str) -> Trigger:
    if name not in TRIGGERS:
        raise UnknownNameError(f"unknown teaching trigger {name!r}: {did_you_mean(name, list(TRIGGERS))}")
    return TRIGGERS[name]()


@dataclass
class TeachingBudget:
    """At most ``teachings`` teachings (None: unlimited) of at most ``steps_per_teaching`` steps each."""

    teachings: int | None = 50
    steps_per_teaching: int = 3

    def __post_init__(self) -> None:
        if self.teachings is not None and self.teachings < 0:
            raise ConfigError(f"teaching budget {self.teachings} is invalid: use an integer >= 0")
        if self.steps_per_teaching < 1:
            raise ConfigError(f"steps per teaching {self.steps_per_teaching} is invalid: use an integer >= 1")

    def left(self, used: int) -> int | None:
        return None if self.teachings is None else max(self.teachings - used, 0)
