"""One run: a task, a teacher, a seed, N problems; its results table and learned population.

The protocol is the standard one of XCS on multi-step problems: each explore
problem (random actions, learning, teaching allowed) is followed by an exploit
problem (greedy, no learning, no teaching) that measures performance.
``problems`` counts the pairs, so ``problem`` k of the table has one explore
and one exploit row.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import ics_lab
from ics_lab.errors import ConfigError, UnknownNameError, did_you_mean
from ics_lab.display.records import DEFAULT_IMAGE_INTERVAL, MatchSet, Recorder, StepRecord
from ics_lab.experiments.results import write_table
from ics_lab.files import write_text_atomic
from ics_lab.ics.covering import SimilarityCovering
from ics_lab.ics.rgc import RuleGeneration
from ics_lab.ics.session import Session
from ics_lab.ics.triggers import TeachingBudget, make_trigger
from ics_lab.options import OptionSpec, convert
from ics_lab.plugins import load_task, parse_teacher
from ics_lab.xcs import XCS, RandomCovering, XCSConfig

COVERINGS = {"random": RandomCovering, "similar": SimilarityCovering}


@dataclass
class RunSpec:
    """Everything that defines a run; the same spec gives the same results, bit for bit."""

    task: str
    teacher: str = "none"
    seed: int = 0
    problems: int = 1000
    task_options: dict[str, Any] = field(default_factory=dict)
    xcs: dict[str, Any] = field(default_factory=dict)  # overrides of the task's XCS parameters
    trigger: str = "paper"
    teachings: int | None = 50
    steps_per_teaching: int = 3
    taught_condition: str = "specific"
    taught_prediction: float | None = None  # None: the task's reward_scale (p_I if it has none)
    taught_error: float | None = None
    taught_fitness: float | None = None
    covering: str = "random"
    label: str = ""  # a sweep's setting (e.g. "xcs.N=400"), so that run ids stay unique

    @property
    def run_id(self) -> str:
        return f"{self.task}-{self.teacher}{'-' + self.label if self.label else ''}-s{self.seed}"

    def validate(self) -> None:
        if not isinstance(self.problems, int) or self.problems < 1:
            raise ConfigError(f"--problems {self.problems!r} is invalid: use an integer >= 1")
        if self.covering not in COVERINGS:
            raise UnknownNameError(f"unknown covering {self.covering!r}: {did_you_mean(self.covering, list(COVERINGS))}")


@dataclass
class RunResult:
    spec: RunSpec
    columns: dict[str, list]
    xcs: XCS
    seconds: float
    task_metrics: tuple[str, ...] = ("steps", "system_error")  # what summaries show, main one first


def load_population(path: str | Path) -> XCS:
    """A saved population (or a run folder's population.npz), with the covering it was trained with."""
    from ics_lab.xcs.storage import read_header

    path = Path(path)
    if path.is_dir():
        path = path / "population.npz"
    name = read_header(path).get("coverer", "random")
    return XCS.load(path, coverer=COVERINGS.get(name, RandomCovering)())


def task_options(task: str, pairs: list[str]) -> dict[str, Any]:
    """Parse ``key=value`` task options (``--option``) against the task's declared options."""
    task_cls = load_task(task)
    options: dict[str, Any] = {}
    for pair in pairs:
        if "=" not in pair:
            raise ConfigError(f"task option {pair!r} is not key=value (e.g. max_steps=50)")
        key, value = pair.split("=", 1)
        if key not in task_cls.options:
            raise ConfigError(
                f"task {task_cls.name!r} has no option {key!r}: {did_you_mean(key, list(task_cls.options))}"
            )
        options[key] = convert(value, task_cls.options[key], f"task option {key}")
    return options


_XCS_TYPES = {"int": int, "float": float, "bool": bool, "str": str, "int | None": int}
MARKERS = ("results.parquet", "run.json")  # files that show a folder holds a run's results


def xcs_overrides(pairs: list[str]) -> dict[str, Any]:
    """Parse ``NAME=VALUE`` XCS parameters (``--xcs``) by the types XCSConfig declares."""
    fields = {f.name: f for f in dataclasses.fields(XCSConfig)}
    out: dict[str, Any] = {}
    for pair in pairs:
        if "=" not in pair:
            raise ConfigError(f"--xcs {pair!r} is not NAME=VALUE (e.g. --xcs N=400)")
        key, value = pair.split("=", 1)
        if key not in fields:
            raise ConfigError(f"--xcs {key}=...: unknown XCS parameter {key!r}; {did_you_mean(key, list(fields))}")
        kind = fields[key].type
        if kind == "int | None" and value.lower() == "none":
            out[key] = None
            continue
        out[key] = convert(value, OptionSpec(_XCS_TYPES.get(kind, str), None, f"XCS parameter {key}"),
                           f"--xcs {key}")
    return out


def claim_output(out: Path, overwrite: bool) -> None:
    """Make sure ``out`` can take a run's files without losing another's; creates the folder."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a folder; pass a folder path")
    held = [m for m in MARKERS if (out / m).exists()]
    if held and not overwrite:
        raise ConfigError(f"--out {out}: already holds results ({held[0]}); pass another folder, "
                          "or --force to replace them")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".ics-lab-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot write there ({exc.strerror}); pass a writable folder") from None


def build(spec: RunSpec):
    """The task, the learner and the session of a run, seeded from ``spec.seed`` alone."""
    spec.validate()
    task_cls = load_task(spec.task)
    teacher_spec = parse_teacher(spec.teacher)
    root = np.random.default_rng(spec.seed)
    task_rng, learner_rng, teacher_rng = root.spawn(3)
    task = task_cls(task_rng, **spec.task_options)
    try:
        config = XCSConfig().replace(**{**task_cls.xcs_defaults, **spec.xcs})
    except ConfigError as exc:
        raise ConfigError(f"{exc} (set with --xcs NAME=VALUE)") from None
    xcs = XCS(config, n_actions=task.n_actions, n_bits=task.n_bits, seed=learner_rng,
              coverer=COVERINGS[spec.covering]())
    teacher = teacher_spec.build(task, teacher_rng)
    # A taught move is taken to be worth the task's top reward until its payoff says
    # otherwise (measured on Woods2: see the README's teaching defaults).
    taught_prediction = spec.taught_prediction
    if taught_prediction is None:
        taught_prediction = getattr(task, "reward_scale", None)
    session = Session(
        xcs, teacher,
        trigger=make_trigger(spec.trigger),
        budget=TeachingBudget(spec.teachings, spec.steps_per_teaching),
        rules=RuleGeneration(spec.taught_condition, taught_prediction, spec.taught_error, spec.taught_fitness),
        reward_scale=getattr(task, "reward_scale", 1.0),
    )
    return task, xcs, session


def run_problem(task, session: Session, explore: bool, recorder: Recorder | None = None,
                clock: dict | None = None):
    """One problem from reset to its end; returns the session's figures and whether the goal was reached.

    With an active ``recorder``, every step is also handed to it (``clock`` counts the
    run's steps and problems for its timelines); without one, nothing is built for it.
    """
    session.begin_problem(explore)
    ts = task.reset()
    world = task.world() if session.teacher is not None and session.teacher.sees == "world" else None
    recording = recorder is not None and recorder.active
    while True:
        obs = ts.observation[0]
        action = session.step(obs.bits, obs.readings, world)
        ts = task.step((action,))
        terminal = ts.last() and ts.discount == 0.0
        if recording:
            _record(recorder, task, session, obs, action, float(ts.reward[0]), explore, clock)
        session.reward(ts.reward[0], terminal)
        if ts.last():
            return session.end_problem(terminal), terminal


def _record(recorder: Recorder, task, session: Session, obs, action: int, reward: float, explore: bool,
            clock: dict) -> None:
    """Hand the recorder this step (it copies what it keeps, and formats and sends many steps at once)."""
    xcs = session.xcs
    step = xcs.last
    pop = xcs.pop
    match = step.match_set
    if pop.version != step.version:  # classifiers deleted since the match set was formed
        match = match[pop.id[match] == step.match_ids]
    rules = MatchSet(pop, match)  # the recorder copies it at once
    clock["step"] += 1
    interval = recorder.image_interval
    image = task.image() if interval and task.has_camera and clock["step"] % interval == 0 else None
    events = list(session.events)
    alarm = task.alarm()
    if alarm:
        events.append(alarm)
    recorder.step(StepRecord(0, clock["step"], clock["problem"], "explore" if explore else "exploit",
                             clock["step"] * clock["dt"], obs.bits, task.bit_names, obs.readings, rules,
                             step.prediction_array, action, task.action_names[action], step.chosen_by, reward,
                             task.pose(), image, events, task.rays()))


def _protocol(spec: RunSpec, task, xcs, session: Session, recorder: Recorder, progress) -> dict[str, list]:
    """The explore/exploit problem pairs of a run: the tidy table's columns."""
    clock = {"step": 0, "problem": 0, "dt": getattr(getattr(task, "sim", None), "control_dt", 1.0)}
    names = ("run_id", "task", "teacher", "seed", "problem", "mode", "steps", "reward", "system_error",
             "macro_size", "micro_size", "teachings", "taught_steps", "rules_inserted", "rules_incremented",
             "goal")
    columns: dict[str, list] = {name: [] for name in names}
    metric_names: list[str] = []
    for problem in range(1, spec.problems + 1):
        clock["problem"] = problem
        for mode in ("explore", "exploit"):
            stats, goal = run_problem(task, session, explore=(mode == "explore"), recorder=recorder, clock=clock)
            row = (spec.run_id, spec.task, spec.teacher, spec.seed, problem, mode, stats.steps, stats.reward,
                   stats.system_error, xcs.pop.macro_size, xcs.pop.micro_size, session.teachings,
                   session.taught_steps, stats.rules_inserted, stats.rules_incremented, goal)
            for name, value in zip(names, row):
                columns[name].append(value)
            metrics = task.problem_metrics()
            if not metric_names:
                metric_names = list(metrics)
                for name in metric_names:
                    columns[name] = []
            for name in metric_names:
                columns[name].append(metrics.get(name, float("nan")))
            if recorder.active:
                recorder.end_problem(problem, mode, {"steps": stats.steps, "reward": stats.reward,
                                                     "system_error": stats.system_error,
                                                     "macro_size": xcs.pop.macro_size,
                                                     "micro_size": xcs.pop.micro_size,
                                                     "teachings": session.teachings, **metrics})
        if progress is not None:
            progress(problem)
    return columns


def run(spec: RunSpec, out: str | Path | None = None, progress=None, overwrite: bool = False,
        record: bool = False, image_interval: int = DEFAULT_IMAGE_INTERVAL) -> RunResult:
    """Run the protocol; with ``out``, write results.parquet/.csv, population.npz and run.json there.

    A folder that already holds results is refused unless ``overwrite``; it is checked
    before the run starts, so a bad folder costs nothing. ``record`` also writes
    ``run.rrd`` there for the rerun viewer (camera frames every ``image_interval`` steps).
    """
    task, xcs, session = build(spec)
    if out is not None:
        claim_output(Path(out), overwrite)
    recorder: Recorder = Recorder()
    if record:
        if out is None:
            raise ConfigError("--record needs --out: the recording is written beside the results")
        from ics_lab.display.rerun import RerunRecorder

        recorder = RerunRecorder(Path(out) / "run.rrd", image_interval=image_interval)
    start = time.perf_counter()
    try:
        recorder.begin_run(task, spec)
        columns = _protocol(spec, task, xcs, session, recorder, progress)
    except BaseException as exc:  # a failed or interrupted run keeps its recording, ending with the reason
        recorder.fail(f"run stopped: {type(exc).__name__}: {exc}")
        raise
    seconds = time.perf_counter() - start
    recorder.close()
    result = RunResult(spec, columns, xcs, seconds, tuple(task.summary_metrics))
    if out is not None:
        save_run(result, Path(out), task)
        if not record:  # a recording left by the run this one replaced would show the wrong run
            (Path(out) / "run.rrd").unlink(missing_ok=True)
    return result


def save_run(result: RunResult, out: Path, task) -> None:
    """Write the run's files; run.json goes last, so its presence means the run is complete."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "run.json").unlink(missing_ok=True)
    write_table(result.columns, out / "results")
    result.xcs.save(out / "population.npz")
    options = {name: result.spec.task_options.get(name, spec.default) for name, spec in task.options.items()}
    meta = {
        "ics_lab_version": ics_lab.__version__,
        "spec": asdict(result.spec),
        "task_options": options,  # every option of the task, defaults included
        "run_id": result.spec.run_id,
        "xcs_config": result.xcs.config.to_dict(),
        "seconds": round(result.seconds, 3),
    }
    write_text_atomic(out / "run.json", json.dumps(meta, indent=2) + "\n")

