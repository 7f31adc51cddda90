"""Judging learned behaviour: greedy episodes of a policy, and agreement between populations."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ics_lab.errors import ConfigError, UnknownNameError
from ics_lab.runs.driver import Driver, Policy
from ics_lab.runs.run import RunSpec
from ics_lab.store.populations import load_population, population_path
from ics_lab.ics.session import Session
from ics_lab.mining.agreement import agreement_matrix
from ics_lab.plugins import load_task, parse_teacher
from ics_lab.task import Task
from ics_lab.xcs import XCS


def _check_seed_and_episodes(seed: int, episodes: int) -> None:
    if episodes < 1:
        raise ConfigError(f"--episodes {episodes}: use an integer >= 1")
    if seed < 0:
        raise ConfigError(f"--seed {seed}: use an integer >= 0")


def population_for(task: Task, path: str | Path, robot: int = 0) -> XCS:
    """A saved population that fits robot ``robot`` of the task (a run folder stands for its
    population file; with several robots, robot ``robot``'s)."""
    name = task.robots[robot].name
    from ics_lab.populations.rules import learner_for
    from ics_lab.store.populations import is_rule_table, load_rules

    if is_rule_table(path):  # a rule table: its rules mapped by name onto the robot
        spec = task.robots[robot]
        try:
            return learner_for(load_rules(path), spec.bit_names, spec.action_names, f"{name} of task {task.name!r}")
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from None
    file = population_path(path, name if Path(path).is_dir() and task.n_robots > 1 else None)
    xcs = load_population(file)
    spec = task.robots[robot]
    if xcs.n_bits != spec.n_bits or xcs.n_actions != spec.n_actions:
        raise ConfigError(f"{file}: a population for {xcs.n_bits} bits and {xcs.n_actions} actions, but {name} of "
                          f"task {task.name!r} with these options has {spec.n_bits} bits and {spec.n_actions} "
                          "actions; use the task and encoder options it was trained with")
    return xcs


def _is_population(policy: str) -> bool:
    """A saved population (.npz or a run folder) or a rule table (rules export's)."""
    from ics_lab.store.populations import is_rule_table

    return policy.endswith(".npz") or Path(policy).is_dir() or is_rule_table(policy)


def _controllers(task: Task, policy: str, rng: np.random.Generator, keep_states: bool = False) -> list:
    """One controller per robot for a policy: a saved population's greedy learner (in a
    Session without a teacher), a teacher's advice, or random actions."""
    controllers = []
    for i, robot in enumerate(task.robots):
        if _is_population(policy):
            xcs = population_for(task, policy, i)
            xcs.rng = rng
            controllers.append(Session(xcs))
            continue
        teacher = None
        if policy != "random":
            try:
                teacher = parse_teacher(policy).build(task, rng, robot=i)
            except UnknownNameError as exc:
                raise UnknownNameError(f"{exc} (a population is a .npz file or a run folder)") from None
        controllers.append(Policy(teacher, rng, robot.n_actions, keep_states=keep_states))
    return controllers


def evaluate(spec: RunSpec, policy: str, episodes: int = 5, seed: int = 2024) -> dict[str, dict[str, float]]:
    """Mean task metrics of a policy over greedy episodes, without learning or teaching, per robot.

    ``policy``: ``random``, a teacher spec (``wall_follower``), or a saved population
    (a ``.npz`` or a run folder) or a rule table (its rules mapped by name): its greedy
    policy, and where no rule matches, what its coverer suggests (the most similar rule's action, or a random one). Every robot
    follows the policy (a run folder of several robots: each its own population). Every
    policy meets the same start poses and noise for the same ``seed``. Returns
    {robot name: {metric: mean}}.
    """
    _check_seed_and_episodes(seed, episodes)
    task_rng, policy_rng = np.random.default_rng(seed).spawn(2)
    task = load_task(spec.task)(task_rng, **spec.task_options)
    try:
        rows: list[list[dict[str, float]]] = []
        with Driver(task, _controllers(task, policy, policy_rng)) as driver:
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
        controllers = _controllers(task, task.default_teacher, policy_rng, keep_states=True)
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
