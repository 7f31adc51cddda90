"""Conformance checks of tasks and teachers, as functions to call on a plug-in of your own.

    from ics_lab.checks import check_task, check_teacher
    check_task(MyTask)                 # every option set of MyTask.conformance_options
    check_task("woods2", {})           # a registered task by name, with given options
    check_teacher(MyTeacher)           # on every registered task (option set) it applies to

Each check raises ``ConformanceError`` naming the plug-in, its options and what is wrong, or
returns quietly. What they hold a plug-in to (the contracts of ``ics_lab.task`` and
``ics_lab.teacher``):

- a task's specs are dm_env specs, one per robot, with ``bits`` as 0/1 ``uint8``;
- its steps follow dm_env: FIRST with neither reward nor discount, then MID (discount 1)
  until LAST (discount 0 at a goal, 1 at the step limit) within ``max_steps``; step() after
  LAST or on a fresh task starts a problem; specs do not change; an observation handed out
  is never changed later;
- the seed fixes the trajectory, whatever the global random state (numpy's and Python's),
  and another seed gives another one;
- a bad action is an ``InputError`` that changes nothing, the random stream included;
- its declared options are its constructor's parameters, with the same defaults;
- a teacher's advice is None or an action of its robot, the same for the same seeds
  whatever the global random state; a teacher that never teaches says nothing.

tests/test_conformance.py runs them over every plug-in the registry finds.
"""

from __future__ import annotations

import contextlib
import inspect
import random
from collections.abc import Iterator
from typing import Any

import dm_env
import numpy as np
from dm_env import specs

from ics_lab import plugins
from ics_lab.errors import ConfigError, IcsLabError, InputError
from ics_lab.task import TEACHING_DEFAULTS, Task
from ics_lab.teacher import Teacher, View

PROBLEMS = 3  # problems per teacher check


class ConformanceError(IcsLabError, AssertionError):
    """A plug-in breaks its contract; the message says which, where and what."""


def _require(condition: object, where: str, message: str) -> None:
    if not condition:
        raise ConformanceError(f"{where}: {message}")


def _task_class(task: str | type[Task]) -> type[Task]:
    return plugins.load_task(task) if isinstance(task, str) else task


def _label(cls: type, options: dict[str, Any]) -> str:
    text = ",".join(f"{k}={v}" for k, v in options.items()) or "defaults"
    return f"task {getattr(cls, 'name', cls.__name__)!r} ({text})"


@contextlib.contextmanager
def made(cls: type[Task], options: dict[str, Any], seed: int = 0) -> Iterator[Task]:
    """A task built as a run builds it, closed afterwards."""
    task = cls(np.random.default_rng(seed), **options)
    try:
        yield task
    finally:
        task.close()


def random_actions(task: Task, rng: np.random.Generator) -> tuple[int, ...]:
    return tuple(int(rng.integers(spec.num_values)) for spec in task.action_spec())


def snapshot(ts: dm_env.TimeStep) -> tuple:
    """A TimeStep as plain copies (for comparing trajectories)."""
    reward = None if ts.reward is None else np.array(ts.reward, copy=True)
    return (ts.step_type, reward, ts.discount,
            tuple({k: np.array(v, copy=True) for k, v in obs.items()} for obs in ts.observation))


def same(a: tuple, b: tuple) -> bool:
    """Two snapshots are the same step."""
    if a[0] != b[0] or a[2] != b[2] or (a[1] is None) != (b[1] is None):
        return False
    if a[1] is not None and not np.array_equal(a[1], b[1]):
        return False
    return all(x.keys() == y.keys() and all(np.array_equal(x[k], y[k]) for k in x) for x, y in zip(a[3], b[3]))


@contextlib.contextmanager
def scrambled(seed: int) -> Iterator[None]:
    """The global RNGs (numpy's and Python's) seeded with ``seed``, and restored afterwards:
    a plug-in that draws from them gives different results under different seeds."""
    saved = np.random.get_state(), random.getstate()
    np.random.seed(seed)
    random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(saved[0])
        random.setstate(saved[1])


def _observations(task: Task, observations: tuple, where: str) -> None:
    obs_specs = task.observation_spec()
    _require(len(observations) == task.n_robots, where, "give one observation per robot")
    for i, (obs, spec) in enumerate(zip(observations, obs_specs)):
        _require(isinstance(obs, dict), where, f"robot {i}: an observation is a dict of arrays")
        _require(set(obs) == set(spec), where, f"robot {i}: observation keys {sorted(obs)} != spec keys {sorted(spec)}")
        for key, array_spec in spec.items():
            try:
                array_spec.validate(obs[key])
            except ValueError as exc:
                raise ConformanceError(f"{where}: robot {i}: observation {key!r} does not fit its spec: {exc}") from None


