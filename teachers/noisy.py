"""Variants of any teacher, for teachers that behave like people: wrong now and then
(``noisy``), answering some requests only (``sparse``), late (``delayed``), and the three
together (``person_like``).

Wrappers compose, outermost first: ``noisy:0.1/sparse:share=0.3/delayed:0.3/wall_follower``
is a wall follower whose advice comes 0.3 s late, for 30% of the requests, and 10% of it
wrong. ``base=`` names the wrapped teacher as well (``noisy:rate=0.2:base=oracle``); without
either, a wrapper wraps the task's scripted teacher.

Random draws: a wrapper draws from the run's teacher stream, shared with the teacher it
wraps, unless it is given a ``seed`` of its own; then its draws come from a stream of
that seed alone (derived from the run's seed, so each run still draws its own), and
changing another wrapper, or the base, changes none of them.
"""

from __future__ import annotations

import collections
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ics_lab.errors import ConfigError
from ics_lab.options import OptionSpec
from ics_lab.teacher import Teacher, View

if TYPE_CHECKING:
    from ics_lab.task import Task

_OWN_STREAM = 0x7EAC4E5  # marks the spawn key of a wrapper's own stream (see own_stream)


def own_stream(rng: np.random.Generator, seed: int, robot: int = 0) -> np.random.Generator:
    """A stream for ``seed`` (and the robot) alone, derived from the seed sequence ``rng`` was
    made from (not from its draws): the same for the same run, robot and seed, whatever else
    draws from ``rng``."""
    sequence = getattr(rng.bit_generator, "seed_seq", None)
    if not isinstance(sequence, np.random.SeedSequence):
        raise ConfigError("a wrapper's seed= needs the run's random generator to come from a seed sequence "
                          "(numpy.random.default_rng(seed)); this one does not: leave seed= out")
    return np.random.default_rng(np.random.SeedSequence(
        sequence.entropy, spawn_key=(*sequence.spawn_key, _OWN_STREAM, robot, seed)))


_BASE = OptionSpec(str, None, "the teacher to wrap (a wrapper chain too); default: the task's scripted teacher")
_SEED = OptionSpec(int, None, "a random stream of this wrapper's own (default: the run's teacher stream, shared "
                   "with its base)")


class _Wrapper(Teacher):
    """A teacher built around another one (``base``, default: the task's scripted teacher)."""

    wraps = True

    def __init__(self, task: Task, rng: np.random.Generator, robot: int = 0, **params: Any) -> None:
        super().__init__(task, rng, robot, **params)
        self.check()
        seed = getattr(self, "seed", None)
        if seed is not None:
            if seed < 0:
                raise ConfigError(f"teacher {self.name}: seed={seed} is invalid; use an integer >= 0")
            self.rng = own_stream(rng, seed, robot)
        self.inner = self._make_base(task, rng, self.base, robot)
        self.sees = self.inner.sees  # what the base sees, the wrapper sees
        if seed is not None and seed in self.chain_seeds(self.inner):
            raise ConfigError(f"teacher {self.spec or self.name}: seed={seed} is given to two wrappers of one chain, "
                              "which would draw the same numbers: give each its own seed")

    @staticmethod
    def chain_seeds(teacher: Teacher) -> list[int]:
        """The seeds of a chain's wrappers, from ``teacher`` inwards."""
        seeds = []
        while isinstance(teacher, _Wrapper):
            if getattr(teacher, "seed", None) is not None:
                seeds.append(teacher.seed)
            teacher = teacher.inner
        return seeds

    def check(self) -> None:
        """Raise ConfigError for parameters out of range."""

    def _make_base(self, task: Task, rng: np.random.Generator, name: str | None, robot: int) -> Teacher:
        from ics_lab.plugins import parse_teacher

        spec = parse_teacher(name or task.default_teacher)
        base = spec.build(task, rng, robot)
        if not base.teaches:
            raise ConfigError(
                f"task {task.name!r} has no scripted teacher to wrap: name one, e.g. {self.name}/oracle"
                if name is None else f"base teacher {spec.text!r} never teaches: wrap one that does"
            )
        return base

    def reset(self) -> None:
        self.inner.reset()

    def observe(self, view: View) -> None:
        self.inner.observe(view)

    def open(self) -> None:
        self.inner.open()

    def close(self) -> None:
        self.inner.close()


class Noisy(_Wrapper):
    """Another teacher whose advice is replaced, with probability ``rate``, by a random other action
    (which may still be another good move: on Woods2, several moves are often optimal)."""

    name = "noisy"
    summary = "a teacher (default: the task's scripted one) that errs with probability rate"
    params = {
        "rate": OptionSpec(float, 0.1, "probability that an advice is replaced by a random other action (0..1)"),
        "base": _BASE,
        "seed": _SEED,
    }

    def check(self) -> None:
        if not 0.0 <= self.rate <= 1.0:
            raise ConfigError(f"teacher noisy: rate={self.rate} is out of range; use a probability in 0..1")

    def advise(self, view: View) -> int | None:
        action = self.inner.advise(view)
        if action is None or self.n_actions < 2 or self.rng.random() >= self.rate:
            return action
        other = int(self.rng.integers(self.n_actions - 1))
        return other + (other >= action)


