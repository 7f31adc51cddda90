"""Pictures of a policy: one greedy episode traced (every robot's pose and reward at each step,
the task's moving things) and drawn from above (``ics_lab.analysis.pictures``).

The episode is the first of ``evaluate``'s at the same seed: the figures in a picture's
title are those ``ics-lab evaluate TASK --policy P --episodes 1 --seed S`` prints.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ics_lab.analysis.pictures import Trace, draw
from ics_lab.errors import ConfigError
from ics_lab.plugins import load_task
from ics_lab.populations.policies import PolicySource, read_policy
from ics_lab.runs.driver import Controller, Driver
from ics_lab.runs.run import RunSpec
from ics_lab.task import ROBOT_COLOURS, Task
from ics_lab.teacher import View


def _number(value: float) -> str:
    """A figure for a title: a count as a whole number, else two decimals."""
    return str(int(value)) if float(value).is_integer() else f"{value:.2f}"


class _Traced:
    """A controller that notes its robot's pose when it is asked for an action, and the
    reward it is paid; otherwise the controller it wraps."""

    def __init__(self, controller: Controller, task: Task, robot: int) -> None:
        self.controller, self.task, self.robot = controller, task, robot
        self.poses: list[tuple[float, float, float]] = []
        self.rewards: list[float] = []
        self.things: list[dict[str, tuple[float, float, float]]] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(self.controller, name)

    def step(self, view: View) -> int:
        self.poses.append(tuple(self.task.pose(self.robot)))
        if self.robot == 0:
            self.things.append(dict(self.task.things()))
        return self.controller.step(view)

    def reward(self, r: float, terminal: bool) -> None:
        self.rewards.append(float(r))
        self.controller.reward(r, terminal)


def picture(spec: RunSpec, policy: PolicySource | str, out: str | Path, seed: int = 2024) -> tuple[Path, str]:
    """Draw one greedy episode of ``policy`` (as ``evaluate``'s first at ``seed``) into ``out``
    (a .png); returns the file and the picture's title."""
    out = Path(out)
    if out.suffix.lower() != ".png":
        raise ConfigError(f"--out {out}: a picture is a PNG file; give a name ending in .png")
    if seed < 0:
        raise ConfigError(f"--seed {seed}: use an integer >= 0")
    source = read_policy(policy)
    task_rng, policy_rng = np.random.default_rng(seed).spawn(2)
    task = load_task(spec.task)(task_rng, **spec.task_options)
    try:
        if not hasattr(task, "pose"):
            raise ConfigError(f"task {spec.task!r} gives no poses (Task.pose): there is nothing to draw")
        controllers = [_Traced(c, task, i) for i, c in enumerate(source.controllers(task, policy_rng))]
        with Driver(task, controllers) as driver:
            driver.run_problem(explore=False)
        layout = task.layout()
        colours = layout.get("robot_colours") or [ROBOT_COLOURS[i % len(ROBOT_COLOURS)] for i in range(task.n_robots)]
        traces = [Trace(robot.name, tuple(colours[i]), np.array([*c.poses, tuple(task.pose(i))], dtype=float),
                        np.array(c.rewards, dtype=float), {"steps": float(len(c.rewards)), **task.problem_metrics(i)})
                  for i, (robot, c) in enumerate(zip(task.robots, controllers))]
        seen = controllers[0].things
        names = list(seen[0]) if seen else []
        things = {name: (tuple((layout.get("things") or {}).get(name, (60, 60, 60))),
                         np.array([step[name][:2] for step in seen], dtype=float)) for name in names}
        rewarded = getattr(task, "rewarded_steps", None)
        main = [m for m in task.summary_metrics if m in traces[0].figures][:2]
    finally:
        task.close()
    figures = ", ".join(f"{m.replace('_', ' ')} {_number(traces[0].figures[m])}" for m in main)
    title = f"{spec.task}: {source.label}, one episode (seed {seed}){'; ' + traces[0].name if len(traces) > 1 else ''}" \
            f"{': ' + figures if figures else ''}"
    out.parent.mkdir(parents=True, exist_ok=True)
    return draw(out, layout, traces, things, title, rewarded), title
