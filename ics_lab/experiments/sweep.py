"""A sweep: every (teacher, setting, seed) combination as an independent run, in parallel, resumable.

A *setting* is one point of the grid over options (``--grid xcs.N=400,800``); without
a grid there is one setting. The output folder holds:

- ``sweep.json``: what the sweep is; written first. A folder holding another sweep
  (or a single run's results) is refused, so nothing there is lost.
- ``runs/<name>/``: each run's files (``results.parquet``/``.csv``, ``population.npz``
  (one ``population-ROBOT.npz`` per robot in a run of several),
  ``run.rrd`` when recorded, and ``run.json`` last: its presence marks a finished run).
  Running the same sweep again keeps the finished runs and redoes the others.
- ``results.parquet``/``.csv``: every run's rows with the option columns;
  ``summary``, ``tests`` (pairwise Mann-Whitney U), ``curves.png`` and ``effort.png``
  (see ``ics_lab.experiments.compare``).

Runs are computed in worker processes (``local``) or as Ray tasks (``ray``), each in a
temporary folder; the worker hands back the files and this process writes them, each
atomically. A run's numbers depend on its spec alone, so they are the same whatever
the backend and the number of workers.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import sys
import tempfile
import time
import traceback
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Iterator

import ics_lab
from ics_lab.display.records import DEFAULT_IMAGE_INTERVAL
from ics_lab.errors import ConfigError, IcsLabError, UnknownNameError, did_you_mean
from ics_lab.experiments.run import MARKERS, RunSpec, build, run, task_options, xcs_overrides
from ics_lab.files import atomic_path, write_text_atomic
from ics_lab.plugins import teacher_parts

SWEEP_FORMAT = 1
BACKENDS = ("local", "ray")
RECORD_CHOICES = ("none", "first", "all")
OUTPUTS = ("results.parquet", "results.csv", "summary.parquet", "summary.csv", "tests.parquet", "tests.csv",
           "curves.png", "effort.png", "steps.png", "system_error.png")  # the last two: ics-lab reproduce's
SCRATCH = ".scratch"  # local workers compute their runs here; cleared when a sweep starts

# Grid dimensions and option columns: name -> (RunSpec field, type, help).
SPEC_OPTIONS: dict[str, tuple[str, type, str]] = {
    "teaching.budget": ("teachings", int, "teaching budget (-1: no limit)"),
    "teaching.steps": ("steps_per_teaching", int, "steps of one teaching"),
    "teaching.trigger": ("trigger", str, "when to teach: paper, covering, any"),
    "teaching.condition": ("taught_condition", str, "taught rules specific or general"),
    "teaching.prediction": ("taught_prediction", float, "initial prediction of taught rules"),
    "teaching.error": ("taught_error", float, "initial error of taught rules"),
    "teaching.fitness": ("taught_fitness", float, "initial fitness of taught rules"),
    "covering": ("covering", str, "autonomous covering: random or similar"),
}
GRID_HELP = ", ".join(SPEC_OPTIONS) + ", xcs.NAME (an XCS parameter), task.NAME (a task option)"


def _convert(task: str, name: str, text: str) -> tuple[str, Any]:
    """One grid value: (the dimension's canonical name, the typed value)."""
    if name in SPEC_OPTIONS:
        _, kind, _ = SPEC_OPTIONS[name]
        try:
            value = kind(text)
        except ValueError:
            raise ConfigError(f"--grid {name}={text}: {text!r} is not a{'n' if kind is int else ''} "
                              f"{kind.__name__}") from None
        if name == "teaching.budget" and value < 0:
            value = None
        return name, value
    try:
        if name.startswith("xcs."):
            key = name[4:]
            return name, xcs_overrides([f"{key}={text}"])[key]
        if name.startswith("task."):
            key = name[5:]
            return name, task_options(task, [f"{key}={text}"])[key]
    except IcsLabError as exc:
        raise type(exc)(f"--grid {name}={text}: {exc}") from None
    raise UnknownNameError(f"--grid {name}=...: unknown option {name!r}; "
                           f"{did_you_mean(name, list(SPEC_OPTIONS) + ['xcs.', 'task.'])}; grid options are "
                           f"{GRID_HELP}")


def parse_grid(task: str, pairs: list[str]) -> dict[str, list]:
    """``["xcs.N=400,800", "task.arena=square,lshape"]`` -> {"xcs.N": [400, 800], ...}, typed and checked."""
    grid: dict[str, list] = {}
    for pair in pairs:
        if "=" not in pair:
            raise ConfigError(f"--grid {pair!r} is not NAME=V1,V2,... (e.g. --grid xcs.N=400,800)")
        name, values = pair.split("=", 1)
        name = name.strip()
        texts = [v.strip() for v in values.split(",") if v.strip()]
        if not texts:
            raise ConfigError(f"--grid {pair!r} has no values: give NAME=V1,V2,...")
        if name in grid:
            raise ConfigError(f"--grid {name} is given twice: list all its values once (NAME=V1,V2,...)")
        converted = [_convert(task, name, t)[1] for t in texts]
        if len(set(map(repr, converted))) < len(converted):
            raise ConfigError(f"--grid {pair!r} repeats a value")
        grid[name] = converted
    return grid


def apply_option(spec: RunSpec, name: str, value: Any) -> RunSpec:
    if name in SPEC_OPTIONS:
        return replace(spec, **{SPEC_OPTIONS[name][0]: value})
    if name.startswith("xcs."):
        return replace(spec, xcs={**spec.xcs, name[4:]: value})
    return replace(spec, task_options={**spec.task_options, name[5:]: value})


def option_values(spec: RunSpec, grid_names) -> dict[str, Any]:
    """The option columns of a run: the teaching options, and every XCS parameter or
    task option that the sweep sets (on the command line or in its grid)."""
    values: dict[str, Any] = {name: getattr(spec, SPEC_OPTIONS[name][0])
                              for name in ("teaching.budget", "teaching.steps", "teaching.trigger",
                                           "teaching.condition", "covering")}
    for name in grid_names:
        if name in SPEC_OPTIONS:
            values[name] = getattr(spec, SPEC_OPTIONS[name][0])
    for key in sorted(spec.xcs):
        values[f"xcs.{key}"] = spec.xcs[key]
    for key in sorted(spec.task_options):
        values[f"task.{key}"] = spec.task_options[key]
    return values


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._=+,-]+", "_", text)