class Sparse(_Wrapper):
    """Another teacher that answers only some of the times it is asked (None otherwise): every
    ``every``-th request, or, with ``share``, each request with that probability."""

    name = "sparse"
    summary = "a teacher (default: the task's scripted one) that answers every k-th request, or a random share"
    params = {
        "every": OptionSpec(int, None, "answer one request in this many (>= 1; 2 unless share is given)"),
        "base": _BASE,
        "share": OptionSpec(float, None, "answer each request with this probability (0..1) instead"),
        "seed": _SEED,
    }

    def __init__(self, task: Task, rng: np.random.Generator, robot: int = 0, **params: Any) -> None:
        super().__init__(task, rng, robot, **params)
        self._asked = 0  # requests so far, over all problems

    def check(self) -> None:
        if self.share is not None:
            if self.every is not None:
                raise ConfigError(f"teacher sparse: every={self.every} and share={self.share} both say how often "
                                  "it answers; give one")
            if not 0.0 <= self.share <= 1.0:
                raise ConfigError(f"teacher sparse: share={self.share} is out of range; use a probability in 0..1")
        elif self.every is None:
            self.every = 2
        elif self.every < 1:
            raise ConfigError(f"teacher sparse: every={self.every} is invalid; use an integer >= 1")

    def advise(self, view: View) -> int | None:
        action = self.inner.advise(view)
        if self.share is not None:
            return action if self.rng.random() < self.share else None
        self._asked += 1
        return action if self._asked % self.every == 0 else None


class Delayed(_Wrapper):
    """Another teacher that answers for what it saw ``delay`` seconds ago: a person's reaction
    time. The delay is counted in the task's control steps, rounded to the nearest (half a step
    up): 0.3 s is 3 steps at 10 Hz (wall_follow), 2 at 5 Hz (soccer, 0.4 s). For the first
    steps of a problem, before anything that old was seen, it gives no advice. It wraps teachers
    that see the sensors only: a view keeps the robot's readings, not the world's state."""

    name = "delayed"
    summary = "a teacher (default: the task's scripted one) whose advice is for what it saw delay seconds ago"
    params = {
        "delay": OptionSpec(float, 0.3, "reaction time in seconds (>= 0), rounded to the task's control steps"),
        "base": _BASE,
    }

    def __init__(self, task: Task, rng: np.random.Generator, robot: int = 0, **params: Any) -> None:
        super().__init__(task, rng, robot, **params)
        if self.steps and self.inner.sees != "sensors":
            raise ConfigError(f"teacher delayed: its base {self.inner.spec!r} sees the world, and a view keeps only "
                              "the robot's readings, not the world as it was: delay a teacher that sees the "
                              "sensors (e.g. wall_follower, striker)")
        self._views: collections.deque[View] = collections.deque(maxlen=self.steps + 1)

    def check(self) -> None:
        if not (math.isfinite(self.delay) and self.delay >= 0.0):
            raise ConfigError(f"teacher delayed: delay={self.delay} is invalid; use seconds >= 0")
        dt = float(self.task.control_dt)
        self.steps = math.floor(self.delay / dt + 0.5 + 1e-9)  # half a step up, whatever the rounding of /
        if self.delay > 0 and self.steps == 0:
            raise ConfigError(f"teacher delayed: delay={self.delay} s is less than half of the {dt:g} s control "
                              f"step of task {self.task.name}, so it would not delay at all: give at least "
                              f"{dt / 2:g} s, or delay=0")

    def reset(self) -> None:
        self._views.clear()
        self.inner.reset()

    def observe(self, view: View) -> None:
        self._views.append(view)
        if len(self._views) > self.steps:  # the base has seen everything up to the view it answers for
            self.inner.observe(self._views[0])

    def advise(self, view: View) -> int | None:
        if not self._views or self._views[-1] is not view:  # asked without observe() first
            self.observe(view)
        if len(self._views) <= self.steps:
            return None
        return self.inner.advise(self._views[0])


class PersonLike(_Wrapper):
    """A scripted teacher made to behave like a person: its advice comes ``delay`` seconds late
    (``delayed``), answers each request with probability ``answers`` (``sparse:share``) and
    is wrong with probability ``wrong`` (``noisy``): ``noisy:WRONG:seed=1/sparse:share=ANSWERS:
    seed=2/delayed:DELAY/BASE``, each part with a random stream of its own (so a chain inside
    its base may not use seeds 1 and 2)."""

    name = "person_like"
    summary = "a teacher (default: the task's scripted one) late, answering a share of requests, sometimes wrong"
    params = {
        "delay": OptionSpec(float, 0.3, "reaction time in seconds, rounded to the task's control steps"),
        "answers": OptionSpec(float, 0.3, "probability that a request is answered"),
        "wrong": OptionSpec(float, 0.1, "probability that an answer is a random other action"),
        "base": _BASE,
    }

    def check(self) -> None:
        for key in ("answers", "wrong"):
            if not 0.0 <= getattr(self, key) <= 1.0:
                raise ConfigError(f"teacher person_like: {key}={getattr(self, key)} is out of range; use a "
                                  "probability in 0..1")
        if not (math.isfinite(self.delay) and self.delay >= 0.0):
            raise ConfigError(f"teacher person_like: delay={self.delay} is invalid; use seconds >= 0")
        dt = float(self.task.control_dt)
        if self.delay > 0 and math.floor(self.delay / dt + 0.5 + 1e-9) == 0:
            raise ConfigError(f"teacher person_like: delay={self.delay} s is less than half of the {dt:g} s control "
                              f"step of task {self.task.name}, so it would not delay at all: give "
                              f"person_like:delay= at least {dt / 2:g} s, or person_like:delay=0")

    def _make_base(self, task: Task, rng: np.random.Generator, name: str | None, robot: int) -> Teacher:
        chain = (f"noisy:rate={self.wrong}:seed=1/sparse:share={self.answers}:seed=2/"
                 f"delayed:delay={self.delay}/{name or task.default_teacher}")
        try:
            return super()._make_base(task, rng, chain, robot)
        except ConfigError as exc:  # say which teacher the person asked for
            raise ConfigError(f"teacher person_like: {exc}") from None

    def advise(self, view: View) -> int | None:
        return self.inner.advise(view)
