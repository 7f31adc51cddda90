"""Helpers shared by the tests: an independent computation of what ``evaluate`` should give."""

from __future__ import annotations

import numpy as np

from ics_lab.plugins import load_task
from ics_lab.ics.covering import COVERINGS
from ics_lab.xcs import XCS
from ics_lab.xcs.storage import read_header

WallFollow = load_task("wall_follow")


def greedy_episodes(options: dict, populations: list, episodes: int, seed: int = 2024) -> list[dict[str, float]]:
    """What ``evaluate`` should give for saved populations, one per robot, computed here with the
    learners' own API: greedy episodes (act without learning, pay, end the problem) from the seed's
    task and policy streams, as evaluate documents (the same start poses and noise for a seed).
    Per robot: the means of the episode's steps and task metrics, and ``paid``, the mean number of
    steps paid the in-band reward (100 with the option reward=band)."""
    task_rng, policy_rng = np.random.default_rng(seed).spawn(2)
    task = WallFollow(task_rng, **options)
    learners = [XCS.load(path, coverer=COVERINGS[read_header(path).get("coverer", "random")]())
                for path in populations]
    for xcs in learners:
        xcs.rng = policy_rng
    rows = []
    for _ in range(episodes):
        ts = task.reset()
        steps, paid = 0, [0] * len(learners)
        while not ts.last():
            actions = tuple(xcs.act(obs["bits"], explore=False) for xcs, obs in zip(learners, ts.observation))
            ts = task.step(actions)
            steps += 1
            for i, (xcs, r) in enumerate(zip(learners, ts.reward.tolist())):
                xcs.reward(r, ts.last() and ts.discount == 0.0)
                paid[i] += r == 100.0
        for xcs, obs in zip(learners, ts.observation):
            xcs.end_problem(obs["bits"])
        rows.append([{"steps": float(steps), **task.problem_metrics(i), "paid": float(paid[i])}
                     for i in range(len(learners))])
    task.close()
    return [{k: float(np.mean([row[i][k] for row in rows])) for k in rows[0][i]} for i in range(len(learners))]


def teacher_walk(options: dict, episodes: int, seed: int, taught=lambda episode: True) -> list[list[int]]:
    """The bits robot 0 meets when the task's scripted teacher drives the episodes that
    ``taught(episode)`` names and random actions the others, from the seed's task and policy
    streams: what ``sample_states`` (the teacher in even episodes) and ``states_met`` of the
    teacher (in every one) document; a state is the robot's bits where it chose each action."""
    from ics_lab.plugins import parse_teacher
    from ics_lab.teacher import View

    task_rng, policy_rng = np.random.default_rng(seed).spawn(2)
    task = WallFollow(task_rng, **options)
    teacher = parse_teacher(task.default_teacher).build(task, policy_rng, robot=0)
    walked = []
    try:
        for episode in range(episodes):
            ts = task.reset()
            teacher.reset()
            step = 0
            while not ts.last():
                obs = ts.observation[0]
                walked.append(obs["bits"].tolist())
                action = teacher.advise(View(0, obs["bits"], obs, None, step, task.alarm(0))) if taught(episode) \
                    else None
                ts = task.step((int(policy_rng.integers(5)) if action is None else action,))
                step += 1
    finally:
        task.close()
    return walked
