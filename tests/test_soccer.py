"""The soccer task (tasks/soccer.py), its camera bits (ics_lab/sensing/soccer_vision.py) and
its teachers (teachers/soccer.py): what a robot's camera sees in placed scenes, goals counted
once and paid by the reward setting, kick-offs after a goal and after a stuck ball, seeded
determinism, every team size and kind of opponent, and the teachers' advice in constructed
situations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ics_lab.errors import ConfigError
from ics_lab.runs.run import RunSpec, run
from ics_lab.plugins import load_task, parse_teacher
from ics_lab.sensing.soccer_vision import TEAM_RGBA
from ics_lab.teacher import View

Soccer = load_task("soccer")
FORWARD, VEER_LEFT, VEER_RIGHT, SPIN_LEFT, SPIN_RIGHT, BACK = range(6)
GOAL_LINE = 0.75  # m: the goal lines' x (pitch.xml)
# behind blue0 at the centre facing +x, out of its view: where robots that should not be seen stand
AWAY = [(-0.5, 0.5, 0.0), (-0.5, -0.5, 0.0), (-0.3, 0.55, 0.0)]


def four(seed: int = 0, **options) -> Soccer:
    """2 vs 2 of learners: 0 blue_striker, 1 blue_goalkeeper, 2 yellow_striker, 3 yellow_goalkeeper."""
    return Soccer(np.random.default_rng(seed), team_size=2, opponents="learners", **options)


def encoded(task: Soccer, robot: int) -> np.ndarray:
    """The robot's bits of the scene as it stands (its encoder's memory carried on)."""
    sim = task.sim
    return task.encoders[robot].encode(sim.ir(robot), sim.render(robot), sim.mouth(robot),
                                       sim.side_mouths(robot) if task.touch else None)


def seen_by(task: Soccer, robot: int, poses: list, ball: tuple[float, float]) -> dict[str, int]:
    task.reset()
    task.sim.reset(poses)
    task.sim.place_ball(*ball)
    return dict(zip(task.robots[robot].bit_names, encoded(task, robot).tolist()))


def test_bits_are_named_per_object_and_the_teams_wear_colours_apart_from_the_ball_and_goals():
    task = four()
    names = task.robots[0].bit_names
    assert names[:6] == ("ir_left<0.03", "ir_left45<0.03", "ir_front_left<0.03", "ir_front_right<0.03",
                         "ir_right45<0.03", "ir_right<0.03")
    assert names[6:10] == ("ball.held", "ball.touch_left", "ball.touch_right", "ball.was_left")
    assert names[10:] == tuple(f"{o}.{b}" for o in ("ball", "own_goal", "opp_goal", "mate", "opp")
                               for b in ("seen", "left", "centre", "right", "near"))
    one = Soccer(np.random.default_rng(0), opponents="none", encoder="camera", touch=False, ball_memory=False)
    assert one.robots[0].bit_names == ("ball.held",) + tuple(f"{o}.{b}" for o in ("ball", "own_goal", "opp_goal")
                                                             for b in ("seen", "left", "centre", "right", "near"))
    for i, (side, _) in enumerate(task.players):
        assert task.sim.model.geom(f"robot{i}/shell").rgba == pytest.approx(TEAM_RGBA[side])
    assert [(r.name, r.team, r.role) for r in task.robots] == [
        ("blue_striker", "blue", "striker"), ("blue_goalkeeper", "blue", "goalkeeper"),
        ("yellow_striker", "yellow", "striker"), ("yellow_goalkeeper", "yellow", "goalkeeper")]
    task.close()
    one.close()


def test_the_ball_straight_ahead_and_near_and_the_goals_ahead_and_behind():
    task = four()
    bits = seen_by(task, 0, [(0.0, 0.0, 0.0)] + AWAY, (0.12, 0.0))
    assert (bits["ball.seen"], bits["ball.left"], bits["ball.centre"], bits["ball.right"], bits["ball.near"]) == \
        (1, 0, 1, 0, 1)
    assert bits["opp_goal.seen"] == 1 and bits["opp_goal.near"] == 0  # the yellow goal 0.75 m ahead
    assert bits["own_goal.seen"] == 0  # the blue goal behind
    assert bits["mate.seen"] == 0 and bits["opp.seen"] == 0
    # the yellow striker at the same spot facing -x: its opponents' goal is the blue one
    bits = seen_by(task, 2, [AWAY[0], AWAY[1], (0.0, 0.0, math.pi), (0.5, 0.5, math.pi)], (-0.12, 0.0))
    assert bits["ball.centre"] == 1 and bits["ball.near"] == 1
    assert bits["opp_goal.seen"] == 1 and bits["own_goal.seen"] == 0
    task.close()


def test_a_far_ball_to_the_left_and_a_goal_near():
    task = four()
    bits = seen_by(task, 0, [(-0.6, 0.0, 0.0)] + [(-0.65, 0.5, 0.0), (-0.65, -0.5, 0.0), (-0.7, 0.3, 0.0)],
                   (0.2, 0.35))
    assert (bits["ball.seen"], bits["ball.left"], bits["ball.centre"], bits["ball.right"], bits["ball.near"]) == \
        (1, 1, 0, 0, 0)
    bits = seen_by(task, 0, [(0.2, -0.1, 0.4)] + AWAY, (0.2, 0.5))  # the ball far off to the left
    assert bits["ball.seen"] == 0
    bits = seen_by(task, 0, [(0.45, 0.0, 0.0)] + AWAY, (-0.4, 0.0))  # 0.3 m before the yellow goal, facing it
    assert bits["opp_goal.seen"] == 1 and bits["opp_goal.near"] == 1 and bits["opp_goal.centre"] == 1
    assert bits["ball.seen"] == 0
    task.close()


def test_a_ball_at_the_front_is_held_which_no_camera_or_ir_bit_sees():
    """The body hides a touching ball from the camera and the IR ring looks over it: only the
    mouth sensor tells; a robot or a wall ahead trips the upper front sensors too, and is not
    a ball."""
    task = four()
    reach = 0.035 + task.sim.ball_radius
    for gap, held in ((0.002, 1), (0.008, 1), (0.02, 0), (0.1, 0)):
        bits = seen_by(task, 0, [(0.0, 0.0, 0.0)] + AWAY, (reach + gap, 0.0))
        assert bits["ball.held"] == held, gap
        if gap < 0.01:
            assert bits["ball.seen"] == 0  # in the body's shadow
            assert not any(bits[n] for n in task.robots[0].bit_names[:6])
    bits = seen_by(task, 0, [(0.0, 0.0, 0.0), AWAY[0], (0.075, 0.0, math.pi), AWAY[1]], (0.3, 0.6))  # a robot
    assert bits["ball.held"] == 0 and bits["ir_front_left<0.03"] == 1
    bits = seen_by(task, 0, [(0.0, 0.6, math.pi / 2)] + AWAY, (0.3, 0.0))  # the side wall 1 cm ahead
    assert bits["ball.held"] == 0 and task.sim.mouth(0) < 0.02
    task.close()


def test_a_ball_touching_the_side_is_sensed_by_the_touch_bits_which_nothing_else_senses():
    """With ``touch``, the low side sensors tell a ball touching the body off its axis (the
    camera does not see it there, nor does the mouth); a wall there trips the IR sensor above
    too, and is not a ball. Between them, the mouth and the camera, a ball within 2 cm of the
    body is sensed from -50 to +50 degrees."""
    task = Soccer(np.random.default_rng(0), opponents="none", touch=True)
    reach = 0.035 + task.sim.ball_radius
    names = task.robots[0].bit_names
    assert names[6:9] == ("ball.held", "ball.touch_left", "ball.touch_right")

    def sensed(degrees: float, gap: float) -> dict[str, int]:
        task.reset()
        task.sim.reset([(0.0, 0.0, 0.0)])
        a = math.radians(degrees)
        task.sim.place_ball((reach + gap) * math.cos(a), (reach + gap) * math.sin(a))
        bits = encoded(task, 0)
        return dict(zip(names, bits.tolist()))

    for degrees in (40, -40):
        plain = seen_by(Soccer(np.random.default_rng(0), opponents="none", touch=False), 0, [(0.0, 0.0, 0.0)],
                        (reach * math.cos(math.radians(degrees)), reach * math.sin(math.radians(degrees))))
        assert not plain["ball.seen"] and not plain["ball.held"]  # the blind spot of before
        bits = sensed(degrees, 0.0)
        assert (bits["ball.touch_left"], bits["ball.touch_right"]) == ((1, 0) if degrees > 0 else (0, 1))
        assert bits["ball.seen"] == 0 and bits["ball.held"] == 0
    for degrees in range(-50, 51, 10):
        for gap in (0.0, 0.005, 0.01, 0.02):
            bits = sensed(degrees, gap)
            assert bits["ball.seen"] or bits["ball.held"] or bits["ball.touch_left"] or bits["ball.touch_right"], \
                (degrees, gap)
    assert not any(sensed(90, 0.0)[n] for n in ("ball.touch_left", "ball.touch_right"))
    task.reset()
    task.sim.reset([(0.0, 0.6, math.pi / 4)])  # the north wall at 45 degrees to the left, close
    task.sim.place_ball(0.3, 0.0)
    bits = dict(zip(names, encoded(task, 0).tolist()))
    assert task.sim.side_mouths(0)[0] < 0.03 and bits["ball.touch_left"] == 0
    task.close()
    pair = four()  # a team-mate touching the body at any angle on the left is not a ball either
    pair.reset()
    for degrees in range(0, 91, 10):
        a = math.radians(degrees)
        pair.sim.reset([(0.0, 0.0, 0.0), (0.0705 * math.cos(a), 0.0705 * math.sin(a), 0.0)] + AWAY[:2])
        pair.sim.place_ball(0.5, 0.5)
        bits = dict(zip(pair.robots[0].bit_names, encoded(pair, 0).tolist()))
        assert bits["ball.touch_left"] == 0 and bits["ball.held"] == 0, degrees
    pair.close()


def test_unsensed_counts_the_steps_after_which_no_bit_senses_the_ball():
    task = Soccer(np.random.default_rng(0), opponents="none", noise=0.0)
    task.reset()
    task.sim.reset([(0.0, 0.0, math.pi)])  # facing away from the ball
    task.sim.place_ball(0.3, 0.0)
    task.step((SPIN_LEFT,))
    assert task.problem_metrics(0)["unsensed"] == 1.0
    task.sim.reset([(0.0, 0.0, 0.0)])  # facing it
    task.sim.place_ball(0.3, 0.0)
    task.step((BACK,))
    assert task.problem_metrics(0)["unsensed"] == 0.5
    task.close()


def test_the_memory_bit_keeps_the_side_where_the_ball_was_last_sensed_until_a_kick_off():
    task = Soccer(np.random.default_rng(0), opponents="none", ball_memory=True, touch=True)
    names = task.robots[0].bit_names
    assert names[6:10] == ("ball.held", "ball.touch_left", "ball.touch_right", "ball.was_left")
    task.reset()

    def look(ball: tuple[float, float]) -> dict[str, int]:
        task.sim.reset([(0.0, 0.0, 0.0)])
        task.sim.place_ball(*ball)
        bits = encoded(task, 0)
        return dict(zip(names, bits.tolist()))

    assert look((0.4, 0.0))["ball.was_left"] == 0
    assert look((0.4, 0.15))["ball.left"] == 1  # seen on the left
    gone = look((-0.4, 0.0))  # then behind the robot: out of sight
    assert gone["ball.seen"] == 0 and gone["ball.was_left"] == 1
    assert look((-0.3, 0.3))["ball.was_left"] == 1
    assert look((0.4, -0.15))["ball.right"] == 1 and look((-0.4, 0.0))["ball.was_left"] == 0  # seen right: 0
    look((0.4, 0.15))
    task.kickoff()
    assert look((-0.4, 0.0))["ball.was_left"] == 0  # a kick-off forgets it
    task.close()


def test_the_sensing_striker_turns_to_a_touching_ball_and_looks_for_a_lost_one_where_it_went():
    from ics_lab.tasks._soccer_moves import sensed_striker_action

    task = Soccer(np.random.default_rng(0), opponents="none", ball_memory=True, touch=True)
    unseen = dict.fromkeys(task.robots[0].bit_names, 0)
    assert sensed_striker_action(unseen) == SPIN_RIGHT  # nothing remembered on the left
    assert sensed_striker_action({**unseen, "ball.was_left": 1}) == SPIN_LEFT
    assert sensed_striker_action({**unseen, "ball.touch_right": 1, "ball.was_left": 1}) == SPIN_RIGHT
    assert sensed_striker_action({**unseen, "ball.touch_left": 1}) == SPIN_LEFT
    old = dict.fromkeys(Soccer(np.random.default_rng(0), opponents="none", touch=False,
                               ball_memory=False).robots[0].bit_names, 0)
    assert sensed_striker_action(old) == SPIN_LEFT  # without the new bits, as before
    task.close()


def test_credit_leaves_the_opponents_dribbling_out_of_a_cooperative_sides_shaping():
    """The ball moved towards the blue goal by a yellow robot: without credit the blue side is
    charged for it (PROGRESS per metre), with credit only its own approach to the ball counts."""
    paid = {}
    for credit in (False, True):
        task = Soccer(np.random.default_rng(0), noise=0.0, credit=credit)
        task.reset()
        task.sim.reset([(-0.6, 0.5, math.pi), (0.058, 0.0, math.pi)])  # yellow touching the ball, facing blue's goal
        task.sim.place_ball(0.0, 0.0)
        task.last_toucher = 1
        ball, gaps = task.ball(), task._ball_gaps()
        reward = float(task.step((SPIN_LEFT,)).reward[0])
        gx = -GOAL_LINE
        came = math.hypot(ball[0] - gx, ball[1]) - math.hypot(task.ball()[0] - gx, task.ball()[1])
        assert task.last_toucher == 1 and came > 0.005  # pushed towards blue's own goal
        approach = 200.0 * (gaps[0] - task._ball_gaps()[0])
        paid[credit] = reward - approach
        task.close()
    assert paid[True] == pytest.approx(0.0, abs=1e-9) and paid[False] < -2.0


def test_3v3_has_a_striker_a_supporter_and_a_goalkeeper_and_the_scripted_supporter_keeps_behind_the_ball():
    task = Soccer(np.random.default_rng(0), team_size=3, episode_steps=40)
    assert [r.name for r in task.robots] == ["blue_striker", "blue_supporter", "blue_goalkeeper"]
    assert [task.role(i) for i in range(3, 6)] == ["striker", "supporter", "goalkeeper"]
    assert "mate.seen" in task.robots[0].bit_names
    task.reset()
    for _ in range(40):
        task.step((SPIN_LEFT,) * 3)
    x, _, _ = task.sim.pose(4)  # yellow's supporter attacks -x: it keeps on the +x side of the ball
    assert x > task.ball()[0] + 0.1
    task.close()


def test_a_team_mate_and_an_opponent_are_told_apart():
    task = four()
    mate_ahead = [(0.0, 0.0, 0.0), (0.25, 0.0, math.pi), (-0.5, 0.5, 0.0), (-0.5, -0.5, 0.0)]
    bits = seen_by(task, 0, mate_ahead, (0.3, 0.6))
    assert bits["mate.seen"] == 1 and bits["mate.centre"] == 1 and bits["opp.seen"] == 0
    opp_right = [(0.0, 0.0, 0.0), (-0.5, 0.5, 0.0), (0.3, -0.15, math.pi), (-0.5, -0.5, 0.0)]
    bits = seen_by(task, 0, opp_right, (0.3, 0.6))
    assert bits["opp.seen"] == 1 and bits["opp.right"] == 1 and bits["mate.seen"] == 0
    near = [(0.0, 0.0, 0.0), (-0.5, 0.5, 0.0), (0.13, 0.0, math.pi), (-0.5, -0.5, 0.0)]
    bits = seen_by(task, 0, near, (0.3, 0.6))
    assert bits["opp.seen"] == 1 and bits["opp.near"] == 1
    # and from the other side: the blue robot is the yellow striker's opponent
    bits = seen_by(task, 2, [(0.25, 0.0, math.pi), (-0.5, 0.5, 0.0), (0.0, 0.0, 0.0), (0.5, -0.5, math.pi)],
                   (0.3, 0.6))
    assert bits["opp.seen"] == 1 and bits["mate.seen"] == 0
    task.close()


def _push_into(task: Soccer, robot: int, goal_x: float, more: int = 5) -> tuple[list[np.ndarray], int]:
    """Put ``robot`` just behind the ball facing the goal at ``goal_x`` (others far away) and
    drive it forward until the ball is in, then ``more`` steps; each step's rewards, and the
    index of the goal's step."""
    sign = 1.0 if goal_x > 0 else -1.0
    n = len(task.players)
    poses = [(0.0, 0.5 - 0.3 * k, 0.0) for k in range(n)]
    poses[robot] = (goal_x - sign * 0.15, 0.0, 0.0 if sign > 0 else math.pi)
    task.reset()
    task.sim.reset(poses)
    task.sim.place_ball(goal_x - sign * 0.15 + sign * (0.035 + 0.0213 + 0.002), 0.0)
    rewards, goal_step = [], None
    for k in range(40):
        actions = [SPIN_LEFT] * task.n_robots
        actions[robot] = FORWARD
        ts = task.step(tuple(actions))
        rewards.append(ts.reward.copy())
        if goal_step is None and sum(task.score.values()):
            goal_step = k
        if goal_step is not None and k >= goal_step + more:
            break
    assert goal_step is not None, "the ball did not go in"
    return rewards, goal_step


