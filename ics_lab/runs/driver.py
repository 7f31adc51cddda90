"""The one rollout loop: a task with N robots, one controller per robot.

Every rollout of the workbench runs here (``with Driver(...) as driver:`` opens the
robots' teachers and closes them at the end): the problems of a run (a ``Session`` per
robot: its learner, teacher and budget), greedy evaluation of policies and the
sampling of sensor states (a ``Policy`` per robot: a teacher's advice or random
actions). One step:

1. each robot's controller is shown its ``View`` (its bits and observation, the world
   if its teacher sees it, the step, the task's proximity alarm) and chooses an action;
2. the recorder, if active, is handed one ``StepRecord`` per robot, every field from
   this same state (bits, match set, pose, rays, image, alarm);
3. the task steps with one action per robot; each controller gets its robot's reward,
   and the recorder the rewards; at the last step, ``terminal`` (the goal: discount 0)
   or not (cut at the step limit: discount 1, and the state reached is handed to
   ``end_problem`` for the learner to bootstrap from, see ``XCSConfig.truncation``);
4. with a ``Pacer``, the loop waits for the wall clock (``--realtime``);
5. ``on_step``, if given, is called with the step's views, actions and the TimeStep the
   task returned (``ics-lab teach`` logs the step, reads the person's device and draws
   its status line there, just before the next step; it may raise to stop the loop).
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass
from collections.abc import Callable, Sequence
from typing import Protocol

import dm_env
import numpy as np

from ics_lab.display.records import Recorder, StepRecord
from ics_lab.errors import ConfigError
from ics_lab.ics.session import ProblemStats
from ics_lab.task import Task
from ics_lab.teacher import Teacher, View


LAST = dm_env.StepType.LAST


class Controller(Protocol):
    """What drives one robot: a Session (learner and teacher) or a Policy (no learner)."""

    teacher: Teacher | None

    def begin_problem(self, explore: bool) -> None: ...

    def step(self, view: View) -> int: ...

    def reward(self, r: float, terminal: bool) -> None: ...

    def end_problem(self, terminal: bool, bits: np.ndarray | None = None) -> ProblemStats: ...


class Policy:
    """A controller without a learner: the teacher's advice, and a random action where it
    has none (or always, without a teacher). ``seen`` keeps the bits it was shown when
    ``keep_states`` is set (the sampling of sensor states); ``use_teacher`` may be turned
    off between problems."""

    def __init__(self, teacher: Teacher | None, rng: np.random.Generator, n_actions: int,
                 keep_states: bool = False) -> None:
        self.teacher = teacher
        self.rng = rng
        self.n_actions = n_actions
        self.use_teacher = True
        self.seen: list[np.ndarray] | None = [] if keep_states else None
        self.advice: int | None = None  # the teacher's advice at the last step (None: it gave none)
        self._stats = ProblemStats()

    def begin_problem(self, explore: bool) -> None:
        self._stats = ProblemStats()
        if self.teacher is not None:
            self.teacher.reset()

    def step(self, view: View) -> int:
        if self.seen is not None:
            self.seen.append(np.array(view.bits))
        action = None
        if self.use_teacher and self.teacher is not None and self.teacher.teaches:
            self.teacher.observe(view)
            action = self.teacher.advise(view)
        self.advice = action
        return int(self.rng.integers(self.n_actions)) if action is None else action

    def reward(self, r: float, terminal: bool) -> None:
        self._stats.steps += 1
        self._stats.reward += float(r)

    def end_problem(self, terminal: bool, bits: np.ndarray | None = None) -> ProblemStats:
        return self._stats


class Pacer:
    """Paces a loop to the wall clock: ``factor`` simulated seconds per wall second (1.0: real
    time, 0.5: half speed, 4: four times faster). A schedule starts at ``pause()`` (the
    Driver calls it as each problem starts): the k-th step after it is due k * dt / factor
    wall seconds later. Measures the lag, how late each step was ready against its due time
    (0 while the loop keeps up; after a slow step the loop catches up, and the steps until
    it has count as late)."""

    def __init__(self, factor: float, clock: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        if not (factor > 0 and math.isfinite(factor)):
            raise ConfigError(f"--realtime {factor}: give a finite speed factor > 0 (1 is real time, 0.5 half "
                              "speed, 4 four times faster)")
        self.factor = float(factor)
        self._clock, self._sleep = clock, sleep
        self._start: float | None = None
        self.simulated = 0.0
        self.steps = 0
        self.lag_sum = 0.0
        self.lag_max = 0.0
        self.late_steps = 0

    def wait(self, dt: float) -> None:
        """Called after each step of ``dt`` simulated seconds: sleep until it is due."""
        now = self._clock()
        if self._start is None:  # no pause() before: the schedule starts with this step, due now
            self._start = now - dt / self.factor
        self.simulated += dt
        self.steps += 1
        due = self._start + self.simulated / self.factor
        if now < due:
            self._sleep(due - now)
            return
        lag = now - due
        self.lag_sum += lag
        self.lag_max = max(self.lag_max, lag)
        self.late_steps += lag > 0.0

    def pause(self) -> None:
        """Start a new schedule now (a problem starts, or the loop was paused): the next step is
        due dt / factor from now, whatever the loop did before."""
        self._start = self._clock()
        self.simulated = 0.0

    @property
    def lag_mean(self) -> float:
        """Seconds the steps were late on average (0 without steps)."""
        return self.lag_sum / self.steps if self.steps else 0.0


@dataclass
class Clock:
    """The run's timelines for the recorder: global step, problem, simulated time."""

    step: int = 0
    problem: int = 0
    sim_time: float = 0.0


