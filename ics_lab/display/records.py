"""What one control step shows the display, and the recorder interface (which does nothing)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ics_lab.xcs.population import Population


DEFAULT_IMAGE_INTERVAL = 20  # steps between recorded camera frames: 2 s at 10 Hz, about 10% of a robot run's time

RULE_COLUMNS = ("id", "condition", "action", "prediction", "error", "fitness", "numerosity", "in_action_set")


@dataclass(slots=True)
class MatchSet:
    """The match set at one step: the learner's population and the rows (slots) of the
    match set's macroclassifiers in it.

    Valid only while ``Recorder.step`` runs: the learner changes the population as soon
    as the step is rewarded, so a recorder copies what it keeps, the moment it gets it
    (``columns`` does; a recorder that keeps many steps gathers straight into its own
    arrays).
    Conditions stay as the learner's words: texts are made for many steps at once
    with ``ics_lab.xcs.population.conditions_to_chars``.
    """

    population: Population
    rows: np.ndarray

    def __len__(self) -> int:
        return len(self.rows)

    def columns(self) -> dict[str, np.ndarray]:
        """Copies of the match set's columns: id, action, numerosity, care, value,
        prediction, error and fitness."""
        pop, rows = self.population, self.rows
        return {"id": pop.id[rows], "action": pop.action[rows], "numerosity": pop.numerosity[rows],
                "care": pop.care[rows], "value": pop.value[rows], "prediction": pop.prediction[rows],
                "error": pop.error[rows], "fitness": pop.fitness[rows]}


@dataclass(slots=True)
class StepRecord:
    """One robot's step: what it sensed, which rules matched, what it did, who decided.

    A record is valid only while ``Recorder.step`` runs: ``rules`` and ``rays`` are views
    of the learner's and the simulation's state, which the step's reward and the next
    step change, so a recorder copies what it keeps when it gets it.
    """

    robot: int
    step: int  # global step of the run
    problem: int
    mode: str  # explore or exploit
    sim_time: float
    bits: np.ndarray
    bit_names: tuple[str, ...]
    readings: Any
    rules: MatchSet
    prediction_array: np.ndarray
    action: int
    action_name: str
    chosen_by: str
    reward: float
    pose: tuple[float, float, float] | None = None  # x, y, yaw in the world
    image: np.ndarray | None = None  # camera frame, at the recorder's interval
    events: list[str] = field(default_factory=list)  # teaching started/ended, taught rule, proximity alarm
    rays: tuple | None = None  # IR rays as (starts, directions, lengths), where the task has them: Task.rays


class Recorder:
    """The default recorder: does nothing, costs nothing."""

    active = False
    image_interval = 0  # steps between camera frames (0: none)

    def begin_run(self, task, spec) -> None:
        pass

    def step(self, record: StepRecord) -> None:
        """One step, just taken and not yet rewarded: copy what you keep (see StepRecord)."""

    def end_problem(self, problem: int, mode: str, figures: dict[str, float]) -> None:
        pass

    def close(self) -> None:
        pass

    def fail(self, reason: str) -> None:
        """The run stopped early (an error, an interrupt): close what was recorded so far."""
