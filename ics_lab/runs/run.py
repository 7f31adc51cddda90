"""One run: a task, its robots' teachers, a seed, N problems; its results table and learned populations.

The protocol is the standard one of XCS on multi-step problems: each explore
problem (random actions, learning, teaching allowed) is followed by an exploit
problem (greedy, no learning, no teaching) that measures performance.
``problems`` counts the pairs, so ``problem`` k of the table has one explore
and one exploit row per robot. Every robot has its own session (learner, teacher,
teaching budget, random streams); the driver (``ics_lab.runs.driver``) steps
them together.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import json
import re
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any
from collections.abc import Callable, Iterator, Sequence

import numpy as np

import ics_lab
from ics_lab.errors import ConfigError, IcsLabError, UnknownNameError, UsageError, did_you_mean
from ics_lab.display.records import DEFAULT_IMAGE_INTERVAL, Recorder, RunDescription
from ics_lab.runs.driver import Driver, Pacer
from ics_lab.mining.recycling import recycle
from ics_lab.store.populations import load_rules, population_entries, population_files
from ics_lab.store.results import write_table
from ics_lab.store.folders import SESSION_FILE, SNAPSHOTS, claim_run_folder, clear_run_folder, clear_snapshots, \
    snapshot_name
from ics_lab.files import FolderLock, free_space, sync_file, sync_folder, write_text_atomic
from ics_lab.provenance import computed_on, provenance
from ics_lab.ics.covering import COVERINGS
from ics_lab.ics.rgc import CONDITIONS, RuleGeneration
from ics_lab.ics.session import Session
from ics_lab.ics.triggers import TRIGGERS, PaperTiming, TeachingBudget, make_trigger
from ics_lab.options import OptionSpec, convert, split_pair
from ics_lab.plugins import load_task, load_teacher, parse_teacher, parse_teachers, teacher_parts
from ics_lab.task import Robot, Task
from ics_lab.xcs import XCS, RandomCovering, XCSConfig



def _budget(text: str) -> int | None:
    value = int(text)
    if value < -1:
        raise ValueError
    return None if value == -1 else value


class _TaskDefault:
    """A teaching option's default that the task may set (``Task.teaching_defaults``), else the
    ICS component's own: resolved when the spec is made."""

    def __repr__(self) -> str:
        return "TASK_DEFAULT"


TASK_DEFAULT = _TaskDefault()


def _teaching(default: Any, grid: str, flag: str, kind: Callable[[str], Any], help: str,
              choices: tuple = (), fallback: Any = None) -> Any:
    """A RunSpec field that is a teaching option: its default, grid name (``--grid NAME=...``),
    command-line flag, parser of its text and help, declared once here for every place
    that takes it; ``fallback``: where the default is the task's, the value without one."""
    return field(default=default, metadata={"grid": grid, "flag": flag, "kind": kind, "help": help,
                                            "choices": choices, "fallback": fallback})


_BUDGET, _RULES = TeachingBudget(), RuleGeneration()
INIT_PARAMETERS = ("keep", "reset")  # as ics_lab.mining.recycling.PARAMETERS


def _rules_file(text: str) -> str | None:
    """--init-rules FILE; ``none`` (a grid's learning from scratch) for no rules."""
    return None if text.strip().lower() in ("", "none") else text


