"""What differs between saved populations (``ics-lab differences``): the populations and their
bit and action names read from the run folders, the states met in the task sampled, and
``ics_lab.mining.differences`` run on them: between populations one by one, or between two
groups of them (conditions, each over several seeds)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ics_lab.errors import ConfigError
from ics_lab.populations.evaluate import sample_states
from ics_lab.runs.run import RunSpec, task_options
from ics_lab.store.populations import load_population
from ics_lab.store.populations import PopulationEntry, population_entries
from ics_lab.mining.differences import (Differences, GroupDifferences, Reliability, condition_states, differences,
                                        group_differences)
from ics_lab.plugins import load_task


def _labels(entries: list[PopulationEntry]) -> list[str]:
    """Short names for the populations: the first of robot name, folder (or file) name, both,
    the path given, that tells them all apart."""
    def folder(e: PopulationEntry) -> str:
        return Path(e.given).name if Path(e.given).is_dir() else e.file.stem if e.run is None else e.file.parent.name

    candidates = [
        [e.robot or "robot0" for e in entries],
        [folder(e) for e in entries],
        [f"{folder(e)}/{e.robot or 'robot0'}" for e in entries],
        [f"{e.given}/{e.robot}" if e.robot else e.given for e in entries],
    ]
    for labels in candidates:
        if len(set(labels)) == len(labels):
            return labels
    return [f"#{i + 1} {label}" for i, label in enumerate(candidates[-1])]


def _mismatch(kind: str, a: tuple[str, ...], b: tuple[str, ...], la: str, lb: str) -> str:
    if len(a) != len(b):
        return f"{la} has {len(a)} {kind} and {lb} {len(b)}"
    k = next(i for i, (x, y) in enumerate(zip(a, b)) if x != y)
    return f"{kind[:-1]} {k} is {a[k]!r} in {la} and {b[k]!r} in {lb}"


def _loaded(paths: list[str], task: str | None, options: list[str] | None, robot: str | None, least: int = 2
            ) -> tuple[list[PopulationEntry], list[str], str, dict, dict]:
    """The populations of ``paths`` loaded with their bit and action names (all the same): the
    entries, their labels, the task, its options and its robots by name (as
    ``population_differences`` says)."""
    entries = [e for path in paths for e in population_entries(path, robot)]
    if len(entries) < least:
        raise ConfigError(f"differences needs two or more populations to compare, got {len(entries)} "
                          f"({', '.join(paths) or 'none'}); give two population files or run folders, or a run "
                          "folder of several robots")
    labels = _labels(entries)
    known = {e.task for e in entries if e.task is not None}
    if task is None:
        if len(known) > 1:
            of = ", ".join(f"{label} of {e.task}" for label, e in zip(labels, entries) if e.task)
            raise ConfigError(f"populations of different tasks ({of}): compare populations of one task")
        if not known:
            raise ConfigError("no run.json says which task these populations are of: give --task TASK")
        task = known.pop()
    for e in entries:
        if e.task is not None and e.task != task:
            raise ConfigError(f"{e.given}: a run of task {e.task!r}, not {task!r}: compare populations of one task")
    if options:
        parsed = task_options(task, options)
    else:
        parsed = next((recorded_options(e.run) for e in entries if e.run), {})
    instance = load_task(task)(np.random.default_rng(0), **parsed)
    robots = {r.name: r for r in instance.robots}
    instance.close()
    for e in entries:
        e.xcs = load_population(e.file)
        record = e.record()
        if record is not None and "bits" in record and "actions" in record:
            e.bits, e.actions = tuple(record["bits"]), tuple(record["actions"])
            where = f"{e.file.parent / 'run.json'}"
        else:
            spec_robot = robots.get(e.robot or "robot0") or next(iter(robots.values()))
            e.bits, e.actions, where = spec_robot.bit_names, spec_robot.action_names, f"task {task!r}"
        if e.xcs.n_bits != len(e.bits) or e.xcs.n_actions != len(e.actions):
            raise ConfigError(f"{e.file}: a population for {e.xcs.n_bits} bits and {e.xcs.n_actions} actions, but "
                              f"{where} names {len(e.bits)} bits and {len(e.actions)} actions; give the task and "
                              "options it was trained with")
    _same_names(entries, labels)
    return entries, labels, task, parsed, robots


def recorded_options(run: dict) -> dict:
    """The task options a run.json records: every option, defaults included (``task_options``),
    or, in a run.json without that record, the options its spec gave."""
    return dict(run.get("task_options") or run.get("spec", {}).get("task_options") or {})


def _same_names(entries: list[PopulationEntry], labels: list[str]) -> None:
    first = entries[0]
    for label, e in zip(labels[1:], entries[1:]):
        for kind, mine, theirs in (("bits", first.bits, e.bits), ("actions", first.actions, e.actions)):
            if mine != theirs:
                raise ConfigError(f"{first.given} and {e.given} are not of the same {kind}: "
                                  f"{_mismatch(kind, mine, theirs, labels[0], label)}; compare populations of one "
                                  "task and encoder")


def _sampled(task: str, parsed: dict, robots: dict, names: list[str], bits: tuple[str, ...],
             episodes: int) -> list[np.ndarray]:
    """The states the robots ``names`` meet in ``episodes`` sampling episodes of the task."""
    spec = RunSpec(task=task, task_options=parsed)
    every = list(robots)
    sampled = []
    for name in dict.fromkeys(names):
        if name not in robots or robots[name].bit_names != bits:
            raise ConfigError(f"task {task!r} with options {parsed or '(defaults)'} has no robot {name!r} of "
                              f"these bits (it has {', '.join(every)}); give the options the runs were trained "
                              "with (--option NAME=VALUE)")
        sampled += sample_states(spec, episodes=episodes, robot=every.index(name))
    return sampled


def population_differences(paths: list[str], task: str | None = None, options: list[str] | None = None,
                           robot: str | None = None, episodes: int = 4,
                           reliability: Reliability | None = None) -> Differences:
    """What differs between saved populations (population files or run folders; a run folder of
    several robots stands for each of them unless ``robot`` names one). The task is ``task``,
    or the one the run folders' run.json names; its options ``options`` (NAME=VALUE), or the
    first run's. Bit and action names come from run.json, else from the task. The states are
    those met by the robots compared in ``episodes`` sampling episodes (``sample_states``), or
    with ``episodes=0`` one per reliable rule's condition."""
    reliability = Reliability() if reliability is None else reliability
    if episodes < 0:
        raise ConfigError(f"--episodes {episodes}: use an integer >= 1, or 0 to compare on the rules' conditions")
    entries, labels, task, parsed, robots = _loaded(paths, task, options, robot)
    first = entries[0]
    learners = [e.xcs for e in entries]
    if episodes == 0:
        states = condition_states(learners, reliability)
    else:
        states = _sampled(task, parsed, robots, [e.robot or list(robots)[0] for e in entries], first.bits, episodes)
    return differences(learners, first.bits, first.actions, states=states, labels=labels, reliability=reliability)