@pytest.mark.parametrize("reward", ["cooperative", "competitive"])
def test_a_goal_is_counted_once_and_paid_by_the_reward_setting(reward):
    task = Soccer(np.random.default_rng(0), opponents="learners", reward=reward, shaping=False, noise=0.0)
    rewards, at = _push_into(task, 0, GOAL_LINE)  # blue scores in the yellow goal
    assert task.score == {"blue": 1, "yellow": 0}
    expected = [1000.0, -1000.0] if reward == "cooperative" else [1000.0, 0.0]
    assert rewards[at].tolist() == expected
    assert all(r.tolist() == [0.0, 0.0] for k, r in enumerate(rewards) if k != at)  # once, not at every step after
    blue, yellow = task.problem_metrics(0), task.problem_metrics(1)
    assert (blue["goals_for"], blue["goals_against"], blue["goal_difference"]) == (1.0, 0.0, 1.0)
    assert (yellow["goals_for"], yellow["goals_against"], yellow["goal_difference"]) == (0.0, 1.0, -1.0)
    assert blue["touches"] >= 1.0 and yellow["touches"] == 0.0
    # an own goal: blue pushes the ball into its own (blue) goal
    rewards, at = _push_into(task, 0, -GOAL_LINE)
    assert task.score == {"blue": 0, "yellow": 1}
    expected = [-1000.0, 1000.0] if reward == "cooperative" else [-1000.0, 0.0]
    assert rewards[at].tolist() == expected
    task.close()


