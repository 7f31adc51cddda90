"""A sweep: every (teacher, setting, seed) combination as an independent run, in parallel, resumable.

A *setting* is one point of the grid over options (``--grid xcs.N=400,800``; see
``ics_lab.sweeps.grid``); without a grid there is one setting. The sweep's folder
(see ``ics_lab.store.folders``) holds ``sweep.json``, ``runs/<name>/`` (each run's
folder) and the comparison's tables and plots (``ics_lab.sweeps.compare``).

Running the same sweep again keeps the finished runs and computes the others; a finished
run that another code computed (another ics-lab version or code fingerprint, see
``ics_lab.provenance``) is computed again, and the sweep says how many and why, so a
table never mixes the numbers of two versions. The runs are computed by a backend
(``ics_lab.sweeps.backends``); this process writes their files, each atomically.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TextIO
from collections.abc import Callable

from ics_lab.display.records import DEFAULT_IMAGE_INTERVAL
from ics_lab.errors import ConfigError, IcsLabError, UnknownNameError, did_you_mean
from ics_lab.sweeps import backends
from ics_lab.store.folders import (SCRATCH, SWEEP_FILES, SWEEP_FORMAT, claim_sweep_folder, run_state, store,
                                        store_failure)
from ics_lab.sweeps.grid import apply_option, value_text
from ics_lab.sweeps.progress import Progress
from ics_lab.runs.run import RunSpec, build, computed_with
from ics_lab.files import FolderLock
from ics_lab.provenance import difference
from ics_lab.plugins import teacher_parts

RECORD_CHOICES = ("none", "first", "all")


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
    record: str = "none"  # none, first (the first seed of every teacher and setting) or all
    image_interval: int = DEFAULT_IMAGE_INTERVAL
    first_seed: int = 0  # the seeds are first_seed .. first_seed + seeds - 1 (held-out seeds: 10 and more)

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
        if not isinstance(self.first_seed, int) or self.first_seed < 0:
            raise ConfigError(f"--seeds: the first seed {self.first_seed!r} is invalid: use an integer >= 0")
        if self.record not in RECORD_CHOICES:
            raise ConfigError(f"--record {self.record!r}: use one of {', '.join(RECORD_CHOICES)}")
        if self.image_interval < 0:
            raise ConfigError(f"--image-interval {self.image_interval}: use 0 (no images) or more steps")

    def settings(self) -> list[tuple[str, dict[str, Any]]]:
        """The grid points as (label, {dimension: value}), in command-line order."""
        points: list[dict[str, Any]] = [{}]
        for name, values in self.grid.items():
            points = [{**p, name: v} for p in points for v in values]
        return [(" ".join(f"{k}={value_text(k, v)}" for k, v in p.items()), p) for p in points]

    def jobs(self) -> list[Job]:
        jobs = []
        for label, point in self.settings():
            base = self.base
            for name, value in point.items():
                base = apply_option(base, name, value)
            base = replace(base, label=_safe(label.replace(" ", ",")) if label else "")
            for teacher in self.teachers:
                for seed in range(self.first_seed, self.first_seed + self.seeds):
                    spec = replace(base, teacher=teacher, seed=seed)
                    name = _safe(f"{teacher}{'-' + base.label if base.label else ''}-s{seed}")
                    record = self.record == "all" or (self.record == "first" and seed == self.first_seed)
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
        base = self.base.to_dict()
        for key in ("teacher", "seed", "label"):
            base.pop(key)
        identity = {"format": SWEEP_FORMAT, "task": self.base.task, "teachers": list(self.teachers),
                    "seeds": self.seeds, "grid": self.grid, "base": base, "record": self.record,
                    "image_interval": self.image_interval}
        if self.first_seed:  # seeds from 0 are written as before
            identity["first_seed"] = self.first_seed
        return identity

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


def _other_code(files: dict[str, bytes], here: dict[str, Any]) -> str:
    """"" if a run's files were computed by this code, else why not (a worker or Ray node that
    runs another ics-lab, or code edited while the sweep ran)."""
    try:
        held = json.loads(files["run.json"]).get("computed_with")
    except (KeyError, ValueError, AttributeError):
        return "the run's files have no readable run.json\n"
    why = difference(held, here)
    return (f"computed by other code than this sweep's ({why}): a worker or Ray node runs another ics-lab, or "
            "the code changed during the sweep; make them one and run the sweep again\n") if why else ""


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'s' if n != 1 else ''}"


@dataclass
class SweepResult:
    jobs: list[Job]
    kept: int  # finished runs found in the folder and kept
    computed: int
    seconds: float
    redone: int = 0  # finished runs of another code, computed again


def execute_sweep(sweep: Sweep, out: Path, *, workers: int | None = None, backend: str = "local",
                  address: str | None = None, force: bool = False, quiet: bool = False,
                  stream: TextIO | None = None, then: Callable[[SweepResult], Any] | None = None) -> SweepResult:
    """Run every run of ``sweep`` not already finished in ``out`` by this code; raises if any failed.

    Everything is checked before the folder is touched. The folder is then held
    (``FolderLock``) while the sweep runs and while ``then`` (given the result: the
    comparison's tables and plots) writes: a second sweep or run on it is refused,
    naming this process.
    """
    if backend not in backends.BACKENDS:
        raise UnknownNameError(f"--backend {backend!r}: {did_you_mean(backend, list(backends.BACKENDS))}")
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers {workers}: use an integer >= 1, or leave it out for one per core")
    if address and backend != "ray":
        raise ConfigError("--ray-address needs --backend ray")
    if backend == "ray":
        backends.import_ray()  # a missing Ray shows before anything is written
    jobs = sweep.jobs()
    sweep.check()
    out = Path(out)
    stream = stream or sys.stderr
    with FolderLock(out):
        claim_sweep_folder(out, sweep.identity(), force)
        runs = out / "runs"
        here = {job.name: computed_with(job.spec) for job in jobs}
        states = {job.name: run_state(runs / job.name, job.spec.to_dict(), job.record, here[job.name]) for job in jobs}
        todo = [job for job in jobs if states[job.name] != "finished"]
        stale = [job for job in todo if states[job.name] != "missing"]
        kept = len(jobs) - len(todo)
        given = workers
        workers = workers or os.cpu_count() or 1
        workers = max(1, min(workers, len(todo))) if backend == "local" else workers
        if not quiet:
            where = f"the Ray cluster at {address}" if address else \
                f"{workers} {'Ray ' if backend == 'ray' else ''}worker{'s' if workers > 1 else ''}"
            plan = f"{len(todo)} to run on {where}" if todo else "nothing to run"
            print(f"{len(jobs)} runs ({_count(len(sweep.teachers), 'teacher')} x "
                  f"{_count(len(sweep.settings()), 'setting')} x {_count(sweep.seeds, 'seed')} x "
                  f"{sweep.base.problems} problems), {kept} already finished; {plan}", file=stream, flush=True)
            reasons: dict[str, list[str]] = {}
            for job in stale:
                reasons.setdefault(states[job.name], []).append(job.name)
            for reason, names in reasons.items():
                shown = ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")
                inputs = reason.startswith("the file of ")  # the code is the same, an input file is not
                what = "from other input files" if inputs else "by other code"
                mixed = "two inputs'" if inputs else "two codes'"
                print(f"{_count(len(names), 'finished run')} computed {what} ({reason}) "
                      f"{'are' if len(names) > 1 else 'is'} computed again, so that no table mixes {mixed} "
                      f"numbers: {shown}", file=stream, flush=True)
        if todo:  # the comparison's tables and plots are of the runs as they were: they go until rewritten
            for name in SWEEP_FILES:
                (out / name).unlink(missing_ok=True)
        progress = Progress(len(jobs), kept, stream=stream, quiet=quiet)
        start = time.perf_counter()
        failures: list[tuple[Job, str]] = []
        started = lambda job: progress.started()
        say = (lambda text: None) if quiet else (lambda text: print(text, file=stream, flush=True))
        outcomes = backends.on_ray(todo, given, address, started, say) if backend == "ray" else \
            backends.local(todo, workers, str(out / SCRATCH), started)
        try:
            with contextlib.closing(outcomes):  # an error here ends the workers too
                for job, files, error in outcomes:
                    if files is not None:
                        error = _other_code(files, here[job.name])
                        files = None if error else files
                    if files is not None:
                        store(runs / job.name, files)
                    else:
                        store_failure(runs / job.name, error or "")
                        failures.append((job, error or ""))
                    progress.finished(files is not None)
        finally:
            progress.close()
            shutil.rmtree(out / SCRATCH, ignore_errors=True)
        seconds = time.perf_counter() - start
        if failures:
            first_job, first_error = failures[0]
            last_line = first_error.strip().splitlines()[-1] if first_error.strip() else "unknown error"
            raise IcsLabError(f"{len(failures)} of {len(jobs)} runs failed (the first: {first_job.name}: "
                              f"{last_line}); each failed run's folder under {runs} holds error.txt. The "
                              f"{len(jobs) - len(failures)} finished runs are kept: fix the cause and run the same "
                              "command again to redo the rest")
        result = SweepResult(jobs, kept, len(todo), seconds, len(stale))
        if then is not None:
            then(result)
    return result