@dataclass(frozen=True)
class Job:
    """One run of a sweep: where its files go, and how it is made."""

    name: str  # its folder under runs/
    spec: RunSpec
    setting: str  # the grid point as text ("" without a grid)
    record: bool = False
    image_interval: int = DEFAULT_IMAGE_INTERVAL


@dataclass
class Sweep:
    """Teachers x grid settings x seeds over one base spec (task, problems, learner and teaching options)."""

    base: RunSpec
    teachers: tuple[str, ...]
    seeds: int
    grid: dict[str, list] = field(default_factory=dict)
    record: str = "none"  # none, first (seed 0 of every teacher and setting) or all
    image_interval: int = DEFAULT_IMAGE_INTERVAL

    def __post_init__(self) -> None:
        named = ["+".join(teacher_parts(t)) for t in self.teachers if t.strip()]  # as RunSpec spells them
        if not named:
            raise ConfigError("--teachers is empty: name at least one teacher, e.g. none,oracle")
        twice = sorted({t for t in named if named.count(t) > 1})
        if twice:
            raise ConfigError(f"--teachers names {', '.join(twice)} more than once: name each teacher once "
                              "(--seeds sets the runs per teacher)")
        self.teachers = tuple(named)
        if not isinstance(self.seeds, int) or self.seeds < 1:
            raise ConfigError(f"--seeds {self.seeds!r} is invalid: use an integer >= 1")
        if self.record not in RECORD_CHOICES:
            raise ConfigError(f"--record {self.record!r}: use one of {', '.join(RECORD_CHOICES)}")
        if self.image_interval < 0:
            raise ConfigError(f"--image-interval {self.image_interval}: use 0 (no images) or more steps")

    def settings(self) -> list[tuple[str, dict[str, Any]]]:
        """The grid points as (label, {dimension: value}), in command-line order."""
        points: list[dict[str, Any]] = [{}]
        for name, values in self.grid.items():
            points = [{**p, name: v} for p in points for v in values]
        return [(" ".join(f"{k}={v}" for k, v in p.items()), p) for p in points]

    def jobs(self) -> list[Job]:
        jobs = []
        for label, point in self.settings():
            base = self.base
            for name, value in point.items():
                base = apply_option(base, name, value)
            base = replace(base, label=_safe(label.replace(" ", ",")) if label else "")
            for teacher in self.teachers:
                for seed in range(self.seeds):
                    spec = replace(base, teacher=teacher, seed=seed)
                    name = _safe(f"{teacher}{'-' + base.label if base.label else ''}-s{seed}")
                    record = self.record == "all" or (self.record == "first" and seed == 0)
                    jobs.append(Job(name, spec, label, record, self.image_interval))
        names = [j.name for j in jobs]
        if len(set(names)) < len(names):
            raise ConfigError("two runs of this sweep would share a folder name: make the teacher specs and grid "
                              "values differ by more than punctuation")
        return jobs

    def identity(self) -> dict[str, Any]:
        """What sweep.json holds: everything that decides the runs' files (a RunSpec field
        added by a later ics-lab makes an older folder another sweep's: --force, or a new
        folder)."""
        base = asdict(self.base)
        for key in ("teacher", "seed", "label"):
            base.pop(key)
        return {"format": SWEEP_FORMAT, "task": self.base.task, "teachers": list(self.teachers),
                "seeds": self.seeds, "grid": self.grid, "base": base, "record": self.record,
                "image_interval": self.image_interval}

    def check(self) -> None:
        """Build one run of every teacher and setting: a mistake shows now, not after minutes of runs."""
        seen = set()
        for job in self.jobs():
            key = (job.spec.teacher, job.setting)
            if key not in seen:
                seen.add(key)
                try:
                    build(job.spec, teacher_option="--teachers")[0].close()
                except IcsLabError as exc:
                    if not job.setting:
                        raise
                    raise type(exc)(f"--grid setting {job.setting}: {exc}") from None