def _rollout(cls: type[Task], options: dict, seed: int, steps: int, scramble: int, action_seed: int = 99) -> list:
    actions = np.random.default_rng(action_seed)
    with scrambled(scramble), made(cls, options, seed) as task:
        out = [snapshot(task.reset())]
        for _ in range(steps):
            out.append(snapshot(task.step(random_actions(task, actions))))
    return out


# -- tasks ----------------------------------------------------------------------------------


def check_specs(task: str | type[Task], options: dict[str, Any]) -> None:
    """The specs: dm_env's, one per robot, bits as 0/1 uint8, rewards per robot, a discount in [0, 1]."""
    cls = _task_class(task)
    where = _label(cls, options)
    with made(cls, options) as env:
        n = env.n_robots
        _require(n >= 1 and len({r.name for r in env.robots}) == n, where, "give robots distinct names")
        names = tuple(r.name for r in env.robots)
        _require(cls.robot_names(**options) == names, where, f"robot_names(**options) gives "
                 f"{cls.robot_names(**options)}, the built task's robots are {names}: make robot_names say "
                 "what the task builds")
        obs_specs = env.observation_spec()
        _require(isinstance(obs_specs, tuple) and len(obs_specs) == n, where, "give a tuple of one observation spec "
                 "per robot")
        for i, (spec, robot) in enumerate(zip(obs_specs, env.robots)):
            _require(isinstance(spec, dict) and "bits" in spec, where, f"robot {i}: an observation spec needs bits")
            for key, array_spec in spec.items():
                _require(isinstance(array_spec, specs.Array), where, f"robot {i}: {key} is not a dm_env spec")
                array_spec.validate(array_spec.generate_value())
            bits = spec["bits"]
            _require(isinstance(bits, specs.BoundedArray) and bits.dtype == np.uint8, where,
                     f"robot {i}: bits are a BoundedArray of uint8")
            _require(bits.shape == (robot.n_bits,) and np.all(bits.minimum == 0) and np.all(bits.maximum == 1), where,
                     f"robot {i}: bits have shape ({robot.n_bits},) and bounds 0 and 1")
        action_specs = env.action_spec()
        _require(isinstance(action_specs, tuple) and len(action_specs) == n, where, "give a tuple of one action spec "
                 "per robot")
        for i, (spec, robot) in enumerate(zip(action_specs, env.robots)):
            _require(isinstance(spec, specs.DiscreteArray) and spec.num_values == robot.n_actions >= 1, where,
                     f"robot {i}: an action spec is a DiscreteArray of the robot's {robot.n_actions} actions")
            spec.validate(spec.generate_value())
        reward = env.reward_spec()
        _require(isinstance(reward, specs.Array) and reward.shape == (n,) and np.issubdtype(reward.dtype, np.floating),
                 where, f"the reward spec is an array of {n} floats, one per robot")
        discount = env.discount_spec()
        _require(isinstance(discount, specs.BoundedArray) and discount.shape == (), where,
                 "the discount spec is a scalar BoundedArray")
        _require(0.0 <= float(discount.minimum) and float(discount.maximum) <= 1.0, where, "a discount lies in [0, 1]")
        discount.validate(discount.generate_value())


def check_steps(task: str | type[Task], options: dict[str, Any], seed: int = 5) -> None:
    """Random actions through two problems and more: the dm_env step types, rewards and
    discounts, problems that end within max_steps, fixed specs, observations never changed later."""
    cls = _task_class(task)
    where = _label(cls, options)
    rng = np.random.default_rng(seed)
    with made(cls, options) as env:
        before = (env.observation_spec(), env.action_spec(), env.reward_spec(), env.discount_spec())
        limit = int(env.max_steps)
        ts = env.reset()
        _require(ts.step_type == dm_env.StepType.FIRST and ts.reward is None and ts.discount is None, where,
                 "reset() gives FIRST with no reward and no discount")
        _observations(env, ts.observation, where)
        kept = [(ts.observation, snapshot(ts))]
        lasts, length = 0, 0
        for _ in range(2 * limit + 5):
            previous = ts
            ts = env.step(random_actions(env, rng))
            kept.append((ts.observation, snapshot(ts)))
            _observations(env, ts.observation, where)
            if previous.last():
                _require(ts.step_type == dm_env.StepType.FIRST, where, "step() after LAST starts a new problem")
                _require(ts.reward is None and ts.discount is None, where, "FIRST has no reward and no discount")
                length = 0
                continue
            _require(ts.step_type in (dm_env.StepType.MID, dm_env.StepType.LAST), where,
                     "a step within a problem is MID or LAST")
            env.reward_spec().validate(ts.reward)
            env.discount_spec().validate(ts.discount)
            length += 1
            _require(length <= limit, where, f"a problem ran past max_steps={limit}")
            if ts.mid():
                _require(ts.discount == 1.0, where, "MID has discount 1")
            else:
                _require(ts.discount in (0.0, 1.0), where, "LAST has discount 0 at a goal, 1 at the step limit")
                lasts += 1
        _require(lasts >= 1, where, f"no problem ended within {2 * limit + 5} steps (max_steps={limit})")
        after = (env.observation_spec(), env.action_spec(), env.reward_spec(), env.discount_spec())
        _require(repr(before) == repr(after), where, "specs must not change while the task runs")
        for k, (returned, copy) in enumerate(kept):  # a learner or a recorder may keep an observation
            for robot, (obs, saved) in enumerate(zip(returned, copy[3])):
                for key in saved:
                    _require(np.array_equal(obs[key], saved[key]), where, f"step {k}: robot {robot}'s {key} changed "
                             "after later steps; return a fresh array")