@dataclass
class RunSpec:
    """Everything that defines a run; the same spec gives the same results, bit for bit."""

    task: str
    teacher: str = "none"
    seed: int = 0
    problems: int = 1000
    task_options: dict[str, Any] = field(default_factory=dict)
    xcs: dict[str, Any] = field(default_factory=dict)  # overrides of the task's XCS parameters
    # The teaching options. Their defaults are the ICS components' own (the paper's settings:
    # PaperTiming, TeachingBudget, RuleGeneration, Wilson's covering), written there once.
    # None: the task's own default (Task.teaching_defaults), else the paper's timing.
    trigger: str | None = _teaching(None, "teaching.trigger", "--trigger", str, "when to teach: paper (covering or "
                                    "no accurate rule), covering (fewer than theta_mna actions match), any, empty (no "
                                    "rule matches), paper_empty (no accurate rule matches)", tuple(TRIGGERS), fallback="paper")
    teachings: int | None = _teaching(TASK_DEFAULT, "teaching.budget", "--teachings", _budget,
                                      "teaching budget of each robot: a number of teachings >= 0, or -1 for no limit",
                                      fallback=_BUDGET.teachings)
    steps_per_teaching: int = _teaching(TASK_DEFAULT, "teaching.steps", "--steps-per-teaching", int,
                                        "steps of one teaching", fallback=_BUDGET.steps_per_teaching)
    taught_condition: str = _teaching(_RULES.condition, "teaching.condition", "--taught-condition", str,
                                      "taught rules fully specific, or generalised with P_hash",
                                      CONDITIONS)
    taught_prediction: float | None = _teaching(_RULES.prediction, "teaching.prediction", "--taught-prediction", float,
                                                "initial prediction of taught rules (default: the task's reward "
                                                "scale at the learner's gamma, Woods2: 1000; p_I for a task "
                                                "without a scale)")
    taught_error: float | None = _teaching(_RULES.error, "teaching.error", "--taught-error", float,
                                           "initial error of taught rules (default: epsilon_I)")
    taught_fitness: float | None = _teaching(_RULES.fitness, "teaching.fitness", "--taught-fitness", float,
                                             "initial fitness of taught rules (default: F_I)")
    covering: str = _teaching(TASK_DEFAULT, "covering", "--covering", str, "autonomous covering: Wilson's random, "
                              "or from the most similar rule", tuple(COVERINGS), fallback=RandomCovering.name)
    # Recycling: the learners start from the rules of a rule table or a population, mapped by name.
    init_rules: str | None = _teaching(None, "init.rules", "--init-rules", _rules_file,
                                       "start every learner from the rules of FILE (a rule table of ics-lab rules "
                                       "export, a population .npz or a run folder; a run folder of several robots "
                                       "gives each robot its namesake's), or each robot from its own: "
                                       "robot0=FILE+robot1=FILE; mapped by bit and action name; none: an empty "
                                       "population")
    init_parameters: str = _teaching("keep", "init.parameters", "--init-parameters", str,
                                     "with --init-rules: keep the rules' prediction, error, fitness and experience, "
                                     "or reset them to the learner's initial values", INIT_PARAMETERS)
    # Every this many problems, each robot's population is saved into the run folder's
    # snapshots/K/ (0: never), so that greedy evaluations of them show how learning went.
    snapshots: int = 0
    label: str = ""  # a sweep's setting (e.g. "xcs.N=400"), so that run ids stay unique

    def to_dict(self) -> dict[str, Any]:
        """The spec as data (run.json, sweep.json): every field, but the recycling ones and the
        snapshots where they are at their defaults, so that a run without them is written as before."""
        data = asdict(self)
        for name in ("init_rules", "init_parameters", "snapshots"):
            if data[name] == RunSpec.__dataclass_fields__[name].default:
                del data[name]
        return data

    def __post_init__(self) -> None:
        # The robots' teachers joined by + (a run's --teacher may join them by commas too).
        self.teacher = "+".join(teacher_parts(self.teacher))
        if self.trigger is None:
            self.trigger = default_trigger(self.task)
        for name in ("teachings", "steps_per_teaching", "covering"):
            if getattr(self, name) is TASK_DEFAULT:
                setattr(self, name, _task_teaching_defaults(self.task).get(
                    name, RunSpec.__dataclass_fields__[name].metadata["fallback"]))

    @property
    def run_id(self) -> str:
        return f"{self.task}-{self.teacher}{'-' + self.label if self.label else ''}-s{self.seed}"

    def validate(self) -> None:
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"--seed {self.seed!r} is invalid: use an integer >= 0")
        if not isinstance(self.problems, int) or self.problems < 1:
            raise ConfigError(f"--problems {self.problems!r} is invalid: use an integer >= 1")
        if not isinstance(self.snapshots, int) or isinstance(self.snapshots, bool) or self.snapshots < 0:
            raise ConfigError(f"--snapshots {self.snapshots!r} is invalid: use an integer K >= 1 (the populations "
                              "saved every K problems), or 0 for none")
        # The ranges are the ICS components' own checks, each given one value, so that its error
        # is the option's and names its flag.
        checks = {"teachings": TeachingBudget, "steps_per_teaching": TeachingBudget,
                  "taught_prediction": lambda prediction: RuleGeneration(prediction=prediction),
                  "taught_error": lambda error: RuleGeneration(error=error),
                  "taught_fitness": lambda fitness: RuleGeneration(fitness=fitness)}
        for name, check in checks.items():
            try:
                check(**{name: getattr(self, name)}) if check is TeachingBudget else check(getattr(self, name))
            except ConfigError as exc:
                flag = TEACHING_OPTIONS_BY_FIELD[name].metadata["flag"]
                raise ConfigError(f"{flag} {getattr(self, name)}: {exc}") from None
        if self.init_rules is None and self.init_parameters != "keep":
            raise ConfigError(f"--init-parameters {self.init_parameters} needs --init-rules FILE: it says what "
                              "becomes of the initial rules' parameters")
        for option in TEACHING_OPTIONS.values():
            value, choices = getattr(self, option.name), option.metadata["choices"]
            if choices and value not in choices:
                raise UnknownNameError(f"{option.metadata['flag']} {value!r}: {did_you_mean(str(value), list(choices))}")


