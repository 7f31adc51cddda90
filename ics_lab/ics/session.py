"""The ICS loop for one robot: teaching mode and autonomous mode by turns.

At each step the session asks its trigger whether a teaching should start
(only in learning problems, while the budget lasts). During a teaching the
teacher is asked for an action; its advice becomes a rule (RGC) and is
executed and credited (RC). Otherwise, or when the teacher says None, the XCS
acts on its own (autonomous mode; covering as configured in the learner).

The session also measures the system error of each problem: the mean over its
steps of |PA(a) - (r + gamma * max PA')| (|PA(a) - r| at a goal; at a cut, the
last step counts only with ``truncation="bootstrap"``, whose target is
r + gamma * max PA of the state reached), divided by
the task's reward scale (``Task.reward_scale(gamma)`` at the learner's gamma: the
most a state can be worth).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ics_lab.errors import ConfigError
from ics_lab.ics.rgc import RuleGeneration
from ics_lab.ics.triggers import PaperTiming, TeachingBudget, Trigger
from ics_lab.teacher import Teacher, View
from ics_lab.xcs import XCS


@dataclass
class ProblemStats:
    """What one problem did, as the session saw it."""

    steps: int = 0
    reward: float = 0.0
    system_error: float = float("nan")
    taught_steps: int = 0
    teachings: int = 0
    rules_inserted: int = 0
    rules_incremented: int = 0


class Session:
    """One robot's learner with its teacher; see the module docstring.

    The driver (``ics_lab.runs.driver``) calls ``begin_problem``, then ``step``
    and ``reward`` at every step, and ``end_problem``; a run has one session per robot.
    """

    def __init__(
        self,
        xcs: XCS,
        teacher: Teacher | None = None,
        *,
        trigger: Trigger | None = None,
        budget: TeachingBudget | None = None,
        rules: RuleGeneration | None = None,
        reward_scale: float | None = None,
    ) -> None:
        if reward_scale is not None and (isinstance(reward_scale, bool) or not isinstance(reward_scale, (int, float))
                                         or not (math.isfinite(reward_scale) and reward_scale > 0)):
            raise ConfigError(f"Session reward_scale={reward_scale!r} is invalid: give a positive finite number "
                              "(the task's reward_scale(gamma)), or None to report the system error in reward units")
        self.xcs = xcs
        self.teacher = teacher if teacher is not None and teacher.teaches else None
        self.trigger = trigger if trigger is not None else PaperTiming()
        self.budget = budget if budget is not None else TeachingBudget()
        self.rules = rules if rules is not None else RuleGeneration()
        self.reward_scale = 1.0 if reward_scale is None else float(reward_scale)
        self.teachings = 0  # teachings started so far, over all problems
        self.taught_steps = 0
        self.chosen_by = ""  # who chose the last action (XCS Step.chosen_by: teacher, learner, explore, ...)
        self.events: list[str] = []  # what happened in teaching at the last step, for the display
        self._teaching_left = 0  # steps left in the current teaching
        self._stats = ProblemStats()
        self._explore = True
        self._pending: float | None = None  # PA(a) of the last step awaiting its target
        self._pending_reward = 0.0
        self._error_sum = 0.0
        self._error_count = 0

    @property
    def budget_left(self) -> int | None:
        return self.budget.left(self.teachings)

    def begin_problem(self, explore: bool) -> None:
        self._explore = explore
        self._teaching_left = 0
        self._stats = ProblemStats()
        self._pending = None
        self._error_sum = 0.0
        self._error_count = 0
        if self.teacher is not None:
            self.teacher.reset()

    def _may_teach(self, bits: np.ndarray) -> bool:
        if self.teacher is None or not self._explore:
            return False
        if self._teaching_left > 0:
            return True
        left = self.budget_left
        if left is not None and left <= 0:
            return False
        if self.trigger.should_teach(self.xcs, bits):
            self._teaching_left = self.budget.steps_per_teaching
            self._new_teaching = True
            return True
        return False

    def step(self, view: View) -> int:
        """Choose this step's action (the teacher's, or the learner's) for the robot's view."""
        xcs = self.xcs
        bits = view.bits
        action = None
        self._new_teaching = False
        self.events = []
        teaching_before = self._teaching_left > 0
        if self.teacher is not None:
            self.teacher.observe(view)
        if self._may_teach(bits):
            action = self.teacher.advise(view)
            self._teaching_left -= 1
            if action is None and self._new_teaching:
                self._teaching_left = 0  # a teaching starts only with advice
        if action is not None:
            self._teach(bits, action)
        else:
            action = self._autonomous(bits)
        if (teaching_before or self._new_teaching) and self._teaching_left <= 0:
            self.events.append("teaching ended")
        step = xcs.last
        self.chosen_by = step.chosen_by
        self._track_error(step.prediction_array, action)
        return action

    def _teach(self, bits: np.ndarray, action: int) -> None:
        """The teacher's action for ``bits`` becomes a rule (RGC), executed and credited."""
        if self._new_teaching:
            self.teachings += 1
            self._stats.teachings += 1
            left = self.budget_left
            self.events.append(f"teaching started ({'no limit' if left is None else f'{left} left'})")
        _, inserted = self.rules.teach(self.xcs, bits, action)
        if inserted:
            self._stats.rules_inserted += 1
            self.events.append("taught rule inserted")
        else:
            self._stats.rules_incremented += 1
            self.events.append("taught rule: numerosity +1")
        self.taught_steps += 1
        self._stats.taught_steps += 1

    def _autonomous(self, bits: np.ndarray) -> int:
        """Autonomous mode: the learner chooses (explore problems: epsilon-greedy, learning)."""
        return self.xcs.act(bits, explore=self._explore)

    def _track_error(self, pa: np.ndarray, action: int | None) -> None:
        """Count the pending step's error against r + gamma * max ``pa``; then ``action``'s
        prediction in ``pa`` (None: no next step) is the one pending."""
        advocated = pa[~np.isnan(pa)]
        if self._pending is not None and advocated.size:
            target = self._pending_reward + self.xcs.config.gamma * float(advocated.max())
            self._error_sum += abs(self._pending - target)
            self._error_count += 1
        value = np.nan if action is None else pa[action]
        self._pending = None if np.isnan(value) else float(value)

    def reward(self, r: float, terminal: bool) -> None:
        self.xcs.reward(r, terminal)
        self._stats.steps += 1
        self._stats.reward += float(r)
        if terminal and self._pending is not None:
            self._error_sum += abs(self._pending - float(r))
            self._error_count += 1
            self._pending = None
        self._pending_reward = float(r)

    def end_problem(self, terminal: bool, bits: np.ndarray | None = None) -> ProblemStats:
        """Close the problem (``terminal``: it ended at its goal) and return its figures.

        A problem cut at its step limit (not ``terminal``; dm_env's LAST with discount 1)
        hands its last action set to ``XCS.end_problem(bits)``, ``bits`` being the state the
        last action reached: forgotten, or bootstrapped from that state, as the learner's
        ``truncation`` says.
        """
        if not terminal:
            xcs = self.xcs
            if xcs.config.truncation == "bootstrap" and bits is not None and self._pending is not None:
                self._track_error(xcs.prediction_array(bits), None)  # the last step's target, before its update
            xcs.end_problem(bits)
        stats = self._stats
        if self._error_count:
            stats.system_error = self._error_sum / self._error_count / self.reward_scale
        self.events = ["teaching ended (the problem ended)"] if self._teaching_left > 0 else []
        self._teaching_left = 0
        return stats