def test_a_goal_in_a_2v2_pays_the_whole_side_or_the_scorer():
    for reward, expected in (("cooperative", [1000.0, 1000.0, -1000.0, -1000.0]),
                             ("competitive", [0.0, 1000.0, 0.0, 0.0])):
        task = four(reward=reward, shaping=False, noise=0.0)
        rewards, at = _push_into(task, 1, GOAL_LINE)  # the blue goalkeeper scores
        assert rewards[at].tolist() == expected, reward
        assert [task.problem_metrics(i)["goals_for"] for i in range(4)] == [1.0, 1.0, 0.0, 0.0]
        task.close()


def _at_start_poses(task: Soccer) -> None:
    for i, (side, _) in enumerate(task.players):
        x, y, yaw = task.sim.pose(i)
        assert any(math.hypot(x - sx, y - sy) < 1e-9 and abs(math.remainder(yaw - syaw, 2 * math.pi)) < 1e-9
                   for sx, sy, syaw in task.sim.starts_of(side)), (i, side, (x, y, yaw))
    if task.team_size == 2:  # a goalkeeper kicks off in front of its goal
        for i, (side, role) in enumerate(task.players):
            if role == "goalkeeper":
                assert task.sim.pose(i)[:2] == pytest.approx(task.sim.starts_of(side)[0][:2])
    assert task.ball() == pytest.approx((0.0, 0.0), abs=1e-12)
    assert task.sim.ball_velocity() == (0.0, 0.0)


