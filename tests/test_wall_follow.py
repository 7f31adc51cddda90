"""The wall-following task, its teachers, evaluation of policies and agreement of populations."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

from ics_lab.populations.evaluate import compare_populations, evaluate, sample_states
from ics_lab.runs.run import RunSpec, run
from ics_lab.mining.agreement import agreement_matrix, greedy_action
from ics_lab.errors import ConfigError
from ics_lab.plugins import load_task, load_teacher, parse_teacher
from ics_lab.teacher import View
from ics_lab.xcs import XCS, XCSConfig

from greedy import greedy_episodes, teacher_walk  # tests/greedy.py

WallFollow = load_task("wall_follow")


def test_bits_and_names():
    task = WallFollow(np.random.default_rng(0))
    ts = task.reset()
    bits = ts.observation[0]["bits"]
    (robot,) = task.robots
    assert len(bits) == robot.n_bits == 24 and robot.bit_names[0] == "ir_left<0.02"
    # thermometer code: a range below a threshold is below every larger one
    levels = bits.reshape(6, 4)
    assert (np.diff(levels.astype(int), axis=1) >= 0).all()
    # by hand: sensor k of left, left45, front_left, front_right, right45, right (IR indices 0..5),
    # bit j set when its range is below threshold j of 0.02, 0.04, 0.06, 0.09
    thresholds = (0.02, 0.04, 0.06, 0.09)
    assert robot.bit_names == tuple(f"ir_{s}<{t:g}" for s in ("left", "left45", "front_left", "front_right", "right45",
                                                                "right") for t in thresholds)
    for pose in ((0.0, -0.42, 0.0), (0.41, 0.2, 0.5), (-0.3, 0.44, 2.5)):  # beside walls, turned
        task.sim.reset([pose])
        ir = task.sim.ir(0)
        assert task.encoder.encode(ir).tolist() == [int(ir[k] < t) for k in range(6) for t in thresholds]
        assert 0 < sum(task.encoder.encode(ir)) < 24
    camera = WallFollow(np.random.default_rng(0), encoder="ir+camera")
    assert camera.robots[0].n_bits == 27 and camera.robots[0].bit_names[-1] == "wall_right_third"
    observation = camera.reset().observation[0]
    assert len(observation["bits"]) == 27 and observation["camera"].shape == (48, 64, 3)
    assert WallFollow(np.random.default_rng(0), ir_sensors="all").robots[0].n_bits == 32


def test_reward_and_metrics_follow_the_band():
    task = WallFollow(np.random.default_rng(0))
    task.reset()
    task.sim.reset([(0.0, -0.42, 0.0)])  # the wall 0.034 m away on the right: inside the band
    ts = task.step((0,))  # forward
    metrics = task.problem_metrics()
    assert ts.reward.tolist() == [pytest.approx(100 * metrics["progress"] / 0.0123, rel=1e-12)]  # reward=progress
    assert metrics["in_band"] == 1.0 and metrics["collisions"] == 0.0
    x, y, yaw = task.pose(0)  # from (0, -0.42) facing +x: the forward travel of the step
    assert metrics["along_wall"] == pytest.approx(x * math.cos(yaw) + (y + 0.42) * math.sin(yaw), abs=1e-12)
    assert metrics["along_wall"] == pytest.approx(0.0106, abs=0.002)  # a first step from rest (~0.0106 m)
    task.sim.reset([(0.0, 0.0, 0.0)])  # the middle of the room: no wall in range
    assert task.step((0,)).reward.tolist() == [0.0]
    band = WallFollow(np.random.default_rng(0), reward="band")  # 100 at every in-band step, as before
    band.reset()
    band.sim.reset([(0.0, -0.42, 0.0)])
    assert band.step((0,)).reward.tolist() == [100.0]
    band.sim.reset([(0.0, 0.0, 0.0)])
    assert band.step((0,)).reward.tolist() == [0.0]
    with pytest.raises(ConfigError, match="reward='distance' is invalid: use progress or band"):
        WallFollow(np.random.default_rng(0), reward="distance")


# The square arena by hand (models/arenas/square.xml): four walls 1 m long on the centre lines
# x = +-0.5 and y = +-0.5, 2 cm thick, so the room's inside is |x|, |y| < 0.49; the robot's body
# has a radius of 0.035 m. The task's definitions (tasks/wall_follow.py): a step is in the band
# when the side IR range after it lies in [0.015, 0.06] and the robot moved forward more than
# 4 mm; along_wall adds up those steps' forward travel, progress their travel along the nearest
# wall (the wall on the right); perimeter is the share of 5 cm cells
# of the walls (on their centre lines) that the robot's centre came within 10 cm (plus half a
# wall thickness) of at an in-band step; a collision is a step at which the body comes within
# 3 mm of a wall after a step at which it was not.
SQUARE_CELLS = [(-0.475 + 0.05 * k, side) for k in range(20) for side in (-0.5, 0.5)] + \
               [(side, -0.475 + 0.05 * k) for k in range(20) for side in (-0.5, 0.5)]


def _square_gap(x: float, y: float) -> float:
    """The gap between the robot's body and the nearest wall of the square, by hand."""
    return min(0.49 - abs(x), 0.49 - abs(y)) - 0.035