@dataclass
class Outcome:
    """One problem: its length, whether it ended at its goal, and each robot's figures."""

    steps: int
    goal: bool
    stats: list[ProblemStats]


class Driver:
    """Runs problems of ``task`` with one controller per robot; see the module docstring."""

    def __init__(self, task: Task, controllers: Sequence[Controller], recorder: Recorder | None = None,
                 pacer: Pacer | None = None,
                 on_step: Callable[[list[View], list[int], dm_env.TimeStep], None] | None = None) -> None:
        if len(controllers) != task.n_robots:
            raise ConfigError(f"task {task.name!r} has {task.n_robots} robots but {len(controllers)} controllers "
                              "were given: one per robot")
        self.task = task
        self.controllers = list(controllers)
        self.recorder = recorder if recorder is not None else Recorder()
        if self.recorder.active and not all(hasattr(c, "xcs") for c in self.controllers):
            raise ConfigError("a recording shows each robot's rules: record runs whose robots are learners "
                              "(sessions), not policies without rules")
        self.pacer = pacer
        self.on_step = on_step
        self.clock = Clock()
        self._teachers = contextlib.ExitStack()

    def __enter__(self) -> Driver:
        """Open every robot's teacher (a device teacher takes its device); ``__exit__`` closes
        them, however the problems ended."""
        self._teachers = contextlib.ExitStack()
        with self._teachers as stack:
            for c in self.controllers:
                if c.teacher is not None:
                    stack.enter_context(c.teacher)
            self._teachers = stack.pop_all()
        return self

    def __exit__(self, *exc: object) -> None:
        self._teachers.close()

    def run_problem(self, explore: bool, problem: int = 0) -> Outcome:
        """One problem from reset to its end (``problem`` numbers it on the recorder's timeline)."""
        task, controllers, recorder, pacer = self.task, self.controllers, self.recorder, self.pacer
        clock = self.clock
        clock.problem = problem
        robots = range(len(controllers))
        for c in controllers:
            c.begin_problem(explore)
        ts = task.reset()
        worlds = [task.world(i) if c.teacher is not None and c.teacher.sees == "world" else None
                  for i, c in enumerate(controllers)]
        recording = recorder.active
        mode = "explore" if explore else "exploit"
        dt = task.control_dt
        steps = 0
        if pacer is not None:
            pacer.pause()
        alarm = task.alarm
        while True:
            observations = ts.observation
            views = [View(i, observation["bits"], observation, world, steps, alarm(i))
                     for i, observation, world in zip(robots, observations, worlds)]
            actions = [c.step(v) for c, v in zip(controllers, views)]
            clock.step += 1
            if recording:
                for i in robots:
                    self._record(i, views[i], actions[i], mode)
            ts = task.step(actions)
            steps += 1
            clock.sim_time += dt
            last = ts.step_type is LAST
            terminal = last and ts.discount == 0.0
            rewards = ts.reward
            if recording:
                recorder.rewards(rewards)
            for c, r in zip(controllers, rewards.tolist()):
                c.reward(r, terminal)
            if pacer is not None:
                pacer.wait(dt)
            if self.on_step is not None:  # after the wait: the person's device is read just before the next step
                self.on_step(views, actions, ts)
            if last:
                # At a goal (discount 0) each controller was paid r as terminal: the learner's last
                # action set is updated toward r alone. Cut at the step limit (discount 1), the state
                # reached still has a value: each controller gets its bits, from which the learner
                # bootstraps the last action set, or forgets it (XCSConfig.truncation).
                stats = [c.end_problem(terminal, None if terminal else o["bits"])
                         for c, o in zip(controllers, ts.observation)]
                if recording:
                    for i, c in enumerate(controllers):
                        if getattr(c, "events", None):  # a teaching the problem's end cut short
                            recorder.events(i, list(c.events))
                return Outcome(steps, terminal, stats)

    def _record(self, i: int, view: View, action: int, mode: str) -> None:
        """Hand the recorder robot i's step in the state the action was chosen in (it copies what it keeps)."""
        task, clock, session = self.task, self.clock, self.controllers[i]
        xcs = session.xcs
        interval = self.recorder.image_interval
        image = task.image(i) if interval and task.has_camera and clock.step % interval == 0 else None
        events = list(session.events)
        if view.alarm:
            events.append(view.alarm)
        step = xcs.last
        self.recorder.step(StepRecord(
            i, clock.step, clock.problem, mode, clock.sim_time, view.bits, view.observation, xcs.match_set_view(),
            step.prediction_array, action, task.robots[i].action_names[action], step.chosen_by,
            task.pose(i), image, events, task.rays(i), task.things() if i == 0 else None))  # world data: once a step