# -- the output folder ----------------------------------------------------------------


def claim_sweep_folder(out: Path, sweep: Sweep, force: bool) -> None:
    """Make ``out`` this sweep's folder: new, or holding this same sweep (then it resumes).

    Another sweep's folder, or a folder with a single run's results, is refused before
    anything is written; ``force`` clears ``out`` of the files a sweep writes first.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a folder; pass a folder path")
    identity = json.loads(json.dumps(sweep.identity()))  # as it reads back from the file
    marker = out / "sweep.json"
    if not force:
        if marker.is_file():
            try:
                held = json.loads(marker.read_text())
            except (OSError, ValueError) as exc:
                raise ConfigError(f"{marker}: not a readable sweep description ({exc}); pass another --out, "
                                  "or --force to replace it") from None
            held.pop("ics_lab_version", None)  # a newer ics-lab may go on with an older sweep
            if held != identity:
                raise ConfigError(f"--out {out}: holds another sweep's results ({_difference(held, identity)}); "
                                  "pass another folder, or --force to replace them")
        elif [m for m in MARKERS if (out / m).exists()] or (out / "runs").exists():
            raise ConfigError(f"--out {out}: already holds results that are not this sweep's; pass another folder, "
                              "or --force to replace them")
    try:
        out.mkdir(parents=True, exist_ok=True)
        if force:
            for name in (*OUTPUTS, "sweep.json", *MARKERS):
                (out / name).unlink(missing_ok=True)
            shutil.rmtree(out / "runs", ignore_errors=True)
        shutil.rmtree(out / SCRATCH, ignore_errors=True)  # what a killed sweep was computing
        for leftover in out.glob("runs/*/.*.tmp"):  # a write cut short by a kill
            leftover.unlink(missing_ok=True)
        if not marker.is_file():
            write_text_atomic(marker, json.dumps({"ics_lab_version": ics_lab.__version__, **identity}, indent=2)
                              + "\n")
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot write there ({exc.strerror}); pass a writable folder") from None


def _difference(held: dict, wanted: dict) -> str:
    held = {k: v for k, v in held.items() if k != "ics_lab_version"}
    for key in wanted:
        if held.get(key) != wanted[key]:
            if isinstance(wanted[key], dict) and isinstance(held.get(key), dict):
                inner = [k for k in wanted[key] if held[key].get(k) != wanted[key][k]]
                if inner:
                    k = inner[0]
                    name = k if key == "base" else f"{key}.{k}"  # base: the options the runs share
                    return f"{name} is {held[key].get(k)!r} there, {wanted[key][k]!r} here"
            return f"{key} is {held.get(key)!r} there, {wanted[key]!r} here"
    return "its sweep.json differs"


def finished(folder: Path, job: Job) -> bool:
    """Whether ``folder`` holds the complete files of exactly this run."""
    try:
        meta = json.loads((folder / "run.json").read_text())
    except (OSError, ValueError):
        return False
    if meta.get("spec") != json.loads(json.dumps(asdict(job.spec))):
        return False
    if meta.get("ics_lab_version") != ics_lab.__version__:  # another version's numbers: redo, do not mix
        return False
    populations = [robot.get("population") for robot in meta.get("robots", [])]
    if not populations or not all(populations):
        return False
    needed = ["results.parquet", *populations] + (["run.rrd"] if job.record else [])
    return all((folder / name).is_file() for name in needed)


def store(folder: Path, files: dict[str, bytes]) -> None:
    """Write a run's files, each atomically; run.json last, so that it marks a complete run."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "run.json").unlink(missing_ok=True)
    for stale in folder.iterdir():  # files of an earlier attempt that this one does not have
        if stale.is_file() and stale.name not in files:
            stale.unlink()
    for name in sorted(files, key=lambda n: n == "run.json"):
        with atomic_path(folder / name) as tmp:
            Path(tmp).write_bytes(files[name])


