"""Scripted soccer teachers: a striker, a goalkeeper and a supporter. Each returns an action
of the soccer task's set.

The striker sees what its robot senses by default (``sees=sensors``: its bits, the
teaching based on sensor information of the seed), or the pitch (``sees=world``: the
robots' poses and the ball, teaching based on observation). The goalkeeper and the
supporter see the pitch: the own goal they keep to is behind them, out of the camera's
view. The moves are the soccer task's (tasks/_soccer_moves.py: functions of the poses or of
the bits), which its scripted side plays too."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ics_lab.errors import ConfigError
from ics_lab.options import OptionSpec
from ics_lab.tasks._soccer_moves import goalkeeper_action, sensed_striker_action, striker_action, supporter_action
from ics_lab.teacher import Teacher, View

if TYPE_CHECKING:
    from ics_lab.task import Task


class _SoccerTeacher(Teacher):
    sees = "world"

    def __init__(self, task: Task, rng: np.random.Generator, robot: int = 0, **params: Any) -> None:
        super().__init__(task, rng, robot, **params)
        if getattr(task, "name", None) != "soccer":
            raise ConfigError(f"teacher {self.name!r} teaches the soccer task, not {task.name!r}")

    def _state(self, view: View):
        game = view.world
        return game, game.sim.pose(view.robot), game.ball()


class Striker(_SoccerTeacher):
    """Seeing its robot's bits (``sees=sensors``, the default): go for the ball and push it,
    steering to the opponents' goal when it is in view (``sensed_striker_action``). Seeing
    the pitch (``sees=world``): get behind the ball relative to the opponents' goal, then
    push it towards the goal (``striker_action``)."""

    name = "striker"
    summary = ("sees its robot's bits (sees=sensors) or the pitch (sees=world); goes for the ball and pushes it "
               "towards the opponents' goal")
    sees = "sensors"
    params = {"sees": OptionSpec(str, "sensors", "what the striker sees: sensors (its robot's bits) or world "
                                 "(the pitch)", choices=("sensors", "world"))}

    def __init__(self, task: Task, rng: np.random.Generator, robot: int = 0, **params: Any) -> None:
        super().__init__(task, rng, robot, **params)
        self._names = task.robots[robot].bit_names

    def advise(self, view: View) -> int | None:
        if self.sees == "sensors":
            return sensed_striker_action(dict(zip(self._names, view.bits.tolist())))
        game, pose, ball = self._state(view)
        return striker_action(pose, ball, game.opp_goal(view.robot))


class Goalkeeper(_SoccerTeacher):
    """Stay between the ball and the own goal, near the goal mouth."""

    name = "goalkeeper"
    summary = "sees the pitch; keeps between the ball and its own goal, near the goal mouth"

    def advise(self, view: View) -> int | None:
        game, pose, ball = self._state(view)
        return goalkeeper_action(pose, ball, game.own_goal(view.robot))


class Supporter(_SoccerTeacher):
    """Keep 0.3 m behind the ball, in line with the opponents' goal, and out of the way of a
    team-mate nearer the ball (``supporter_action``)."""

    name = "supporter"
    summary = "sees the pitch; keeps a distance behind the ball in line with the opponents' goal, clear of the striker"

    def advise(self, view: View) -> int | None:
        game, pose, ball = self._state(view)
        return supporter_action(pose, ball, game.opp_goal(view.robot), game.mate_poses(view.robot))