def check_fresh_step(task: str | type[Task], options: dict[str, Any]) -> None:
    """step() on a fresh task starts a problem as reset() does, without taking the action."""
    cls = _task_class(task)
    where = _label(cls, options)
    with made(cls, options) as env:
        ts = env.step(random_actions(env, np.random.default_rng(0)))
        _require(ts.step_type == dm_env.StepType.FIRST and ts.reward is None and ts.discount is None, where,
                 "step() on a fresh task gives FIRST with no reward and no discount")
        _observations(env, ts.observation, where)
        with made(cls, options) as fresh:
            _require(same(snapshot(ts), snapshot(fresh.reset())), where, "step() on a fresh task starts the problem "
                     "reset() starts (the action is not taken)")
        ts = env.step(random_actions(env, np.random.default_rng(1)))
        _require(ts.step_type in (dm_env.StepType.MID, dm_env.StepType.LAST), where, "the next step is MID or LAST")


def check_seed(task: str | type[Task], options: dict[str, Any]) -> None:
    """The seed fixes the trajectory whatever the global random state; another seed another one."""
    cls = _task_class(task)
    where = _label(cls, options)
    with made(cls, options) as env:
        steps = int(env.max_steps) + 5  # across the end of a problem
    first = _rollout(cls, options, seed=3, steps=steps, scramble=1)
    again = _rollout(cls, options, seed=3, steps=steps, scramble=2)
    for k, (a, b) in enumerate(zip(first, again)):
        _require(same(a, b), where, f"same seed, same actions: the trajectories differ at step {k} (draw from the "
                 "task's rng, not from numpy's or Python's global random state)")
    other = _rollout(cls, options, seed=4, steps=steps, scramble=1)
    _require(not all(same(a, b) for a, b in zip(first, other)), where, "a different seed gave the same trajectory")


def check_bad_actions(task: str | type[Task], options: dict[str, Any]) -> None:
    """Out-of-range, fractional and wrongly counted actions are InputErrors that change nothing."""
    cls = _task_class(task)
    where = _label(cls, options)

    def refused(env: Task, actions: list, what: str) -> None:
        try:
            env.step(actions)
        except InputError:
            return
        raise ConformanceError(f"{where}: step({actions!r}) ({what}) was taken; raise an InputError")

    with made(cls, options) as env:
        env.reset()
        good = random_actions(env, np.random.default_rng(0))
        for i, spec in enumerate(env.action_spec()):
            for bad in (spec.num_values, -1, 0.5):
                actions = list(good)
                actions[i] = bad
                refused(env, actions, f"robot {i}'s action {bad!r}")
        refused(env, list(good + (0,)), "one action too many")
        refused(env, list(good[:-1]), "one action too few")
        ts = env.step(good)
        _require(ts.step_type in (dm_env.StepType.MID, dm_env.StepType.LAST), where, "a good step after refused ones "
                 "is MID or LAST")
        rejected = snapshot(ts)
    with made(cls, options) as fresh:  # the same seed without the refused steps: the same step
        fresh.reset()
        _require(same(snapshot(fresh.step(good)), rejected), where, "a refused step changed the task's state or its "
                 "random stream")


def check_declared_options(task: str | type[Task]) -> None:
    """Every declared option is a constructor parameter with the declared default (of its type)."""
    cls = _task_class(task)
    where = f"task {getattr(cls, 'name', cls.__name__)!r}"
    params = inspect.signature(cls).parameters
    for key, spec in cls.options.items():
        _require(key in params, where, f"option {key} is not a parameter of {cls.__name__}()")
        default = params[key].default
        _require(default is not inspect.Parameter.empty and default == spec.default, where,
                 f"option {key}: declared default {spec.default!r}, constructor default {default!r}")
        if spec.default is not None:
            _require(isinstance(spec.default, spec.type), where, f"option {key}: the default is not a "
                     f"{spec.type.__name__}")
    for key in cls.teaching_defaults:
        _require(key in TEACHING_DEFAULTS, where, f"teaching_defaults sets {key!r}; a task sets only "
                 f"{', '.join(TEACHING_DEFAULTS)}")