@pytest.mark.parametrize("control_hz", [5.0, 10.0])
def test_kick_off_after_a_goal_and_after_a_stuck_ball(control_hz):
    task = four(shaping=False, noise=0.0, control_hz=control_hz)
    assert task.control_dt == pytest.approx(1.0 / control_hz)
    _push_into(task, 0, GOAL_LINE, more=0)
    assert task.kickoffs == 1
    _at_start_poses(task)
    task.reset()
    task.sim.reset([(0.3, 0.4, 1.0), (-0.2, -0.4, 2.0), (0.5, -0.4, 0.0), (0.1, 0.3, 0.0)])  # nobody at a start
    task.sim.place_ball(0.2, -0.2)
    task.sim.step([(0.0, 0.0)] * 4)
    assert task.goal_lines and task.kickoffs == 0
    steps = 0
    while task.kickoffs == 0:  # spinning on the spot, away from the ball: it does not move
        task.step((SPIN_LEFT,) * 4)
        steps += 1
        assert steps <= 200, "no kick-off for a stuck ball"
    # the first step finds the ball 0.28 m from the last kick-off's spot; then 10 s of still steps
    assert steps == 1 + round(10.0 * control_hz)
    _at_start_poses(task)
    task.close()


def test_after_a_goal_everyone_is_back_at_a_start_pose_and_the_ball_on_the_spot():
    task = four(shaping=False, noise=0.0)
    task.reset()
    task.sim.reset([(GOAL_LINE - 0.15, 0.0, 0.0), (0.0, 0.2, 0.0), (0.0, -0.2, 0.0), (-0.2, 0.4, 0.0)])
    task.sim.place_ball(GOAL_LINE - 0.15 + 0.058, 0.0)
    while not sum(task.score.values()):
        task.step((FORWARD, SPIN_LEFT, SPIN_LEFT, SPIN_LEFT))
    _at_start_poses(task)
    assert task.last_toucher is None
    task.close()