def _task_teaching_defaults(task: str) -> dict[str, Any]:
    """The task's ``teaching_defaults`` ({} for a task that does not load: building the run says why)."""
    try:
        return load_task(task).teaching_defaults
    except IcsLabError:
        return {}


def default_trigger(task: str) -> str:
    """The trigger a run of ``task`` teaches with unless told otherwise: the task's
    ``teaching_defaults``, else the paper's timing (also for a task that does not load:
    building the run says why)."""
    try:
        return load_task(task).teaching_defaults.get("trigger", PaperTiming.name)
    except IcsLabError:
        return PaperTiming.name


TEACHING_OPTIONS: dict[str, dataclasses.Field] = {f.metadata["grid"]: f for f in dataclasses.fields(RunSpec)
                                                   if "grid" in f.metadata}  # by grid name
TEACHING_OPTIONS_BY_FIELD = {f.name: f for f in TEACHING_OPTIONS.values()}


def teaching_value(name: str, text: str, option: str) -> Any:
    """The value of teaching option ``name`` (its grid name) from its text; the error names
    ``option`` (how the user gave it) and what the option takes."""
    meta = TEACHING_OPTIONS[name].metadata
    try:
        value = meta["kind"](text)
    except ValueError:
        raise ConfigError(f"{option} {text!r} is invalid: {meta['help']}") from None
    if meta["choices"] and value not in meta["choices"]:
        raise UnknownNameError(f"{option} {text!r}: {did_you_mean(value, list(meta['choices']))}")
    return value


@dataclass
class RunResult:
    spec: RunSpec
    columns: dict[str, list]
    learners: list[XCS]  # one per robot
    seconds: float
    task_metrics: tuple[str, ...] = ("steps", "system_error")  # what summaries show, main one first
    robots: tuple[str, ...] = ("robot0",)
    pacer: Pacer | None = None  # with --realtime: its lag figures

    @property
    def xcs(self) -> XCS:
        """The learner of a one-robot run."""
        if len(self.learners) != 1:
            raise UsageError(f"this run has {len(self.learners)} robots: take result.learners[i]")
        return self.learners[0]


def task_options(task: str, pairs: list[str]) -> dict[str, Any]:
    """Parse ``key=value`` task options (``--option``) against the task's declared options."""
    task_cls = load_task(task)
    options: dict[str, Any] = {}
    for pair in pairs:
        key, value = split_pair(pair, "--option", "max_steps=50")
        if key not in task_cls.options:
            raise ConfigError(
                f"task {task_cls.name!r} has no option {key!r}: {did_you_mean(key, list(task_cls.options))}"
            )
        options[key] = convert(value, task_cls.options[key], f"task option {key}")
    return options


_XCS_TYPES = {"int": int, "float": float, "bool": bool, "str": str, "int | None": int}


