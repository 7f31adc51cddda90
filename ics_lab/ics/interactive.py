"""The session of a robot that a person teaches in real time (``ics-lab teach``).

A ``Session`` whose teacher is a person at a device (``ics_lab.teacher.PersonTeacher``):

- while the person drives (the device holds an action) and learning is on, the step is
  taught as any teacher's advice is: the RGC makes the rule, the robot executes it, and
  it is credited (``ics-lab teach`` asks at any step, without a limit; with another
  trigger or a budget, a step they refuse is the rules' own, whatever the person holds);
- when the person lets go, the robot acts from its rules: greedily (``greedy``, the
  default: a person watching expects what the rules say, not random tries), learning
  from its rewards while learning is on;
- with learning off nothing changes the rules: the person's driving is executed but not
  taught (``driving``), and the robot acts greedily from its rules when let go;
- a proximity alarm (the task's, or any IR range below ``alarm_distance``) is told to the
  person at once (``teacher.alert``: a bell, a rumble) and is an event of the step.

``mode`` says what the last step was: ``teaching``, ``driving`` or ``autonomous``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ics_lab.ics.session import Session
from ics_lab.teacher import View


class InteractiveSession(Session):
    """See the module docstring; built like a Session (``from_session`` takes one's parts)."""

    def __init__(self, *args: Any, greedy: bool = True, alarm_distance: float | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.greedy = greedy
        self.alarm_distance = alarm_distance
        self.learning = True
        self.mode = "autonomous"
        self.alarm: str | None = None  # the last step's alarm
        self.last_taught: tuple[np.ndarray, int] | None = None  # bits and action of the last taught step

    @classmethod
    def from_session(cls, session: Session, **kwargs: Any) -> InteractiveSession:
        return cls(session.xcs, session.teacher, trigger=session.trigger, budget=session.budget, rules=session.rules,
                   reward_scale=session.reward_scale, **kwargs)

    def set_learning(self, on: bool) -> None:
        """Learning on or off from the next step (the learner breaks its payoff chain there)."""
        self.learning = bool(on)
        self._explore = self.learning
        if not self.learning:
            self._teaching_left = 0

    def begin_problem(self, explore: bool) -> None:
        super().begin_problem(explore and self.learning)

    def _alarm(self, view: View) -> str | None:
        if view.alarm:
            return view.alarm
        ir = view.observation.get("ir") if self.alarm_distance is not None else None
        if ir is not None and len(ir):
            near = float(np.min(ir))
            if near < self.alarm_distance:
                return (f"proximity alarm: an obstacle {100 * near:.1f} cm away "
                        f"(below {100 * self.alarm_distance:g} cm)")
        return None

    def _autonomous(self, bits: np.ndarray) -> int:
        if self.greedy:
            return self.xcs.act(bits, explore=False, learn=self._explore)
        return super()._autonomous(bits)

    def step(self, view: View) -> int:
        teacher = self.teacher
        self.alarm = alarm = self._alarm(view)
        if alarm and teacher is not None and hasattr(teacher, "alert"):
            teacher.alert(alarm)
        held = teacher.held() if teacher is not None and hasattr(teacher, "held") else None
        if self.learning:
            taught_before = self.taught_steps
            action = super().step(view)
            if self.taught_steps > taught_before:
                self.mode = "teaching"
                self.last_taught = (np.array(view.bits), action)
            else:  # the person let go, or the trigger or the budget said no: the rules acted (and learn)
                self.mode = "autonomous"
        else:
            self.events = []
            action = self.xcs.act(view.bits, explore=False, learn=False)  # the rules' choice (and the display's sets)
            self.chosen_by = self.xcs.last.chosen_by
            self.mode = "autonomous"
            if held is not None:
                action = self._drive(view.bits, held)
                self.mode = "driving"
        if alarm and alarm != view.alarm:  # the driver records the task's own alarm
            self.events.append(alarm)
        return action

    def _drive(self, bits: np.ndarray, action: int) -> int:
        """The person's action, executed and not taught: the step's record says who chose it."""
        self.xcs.last = dataclasses.replace(self.xcs.last, action=int(action), chosen_by="person (not taught)")
        self.chosen_by = "person (not taught)"
        return int(action)