def _episode(seed: int, options: dict) -> list:
    task = Soccer(np.random.default_rng(seed), **options)
    actions = np.random.default_rng(7)
    out = [task.reset().observation]
    ts = None
    while ts is None or not ts.last():
        ts = task.step(tuple(int(actions.integers(6)) for _ in task.robots))
        out.append((ts.reward.copy(), ts.observation))
    out.append([task.problem_metrics(i) for i in range(task.n_robots)])
    task.close()
    return out


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b)
    return a == b


def _same_column(a, b) -> bool:
    """Equal columns, NaN equal to NaN (a robot's system error is NaN in a problem where no
    error was measured)."""
    a, b = np.asarray(a), np.asarray(b)
    return np.array_equal(a, b, equal_nan=a.dtype.kind == "f")


@pytest.mark.slow  # four soccer episodes and three soccer runs
def test_a_seed_fixes_the_episode_and_the_run_table(tmp_path):
    options = {"team_size": 2, "opponents": "scripted", "episode_steps": 40}
    assert _same(_episode(3, options), _episode(3, options))
    assert not _same(_episode(3, options), _episode(4, options))
    spec = RunSpec("soccer", "striker+goalkeeper", seed=1, problems=1, task_options=options, teachings=5)
    a, b = run(spec, tmp_path / "a").columns, run(spec, tmp_path / "b").columns
    assert a.keys() == b.keys() and all(_same_column(a[k], b[k]) for k in a)
    c = run(RunSpec("soccer", "striker+goalkeeper", seed=2, problems=1, task_options=options, teachings=5),
            tmp_path / "c").columns
    assert any(not np.array_equal(np.asarray(a[k]), np.asarray(c[k])) for k in a if k not in ("seed", "run_id"))