def check_task(task: str | type[Task], options: dict[str, Any] | None = None) -> None:
    """Every task check, with ``options`` or with each set of the task's ``conformance_options``."""
    cls = _task_class(task)
    _require(getattr(cls, "name", None), cls.__name__, "a task needs a name")
    check_declared_options(cls)
    sets = [options] if options is not None else list(cls.conformance_options)
    _require(sets, f"task {cls.name!r}", "give conformance_options at least one (short) set of options")
    for each in sets:
        for check in (check_specs, check_steps, check_fresh_step, check_seed, check_bad_actions):
            check(cls, each)


# -- teachers -------------------------------------------------------------------------------


def _build(spec: str, task: Task, robot: int, seed: int) -> Teacher | None:
    """The teacher for one robot, or None where it does not apply (a ConfigError)."""
    try:
        return plugins.parse_teacher(spec).build(task, np.random.default_rng([seed, robot]), robot=robot)
    except ConfigError:
        return None


def advice(teacher: str, task: str | type[Task], options: dict[str, Any], seed: int, scramble: int) -> list | None:
    """Every robot's advice at every step of a few problems driven by random actions, as
    (robot, step, action or None); None if the teacher applies to no robot of the task. The
    global RNGs are seeded with ``scramble``. Each piece of advice is checked as it comes."""
    cls = _task_class(task)
    where = f"teacher {teacher!r} on {_label(cls, options)}"
    actions = np.random.default_rng([seed, 99])
    with scrambled(scramble), made(cls, options, seed) as env:
        teachers = {i: t for i in range(env.n_robots) if (t := _build(teacher, env, i, seed)) is not None}
        if not teachers:
            return None
        out = []
        with contextlib.ExitStack() as stack:
            for t in teachers.values():
                _require(stack.enter_context(t) is t, where, "with teacher: gives the teacher")
            for _ in range(PROBLEMS):
                ts = env.reset()
                for t in teachers.values():
                    t.reset()
                step = 0
                while not ts.last():
                    for i, t in teachers.items():
                        obs = ts.observation[i]
                        view = View(i, obs["bits"], obs, env.world(i) if t.sees == "world" else None, step, env.alarm(i))
                        t.observe(view)
                        a = t.advise(view)
                        n_actions = env.robots[i].n_actions
                        _require(a is None or (isinstance(a, (int, np.integer)) and not isinstance(a, bool)
                                               and 0 <= a < n_actions), where,
                                 f"robot {i}, step {step}: advice {a!r} is not None or an action in 0..{n_actions - 1}")
                        if not t.teaches:
                            _require(a is None, where, "a teacher with teaches=False never advises")
                        out.append((i, step, None if a is None else int(a)))
                    ts = env.step(random_actions(env, actions))
                    step += 1
    return out


def check_teacher_on(teacher: str, task: str | type[Task], options: dict[str, Any]) -> list | None:
    """The teacher (a spec: ``noisy:0.2``) on one task: valid advice, the same for the same
    seeds whatever the global random state. Returns the advice (as ``advice`` gives it), or
    None where the teacher does not apply to the task."""
    cls = _task_class(task)
    first = advice(teacher, cls, options, seed=11, scramble=1)
    if first is None:
        return None
    again = advice(teacher, cls, options, seed=11, scramble=2)
    _require(first == again, f"teacher {teacher!r} on {_label(cls, options)}", "same seeds, other advice (draw from "
             "the teacher's rng, not from numpy's or Python's global random state)")
    return first


def check_teacher(teacher: str | type[Teacher], tasks: dict[str, type[Task]] | None = None) -> list[str]:
    """The teacher on every task of ``tasks`` (default: every registered one), with each of
    their conformance option sets; it must apply to one at least. Returns the tasks it applies to."""
    spec = teacher if isinstance(teacher, str) else teacher.name
    if not isinstance(teacher, str):
        _require(plugins.load_teacher(spec) is teacher, f"teacher {spec!r}", "register the teacher (a file in "
                 "teachers/ or an entry point) under its name, so that a spec can name it")
    cls = plugins.load_teacher(plugins.parse_teacher(spec).name)
    _require(not cls.unattended, f"teacher {spec!r}", f"cannot be checked unattended: {cls.unattended}")
    applied = []
    for name, task_cls in sorted((tasks if tasks is not None else plugins.tasks()).items()):
        if any([check_teacher_on(spec, task_cls, options) is not None for options in task_cls.conformance_options]):
            applied.append(name)
    _require(applied, f"teacher {spec!r}", "applies to no task; a teacher refuses a task with a ConfigError only "
             "where it cannot teach it")
    return applied
