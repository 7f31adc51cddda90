"""Scripted wall-following teachers: one that sees only the IR ranges, one that sees the world."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ics_lab.errors import ConfigError
from ics_lab.options import OptionSpec
from ics_lab.sim.world import BODY_RADIUS
from ics_lab.teacher import Teacher, View

if TYPE_CHECKING:
    from ics_lab.task import Task

FORWARD, VEER_LEFT, VEER_RIGHT, SPIN_LEFT, SPIN_RIGHT = range(5)
# IR order: left, left45, front_left, front_right, right45, right, rear_right, rear_left


def _mirror(action: int) -> int:
    mirrored = {VEER_LEFT: VEER_RIGHT, VEER_RIGHT: VEER_LEFT, SPIN_LEFT: SPIN_RIGHT, SPIN_RIGHT: SPIN_LEFT}
    return mirrored.get(action, action)


class _WallTeacher(Teacher):
    def __init__(self, task: Task, rng: np.random.Generator, robot: int = 0, **params: Any) -> None:
        super().__init__(task, rng, robot, **params)
        if getattr(task, "name", None) != "wall_follow":
            raise ConfigError(f"teacher {self.name!r} teaches the wall_follow task, not {task.name!r}")
        self.low, self.high = task.band
        self.mirror = task.side == "left"


class WallFollower(_WallTeacher):
    """Teaching based on sensor information: rules on the IR ranges only (for the right side;
    mirrored for the left), at the IR encoder's default levels (0.02, 0.04, 0.06, 0.09 m), so
    that the learner's condition bits can express every rule.

    ``law=heading`` (the default) holds the 45-degree sensor between its 0.06 and 0.09 levels:
    that sensor reads shorter as the robot turns towards the wall, so the law holds the heading
    along the wall as well as the distance. ``law=reactive`` (the default until the robot study
    chose the heading law) steers by the side sensor alone: it veers towards the wall when the
    side sensor reads 0.06 or more and away below 0.02. Turned towards the wall, that sensor's
    ray meets it at a slant and reads longer, so the robot veers on until the front sensors
    call for a spin: it swings about +-30 degrees around the wall's direction
    (docs/wall-following.md, the teachers)."""

    name = "wall_follower"
    summary = "sees the IR ranges only; a reactive wall follower (teaching based on sensor information)"
    sees = "sensors"
    params = {"law": OptionSpec(str, "heading", "heading: hold the 45-degree sensor at 0.06-0.09 m, which keeps "
                                "the heading along the wall; reactive: steer by the side sensor (0.02-0.06 m), "
                                "the old law, which swings about the wall's direction",
                                choices=("heading", "reactive"))}

    def advise(self, view: View) -> int | None:
        ir = view.observation["ir"]
        if self.mirror:  # swap left and right sensors
            ir = ir[[5, 4, 3, 2, 1, 0, 7, 6]]
        front_l, front_r, right45, right = ir[2:6]
        if self.law == "heading":
            if min(front_l, front_r) < 0.04:
                action = SPIN_LEFT  # a wall ahead: turn away
            elif right45 < 0.06 or right < 0.02:
                action = VEER_LEFT  # turned towards the wall, or too near it
            elif right45 >= 0.09:
                action = VEER_RIGHT  # turned away, drifting off, or an outer corner
            else:
                action = FORWARD
        elif min(front_l, front_r) < 0.04 or right45 < 0.02:
            action = SPIN_LEFT  # a wall ahead, or the side wall closing in: turn away
        elif right < 0.02:
            action = VEER_LEFT
        elif right >= 0.06:
            action = VEER_RIGHT  # drifting off, or an outer corner: curve towards the wall
        else:
            action = FORWARD
        return _mirror(action) if self.mirror else action


class Overseer(_WallTeacher):
    """Teaching based on observation: from the true pose and the wall geometry, steer along a
    wall's tangent, correcting towards the middle of the band; spin away from a wall 7 cm ahead.

    ``law=ahead`` (the default) follows the wall nearest a point 3 cm ahead of the robot, which
    at an inner corner is the wall ahead: the robot turns onto it once. ``law=nearest`` (the
    default until the robot study chose the look-ahead) follows the wall nearest the robot. At
    an inner corner that is still the side wall when the spin away from the wall ahead has
    begun, so the two rules take turns (spin left, spin right, about a hundred times an
    episode) until the wheels' noise breaks the tie (docs/wall-following.md, the teachers)."""

    name = "overseer"
    summary = "sees the world (pose and walls); steers along the nearest wall (teaching based on observation)"
    sees = "world"
    params = {"law": OptionSpec(str, "ahead", "the wall to follow: nearest a point 3 cm ahead of the robot (turns "
                                "once at an inner corner), or nearest the robot (the old law, which swings between "
                                "the spins at an inner corner)", choices=("ahead", "nearest"))}
    AHEAD = 0.03  # m: law=ahead's look-ahead (chosen on evaluation seed 9301 among 0.03-0.15)

    def advise(self, view: View) -> int | None:
        sim = view.world.sim
        x, y, yaw = sim.pose(view.robot)
        sign = 1.0 if self.mirror else -1.0  # the wall lies on this side (+: left)
        ahead = [(w.distance(x + 0.07 * math.cos(yaw), y + 0.07 * math.sin(yaw))) for w in sim.walls]
        if min(ahead) < 0.02:
            return _mirror(SPIN_LEFT) if self.mirror else SPIN_LEFT
        if self.law == "ahead":
            px, py = x + self.AHEAD * math.cos(yaw), y + self.AHEAD * math.sin(yaw)
            wall = min(sim.walls, key=lambda w: w.distance(px, py))
        else:
            wall = min(sim.walls, key=lambda w: w.distance(x, y))
        gap = wall.distance(x, y) - BODY_RADIUS
        if wall.radius:
            nx, ny = x - wall.x0, y - wall.y0
        else:
            dx, dy = wall.x1 - wall.x0, wall.y1 - wall.y0
            t = max(0.0, min(1.0, ((x - wall.x0) * dx + (y - wall.y0) * dy) / (dx * dx + dy * dy)))
            nx, ny = x - (wall.x0 + t * dx), y - (wall.y0 + t * dy)
        away = math.atan2(ny, nx)  # direction from the wall to the robot
        heading = away + sign * math.pi / 2  # along the wall, keeping it on the chosen side
        target = 0.5 * (self.low + self.high) + 0.001
        heading += sign * max(-0.6, min(0.6, 12.0 * (gap - target)))  # towards the wall when too far
        error = math.atan2(math.sin(heading - yaw), math.cos(heading - yaw))
        if error > 0.6:
            return SPIN_LEFT
        if error < -0.6:
            return SPIN_RIGHT
        if error > 0.15:
            return VEER_LEFT
        if error < -0.15:
            return VEER_RIGHT
        return FORWARD