def _metrics_by_hand(path: list[tuple[tuple[float, float, float], tuple[float, float, float], float]],
                     band=(0.015, 0.06), rewards: list | None = None) -> dict[str, float]:
    """The episode's metrics from (pose before, pose after, side IR range after) of each step;
    ``rewards`` gets each step's reward (reward=progress: 100 x the step's progress over the
    12.3 mm a full-speed step drives, 6 rad/s x 20.5 mm x 0.1 s, at most 100, in the band)."""
    in_band, along, progress, collisions, touching = 0, 0.0, 0.0, 0, False
    visited = set()
    for (x0, y0, _), (x, y, yaw), side in path:
        forward = (x - x0) * math.cos(yaw) + (y - y0) * math.sin(yaw)
        reward = 0.0
        if band[0] <= side <= band[1] and forward > 0.004:
            in_band += 1
            along += forward
            # the nearest wall's normal into the room; the way along it with the wall on the right
            nx, ny = (-math.copysign(1.0, x), 0.0) if abs(x) > abs(y) else (0.0, -math.copysign(1.0, y))
            made = (x - x0) * ny - (y - y0) * nx
            progress += made
            reward = min(100.0, max(0.0, 100.0 * made / (6.0 * 0.0205 * 0.1)))
            visited |= {cell for cell in SQUARE_CELLS if math.hypot(cell[0] - x, cell[1] - y) < 0.11}
        if rewards is not None:
            rewards.append(reward)
        touch = _square_gap(x, y) < 0.003
        collisions += touch and not touching
        touching = touch
    return {"in_band": in_band / len(path), "along_wall": along, "progress": progress,
            "collisions": float(collisions), "perimeter": len(visited) / len(SQUARE_CELLS), "robot_contacts": 0.0}


def _drive(task, actions, path, rewards):
    """Step the task with these actions, keeping (pose before, pose after, side range after) and
    the rewards; returns the last TimeStep."""
    for action in actions:
        before = task.pose(0)
        ts = task.step((action,))
        path.append((before, task.pose(0), float(ts.observation[0]["ir"][5])))  # ir_right
        rewards.append(float(ts.reward[0]))
    return ts


