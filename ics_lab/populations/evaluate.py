"""Judging learned behaviour: greedy episodes of a policy, and agreement between populations."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ics_lab.errors import ConfigError
from ics_lab.mining.agreement import agreement_matrix
from ics_lab.plugins import load_task
from ics_lab.populations.policies import PolicySource, RuleSet, SavedPopulation, read_policy
from ics_lab.runs.driver import Driver
from ics_lab.runs.run import RunSpec
from ics_lab.task import Task
from ics_lab.xcs import XCS


def _check_seed_and_episodes(seed: int, episodes: int) -> None:
    if episodes < 1:
        raise ConfigError(f"--episodes {episodes}: use an integer >= 1")
    if seed < 0:
        raise ConfigError(f"--seed {seed}: use an integer >= 0")


def population_for(task: Task, path: str | Path, robot: int = 0) -> XCS:
    """A saved population or rule table (a run folder stands for its population file; with
    several robots, robot ``robot``'s) as a greedy learner for robot ``robot`` of the task."""
    source = read_policy(str(path))
    if not isinstance(source, (SavedPopulation, RuleSet)):
        raise ConfigError(f"{path}: not a population (.npz), a run folder or a rule table")
    return source.learner(task, robot)


def evaluations(spec: RunSpec, policies: list[PolicySource | str], episodes: int = 5,
                seed: int = 2024) -> dict[str, dict[str, dict[str, float]]]:
    """``evaluate`` of each policy, on the same episodes: {policy label: {robot: {metric: mean}}}."""
    found = [read_policy(policy) for policy in policies]
    return {policy.label: evaluate(spec, policy, episodes=episodes, seed=seed) for policy in found}


def evaluate(spec: RunSpec, policy: PolicySource | str, episodes: int = 5,
             seed: int = 2024) -> dict[str, dict[str, float]]:
    """Mean task metrics of a policy over greedy episodes, without learning or teaching, per robot.

    ``policy``: a policy (``ics_lab.populations.policies``: random actions, a teacher's advice,
    a saved population or run folder, a rule table's rules), or the text ``read_policy`` reads
    as one (``random``, ``wall_follower``, a path). A learned policy acts greedily, and where
    no rule matches, by what its coverer suggests (the most similar rule's action, or a random
    one). Every robot follows the policy (a run folder of several robots: each its own
    population). Every policy meets the same start poses and noise for the same ``seed``.
    Returns {robot name: {metric: mean}}.
    """
    _check_seed_and_episodes(seed, episodes)
    source = read_policy(policy)
    task_rng, policy_rng = np.random.default_rng(seed).spawn(2)
    task = load_task(spec.task)(task_rng, **spec.task_options)
    try:
        rows: list[list[dict[str, float]]] = []
        with Driver(task, source.controllers(task, policy_rng)) as driver:
            for _ in range(episodes):
                outcome = driver.run_problem(explore=False)
                rows.append([{"steps": float(outcome.steps), **task.problem_metrics(i)}
                             for i in range(task.n_robots)])
    finally:
        task.close()
    return {robot.name: {k: float(np.mean([r[i][k] for r in rows])) for k in rows[0][i]}
            for i, robot in enumerate(task.robots)}


def sample_states(spec: RunSpec, episodes: int = 4, seed: int = 12345, robot: int = 0) -> list[np.ndarray]:
    """Sensor states met by robot ``robot`` when every robot follows the task's scripted
    teacher (even episodes) or random actions (odd episodes): the states on which learned
    populations are compared."""
    _check_seed_and_episodes(seed, episodes)
    task_rng, policy_rng = np.random.default_rng(seed).spawn(2)
    task = load_task(spec.task)(task_rng, **spec.task_options)
    try:
        controllers = read_policy(task.default_teacher).controllers(task, policy_rng, keep_states=True)
        with Driver(task, controllers) as driver:
            for episode in range(episodes):
                for c in controllers:
                    c.use_teacher = episode % 2 == 0
                driver.run_problem(explore=False)
    finally:
        task.close()
    return controllers[robot].seen


def compare_populations(spec: RunSpec, paths: list[str], episodes: int = 4, robot: str | None = None
                        ) -> tuple[int, np.ndarray]:
    """The number of sampled states and the pairwise agreement matrix of the populations
    (of robot ``robot`` where the task has several; paths may be run folders): per state, the
    probability that two populations take the same greedy action, ties broken at random as
    the learner (and so ``evaluate``) breaks them (``ics_lab.mining.agreement``)."""
    if len(paths) < 2:
        raise ConfigError("agree needs two or more populations to compare")
    task = load_task(spec.task)(np.random.default_rng(0), **spec.task_options)
    names = [r.name for r in task.robots]
    task.close()
    if robot is not None and robot not in names:
        raise ConfigError(f"--robot {robot!r}: task {spec.task!r} has {', '.join(names)}")
    index = names.index(robot) if robot is not None else 0
    learners = [population_for(task, path, index) for path in paths]
    states = sample_states(spec, episodes=episodes, robot=index)
    return len(states), agreement_matrix(learners, states)