def xcs_overrides(pairs: list[str]) -> dict[str, Any]:
    """Parse ``NAME=VALUE`` XCS parameters (``--xcs``) by the types XCSConfig declares."""
    fields = {f.name: f for f in dataclasses.fields(XCSConfig)}
    out: dict[str, Any] = {}
    for pair in pairs:
        key, value = split_pair(pair, "--xcs", "N=400")
        if key not in fields:
            raise ConfigError(f"--xcs {key}=...: unknown XCS parameter {key!r}; {did_you_mean(key, list(fields))}")
        kind = fields[key].type
        if kind == "int | None" and value.lower() == "none":
            out[key] = None
            continue
        out[key] = convert(value, OptionSpec(_XCS_TYPES.get(kind, str), None, f"XCS parameter {key}"),
                           f"--xcs {key}")
    return out


@functools.cache
def _code() -> dict[str, Any]:
    from ics_lab.plugins import plugin_sources

    return provenance(*plugin_sources())


def computed_with(spec: RunSpec | None = None) -> dict[str, Any]:
    """What a run of ``spec`` is computed with (``ics_lab.provenance``): the version and a
    fingerprint of the package and of every task and teacher plug-in the registry finds,
    taken once per process, when its first run is built (so it is the code that ran, even if
    a file is edited during the run); and, under "inputs", the SHA-256 of every file a task
    option names (a Woods2 map, an arena), so that a changed map is another run's input, and
    of every file a teacher parameter names (``teacher_inputs``: a replayed session)."""
    found = dict(_code())
    inputs = {}
    for name, value in sorted((spec.task_options if spec is not None else {}).items()):
        if isinstance(value, str) and value and Path(value).is_file():
            inputs[name] = hashlib.sha256(Path(value).read_bytes()).hexdigest()[:16]
    if spec is not None and spec.init_rules is not None:  # the initial rules are an input too
        for robot, source in init_rules_files(spec.init_rules).items():
            inputs["init_rules" if robot is None else f"init_rules.{robot}"] = _fingerprint(Path(source))
    if spec is not None:
        for key, path in teacher_inputs(spec.teacher).items():
            inputs[key] = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    if inputs:
        found["inputs"] = inputs
    return found


def teacher_inputs(text: str) -> dict[str, Path]:
    """The files that the teachers of a ``--teacher`` text read (``Teacher.input_files``), keyed
    ``teacher.PARAM`` (one spec for every robot), ``teacher.ROBOT.PARAM`` (robots named) or
    ``teacher.K.PARAM`` (the K-th of several specs in order)."""
    parts = teacher_parts(text)
    found: dict[str, Path] = {}
    for k, part in enumerate(parts):
        label = "" if len(parts) == 1 else f"{k}."
        if "=" in part.split(":", 1)[0]:
            robot, part = part.split("=", 1)
            label = f"{robot.strip()}."
        try:
            parsed = parse_teacher(part)
        except IcsLabError:  # not a teacher (the run refuses it): nothing it reads
            continue
        for param, path in load_teacher(parsed.name).input_files(parsed.params).items():
            found[f"teacher.{label}{param}"] = path
    return found


def _fingerprint(path: Path) -> str:
    """SHA-256 of a file, or of a run folder's run.json and population files ("" if there is none)."""
    digest = hashlib.sha256()
    files = [path] if path.is_file() else sorted([*path.glob("population*.npz"), *path.glob("run.json")]) \
        if path.is_dir() else []
    for file in files:
        digest.update(file.name.encode())
        digest.update(file.read_bytes())
    return digest.hexdigest()[:16] if files else ""


# ``--init-rules robot0=FILE+robot1=FILE``: a part starts where a robot's name and "=" follow a
# + or a comma, so that the + and = of run folders' names ("striker+goalkeeper-s10",
# "none-task.reward=cooperative-s10") stay inside their paths; a whole text that is a path is one.
_ROBOT_RULES = re.compile(r"[+,](?=[A-Za-z_][A-Za-z0-9_]*=)")
_ROBOT_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)=(.+)", re.S)


def init_rules_files(text: str) -> dict[str | None, str]:
    """``--init-rules`` as files by robot: ``{None: FILE}`` (one source for every robot) or
    ``{robot: FILE, ...}`` from ``robot0=FILE+robot1=FILE`` (robots not named start empty)."""
    if Path(text).exists():
        return {None: text}
    parts = [part.strip() for part in _ROBOT_RULES.split(text)]
    found = [_ROBOT_PART.fullmatch(part) for part in parts]
    if not all(found):
        return {None: text}
    files: dict[str | None, str] = {}
    for match in found:
        if match[1] in files:
            raise ConfigError(f"--init-rules {text!r} names robot {match[1]!r} twice; give each robot one source")
        files[match[1]] = match[2].strip()
    return files


