"""The one reader of a user's path into populations and rule tables: a population file, a run
folder (each robot's population, by what its run.json says), a rule table.

A path stands for populations thus: a ``.npz`` written by ``XCS.save`` is one; a run folder
written by ``ics-lab run`` holds one per robot (``population.npz`` for one robot,
``population-NAME.npz`` each for several) and a ``run.json`` naming each robot's file and its
bit and action names; a folder without ``run.json`` is read by its file names, unless it holds
the results of a run that did not finish. ``load_rules`` reads a rule table (``ics-lab rules
export``), or a population with the names that make it one.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ics_lab.errors import ConfigError, FileFormatError
from ics_lab.ics.covering import COVERINGS
from ics_lab.mining import rules as rule_tables
from ics_lab.mining.rules import RuleTable
from ics_lab.plugins import load_task
from ics_lab.xcs import XCS, RandomCovering


def population_path(path: str | Path, robot: str | None = None) -> Path:
    """The population file a path stands for: the file itself, or a run folder's (the one of
    ``robot`` where the run had several robots; run.json says which file is whose)."""
    path = Path(path)
    if not path.is_dir():
        return path
    try:
        files = {r["name"]: r["population"] for r in json.loads((path / "run.json").read_text())["robots"]}
    except (OSError, ValueError, KeyError, TypeError):  # no run.json: go by the files
        if (path / "results.parquet").is_file():
            raise FileFormatError(f"{path}: holds a run that did not finish (a results table, no run.json), so its "
                                  "population files may be another run's; run it again, or give a population file "
                                  "itself") from None
        files = {p.name.removeprefix("population-").removesuffix(".npz"): p.name
                 for p in sorted(path.glob("population-*.npz"))}
        if (path / "population.npz").is_file():
            files = {"robot0": "population.npz", **files}
    if not files:
        raise FileFormatError(f"{path}: no population here (no population.npz, and no run.json naming one); "
                              "give a run folder written by ics-lab run, or a population file")
    if robot is None:
        if len(files) > 1:
            raise ConfigError(f"{path}: a run of {len(files)} robots ({', '.join(files)}); name one (--robot "
                              f"{next(iter(files))}), give its population file, or evaluate them all with the "
                              "task options of that run (--option robots=...)")
        return path / next(iter(files.values()))
    if robot not in files:
        raise ConfigError(f"{path}: no population of robot {robot!r}; the run has {', '.join(files)}")
    return path / files[robot]


def load_population(path: str | Path, robot: str | None = None) -> XCS:
    """A saved population (or a run folder's), with the covering it was trained with."""
    from ics_lab.xcs.storage import read_header

    path = population_path(path, robot)
    name = read_header(path).get("coverer", "random")
    return XCS.load(path, coverer=COVERINGS.get(name, RandomCovering)())


def population_files(robots: tuple[str, ...] | list[str]) -> list[str]:
    """A run's population file names: population.npz for one robot, population-NAME.npz each for several."""
    return ["population.npz"] if len(robots) == 1 else [f"population-{name}.npz" for name in robots]



@dataclass
class PopulationEntry:
    """One population to compare: where it came from, whose it is, and the run that wrote it (if known)."""

    given: str  # the path as given
    file: Path
    robot: str | None  # the robot's name, where known
    run: dict[str, Any] | None  # the run.json of its folder
    xcs: XCS | None = None
    bits: tuple[str, ...] = ()
    actions: tuple[str, ...] = ()

    @property
    def task(self) -> str | None:
        return None if self.run is None else self.run.get("spec", {}).get("task")

    def record(self) -> dict[str, Any] | None:
        """Its robot's entry in run.json."""
        if self.run is None:
            return None
        return next((r for r in self.run.get("robots", []) if r.get("name") == self.robot), None)


def run_json(folder: Path) -> dict[str, Any] | None:
    """The run.json of a run folder; for a snapshot folder (RUN/snapshots/K/), its run's."""
    path = folder / "run.json"
    if not path.is_file() and folder.parent.name == "snapshots" and folder.name.isdigit():
        path = folder.parent.parent / "run.json"
    if not path.is_file():
        return None
    try:
        meta = json.loads(path.read_text())
        robots = meta["robots"]
        if not isinstance(robots, list) or not all(isinstance(r, dict) and "name" in r for r in robots):
            raise TypeError
        return meta
    except (OSError, ValueError, KeyError, TypeError):
        raise FileFormatError(f"{path}: not a run.json written by ics-lab run (unreadable or without its robots); "
                              "give the population files themselves and --task") from None


def population_entries(path: str, robot: str | None) -> list[PopulationEntry]:
    """The populations a command-line argument stands for: a population file, or a run folder's
    (every robot's, or ``robot``'s)."""
    p = Path(path)
    if not p.exists():
        raise FileFormatError(f"{path}: no such file or folder; give a population .npz or a run folder")
    if p.is_dir():
        run = run_json(p)
        if run is None:
            files = sorted(p.glob("population*.npz"))
            if (p / "results.parquet").is_file() or not files:
                population_path(p, robot)  # an unfinished run, or no population: its error says which
            names = {f.name.removeprefix("population-").removesuffix(".npz") if f.name != "population.npz"
                     else "robot0": f for f in files}
        else:
            names = {r["name"]: p / str(r.get("population", "")) for r in run["robots"]}
        if robot is not None:
            if robot not in names:
                raise ConfigError(f"{path}: no population of robot {robot!r}; the run has {', '.join(names)}")
            names = {robot: names[robot]}
        return [PopulationEntry(path, file, name, run) for name, file in names.items()]
    run = run_json(p.parent)
    record = None if run is None else next((r for r in run["robots"] if r.get("population") == p.name), None)
    if record is None:
        return [PopulationEntry(path, p, robot, None)]
    if robot is not None and record["name"] != robot:
        raise ConfigError(f"{path}: the population of {record['name']} (its run.json says), not of --robot {robot}")
    return [PopulationEntry(path, p, record["name"], run)]


def is_rule_table(path: str | Path) -> bool:
    """Whether ``path`` is a file that reads as a rule table (by its contents)."""
    p = Path(path)
    return p.is_file() and rule_tables.sniff(p) in ("parquet", "csv", "text")


def load_rules(path: str | Path, robot: str | None = None, task: str | None = None,
               options: dict[str, Any] | None = None, fallback: bool = False) -> RuleTable:
    """The rule table a source stands for (module docstring). ``task`` and ``options`` name a
    bare population's task; a source that names its own takes no other (an error), unless
    they are only a ``fallback`` (recycling rules into a task names the target task)."""
    p = Path(path)
    if not p.exists():
        raise FileFormatError(f"{path}: no such file or folder; give a rule table (.parquet, .csv, .txt), a "
                              "population .npz or a run folder")
    if p.is_file() and rule_tables.sniff(p) != "population":
        return _own_task(rule_tables.read(p), path, task, options, fallback)
    found = population_entries(str(path), robot)
    if len(found) > 1:
        raise ConfigError(f"{path}: a run of {len(found)} robots ({', '.join(e.robot for e in found)}); name one "
                          f"with --robot")
    entry = found[0]
    xcs = load_population(entry.file)
    record = entry.record()
    if entry.run is not None and record is not None and "bits" in record:
        spec = entry.run.get("spec", {})
        full = entry.run.get("task_options", {}) or {}
        return _own_task(rule_tables.from_learner(xcs, record["bits"], record["actions"], str(spec.get("task", "")),
                                                  str(full.get("encoder", "")), dict(spec.get("task_options") or {}),
                                                  source=str(path)), path, task, options, fallback)
    if task is None:
        raise ConfigError(f"{path}: no run.json says which task this population is of (and so its bit and action "
                          "names): give --task TASK")
    instance = load_task(task)(np.random.default_rng(0), **(options or {}))
    try:
        named = next((r for r in instance.robots if r.name == (entry.robot or "robot0")), instance.robots[0])
        return rule_tables.from_learner(xcs, named.bit_names, named.action_names, task,
                                        str((options or {}).get("encoder", "")),
                                        dict(options or {}), source=str(path))
    finally:
        instance.close()


def _own_task(table: RuleTable, path: str | Path, task: str | None, options: dict[str, Any] | None,
              fallback: bool) -> RuleTable:
    """A source that names its task (a rule table, a run folder's run.json) takes no --task
    or --option of another: they would be ignored, so they are an error."""
    if fallback:
        return table
    if task is not None and task != table.task:
        raise ConfigError(f"--task {task}: {path} holds rules of task {table.task!r}; leave --task out (it names the "
                          "task of a population without run.json)")
    if options:
        raise ConfigError(f"--option: {path} names its task and options itself; leave --option out (it is read for a "
                          "population without run.json)")
    return table