# -- running ----------------------------------------------------------------------------


def execute(job: Job, scratch: str | None = None) -> dict[str, bytes]:
    """Compute one run in a temporary folder (under ``scratch``, or the system's) and hand
    back its files (runs in a worker)."""
    if scratch is not None:
        Path(scratch).mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"{job.name}.", dir=scratch) as tmp:
        run(job.spec, tmp, record=job.record, image_interval=job.image_interval)
        return {p.name: p.read_bytes() for p in sorted(Path(tmp).iterdir()) if p.is_file()}


Outcome = tuple[Job, "dict[str, bytes] | None", "str | None"]  # files, or the error text


def _local(jobs: list[Job], workers: int, scratch: str, started: Callable[[Job], None]) -> Iterator[Outcome]:
    if workers == 1:  # in this process: no start-up cost
        for job in jobs:
            started(job)
            try:
                yield job, execute(job, scratch), None
            except Exception as exc:  # noqa: BLE001 - a failed run is reported, the others go on
                yield job, None, _error_text(exc)
        return
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    context = multiprocessing.get_context("spawn")  # no state of this process leaks into the runs
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=context)
    queue = list(jobs)
    pending: dict = {}

    def fill() -> None:  # a job is submitted when a worker is free: "running" is exact
        while queue and len(pending) < workers:
            job = queue.pop(0)
            pending[pool.submit(execute, job, scratch)] = job
            started(job)

    try:
        fill()
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            finished_jobs = [(pending.pop(f), f) for f in sorted(done, key=lambda f: jobs.index(pending[f]))]
            try:
                fill()  # before the results are written: the workers do not wait for this process
            except BrokenProcessPool:
                pass  # reported below, with the jobs that did not run
            for job, future in finished_jobs:
                try:
                    yield job, future.result(), None
                except BrokenProcessPool:
                    yield job, None, "a worker process died while running this run (out of memory?)\n"
                except Exception as exc:  # noqa: BLE001
                    yield job, None, _error_text(exc)
            if getattr(pool, "_broken", False):
                for job in list(pending.values()) + queue:
                    yield job, None, "not run: a worker process died (out of memory?); run the sweep again\n"
                return
    except BaseException:  # an interrupt: stop the workers now, the finished runs are already written
        for process in list(getattr(pool, "_processes", {}).values()):
            process.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _import_ray():
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # nothing is sent anywhere
    try:
        import ray
    except ImportError:
        raise IcsLabError("--backend ray needs Ray: pip install 'ics-lab[ray]' (or pip install ray); "
                          "the local backend needs nothing more") from None
    return ray


