"""Rule tables at work (``ics-lab rules`` and ``--init-rules``): rules read from a table or a
saved population with their names, ordered, compacted and judged on the task,
their basic rules found across runs, and recycled as a new run's initial rules.

A *source* is a rule table (Parquet, CSV or text written by ``rules export``), a population
file, or a run folder; a population takes its bit and action names, task and options from
its run's run.json, or from ``task`` where there is none.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ics_lab.errors import ConfigError, IcsLabError
from ics_lab.mining import rules as rule_tables
from ics_lab.mining.basic import BasicRule, basic_rules
from ics_lab.mining.compaction import METHODS, Compacted, agreement, cra, quick_filter
from ics_lab.mining.recycling import map_rules
from ics_lab.mining.rules import RuleTable
from ics_lab.plugins import load_task
from ics_lab.store.populations import load_rules
from ics_lab.task import Task
from ics_lab.xcs import XCS, XCSConfig

SORTS = ("strength", "numerosity", "fitness", "prediction", "experience", "specificity")


def _written_by_us(path: Path) -> bool:
    """Whether a file reads back as a rule table (one that ics-lab wrote: its header says so)."""
    try:
        rule_tables.read(path)
    except (IcsLabError, OSError):
        return False
    return True


# -- show ------------------------------------------------------------------------------------

def ordered(table: RuleTable, sort: str = "strength") -> list:
    """The table's rules in the order ``sort`` names (``SORTS``; strongest first by default)."""
    if sort not in SORTS:
        raise ConfigError(f"--sort {sort!r}: use one of {', '.join(SORTS)}")
    keys = {"strength": lambda r: -r.numerosity * r.fitness, "numerosity": lambda r: -r.numerosity,
            "fitness": lambda r: -r.fitness, "prediction": lambda r: -r.prediction,
            "experience": lambda r: -r.experience, "specificity": lambda r: r.specificity}
    return sorted(table.rules, key=lambda r: (keys[sort](r), r.condition, r.action))


def export(table: RuleTable, out: str | Path, fmt: str | None = None, force: bool = False) -> str:
    """Write the table; returns the format written."""
    out = Path(out)
    if out.is_dir():
        raise ConfigError(f"--out {out}: is a folder; give a file (.parquet, .csv, .txt or .rules)")
    if out.exists() and not force and not _written_by_us(out):
        raise ConfigError(f"--out {out}: the file exists and is not a rule table that ics-lab wrote; give another "
                          "file, or --force to replace it")
    return rule_tables.write(table, out, fmt)


# -- states, learners and evaluation ---------------------------------------------------------

def _task_for(table: RuleTable, options: dict[str, Any] | None = None) -> tuple[Task, int]:
    """The table's task (with its options, or ``options``) and the index of its robot of the table's bits."""
    if not table.task:
        raise ConfigError(f"{table.source}: the table names no task; give a table written from a run")
    task = load_task(table.task)(np.random.default_rng(0), **(table.task_options if options is None else options))
    index = next((i for i, r in enumerate(task.robots) if tuple(r.bit_names) == table.bits), None)
    if index is None:
        task.close()
        raise ConfigError(f"{table.source}: task {table.task!r} with these options has no robot of the table's "
                          f"{len(table.bits)} bits; give the options the rules were learned with")
    return task, index


def states_for(table: RuleTable, episodes: int = 4, seed: int = 12345, kind: str = "teacher"
               ) -> tuple[list[np.ndarray], str]:
    """The states to judge the table's rules on, and what they are: every state of a task
    that lists them (Woods2's cells), else the sensor states ``ics-lab agree`` samples
    (``kind`` teacher: of the task's scripted teacher and random actions; learned: of the
    table's own greedy episodes)."""
    from ics_lab.populations.evaluate import STATES, sample_states, states_met
    from ics_lab.populations.policies import RuleSet
    from ics_lab.runs.run import RunSpec

    task, index = _task_for(table)
    try:
        every = task.states(index)
    finally:
        task.close()
    if every is not None:
        return list(every), (f"every state {table.task} lists ({len(every)}, of which "
                             f"{len({s.tobytes() for s in every})} distinct)")
    if kind not in STATES:
        raise ConfigError(f"--states {kind!r}: use {' or '.join(STATES)}")
    spec = RunSpec(table.task, task_options=table.task_options)
    if kind == "learned":
        states = states_met(spec, RuleSet(table), episodes=episodes, seed=seed, robot=index)
        where = f"met in {episodes} greedy episodes of the full population"
    else:
        states = sample_states(spec, episodes=episodes, seed=seed, robot=index)
        where = f"sampled in {episodes} episodes"
    return states, f"{len(states)} sensor states {where} ({len({s.tobytes() for s in states})} distinct)"


def coverer_for(name: str) -> Any:
    from ics_lab.ics.covering import COVERINGS

    return COVERINGS.get(name, COVERINGS["random"])()


def learner_for(table: RuleTable, bits: tuple[str, ...], actions: tuple[str, ...], target: str) -> XCS:
    """A learner holding the table's rules mapped by name onto ``bits`` and ``actions``, with the
    covering it was learned with (for greedy use: evaluation, agreement)."""
    mapped = table.with_rules(map_rules(table, bits, actions, target))
    mapped = RuleTable(mapped.task, tuple(bits), tuple(actions), mapped.rules, mapped.encoder, mapped.task_options,
                       mapped.covering, mapped.source)
    return mapped.learner(coverer=coverer_for(table.covering))