def initial_rules(path: str, xcs: XCS, task: Task, robot: int, parameters: str) -> int:
    """Put the rules that ``path`` (``--init-rules``) gives robot ``robot`` into its new learner,
    mapped by name, and return how many; every error names the option and the file.

    ``path`` is one source for every robot, or ``robot0=FILE+robot1=FILE`` (a robot not named
    starts empty). A run folder of several robots gives each robot of the task its robot of the
    same name (a run folder of one robot gives every robot its rules)."""
    named = task.robots[robot]
    files = init_rules_files(path)
    names = [r.name for r in task.robots]
    unknown = [name for name in files if name is not None and name not in names]
    if unknown:
        raise UnknownNameError(f"--init-rules {path!r}: no robot named {unknown[0]!r}; this task's robots are "
                               f"{', '.join(names)}")
    source = files.get(None, files.get(named.name))
    if source is None:
        return 0
    try:
        of_robot = None
        if Path(source).is_dir() and len(population_entries(source, None)) > 1:
            held = [entry.robot for entry in population_entries(source, None)]
            if named.name not in held:
                raise ConfigError(f"a run of robots {', '.join(held)}, none named {named.name!r}: say which "
                                  f"robot starts from which, e.g. --init-rules {named.name}={source}/population-"
                                  f"{held[0]}.npz")
            of_robot = named.name
        table = load_rules(source, of_robot, task=task.name, fallback=True)
        return recycle(xcs, table, named.bit_names, named.action_names, parameters,
                       target=f"{named.name} of task {task.name!r}")
    except IcsLabError as exc:
        text = str(exc)
        text = text if text.startswith(str(source)) else f"{source}: {text}"
        raise type(exc)(f"--init-rules {text}") from None


@contextlib.contextmanager
def _task_options_named(task_cls: type[Task]) -> Iterator[None]:
    """A task's refusal of an option value ("max_steps=0 is invalid: ...") as the user's
    ``--option max_steps=0``."""
    try:
        yield
    except ConfigError as exc:
        text = str(exc)
        if any(text.startswith(f"{name}=") for name in task_cls.options):
            raise ConfigError(f"--option {text}") from None
        raise


def robot_names(spec: RunSpec) -> list[str]:
    """The names of the robots a run of ``spec`` has, without building its task."""
    task_cls = load_task(spec.task)
    with _task_options_named(task_cls):
        return list(task_cls.robot_names(**spec.task_options))


def build(spec: RunSpec, teacher_option: str = "--teacher") -> tuple[Task, list[Session], list[str]]:
    """The task, one session per robot (its learner, teacher and budget) and each robot's
    teacher spec, seeded from ``spec.seed`` alone: the task, robot 0's learner and robot
    0's teacher draw from the first three streams spawned from the seed, robot i's learner
    and teacher from the next two each (so a one-robot run draws exactly what it always did)."""
    spec.validate()
    _code()  # the code this process runs, taken before its first run starts
    task_cls = load_task(spec.task)
    root = np.random.default_rng(spec.seed)
    task_rng, *robot_rngs = root.spawn(3)
    with _task_options_named(task_cls):
        task = task_cls(task_rng, **spec.task_options)
    names = [robot.name for robot in task.robots]
    teacher_specs = parse_teachers(spec.teacher, names, teacher_option)  # errors name the option
    for _ in names[1:]:
        robot_rngs += root.spawn(2)
    try:
        config = XCSConfig().replace(**{**task_cls.xcs_defaults, **spec.xcs})
    except ConfigError as exc:
        raise ConfigError(f"{exc} (set with --xcs NAME=VALUE)") from None
    # A taught move is taken to be worth the task's top reward until its payoff says
    # otherwise (measured on Woods2: docs/ics.md, the teaching defaults).
    taught_prediction = spec.taught_prediction
    if taught_prediction is None:
        taught_prediction = task.checked_reward_scale(config.gamma)  # the scale at this gamma (None: p_I)
    sessions = []
    for i, robot in enumerate(task.robots):
        learner_rng, teacher_rng = robot_rngs[2 * i], robot_rngs[2 * i + 1]
        xcs = XCS(config, n_actions=robot.n_actions, n_bits=robot.n_bits, seed=learner_rng,
                  coverer=COVERINGS[spec.covering]())
        if spec.init_rules is not None:  # draws no random number
            try:
                initial_rules(spec.init_rules, xcs, task, i, spec.init_parameters)
            except BaseException:
                task.close()
                raise
        teacher = teacher_specs[i].build(task, teacher_rng, robot=i)
        sessions.append(Session(
            xcs, teacher,
            trigger=make_trigger(spec.trigger),
            budget=TeachingBudget(spec.teachings, spec.steps_per_teaching),
            rules=RuleGeneration(spec.taught_condition, taught_prediction, spec.taught_error, spec.taught_fitness),
            reward_scale=task.checked_reward_scale(config.gamma),
        ))
    return task, sessions, [t.text for t in teacher_specs]