def test_metrics_of_a_constructed_episode_by_hand():
    """Beside the south wall, without wheel noise: 20 steps forward in the band, then 5 spins
    on the spot (no forward travel: out of the band whatever the IR reads); then twice into the
    wall, teleported back between the touches."""
    task = WallFollow(np.random.default_rng(0), noise=0.0)
    task.reset()
    task.sim.reset([(0.0, -0.42, 0.0)])  # facing +x, ir_right 0.034 m from the wall
    path: list = []
    rewards: list = []
    _drive(task, [0] * 20 + [3] * 5, path, rewards)
    paid: list = []
    figures = task.problem_metrics()
    assert figures == pytest.approx(_metrics_by_hand(path, rewards=paid), rel=1e-12, abs=1e-12)
    assert rewards == pytest.approx(paid, rel=1e-12, abs=1e-12)
    # straight along the wall: 98.7 a step (the wheels slip 1.3%), less in the first from rest
    assert rewards[1:20] == pytest.approx([98.7] * 19, abs=0.05) and 0 < rewards[0] < 98 and rewards[20:] == [0.0] * 5
    assert figures["in_band"] == 20 / 25 and figures["collisions"] == 0.0
    # straight along y = -0.42 at 6 rad/s x 20.5 mm = 0.123 m/s (after a first step of
    # spin-up): from x = 0 to x = along_wall
    x_end = path[19][1][0]
    assert figures["along_wall"] == pytest.approx(x_end, abs=1e-9) and x_end == pytest.approx(20 * 0.0123, rel=0.03)
    assert figures["progress"] == pytest.approx(figures["along_wall"], abs=1e-12)  # parallel to the wall
    # the south wall's cells whose centre lies within sqrt(0.11^2 - 0.08^2) = 0.0755 m of x in
    # [0.011, x_end]: -0.025, 0.025, ..., 0.275: 7 of the 80 cells
    assert figures["perimeter"] == 7 / 80
    task.sim.reset([(0.0, -0.40, -math.pi / 2)])  # facing the south wall, 5.5 cm from it
    _drive(task, [0] * 10, path, rewards)  # touches at the 5th step and stays pressed: one collision
    assert task.problem_metrics()["collisions"] == 1.0
    task.sim.reset([(0.0, -0.30, -math.pi / 2)])  # away (no touch), then into it again: a second one
    _drive(task, [0] * 15, path, rewards)
    figures = task.problem_metrics()
    assert figures["collisions"] == 2.0 and figures["in_band"] == 20 / 50
    assert figures == pytest.approx(_metrics_by_hand(path), rel=1e-12, abs=1e-12)


def test_progress_is_the_travel_along_the_wall_less_at_a_slant():
    """Driving straight at 0.3 rad off the south wall's direction (away from it, still in the
    band for some steps): progress is cos(0.3) of the distance driven in the band."""
    task = WallFollow(np.random.default_rng(0), noise=0.0)
    task.reset()
    task.sim.reset([(0.0, -0.42, 0.3)])
    path: list = []
    _drive(task, [0] * 6, path, [])
    figures = task.problem_metrics()
    assert figures["in_band"] > 0 and figures == pytest.approx(_metrics_by_hand(path), rel=1e-12, abs=1e-12)
    assert figures["progress"] < figures["along_wall"]
    assert figures["progress"] == pytest.approx(math.cos(0.3) * figures["along_wall"], rel=0.01)  # the body turns
    # a little as it starts from rest, so the heading is not exactly 0.3


def test_metrics_of_a_driven_episode_match_a_hand_computation():
    """A whole episode with wheel noise, driven half by the teacher and half at random (it follows
    walls and runs into them): every metric recomputed from the poses and IR ranges step by
    step, by the definitions above."""
    task = WallFollow(np.random.default_rng(9), episode_steps=200)
    advisor = parse_teacher("wall_follower:law=reactive").build(task, np.random.default_rng(9))  # the old law
    # swings into the walls now and then: the episode meets touches
    rng = np.random.default_rng(10)
    ts = task.reset()
    path, rewards = [], []
    while not ts.last():
        obs = ts.observation[0]
        action = advisor.advise(View(0, obs["bits"], obs, None, len(path)))
        if action is None or rng.random() < 0.5:
            action = int(rng.integers(5))
        ts = _drive(task, [action], path, rewards)
    figures = task.problem_metrics()
    assert len(path) == 200
    paid: list = []
    expected = _metrics_by_hand(path, rewards=paid)
    assert figures == pytest.approx(expected, rel=1e-12, abs=1e-12)
    assert rewards == pytest.approx(paid, rel=1e-12, abs=1e-12)
    # the check met steps in and out of the band, and touches of a wall (2 with these seeds)
    assert 0.0 < figures["in_band"] < 1.0 and figures["perimeter"] > 0.0 and figures["collisions"] > 0.0