@pytest.mark.parametrize("team_size", [1, 2, 3])
@pytest.mark.parametrize("opponents", ["none", "scripted", "learners"])
def test_every_team_size_and_kind_of_opponent_constructs_and_steps(team_size, opponents):
    task = Soccer(np.random.default_rng(0), team_size=team_size, opponents=opponents, episode_steps=15)
    sides = 2 if opponents != "none" else 1
    assert len(task.players) == team_size * sides and task.sim.n_robots == team_size * sides
    assert task.n_robots == team_size * (2 if opponents == "learners" else 1)
    assert {r.team for r in task.robots} == ({"blue", "yellow"} if opponents == "learners" else {"blue"})
    ts = task.reset()
    steps = 0
    while not ts.last():
        ts = task.step((FORWARD,) * task.n_robots)
        steps += 1
        assert ts.reward.shape == (task.n_robots,)
    assert steps == 15 and ts.discount == 1.0
    for i in range(task.n_robots):
        metrics = task.problem_metrics(i)
        assert set(metrics) == {"goal_difference", "goals_for", "goals_against", "touches", "possession",
                                "ball_distance", "unsensed"}
        assert 0.0 <= metrics["possession"] <= 1.0 and metrics["ball_distance"] > 0.0
        assert 0.0 <= metrics["unsensed"] <= 1.0
    if opponents == "scripted":  # the scripted side moved
        start = task.sim.starts_of("yellow")
        assert all(min(math.hypot(task.sim.pose(i)[0] - x, task.sim.pose(i)[1] - y) for x, y, _ in start) > 0.01
                   for i in range(task.n_robots, len(task.players)))
    task.close()


