"""The soccer moves, as functions of what a player sees: the scripted side of the soccer task
plays them (``striker_action``, ``goalkeeper_action``, ``supporter_action``), and the soccer teachers teach them
(teachers/soccer.py). They live with the task, below both, so that the task imports no
teacher. Actions are the soccer task's set (tasks/soccer.py)."""

from __future__ import annotations

import math

FORWARD, VEER_LEFT, VEER_RIGHT, SPIN_LEFT, SPIN_RIGHT, BACK = range(6)
BEHIND = 0.09  # m: the striker's spot behind the ball, on the line from the goal through the ball
IN_LINE = 0.35  # rad: the striker pushes when the ball lies this straight ahead, between it and the goal
KEEPER_LINE = 0.1  # m: the goalkeeper's distance out from its goal line
SUPPORT = 0.3  # m: the supporter's distance behind the ball, in line with the opponents' goal


def _angle_to(pose: tuple[float, float, float], x: float, y: float) -> float:
    error = math.atan2(y - pose[1], x - pose[0]) - pose[2]
    return math.atan2(math.sin(error), math.cos(error))


def _steer(error: float) -> int:
    """Turn a heading error (rad, + to the left) away, driving on when it is small."""
    if error > 0.7:
        return SPIN_LEFT
    if error < -0.7:
        return SPIN_RIGHT
    if error > 0.2:
        return VEER_LEFT
    if error < -0.2:
        return VEER_RIGHT
    return FORWARD


def towards(pose: tuple[float, float, float], x: float, y: float, face: tuple[float, float]) -> int:
    """Drive to (x, y); once there (within 3 cm), turn to face ``face``. A target well behind
    the robot is reached backing up when it is near (within 15 cm)."""
    distance = math.hypot(x - pose[0], y - pose[1])
    if distance < 0.03:
        error = _angle_to(pose, *face)
        return FORWARD if abs(error) < 0.3 else _steer(error)
    error = _angle_to(pose, x, y)
    if abs(error) > 2.5 and distance < 0.15:
        return BACK
    return _steer(error)


def striker_action(pose: tuple[float, float, float], ball: tuple[float, float], goal: tuple[float, float]) -> int:
    """Get behind the ball (on the line from ``goal`` through it), then push it towards the goal."""
    to_goal = math.hypot(goal[0] - ball[0], goal[1] - ball[1]) or 1.0
    ux, uy = (goal[0] - ball[0]) / to_goal, (goal[1] - ball[1]) / to_goal  # the way the ball should go
    behind = (pose[0] - ball[0]) * ux + (pose[1] - ball[1]) * uy  # < 0: the robot is behind the ball
    across = -(pose[0] - ball[0]) * uy + (pose[1] - ball[1]) * ux
    if behind < -0.02 and abs(across) < 0.04 and abs(_angle_to(pose, *ball)) < IN_LINE:
        return _steer(_angle_to(pose, ball[0] + 0.1 * ux, ball[1] + 0.1 * uy))  # in line: push it on
    spot = (ball[0] - BEHIND * ux, ball[1] - BEHIND * uy)
    if behind > -0.05 and abs(across) < 0.1:  # in front of the ball or beside it: go round it, not through it
        side = 1.0 if across >= 0 else -1.0
        spot = (ball[0] - 0.5 * BEHIND * ux - side * 1.2 * BEHIND * uy,
                ball[1] - 0.5 * BEHIND * uy + side * 1.2 * BEHIND * ux)
    return towards(pose, *spot, face=ball)


def sensed_striker_action(bits: dict[str, int]) -> int:
    """The striker's move from the robot's own bits (the soccer task's names): with the ball in
    the mouth, push it on, steering to the opponents' goal where the camera sees it; else turn
    to the ball where the camera sees it (on the spot when it is near) and drive at it, and
    turn on the spot to look for it. With the ``touch`` bits it turns on the spot to a ball
    that touches its side; with ``ball.was_left`` it looks for a lost ball on the side it was
    last sensed (to the right when it was not on the left), else always to the left."""
    if bits["ball.held"]:
        if bits["opp_goal.seen"] and not bits["opp_goal.centre"]:
            return VEER_LEFT if bits["opp_goal.left"] else VEER_RIGHT
        return FORWARD
    if not bits["ball.seen"]:
        if bits.get("ball.touch_left"):
            return SPIN_LEFT
        if bits.get("ball.touch_right"):
            return SPIN_RIGHT
        if "ball.was_left" in bits:
            return SPIN_LEFT if bits["ball.was_left"] else SPIN_RIGHT
        return SPIN_LEFT
    if bits["ball.left"]:
        return SPIN_LEFT if bits["ball.near"] else VEER_LEFT
    if bits["ball.right"]:
        return SPIN_RIGHT if bits["ball.near"] else VEER_RIGHT
    return FORWARD


def goalkeeper_action(pose: tuple[float, float, float], ball: tuple[float, float], home: tuple[float, float]) -> int:
    """Stay on the line from the own goal (``home``, the middle of its goal line) to the ball,
    ``KEEPER_LINE`` out from the goal line and within the mouth, facing the ball."""
    dx, dy = ball[0] - home[0], ball[1] - home[1]
    norm = math.hypot(dx, dy) or 1.0
    x, y = home[0] + KEEPER_LINE * dx / norm, home[1] + KEEPER_LINE * dy / norm
    return towards(pose, x, max(-0.18, min(0.18, y)), face=ball)


def supporter_action(pose: tuple[float, float, float], ball: tuple[float, float], goal: tuple[float, float],
                     mates: list[tuple[float, float, float]]) -> int:
    """Keep ``SUPPORT`` behind the ball on the line from the opponents' goal (``goal``) through
    it, facing the ball; where a team-mate (``mates``: their poses) stands near that spot,
    stand 0.2 m off to its side instead of crowding it. The spot is kept on the pitch."""
    to_goal = math.hypot(goal[0] - ball[0], goal[1] - ball[1]) or 1.0
    ux, uy = (goal[0] - ball[0]) / to_goal, (goal[1] - ball[1]) / to_goal
    x, y = ball[0] - SUPPORT * ux, ball[1] - SUPPORT * uy
    for mx, my, _ in mates:
        if math.hypot(mx - x, my - y) < 0.15:
            side = 1.0 if y <= my else -1.0
            y = my - side * 0.2
    return towards(pose, max(-0.7, min(0.7, x)), max(-0.6, min(0.6, y)), face=ball)