@pytest.mark.parametrize("teacher", ["wall_follower", "overseer", "noisy:0.2", "sparse:2", "wall_follower:law=reactive",
                                     "overseer:law=nearest"])
def test_teachers_are_deterministic_and_beat_random(teacher):
    def in_band(seed):
        task = WallFollow(np.random.default_rng(seed))
        advisor = parse_teacher(teacher).build(task, np.random.default_rng(seed))
        ts = task.reset()
        actions = []
        while not ts.last():
            obs = ts.observation[0]
            action = advisor.advise(View(0, obs["bits"], obs, task if advisor.sees == "world" else None, 0))
            action = 0 if action is None else action
            actions.append(action)
            ts = task.step((action,))
        return task.problem_metrics()["in_band"], actions

    first, second = in_band(1), in_band(1)
    assert first == second
    assert first[0] > 0.2  # random actions stay far below (test below)
    task = WallFollow(np.random.default_rng(1))  # the same start and wheel noise, random actions
    rng = np.random.default_rng(1)
    ts = task.reset()
    while not ts.last():
        ts = task.step((int(rng.integers(5)),))
    assert first[0] > 2 * task.problem_metrics()["in_band"]


def test_random_policy_baseline_is_low():
    assert evaluate(RunSpec("wall_follow"), "random", episodes=2)["robot0"]["in_band"] < 0.1


def test_wall_follow_run_is_deterministic(tmp_path):
    spec = RunSpec("wall_follow", "wall_follower", seed=2, problems=2, teachings=20, steps_per_teaching=5)
    a, b = run(spec, tmp_path / "a").columns, run(spec, tmp_path / "b").columns
    assert a["in_band"] == b["in_band"] and a["teachings"] == b["teachings"]
    assert a["teachings"][-1] == 20
    population = tmp_path / "a" / "population.npz"
    judged = {"arena": "lshape", "reward": "band"}  # paid 100 at every in-band step: in_band counts them
    figures = evaluate(RunSpec("wall_follow", task_options=judged), str(population), episodes=2)["robot0"]
    (expected,) = greedy_episodes(judged, [population], episodes=2)
    assert figures == {k: v for k, v in expected.items() if k != "paid"}
    assert figures["steps"] == 300.0 and figures["in_band"] == pytest.approx(expected["paid"] / 300, rel=1e-12)


def test_agreement_by_hand():
    states = [np.array(s) for s in ([0, 0], [0, 1], [1, 0], [1, 1])]
    a = XCS(XCSConfig(N=10), n_actions=2, n_bits=2, seed=0)
    b = XCS(XCSConfig(N=10), n_actions=2, n_bits=2, seed=0)
    for slot_xcs, rules in ((a, [(0b11, 0b00, 0), (0b11, 0b10, 1), (0b11, 0b01, 1)]),
                            (b, [(0b11, 0b00, 0), (0b11, 0b10, 0)])):
        for care, value, action in rules:
            slot_xcs.pop.add(care, value, action, prediction=10, error=0, fitness=0.1, time_stamp=0)
    # a: 00->0, 01->1 (bit 0 is the first input bit), 10->1, 11->none; b: 00->0, 01->0, 10->none, 11->none
    assert [greedy_action(a, s) for s in states] == [0, 1, 1, -1]
    assert [greedy_action(b, s) for s in states] == [0, 0, -1, -1]
    # 00 agree, 11 both without a rule (random covering suggests nothing): 2 of 4
    assert agreement_matrix([a, b], states).tolist() == [[1.0, 0.5], [0.5, 1.0]]