def _ray(jobs: list[Job], workers: int, address: str | None, started: Callable[[Job], None]) -> Iterator[Outcome]:
    ray = _import_ray()
    started_here = not ray.is_initialized()
    if started_here:
        options = {"address": address} if address else {"num_cpus": workers}
        try:
            ray.init(include_dashboard=False, log_to_driver=False, logging_level="ERROR",
                     configure_logging=True, **options)
        except Exception as exc:  # noqa: BLE001 - Ray's own errors, named for the user
            raise IcsLabError(f"--backend ray: cannot start or reach Ray"
                              f"{' at ' + address if address else ''} ({exc})") from None
    if address:  # as many runs at once as the cluster has cores
        workers = max(1, int(ray.cluster_resources().get("CPU", workers)))
    remote = ray.remote(num_cpus=1, max_retries=0)(execute)
    queue = list(jobs)
    refs: dict = {}
    try:
        while queue or refs:
            while queue and len(refs) < workers:  # a window of running tasks: "running" is exact
                job = queue.pop(0)
                refs[remote.remote(job)] = job
                started(job)
            done, _ = ray.wait(list(refs), num_returns=1)
            for ref in done:
                job = refs.pop(ref)  # and the object store may let the files go
                try:
                    yield job, ray.get(ref), None
                except Exception as exc:  # noqa: BLE001 - a RayTaskError wraps the run's own error
                    cause = getattr(exc, "cause", None)
                    yield job, None, _error_text(cause if isinstance(cause, BaseException) else exc)
    except BaseException:
        for ref in refs:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started_here:  # a Ray this sweep started ends with it; a cluster or a caller's Ray stays
            ray.shutdown()


def _error_text(exc: BaseException) -> str:
    return "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))


