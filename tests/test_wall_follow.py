"""The wall-following task, its teachers, evaluation of policies and agreement of populations."""

from __future__ import annotations

import numpy as np
import pytest

from ics_lab.experiments.evaluate import evaluate, sample_states
from ics_lab.experiments.run import RunSpec, run
from ics_lab.mining.agreement import agreement_matrix, greedy_action
from ics_lab.plugins import load_task, parse_teacher
from ics_lab.teacher import View
from ics_lab.xcs import XCS, XCSConfig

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
    assert ts.reward.tolist() == [100.0]
    metrics = task.problem_metrics()
    assert metrics["in_band"] == 1.0 and metrics["along_wall"] > 0.0 and metrics["collisions"] == 0.0
    task.sim.reset([(0.0, 0.0, 0.0)])  # the middle of the room: no wall in range
    assert task.step((0,)).reward.tolist() == [0.0]


@pytest.mark.parametrize("teacher", ["wall_follower", "overseer", "noisy:0.2", "sparse:2"])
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


def test_random_policy_baseline_is_low():
    assert evaluate(RunSpec("wall_follow"), "random", episodes=2)["robot0"]["in_band"] < 0.1


def test_wall_follow_run_is_deterministic(tmp_path):
    spec = RunSpec("wall_follow", "wall_follower", seed=2, problems=2, teachings=20, steps_per_teaching=5)
    a, b = run(spec, tmp_path / "a").columns, run(spec, tmp_path / "b").columns
    assert a["in_band"] == b["in_band"] and a["teachings"] == b["teachings"]
    assert a["teachings"][-1] == 20
    figures = evaluate(RunSpec("wall_follow", task_options={"arena": "lshape"}), str(tmp_path / "a" / "population.npz"),
                       episodes=1)["robot0"]
    assert 0.0 <= figures["in_band"] <= 1.0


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
    agree = cli("agree", "wall_follow", str(tmp_path / "a" / "population.npz"), str(tmp_path / "b" / "population.npz"),
                "--episodes", "1")
    assert agree.returncode == 0 and "sampled sensor states" in agree.stdout, agree.stderr
    for args, needle in [
        (["evaluate", "wall_follow", "--policy", "random", "--episodes", "0"], "--episodes 0"),
        (["evaluate", "wall_follow", "--policy", "random", "--seed", "-1"], "--seed -1"),
        (["evaluate", "wall_follow", "--policy", "runs/nothing-here"], "a population is a .npz"),
        (["evaluate", "wall_follow", "--policy", str(tmp_path / "w" / "population.npz")], "8 actions"),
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