@pytest.mark.slow  # trains populations, then greedy episodes of each
def test_evaluate_and_agree_commands(tmp_path):
    import subprocess
    import sys

    run(RunSpec("wall_follow", "wall_follower", seed=1, problems=1, teachings=5), tmp_path / "a")
    run(RunSpec("wall_follow", "none", seed=2, problems=1), tmp_path / "b")
    run(RunSpec("woods2", "none", seed=2, problems=3), tmp_path / "w")

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "ics_lab.cli", *args], capture_output=True, text=True)

    ok = cli("evaluate", "wall_follow", "--episodes", "1", "--policy", "random", "--policy", str(tmp_path / "a"))
    assert ok.returncode == 0 and "in_band" in ok.stdout and "random" in ok.stdout, ok.stderr
    # the table holds, per policy, the figures of evaluate() with the command's default seed (2024)
    header, *lines = ok.stdout.splitlines()
    names = header.split()[1:]
    assert names[:2] == ["steps", "in_band"] and len(lines) == 2
    for line, policy in zip(lines, ("random", str(tmp_path / "a"))):
        label, *numbers = line.split()
        figures = evaluate(RunSpec("wall_follow"), policy, episodes=1, seed=2024)["robot0"]
        assert label == policy and numbers == [f"{figures[name]:.3f}" for name in names], (line, figures)
    (learned,) = greedy_episodes({}, [tmp_path / "a" / "population.npz"], episodes=1)
    assert lines[1].split()[1:3] == ["300.000", f"{learned['in_band']:.3f}"]
    a, b = str(tmp_path / "a" / "population.npz"), str(tmp_path / "b" / "population.npz")
    agree = cli("agree", "wall_follow", a, b, "--episodes", "1")
    assert agree.returncode == 0 and "sampled sensor states" in agree.stdout, agree.stderr
    n, matrix = compare_populations(RunSpec("wall_follow"), [a, b], episodes=1)
    title, _, first, second = agree.stdout.splitlines()
    assert n == 300 and title == "agreement of greedy actions on 300 sampled sensor states"  # one episode of 300 steps
    assert first.split()[-2:] == [f"{matrix[0, 0]:.2f}", f"{matrix[0, 1]:.2f}"]
    assert second.split()[-2:] == [f"{matrix[1, 0]:.2f}", f"{matrix[1, 1]:.2f}"]
    bare = tmp_path / "bare" / "woods2.npz"
    bare.parent.mkdir()
    shutil.copy(tmp_path / "w" / "population.npz", bare)
    for args, needle in [
        (["evaluate", "wall_follow", "--policy", "random", "--episodes", "0"], "--episodes 0"),
        (["evaluate", "wall_follow", "--policy", "random", "--seed", "-1"], "--seed -1"),
        (["evaluate", "wall_follow", "--policy", "runs/nothing-here"], "a population is a .npz"),
        (["evaluate", "wall_follow", "--policy", str(tmp_path / "w" / "population.npz")],
         "a run of task 'woods2', not 'wall_follow'"),  # its run.json names the task
        (["evaluate", "wall_follow", "--policy", str(bare)], "8 actions"),  # no run.json: the actions tell
        (["agree", "wall_follow", str(tmp_path / "a" / "population.npz")], "two or more"),
        (["evaluate", "wall_follow", "--policy", "random", "--option", "band=0.02,0.1"], "band"),
        (["evaluate", "wall_follow", "--policy", "random", "--option", "ir_sensors=left,lft"], "'ir_lft' is unknown"),
        (["evaluate", "wall_follow", "--policy", "random", "--option", "encoder=ir+camera",
          "--option", "camera=1000x800"], "640x480"),
    ]:
        proc = cli(*args)
        assert proc.returncode == 2 and needle in proc.stderr and "Traceback" not in proc.stderr, (args, proc.stderr)