def _evaluate(table: RuleTable, episodes: int, seed: int) -> dict[str, float]:
    from ics_lab.populations.evaluate import evaluate
    from ics_lab.runs.run import RunSpec

    from ics_lab.populations.policies import RuleSet

    task, index = _task_for(table)
    name = task.robots[index].name
    task.close()
    return evaluate(RunSpec(table.task, task_options=table.task_options), RuleSet(table), episodes=episodes,
                    seed=seed)[name]


# -- compaction ------------------------------------------------------------------------------

@dataclass
class CompactionReport:
    source: str
    method: str
    compacted: Compacted
    agreement: float  # measured with the learners
    figures: dict[str, float]  # greedy episodes of the compacted set
    full_figures: dict[str, float]


def thresholds(table: RuleTable, min_experience: int | None, max_error: float | None) -> tuple[int, float]:
    """The quick filter's bounds: given, else the learner's own test of a subsumer at the
    task's XCS parameters (experience above theta_sub, error below epsilon_0)."""
    config = XCSConfig().replace(**getattr(load_task(table.task), "xcs_defaults", {})) if table.task else XCSConfig()
    return (config.theta_sub + 1 if min_experience is None else min_experience,
            config.epsilon_0 if max_error is None else max_error)


def compact(table: RuleTable, method: str, states: list[np.ndarray], min_experience: int | None = None,
            max_error: float | None = None) -> Compacted:
    if method not in METHODS:
        raise ConfigError(f"--method {method!r}: use one of {', '.join(METHODS)}")
    if not len(table):
        raise ConfigError(f"{table.source}: no rules to compact")
    if method == "cra":
        done = cra(table, states)
    else:
        least, bound = thresholds(table, min_experience, max_error)
        done = quick_filter(table, states, least, bound)
    return replace(done, table=done.table.with_rules(done.table.rules, f"{table.source} compacted by {method}"))


def compare_compactions(sources: list[str], methods: list[str], robot: str | None = None, task: str | None = None,
                        episodes: int = 4, evaluation_episodes: int = 100, seed: int = 2024,
                        min_experience: int | None = None, max_error: float | None = None,
                        states: str = "teacher") -> tuple[list[CompactionReport], str]:
    """Every source compacted by every method, judged on the same states (``states_for``'s
    ``kind``: each source's own with learned) and the same greedy episodes; returns the
    reports and what the states were."""
    if evaluation_episodes < 0:
        raise ConfigError(f"--evaluation-episodes {evaluation_episodes}: use an integer >= 0 (0: no episodes)")
    bad = [m for m in methods if m not in METHODS]
    if bad or not methods:
        raise ConfigError(f"--method {','.join(methods)!r}: use one or more of {', '.join(METHODS)}, comma-separated")
    reports, what = [], ""
    for source in sources:
        with _naming(source):
            found, what = _compactions(source, methods, robot, task, episodes, evaluation_episodes, seed,
                                       min_experience, max_error, states)
        reports += found
    if states == "learned" and len(sources) > 1:  # each source was judged on its own states
        what = f"the sensor states each full population meets in {episodes} greedy episodes of its own"
    return reports, what


@contextlib.contextmanager
def _naming(path: str | Path) -> Iterator[None]:
    """Errors about a source name it (where they do not already)."""
    try:
        yield
    except IcsLabError as exc:
        text = str(exc)
        if str(path) in text:
            raise
        raise type(exc)(f"{path}: {text}") from None


def _compactions(source: str, methods: list[str], robot: str | None, task: str | None, episodes: int,
                 evaluation_episodes: int, seed: int, min_experience: int | None, max_error: float | None,
                 kind: str = "teacher") -> tuple[list[CompactionReport], str]:
    """One source compacted by every method (``compare_compactions``)."""
    table = load_rules(source, robot, task)
    states, what = states_for(table, episodes, kind=kind)
    full = table.learner(coverer=coverer_for(table.covering))
    full_figures = _evaluate(table, evaluation_episodes, seed) if evaluation_episodes else {}
    reports = []
    for method in methods:
        done = compact(table, method, states, min_experience, max_error)
        learner = done.table.learner(coverer=coverer_for(table.covering))
        figures = _evaluate(done.table, evaluation_episodes, seed) if evaluation_episodes else {}
        reports.append(CompactionReport(source, method, done, agreement(full, learner, states), figures, full_figures))
    return reports, what


# -- basic rules -----------------------------------------------------------------------------

def find_basic(sources: list[str], robot: str | None = None, task: str | None = None, min_support: int = 2,
               reliable: bool = True, min_experience: int | None = None, max_error: float | None = None,
               compaction: str | None = None, episodes: int = 4) -> tuple[list[BasicRule], list[RuleTable]]:
    """The basic rules of the sources' rules: their reliable rules (or every rule), or their
    compacted sets (``compaction``: cra or filter)."""
    tables = []
    for source in sources:
        with _naming(source):
            tables.append(load_rules(source, robot, task))
    if len(tables) < 2:
        raise ConfigError(f"rules basic needs two or more runs (rule tables, populations or run folders), got "
                          f"{len(tables)}")
    first = tables[0]
    for source, t in zip(sources[1:], tables[1:]):
        if t.bits != first.bits or t.actions != first.actions:
            raise ConfigError(f"{source} and {sources[0]} are not of the same bits and actions: basic rules are "
                              "found among runs of one task and encoder")
    if min_support < 1:
        raise ConfigError(f"--min-support {min_support}: use an integer >= 1")
    least, bound = 0, float("inf")
    if compaction is not None:
        states, _ = states_for(first, episodes)
        tables = [compact(t, compaction, states, min_experience, max_error).table for t in tables]
    elif reliable:
        least, bound = thresholds(first, min_experience, max_error)
    return basic_rules(tables, min_support, least, bound), tables


# -- recycling -------------------------------------------------------------------------------