def test_shaping_pays_the_approach_to_the_ball():
    task = Soccer(np.random.default_rng(0), opponents="none", noise=0.0)
    task.reset()
    task.sim.reset([(-0.4, 0.0, 0.0)])
    before = task._ball_gaps()[0]
    reward = float(task.step((FORWARD,)).reward[0])
    assert reward == pytest.approx(200.0 * (before - task._ball_gaps()[0])) and reward > 0.5
    plain = Soccer(np.random.default_rng(0), opponents="none", noise=0.0, shaping=False)
    plain.reset()
    plain.sim.reset([(-0.4, 0.0, 0.0)])
    assert plain.step((FORWARD,)).reward.tolist() == [0.0]
    task.close()
    plain.close()


def test_bad_options_name_the_option():
    for options, name in (({"team_size": 4}, "team_size"), ({"opponents": "robots"}, "opponents"),
                          ({"reward": "greedy"}, "reward"), ({"episode_steps": 0}, "episode_steps"),
                          ({"opponent_speed": 0.0}, "opponent_speed"), ({"control_hz": 0.5}, "control_hz")):
        with pytest.raises(ConfigError, match=name):
            Soccer(np.random.default_rng(0), **options)


# -- teachers ---------------------------------------------------------------------------------


def _advice(task: Soccer, teacher: str, robot: int) -> int:
    built = parse_teacher(teacher).build(task, np.random.default_rng(0), robot=robot)
    return built.advise(View(robot, np.zeros(1, np.uint8), {}, task.world(robot), 0))


def test_the_striker_seeing_the_pitch_drives_at_the_ball_from_behind_and_goes_round_it_from_in_front():
    task = four()
    task.reset()
    task.sim.reset([(0.0, 0.0, 0.0)] + AWAY)
    task.sim.place_ball(0.15, 0.0)  # between the striker and the yellow goal
    assert _advice(task, "striker:sees=world", 0) == FORWARD
    task.sim.reset([(0.3, 0.0, math.pi)] + AWAY)  # in front of the ball, facing it: do not push it back
    task.sim.place_ball(0.15, 0.0)
    assert _advice(task, "striker:sees=world", 0) != FORWARD
    task.sim.reset([(0.0, 0.0, math.pi / 2)] + AWAY)  # behind, facing away from it: turn
    task.sim.place_ball(0.15, 0.0)
    assert _advice(task, "striker:sees=world", 0) in (SPIN_LEFT, SPIN_RIGHT)
    task.close()


def test_the_striker_seeing_its_bits_goes_for_the_ball_and_pushes_it_to_the_goal_in_view():
    task = four()
    teacher = parse_teacher("striker").build(task, np.random.default_rng(0), robot=0)
    assert teacher.sees == "sensors" and parse_teacher("striker:sees=world").build(task, None).sees == "world"
    names = task.robots[0].bit_names

    def advice(**on) -> int:
        bits = np.array([int(on.get(n.replace(".", "_"), 0)) for n in names], dtype=np.uint8)
        return teacher.advise(View(0, bits, {}, None, 0))

    assert advice() == SPIN_RIGHT  # no ball in view, none remembered on the left: look for it to the right
    assert advice(ball_was_left=1) == SPIN_LEFT
    assert advice(ball_seen=1, ball_left=1) == VEER_LEFT and advice(ball_seen=1, ball_right=1) == VEER_RIGHT
    assert advice(ball_seen=1, ball_left=1, ball_near=1) == SPIN_LEFT
    assert advice(ball_seen=1, ball_right=1, ball_near=1) == SPIN_RIGHT
    assert advice(ball_seen=1, ball_centre=1) == FORWARD
    assert advice(ball_held=1) == FORWARD  # no goal in view: push on
    assert advice(ball_held=1, opp_goal_seen=1, opp_goal_left=1) == VEER_LEFT
    assert advice(ball_held=1, opp_goal_seen=1, opp_goal_right=1) == VEER_RIGHT
    assert advice(ball_held=1, opp_goal_seen=1, opp_goal_left=1, opp_goal_centre=1) == FORWARD
    # from rendered bits: the ball ahead, then touching the front with the yellow goal ahead
    task.reset()
    task.sim.reset([(0.0, 0.0, 0.0)] + AWAY)
    for ball_x in (0.15, 0.035 + task.sim.ball_radius + 0.003):
        task.sim.place_ball(ball_x, 0.0)
        assert teacher.advise(View(0, encoded(task, 0), {}, None, 0)) == FORWARD
    task.close()