def between_groups(groups: list[list[str]], task: str | None = None, options: list[str] | None = None,
                   robot: str | None = None, episodes: int = 4, reliability: Reliability | None = None,
                   correction: str = "holm") -> GroupDifferences:
    """What differs between two groups of saved populations (``groups``: each a name, then its
    population files or run folders: the runs of one condition, a seed each) more than between
    the seeds of one group (``ics_lab.mining.differences.group_differences``). Each group's task
    and options come from its runs, as in ``population_differences`` (``options`` overrides both),
    and the runs of one group must share them (a run may be in one group only); the bits and
    actions must be the same in both. The states are those the robot compared meets in
    ``episodes`` sampling episodes under each group's options (once where both share them),
    pooled; ``episodes=0``: one per reliable rule's condition. In runs of several robots,
    ``robot`` names the one compared."""
    reliability = Reliability() if reliability is None else reliability
    if len(groups) != 2:
        raise ConfigError(f"--group was given {len(groups)} time(s): give two groups to compare, each a name and its "
                          "runs (--group cooperative RUN... --group competitive RUN...)")
    for group in groups:
        if len(group) < 3:
            raise ConfigError(f"--group {' '.join(group)}: give a name and two or more runs (seeds of one condition)")
    if groups[0][0] == groups[1][0]:
        raise ConfigError(f"both groups are named {groups[0][0]!r}: give each group its own name")
    if episodes < 0:
        raise ConfigError(f"--episodes {episodes}: use an integer >= 1, or 0 to compare on the rules' conditions")
    both = sorted(set(groups[0][1:]) & set(groups[1][1:]))
    if both:
        raise ConfigError(f"{both[0]} is in both groups: give each run to one group")
    loaded = []
    for name, *paths in groups:
        entries, labels, task_of, parsed, robots = _loaded(paths, task, options, robot)
        several = sorted({e.robot for e in entries if e.robot})
        if len(entries) != len(paths):
            raise ConfigError(f"--group {name}: the runs hold several robots ({', '.join(several)}); name the one to "
                              "compare with --robot")
        runs = [e for e in entries if e.run]
        for e in runs[1:]:
            mine, theirs = recorded_options(runs[0].run), recorded_options(e.run)
            if mine != theirs:
                key = next(k for k in sorted(set(mine) | set(theirs)) if mine.get(k) != theirs.get(k))
                raise ConfigError(f"--group {name}: {runs[0].given} and {e.given} were run with other task options "
                                  f"({key}={mine.get(key)!r} and {theirs.get(key)!r}): a group is the runs of one "
                                  "condition, seeds apart")
        loaded.append((name, entries, labels, task_of, parsed, robots))
    (_, one, _, task_a, _, _), (_, two, _, task_b, _, _) = loaded
    if task_a != task_b:
        raise ConfigError(f"group {groups[0][0]!r} holds runs of {task_a!r} and {groups[1][0]!r} of {task_b!r}: "
                          "compare groups of one task")
    _same_names([one[0], two[0]], [f"group {groups[0][0]}", f"group {groups[1][0]}"])
    learners = [e.xcs for e in one + two]
    if episodes == 0:
        states = condition_states(learners, reliability)
    else:
        states, sampled = [], []
        for _, entries, _, task_of, parsed, robots in loaded:
            name = entries[0].robot or list(robots)[0]
            if (parsed, name) in sampled:  # the groups' runs share their options: their states once
                continue
            sampled.append((parsed, name))
            states += _sampled(task_of, parsed, robots, [name], entries[0].bits, episodes)
    return group_differences([e.xcs for e in one], [e.xcs for e in two], one[0].bits, one[0].actions, states,
                             groups=(groups[0][0], groups[1][0]), reliability=reliability, correction=correction)