def test_sampled_states_are_bit_vectors_of_the_task():
    states = sample_states(RunSpec("wall_follow"), episodes=2)
    assert len(states) == 600 and all(len(s) == 24 for s in states)
    assert all(set(s.tolist()) <= {0, 1} for s in states)
    # each sensor's 4 bits are a thermometer code: below a threshold means below every larger one
    assert all((np.diff(s.reshape(6, 4).astype(int), axis=1) >= 0).all() for s in states)
    # The same states replayed here, as sample_states documents them: the task's scripted teacher
    # drives the even episodes, random actions the odd ones (tests/greedy.py)
    replayed = teacher_walk({}, 2, 12345, taught=lambda episode: episode % 2 == 0)
    assert [s.tolist() for s in states] == replayed
    assert len({tuple(s) for s in replayed[:300]}) > 3 and replayed[:300] != replayed[300:]  # two different walks


@pytest.mark.slow  # 10 greedy episodes of each law in each room and side
@pytest.mark.parametrize("teacher", ["wall_follower", "overseer"])
def test_the_teachers_laws_keep_the_band_in_every_room_and_on_either_side(teacher):
    """docs/wall-following.md, the teachers: the default laws (heading and ahead), on evaluation
    seed 4242 (the laws' settings were chosen on 9301), 10 greedy episodes in each room and on each side keep the band 0.9 of the
    time or more and touch no wall; the sensor law follows 0.95 of the square's walls."""
    for arena in ("square", "lshape", "pillars"):
        for side in ("right", "left"):
            figures = evaluate(RunSpec("wall_follow", task_options={"arena": arena, "side": side}), teacher,
                               episodes=10, seed=4242)["robot0"]
            assert figures["in_band"] >= 0.9 and figures["collisions"] == 0, (arena, side, figures)
            if arena == "square" and teacher.startswith("wall_follower"):
                assert figures["perimeter"] >= 0.95, (side, figures)


def test_a_law_the_teachers_do_not_know_is_a_clear_error():
    task = WallFollow(np.random.default_rng(0))
    for spec, fix in (("wall_follower:law=zigzag", "heading, reactive"), ("overseer:law=far", "ahead, nearest")):
        with pytest.raises(ConfigError, match=f"law='{spec.split('=')[1]}' is invalid: use one of {fix}"):
            parse_teacher(spec)
    for name in ("wall_follower", "overseer"):  # the classes refuse it too when built directly
        with pytest.raises(ConfigError, match="law='x' is unknown"):
            load_teacher(name)(task, np.random.default_rng(0), law="x")
    task.close()


def test_memory_turn_adds_two_bits_that_say_which_way_the_last_action_turned():
    plain = WallFollow(np.random.default_rng(3))
    task = WallFollow(np.random.default_rng(3), memory="turn", robots=2)
    assert task.robots[0].bit_names == WallFollow(np.random.default_rng(0)).robots[0].bit_names + (
        "turned_left", "turned_right")
    ts = task.reset()
    plain_ts = plain.reset()
    assert ts.observation[0]["bits"][-2:].tolist() == [0, 0]  # an episode starts with no turn
    turns = {0: [0, 0], 1: [1, 0], 2: [0, 1], 3: [1, 0], 4: [0, 1]}  # forward, veer/spin left, veer/spin right
    for step, (a, b) in enumerate([(1, 4), (3, 0), (0, 2), (2, 3), (4, 1)]):
        ts = task.step((a, b))
        for robot, action in ((0, a), (1, b)):
            bits = ts.observation[robot]["bits"]
            assert len(bits) == 26 and bits.dtype == np.uint8
            assert bits[-2:].tolist() == turns[action], (step, robot)
            assert bits[:-2].tolist() == task.encoder.encode(ts.observation[robot]["ir"]).tolist()
    ts = task.reset()
    assert ts.observation[0]["bits"][-2:].tolist() == [0, 0] and ts.observation[1]["bits"][-2:].tolist() == [0, 0]
    # The option changes what the learner sees, not the world: the same seed drives the same episode.
    plain_step = plain.step((3,))
    one = WallFollow(np.random.default_rng(3), memory="turn")
    one.reset()
    assert np.array_equal(one.step((3,)).observation[0]["ir"], plain_step.observation[0]["ir"])
    assert plain_ts.observation[0]["bits"].size == 24
    with pytest.raises(ConfigError, match="memory='last'"):
        WallFollow(np.random.default_rng(0), memory="last")