def test_the_goalkeeper_off_its_line_drives_back_towards_its_goal():
    task = four()
    task.reset()
    task.sim.reset([AWAY[0], (-0.3, 0.0, math.pi), AWAY[1], (0.5, 0.5, 0.0)])  # 0.45 m out, facing its goal
    task.sim.place_ball(0.2, 0.0)
    assert _advice(task, "goalkeeper", 1) == FORWARD
    before = math.hypot(task.sim.pose(1)[0] + GOAL_LINE, task.sim.pose(1)[1])
    for _ in range(20):  # following its advice brings it back to the mouth
        task.step((SPIN_LEFT, _advice(task, "goalkeeper", 1), SPIN_LEFT, SPIN_LEFT))
    x, y, _ = task.sim.pose(1)
    assert math.hypot(x + GOAL_LINE, y) < before - 0.15 and abs(y) < 0.2
    task.close()


def test_the_supporter_keeps_behind_the_ball_and_clear_of_the_striker():
    task = four()
    task.reset()
    task.sim.reset([(-0.1, 0.0, 0.0), (-0.5, 0.0, 0.0), AWAY[1], (0.5, 0.5, 0.0)])
    task.sim.place_ball(0.0, 0.0)
    for _ in range(40):
        task.step((SPIN_LEFT, _advice(task, "supporter", 1), SPIN_LEFT, SPIN_LEFT))
    x, y, _ = task.sim.pose(1)
    assert x < -0.15  # behind the ball (towards its own goal)
    sx, sy, _ = task.sim.pose(0)
    assert math.hypot(x - sx, y - sy) > 0.12  # not crowding the striker
    task.close()


def test_the_soccer_teachers_refuse_other_tasks():
    wall = load_task("wall_follow")(np.random.default_rng(0))
    for name in ("striker", "goalkeeper", "supporter"):
        with pytest.raises(ConfigError, match="soccer"):
            parse_teacher(name).build(wall, np.random.default_rng(0))
    wall.close()


@pytest.mark.slow
@pytest.mark.ci  # 12 soccer runs of 40 games: minutes on 2 cores
def test_a_taught_team_scores_more_than_an_untaught_one_against_the_scripted_side(tmp_path):
    """The striker (seeing its robot's bits) teaches with the task's defaults (300 teachings
    of up to 10 steps: the first explore episodes); over exploit episodes 1-20, seeds 20-25
    (used for nothing else), the taught learners score goals and the untaught ones nearly
    never, and end the episodes with a better goal difference: the 95% bootstrap intervals
    over seeds do not overlap. (docs/multi-robot.md, soccer: the same on seeds 10-19 over 40
    and 200 episodes.)"""
    import pyarrow.csv as pacsv

    from ics_lab.sweeps.compare import compare
    from ics_lab.sweeps.sweep import Sweep

    base = RunSpec("soccer", problems=20, task_options={"opponents": "scripted"})
    compare(Sweep(base, ("none", "striker"), 6, first_seed=20), tmp_path, milestones=[20], workers=2, quiet=True)
    rows = pacsv.read_csv(tmp_path / "summary.csv").to_pylist()
    at = {(r["teacher"], r["metric"]): r for r in rows if r["problem"] == 20}
    for metric in ("goals_for", "goal_difference"):
        taught, untaught = at[("striker", metric)], at[("none", metric)]
        assert taught["runs"] == untaught["runs"] == 6
        assert taught["ci_low"] > untaught["ci_high"], (metric, taught, untaught)
    assert at[("striker", "goals_for")]["taught_steps"] > 1000 and at[("none", "goals_for")]["taught_steps"] == 0
