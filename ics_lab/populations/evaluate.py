"""Judging learned behaviour: greedy episodes of a policy, and agreement between populations."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ics_lab.errors import ConfigError, FileFormatError
from ics_lab.mining.agreement import agreement_matrix, agreement_with_actions
from ics_lab.plugins import load_task
from ics_lab.populations.policies import PolicySource, RuleSet, SavedPopulation, TeacherAdvice, read_policy
from ics_lab.runs.driver import Controller, Driver
from ics_lab.runs.run import RunSpec
from ics_lab.store.folders import SNAPSHOTS
from ics_lab.store.populations import run_json
from ics_lab.task import Task
from ics_lab.teacher import View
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


def _closed_task(spec: RunSpec, robot: str | None) -> tuple[Task, int]:
    """The task of ``spec`` built and closed (its robots' names and bits, for reading
    populations), and the index of robot ``robot`` (None: the first)."""
    task = load_task(spec.task)(np.random.default_rng(0), **spec.task_options)
    names = [r.name for r in task.robots]
    task.close()
    if robot is not None and robot not in names:
        raise ConfigError(f"--robot {robot!r}: task {spec.task!r} has {', '.join(names)}")
    return task, names.index(robot) if robot is not None else 0


def _recorded(path: str) -> tuple[str, dict[str, Any]] | None:
    """(the task, every task option) a run folder, a snapshot folder of one, or a population
    file in one was run with, from its run.json; None for anything else (a teacher, random, a
    bare file)."""
    where = Path(path)
    if where.is_file():
        where = where.parent
    if not where.is_dir():
        return None
    meta = run_json(where)
    if meta is None:
        return None
    options = meta.get("task_options") or meta.get("spec", {}).get("task_options") or {}
    return str(meta.get("spec", {}).get("task")), dict(options)


def _robots(task: str, options: dict[str, Any]) -> list[tuple]:
    built = load_task(task)(np.random.default_rng(0), **options)
    built.close()
    return [(r.name, r.bit_names, r.action_names) for r in built.robots]


def judging_options(task: str, paths: list[str], given: dict[str, Any]) -> dict[str, Any]:
    """The task options to judge populations in: those the run folders among ``paths`` were
    run with (run.json's record of every option; the runs must agree), with the ``given``
    ones over them: a run learned in one room can be judged in another (``arena``). A given
    option that would change the robots the runs learned for (their names, bits or actions:
    ``robots``, an encoder's, ``team_size``) is an error naming both values. Without runs
    among ``paths``, the ``given`` options alone."""
    runs = [(path, found) for path in paths if (found := _recorded(path)) is not None]
    if not runs:
        return dict(given)
    for path, (held, _) in runs:
        if held != task:
            raise ConfigError(f"{path}: a run of task {held!r}, not {task!r}")
    first, (_, options) = runs[0]
    for path, (_, theirs) in runs[1:]:
        if theirs != options:
            key = next(k for k in sorted(set(options) | set(theirs)) if options.get(k) != theirs.get(k))
            raise ConfigError(f"{first} and {path} were run with other task options ({key}={options.get(key)!r} and "
                              f"{theirs.get(key)!r}): judge runs of one setting together, or set it with "
                              f"--option {key}=VALUE")
    merged = {**options, **given}
    if merged != options and _robots(task, merged) != _robots(task, options):
        changed = [k for k in given if options.get(k) != given[k]]
        named = ", ".join(f"--option {k}={given[k]} ({first} was run with {k}={options.get(k)!r})" for k in changed)
        raise ConfigError(f"{named}: that gives the task other robots, sensors or actions than the run's; drop it "
                          "to judge the run as it learned")
    return merged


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


class _Watched:
    """A controller that keeps the condition bits it is shown (``seen``) and is otherwise the
    controller it wraps (the driver asks for its teacher, its learner, its steps)."""

    def __init__(self, controller: Controller) -> None:
        self.controller = controller
        self.seen: list[np.ndarray] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(self.controller, name)

    def step(self, view: View) -> int:
        self.seen.append(np.array(view.bits))
        return self.controller.step(view)


def states_met(spec: RunSpec, policy: PolicySource | str, episodes: int = 4, seed: int = 12345,
               robot: int = 0) -> list[np.ndarray]:
    """Sensor states met by robot ``robot`` in greedy episodes of ``policy`` (every robot
    follows it, as in ``evaluate``): for a learned population, the states it leads itself into."""
    return _watch(spec, read_policy(policy), episodes, seed, robot, _Watched).seen


def _watch(spec: RunSpec, source: PolicySource, episodes: int, seed: int, robot: int,
           watcher: type[_Watched]) -> _Watched:
    """Greedy episodes of ``source`` (every robot follows it), each controller wrapped in
    ``watcher``: robot ``robot``'s watcher, with what it kept."""
    _check_seed_and_episodes(seed, episodes)
    task_rng, policy_rng = np.random.default_rng(seed).spawn(2)
    task = load_task(spec.task)(task_rng, **spec.task_options)
    try:
        controllers = [watcher(c) for c in source.controllers(task, policy_rng)]
        with Driver(task, controllers) as driver:
            for _ in range(episodes):
                driver.run_problem(explore=False)
    finally:
        task.close()
    return controllers[robot]


STATES = ("teacher", "learned")  # where compare_populations takes its states from


def advice_met(spec: RunSpec, teacher: str, episodes: int = 4, seed: int = 12345,
               robot: int = 0) -> tuple[list[np.ndarray], list[int]]:
    """The sensor states robot ``robot`` meets while a teacher drives every robot (greedy
    episodes, as ``evaluate --policy TEACHER``), with the teacher's advice at each: the
    teacher's own states. Steps where it gave no advice (the robot then acted at random) are
    left out."""
    source = read_policy(teacher)
    if not isinstance(source, TeacherAdvice):
        raise ConfigError(f"--teacher {teacher!r} is not a teacher: give a teacher spec (ics-lab teachers lists "
                          "them), not a population or a rule table")
    watched = _watch(spec, source, episodes, seed, robot, _Advised)
    return watched.seen, watched.advised


class _Advised(_Watched):
    """A teacher's controller that keeps the bits it was shown where the teacher advised, and
    the advice (``advised``)."""

    def __init__(self, controller: Controller) -> None:
        super().__init__(controller)
        self.advised: list[int] = []

    def step(self, view: View) -> int:
        action = self.controller.step(view)
        if self.controller.advice is not None:
            self.seen.append(np.array(view.bits))
            self.advised.append(int(self.controller.advice))
        return action


@dataclass(frozen=True)
class TeacherAgreement:
    """Each population's agreement with a teacher's advice on the teacher's own states."""

    teacher: str
    n_states: int  # steps with advice (a state met twice counts twice)
    n_distinct: int
    agreement: tuple[float, ...]  # per population, in the order given


def agree_with_teacher(spec: RunSpec, paths: list[str], teacher: str, episodes: int = 4,
                       robot: str | None = None) -> TeacherAgreement:
    """Per population (of robot ``robot`` where the task has several), the probability that its
    greedy step takes the teacher's action, over the states the teacher meets driving the
    robot itself (``advice_met``): how much of what it was taught a learner does."""
    from ics_lab.mining.agreement import distinct_states

    if not paths:
        raise ConfigError("agree --teacher needs one or more populations")
    task, index = _closed_task(spec, robot)
    learners = [population_for(task, path, index) for path in paths]
    states, advice = advice_met(spec, teacher, episodes=episodes, robot=index)
    if not states:
        raise ConfigError(f"--teacher {teacher!r} gave no advice in {episodes} episodes: nothing to agree with")
    return TeacherAgreement(teacher, len(states), len(distinct_states(states)[0]),
                            tuple(agreement_with_actions(x, states, advice) for x in learners))


def compare_populations(spec: RunSpec, paths: list[str], episodes: int = 4, robot: str | None = None,
                        states: str = "teacher") -> tuple[int, np.ndarray]:
    """The number of sampled states and the pairwise agreement matrix of the populations
    (of robot ``robot`` where the task has several; paths may be run folders): per state, the
    probability that two populations take the same greedy action, ties broken at random as
    the learner (and so ``evaluate``) breaks them (``ics_lab.mining.agreement``).

    ``states``: ``teacher``, the states of the task's scripted teacher and of random actions
    (``sample_states``); ``learned``, the states every compared population meets in its own
    greedy episodes (``states_met``, ``episodes`` each), pooled: the seed's test that the
    programs a robot acquired are the same, on the states the learned robots live in."""
    if states not in STATES:
        raise ConfigError(f"--states {states!r}: use {' or '.join(STATES)}")
    if len(paths) < 2:
        raise ConfigError("agree needs two or more populations to compare")
    task, index = _closed_task(spec, robot)
    learners = [population_for(task, path, index) for path in paths]
    if states == "learned":
        sampled = [s for path in paths for s in states_met(spec, str(path), episodes=episodes, robot=index)]
    else:
        sampled = sample_states(spec, episodes=episodes, robot=index)
    return len(sampled), agreement_matrix(learners, sampled)


@dataclass(frozen=True)
class SnapshotCurve:
    """Greedy evaluations of one run's population snapshots (``RunSpec.snapshots``)."""

    run: str  # the run folder as given
    problems: tuple[int, ...]  # the problem after which each snapshot was taken
    figures: tuple[dict[str, float], ...]  # robot 0's mean metrics, per snapshot


@dataclass(frozen=True)
class SnapshotEvaluation:
    curves: tuple[SnapshotCurve, ...]
    reference: str  # the policy the figures are judged against
    reference_figures: dict[str, float]
    task_options: dict[str, Any]
    episodes: int
    seed: int


def run_snapshots(folder: str | Path) -> list[tuple[int, Path]]:
    """A run folder's snapshots (``snapshots/K/``) as (K, folder), in problem order."""
    path = Path(folder)
    root = path / SNAPSHOTS
    found = sorted((int(p.name), p) for p in root.iterdir() if p.is_dir() and p.name.isdigit()) \
        if root.is_dir() else []
    if not found:
        raise FileFormatError(f"{folder}: no population snapshots (no {SNAPSHOTS}/K/ folder); run it with "
                              "--snapshots K to save the populations every K problems")
    return found


def _run_options(folder: str | Path, task: str) -> dict[str, Any]:
    """The task options a run folder's run.json says it was run with (its task must be ``task``)."""
    if not Path(folder).is_dir():
        raise FileFormatError(f"{folder}: no such folder; give a run folder written by ics-lab run or compare")
    meta = run_json(Path(folder))
    if meta is None:
        raise FileFormatError(f"{folder}: no run.json; give a run folder written by ics-lab run or compare")
    held = meta.get("spec", {}).get("task")
    if held != task:
        raise ConfigError(f"{folder}: a run of task {held!r}, not {task!r}")
    return dict(meta.get("spec", {}).get("task_options", {}))


def evaluate_snapshots(task: str, runs: list[str], options: dict[str, Any], reference: str | None = None,
                       episodes: int = 10, seed: int = 2024, start: int = 0, metric: str | None = None
                       ) -> SnapshotEvaluation:
    """Greedy episodes of every snapshot of each run from problem ``start`` on (the same
    episodes for every snapshot, run and the ``reference`` policy, by default the task's
    scripted teacher), in the task options each run was run with, overridden by ``options``
    (a run learned in one room judged in another: ``{"arena": "lshape"}``). The runs must then
    share their options. In a run of several robots, each follows its own snapshot and the
    figures are robot 0's. ``metric``, if given, must be one the task measures."""
    _check_seed_and_episodes(seed, episodes)
    if not runs:
        raise ConfigError("give one or more run folders with snapshots")
    chosen = [{**_run_options(run, task), **options} for run in runs]
    if any(c != chosen[0] for c in chosen[1:]):
        other = next(k for k, c in enumerate(chosen) if c != chosen[0])
        raise ConfigError(f"{runs[0]} and {runs[other]} were run with other task options ({chosen[0]} and "
                          f"{chosen[other]}): judge runs of one setting together, or set the options that differ "
                          "with --option")
    spec = RunSpec(task, task_options=chosen[0])
    reference = reference or load_task(task).default_teacher
    figures = next(iter(evaluate(spec, reference, episodes, seed).values()))  # first: a bad metric costs little
    if metric is not None and metric not in figures:
        raise ConfigError(f"--metric {metric!r}: task {task!r} measures {', '.join(figures)}")
    curves = []
    for run in runs:
        found = [(k, path) for k, path in run_snapshots(run) if k >= start]
        if not found:
            raise ConfigError(f"{run}: no snapshot from problem {start} on; the last is of problem "
                              f"{run_snapshots(run)[-1][0]}")
        curves.append(SnapshotCurve(run, tuple(k for k, _ in found), tuple(
            next(iter(evaluate(spec, SavedPopulation(str(path)), episodes, seed).values())) for _, path in found)))
    return SnapshotEvaluation(tuple(curves), reference, figures, chosen[0], episodes, seed)