class Progress:
    """One line on stderr: runs done, running and left, elapsed time and an estimate of the rest."""

    def __init__(self, total: int, kept: int, workers: int, stream=None, quiet: bool = False) -> None:
        self.total, self.kept, self.workers = total, kept, workers
        self.done = kept
        self.running = 0
        self.failed = 0
        self.stream = stream or sys.stderr
        self.quiet = quiet
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.start = time.perf_counter()
        self._last_line = ""

    def started(self) -> None:
        self.running += 1
        if self.done == self.kept:  # the first runs going: show them; later, finishing runs show the line
            self._show()

    def finished(self, ok: bool) -> None:
        self.running -= 1
        self.done += 1
        self.failed += 0 if ok else 1
        self._show(force=True)

    def line(self) -> str:
        elapsed = time.perf_counter() - self.start
        computed = self.done - self.kept
        left = self.total - self.done - self.running
        text = f"runs: {self.done}/{self.total} done, {self.running} running, {left} left"
        if self.failed:
            text += f", {self.failed} failed"
        text += f"; {_clock(elapsed)} elapsed"
        if computed and self.done < self.total:
            per_run = elapsed * min(self.workers, self.total - self.kept) / computed
            text += f", about {_clock(per_run * (left + self.running / 2) / self.workers)} to go"
        return text

    def _show(self, force: bool = False) -> None:
        if self.quiet:
            return
        line = self.line()
        if self.tty:
            print("\r" + line.ljust(len(self._last_line)), end="", file=self.stream, flush=True)
        elif force:  # a log file gets a line per finished run
            print(line, file=self.stream, flush=True)
        self._last_line = line

    def close(self) -> None:
        if self.tty and not self.quiet:
            print(file=self.stream, flush=True)


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'s' if n != 1 else ''}"


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}" if seconds >= 3600 else \
        f"{seconds // 60}:{seconds % 60:02d}"


@dataclass
class SweepResult:
    jobs: list[Job]
    kept: int  # finished runs found in the folder and kept
    computed: int
    seconds: float


def execute_sweep(sweep: Sweep, out: Path, *, workers: int | None = None, backend: str = "local",
                  address: str | None = None, force: bool = False, quiet: bool = False,
                  stream=None) -> SweepResult:
    """Run every run of ``sweep`` not already finished in ``out``; raises if any failed."""
    if backend not in BACKENDS:
        raise UnknownNameError(f"--backend {backend!r}: {did_you_mean(backend, list(BACKENDS))}")
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers {workers}: use an integer >= 1, or leave it out for one per core")
    if address and backend != "ray":
        raise ConfigError("--ray-address needs --backend ray")
    if backend == "ray":
        _import_ray()  # a missing Ray shows before anything is written
    jobs = sweep.jobs()
    sweep.check()
    out = Path(out)
    claim_sweep_folder(out, sweep, force)
    runs = out / "runs"
    todo = [job for job in jobs if not finished(runs / job.name, job)]
    kept = len(jobs) - len(todo)
    workers = workers or os.cpu_count() or 1
    workers = max(1, min(workers, len(todo))) if backend == "local" else workers
    progress = Progress(len(jobs), kept, workers, stream=stream, quiet=quiet)
    if not quiet:
        where = f"the Ray cluster at {address}" if address else \
            f"{workers} {'Ray ' if backend == 'ray' else ''}worker{'s' if workers > 1 else ''}"
        plan = f"{len(todo)} to run on {where}" if todo else "nothing to run"
        print(f"{len(jobs)} runs ({_count(len(sweep.teachers), 'teacher')} x {_count(len(sweep.settings()), 'setting')}"
              f" x {_count(sweep.seeds, 'seed')} x {sweep.base.problems} problems), {kept} already finished; {plan}",
              file=stream or sys.stderr, flush=True)
    start = time.perf_counter()
    failures: list[tuple[Job, str]] = []
    outcomes = _ray(todo, workers, address, lambda job: progress.started()) if backend == "ray" else \
        _local(todo, workers, str(out / SCRATCH), lambda job: progress.started())
    try:
        for job, files, error in outcomes:
            folder = runs / job.name
            if files is not None:
                store(folder, files)
            else:
                folder.mkdir(parents=True, exist_ok=True)
                (folder / "run.json").unlink(missing_ok=True)
                write_text_atomic(folder / "error.txt", error or "unknown error\n")
                failures.append((job, error or ""))
            progress.finished(files is not None)
    finally:
        progress.close()
        shutil.rmtree(out / SCRATCH, ignore_errors=True)
    seconds = time.perf_counter() - start
    if failures:
        first_job, first_error = failures[0]
        last_line = first_error.strip().splitlines()[-1] if first_error.strip() else "unknown error"
        raise IcsLabError(f"{len(failures)} of {len(jobs)} runs failed (the first: {first_job.name}: {last_line}); "
                          f"each failed run's folder under {runs} holds error.txt. The {len(jobs) - len(failures)} "
                          "finished runs are kept: fix the cause and run the same command again to redo the rest")
    return SweepResult(jobs, kept, len(todo), seconds)
