"""What one control step shows the display, and the recorder interface (which does nothing)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ics_lab.task import Task
    from ics_lab.xcs import MatchSetView


@dataclass(frozen=True)
class RunDescription:
    """What a recording says of the run it shows (the display's own, not the run's spec)."""

    task: str
    teacher: str = "none"
    seed: int = 0
    problems: int = 0


DEFAULT_IMAGE_INTERVAL = 20  # steps between recorded camera frames: 2 s at 10 Hz, about 10% of a robot run's time

RULE_COLUMNS = ("id", "condition", "action", "prediction", "error", "fitness", "numerosity", "in_action_set")


@dataclass(slots=True)
class StepRecord:
    """One robot's step: what it sensed, which rules matched, what it did, who decided.

    Every field belongs to one moment: the state in which the action was chosen (its
    bits, match set, pose, IR rays, camera image and alarm). The reward that the action
    earns comes after the task stepped, through ``Recorder.rewards``. The match set's
    rules carry their parameters after the step's learning: XCS forms the prediction
    array (``prediction_array``, as it was) and chooses, then pays the previous action
    set with this step's max PA and may run the GA there, which can change rules of this
    match set too.

    A record is valid only while ``Recorder.step`` runs: ``rules`` and ``rays`` are views
    of the learner's and the simulation's state, which the step's reward and the task's
    step change, so a recorder copies what it keeps when it gets it.
    """

    robot: int  # index into the task's robots (their names: task.robots[i].name)
    step: int  # global step of the run
    problem: int
    mode: str  # explore or exploit
    sim_time: float
    bits: np.ndarray
    observation: dict[str, Any]
    rules: MatchSetView
    prediction_array: np.ndarray
    action: int
    action_name: str
    chosen_by: str
    pose: tuple[float, float, float] | None = None  # x, y, yaw in the world
    image: np.ndarray | None = None  # camera frame, at the recorder's interval
    events: list[str] = field(default_factory=list)  # teaching started/ended, taught rule, proximity alarm
    rays: tuple | None = None  # IR rays as (starts, directions, lengths), where the task has them: Task.rays
    # The task's moving things (Task.things: name -> (x, y, radius)), world data given once
    # per step: with robot 0's record, None with the others'.
    things: dict[str, tuple[float, float, float]] | None = None


class Recorder:
    """The default recorder: does nothing, costs nothing."""

    active = False
    image_interval = 0  # steps between camera frames (0: none)

    def begin_run(self, task: Task, run: RunDescription) -> None:
        pass

    def step(self, record: StepRecord) -> None:
        """One robot's step, decided and not yet taken: copy what you keep (see StepRecord)."""

    def rewards(self, rewards: np.ndarray) -> None:
        """The rewards of the step just taken, one per robot (after every robot's ``step``)."""

    def events(self, robot: int, texts: list[str]) -> None:
        """Events of robot ``robot`` that its problem's end brought (a teaching cut short), at
        its last step."""

    def end_problem(self, problem: int, mode: str, figures: dict[str, dict[str, float]]) -> None:
        """A problem ended: ``figures`` per robot name (steps, reward, system error, ...)."""

    def close(self) -> None:
        pass

    def fail(self, reason: str) -> None:
        """The run stopped early (an error, an interrupt): close what was recorded so far."""