BASE_COLUMNS = ("run_id", "task", "teacher", "seed", "robot", "robot_teacher", "problem", "mode", "steps", "reward",
                "system_error", "macro_size", "micro_size", "teachings", "taught_steps", "rules_inserted",
                "rules_incremented", "goal")


def table_columns(robots: Sequence[Robot]) -> dict[str, list]:
    """The empty columns of a run's tidy table: BASE_COLUMNS, with ``team`` and ``role`` after
    ``robot`` where the task's robots declare them (the task's metrics follow, added by
    ``append_rows``)."""
    names = list(BASE_COLUMNS)
    names[5:5] = [g for g in ("team", "role") if any(getattr(r, g) for r in robots)]
    return {name: [] for name in names}


def append_rows(columns: dict[str, list], metric_names: list[str], spec: RunSpec, task: Task,
                sessions: Sequence[Session], teachers: Sequence[str], problem: int, mode: str, stats: Sequence,
                goal: bool) -> tuple[list[str], list[dict[str, float]]]:
    """Append one row per robot for a problem just ended (``stats``: each robot's
    ProblemStats) to ``columns`` (made by ``table_columns``). The task's metric columns are
    added at the first call; returns their names and each robot's metrics."""
    found = []
    for i, (robot, session, teacher, st) in enumerate(zip(task.robots, sessions, teachers, stats)):
        pop = session.xcs.pop
        row = {"run_id": spec.run_id, "task": spec.task, "teacher": spec.teacher, "seed": spec.seed,
               "robot": robot.name, "team": robot.team, "role": robot.role,
               "robot_teacher": teacher, "problem": problem, "mode": mode,
               "steps": st.steps, "reward": st.reward, "system_error": st.system_error,
               "macro_size": pop.macro_size, "micro_size": pop.micro_size, "teachings": session.teachings,
               "taught_steps": session.taught_steps, "rules_inserted": st.rules_inserted,
               "rules_incremented": st.rules_incremented, "goal": goal}
        metrics = task.problem_metrics(i)
        if not metric_names:
            metric_names = list(metrics)
            for name in metric_names:
                columns[name] = []
        for name, column in columns.items():
            column.append(row[name] if name in row else metrics.get(name, float("nan")))
        found.append(metrics)
    return metric_names, found


def _protocol(spec: RunSpec, task: Task, sessions: list[Session], teachers: list[str], driver: Driver,
              progress: Callable[[int], None] | None, out: Path | None = None) -> dict[str, list]:
    """The explore/exploit problem pairs of a run: the tidy table's columns, one row per
    problem per robot; with ``spec.snapshots``, the populations saved into ``out``/snapshots/."""
    columns = table_columns(task.robots)
    metric_names: list[str] = []
    recorder = driver.recorder
    for problem in range(1, spec.problems + 1):
        for mode in ("explore", "exploit"):
            outcome = driver.run_problem(explore=(mode == "explore"), problem=problem)
            metric_names, metrics = append_rows(columns, metric_names, spec, task, sessions, teachers, problem, mode,
                                                outcome.stats, outcome.goal)
            if recorder.active:
                figures = {}
                for robot, session, stats, found in zip(task.robots, sessions, outcome.stats, metrics):
                    pop = session.xcs.pop
                    figures[robot.name] = {"steps": stats.steps, "reward": stats.reward,
                                           "system_error": stats.system_error, "macro_size": pop.macro_size,
                                           "micro_size": pop.micro_size, "teachings": session.teachings, **found}
                recorder.end_problem(problem, mode, figures)
        if spec.snapshots and problem % spec.snapshots == 0 and out is not None:
            save_snapshot(out, problem, spec.problems, task, sessions)
        if progress is not None:
            progress(problem)
    return columns


def save_snapshot(out: Path, problem: int, problems: int, task: Task, sessions: Sequence[Session]) -> None:
    """Each robot's population as it is after ``problem``, into ``out``/snapshots/K/ under the
    run's population names (a folder that ``ics-lab evaluate --policy`` reads as a population)."""
    folder = out / SNAPSHOTS / snapshot_name(problem, problems)
    with _saving(folder, out, []):  # a failed run's snapshots are cleared where it fails
        folder.mkdir(parents=True, exist_ok=True)
    for session, name in zip(sessions, population_files([r.name for r in task.robots])):
        with _saving(folder / name, out, []):
            session.xcs.save(folder / name)


def make_recorder(out: Path | None, record: bool, live: str | None, image_interval: int) -> Recorder:
    """The run's recorder: the rerun recorder writing ``out``/run.rrd and/or streaming live, or
    the one that does nothing."""
    if not record and live is None:
        return Recorder()
    if record and out is None:
        raise ConfigError("--record needs --out: the recording is written beside the results")
    from ics_lab.display.rerun import RerunRecorder

    return RerunRecorder(Path(out) / "run.rrd" if record else None, image_interval=image_interval, live=live)


def run(spec: RunSpec, out: str | Path | None = None, progress: Callable[[int], None] | None = None,
        overwrite: bool = False, record: bool = False, image_interval: int = DEFAULT_IMAGE_INTERVAL,
        live: str | None = None, realtime: float | None = None,
        announce: Callable[[str], None] | None = None, durable: bool = True) -> RunResult:
    """Run the protocol; with ``out``, write results.parquet/.csv, the populations and run.json there.

    A folder that already holds results is refused unless ``overwrite``; it is checked
    before the run starts, so a bad folder costs nothing. ``record`` also writes
    ``run.rrd`` there for the rerun viewer (camera frames every ``image_interval`` steps);
    ``live`` streams the same recording to a viewer (see ``RerunRecorder``), and
    ``announce`` is told where to point one. ``realtime`` paces the loop to the wall clock
    (``realtime`` simulated seconds per second). ``durable`` fsyncs the files (a sweep's
    workers compute in a scratch folder and leave that to the sweep, which writes them).
    """
    if spec.snapshots and out is None:
        raise ConfigError("--snapshots needs --out: the snapshots are written into the run's folder")
    task, sessions, teachers = build(spec)
    pacer = Pacer(realtime) if realtime is not None else None
    if live is not None:  # a viewer that does not listen, or a port that is taken, costs nothing
        from ics_lab.display.rerun import live_address

        live_address(live)
    created = out is not None and not Path(out).exists()  # a run that fails before writing leaves no folder
    try:
        lock = FolderLock(out).acquire() if out is not None else None  # released at the end, or by the OS
    except BaseException:
        task.close()
        raise
    failed = True
    try:
        if out is not None:
            try:
                claim_run_folder(Path(out), overwrite)
            except BaseException:
                task.close()
                raise
        result = _run(spec, task, sessions, teachers, pacer, out, progress, record, image_interval, live, announce,
                      durable)
        failed = False
        return result
    finally:
        if failed and out is not None and spec.snapshots:  # a failed run's snapshots would pass for a finished one's
            with contextlib.suppress(OSError):
                clear_snapshots(Path(out))
        if lock is not None:
            lock.release()  # removes the lock file
        if failed and created:
            with contextlib.suppress(OSError):  # only if nothing was written into it
                Path(out).rmdir()


def _run(spec: RunSpec, task: Task, sessions: list[Session], teachers: list[str], pacer: Pacer | None,
         out: str | Path | None, progress: Callable[[int], None] | None, record: bool, image_interval: int,
         live: str | None, announce: Callable[[str], None] | None, durable: bool) -> RunResult:
    recorder = make_recorder(None if out is None else Path(out), record, live, image_interval)
    if announce is not None and getattr(recorder, "live_url", None):
        announce(getattr(recorder, "web_url", None) or recorder.live_url)  # a browser's page, or the stream
    start = time.perf_counter()
    try:
        with Driver(task, sessions, recorder, pacer) as driver:
            recorder.begin_run(task, RunDescription(spec.task, spec.teacher, spec.seed, spec.problems))
            columns = _protocol(spec, task, sessions, teachers, driver, progress, None if out is None else Path(out))
        seconds = time.perf_counter() - start
        recorder.close()
    except BaseException as exc:  # a failed or interrupted run keeps its recording, ending with the reason
        recorder.fail(f"run stopped: {type(exc).__name__}: {exc}")
        raise
    finally:
        task.close()
    result = RunResult(spec, columns, [s.xcs for s in sessions], seconds, tuple(task.summary_metrics),
                       tuple(r.name for r in task.robots), pacer)
    if out is not None:
        save_run(result, Path(out), task, teachers, durable)
        if not record:  # a recording left by the run this one replaced would show the wrong run
            (Path(out) / "run.rrd").unlink(missing_ok=True)
    return result


@contextlib.contextmanager
def _saving(path: Path, out: Path, written: list[Path]) -> Iterator[None]:
    """A write of the run's files that fails (a full disk, a folder gone) is an error naming the
    file and the free space; the files this save wrote go, so that no half a run is left (a run
    folder without run.json is an unfinished run's, and readers say so)."""
    try:
        yield
    except OSError as exc:
        for file in written:
            with contextlib.suppress(OSError):
                file.unlink(missing_ok=True)
        raise IcsLabError(f"{path}: cannot write it ({exc.strerror or exc}){free_space(out)}; the run's results are not "
                          "saved: free some space, or pass another --out") from None


def save_run(result: RunResult, out: Path, task: Task, teachers: list[str], durable: bool = True) -> None:
    """Write the run's files; run.json goes last, so its presence means the run is complete.
    ``durable``: each file and the folder's entries reach the disk before run.json is
    written, and run.json before this returns."""
    out.mkdir(parents=True, exist_ok=True)
    files = population_files(result.robots)
    # a run this one replaces: its run files go (the recording and a person's session file are
    # this run's own when written: a replaced run's went when the folder was claimed)
    clear_run_folder(out, keep=("run.rrd", SESSION_FILE, *files, *([SNAPSHOTS] if result.spec.snapshots else [])))
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    with _saving(out / "results.parquet", out, written):
        written += [out / "results.parquet", out / "results.csv"]
        write_table(result.columns, out / "results", durable=durable)
    for learner, name in zip(result.learners, files):
        with _saving(out / name, out, written):
            written.append(out / name)
            learner.save(out / name)
            if durable:
                sync_file(out / name)
    if durable:
        sync_folder(out)  # the populations' names, before run.json can say the run is finished
    options = {name: result.spec.task_options.get(name, spec.default) for name, spec in task.options.items()}
    meta = {
        "ics_lab_version": ics_lab.__version__,
        "computed_with": computed_with(result.spec),
        "computed_on": computed_on(),
        "spec": result.spec.to_dict(),
        "task_options": options,  # every option of the task, defaults included
        "run_id": result.spec.run_id,
        "robots": [{"name": robot.name, "team": robot.team, "role": robot.role, "teacher": teacher,
                    "population": name, "bits": list(robot.bit_names), "actions": list(robot.action_names)}
                   for robot, teacher, name in zip(task.robots, teachers, files)],
        "xcs_config": result.learners[0].config.to_dict(),
        "seconds": round(result.seconds, 3),
    }
    if result.pacer is not None:
        meta["realtime"] = {"factor": result.pacer.factor, "lag_mean_s": result.pacer.lag_sum / max(result.pacer.steps, 1),
                            "lag_max_s": result.pacer.lag_max, "late_steps": result.pacer.late_steps}
    with _saving(out / "run.json", out, written):
        write_text_atomic(out / "run.json", json.dumps(meta, indent=2) + "\n", durable=durable)
