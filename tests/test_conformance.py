"""Conformance of every task and every teacher the registry finds.

The checks are parametrized over ``plugins.tasks()`` and ``plugins.teachers()``: a new
plug-in, in a folder or installed through an entry point, is checked without a test
of its own. A task is run with each of its ``conformance_options`` (keep them short);
a teacher on every task (option set) it applies to, for every robot.
"""

from __future__ import annotations

import contextlib
import inspect
import json
import os
import random
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import dm_env
import numpy as np
import pytest
from dm_env import specs

from ics_lab import plugins
from ics_lab.errors import ConfigError, IcsLabError, InputError
from ics_lab.experiments.run import task_options
from ics_lab.teacher import View

REPO = Path(__file__).resolve().parents[1]
TASKS = plugins.tasks()
TEACHERS = plugins.teachers()
PROBLEMS = 3  # problems per teacher run


def _label(options: dict) -> str:
    return ",".join(f"{k}={v}" for k, v in options.items()) or "defaults"


TASK_CASES = [pytest.param(name, options, id=f"{name}:{_label(options)}")
              for name, cls in sorted(TASKS.items()) for options in cls.conformance_options]
OPTION_CASES = [pytest.param(name, key, id=f"{name}:{key}")
                for name, cls in sorted(TASKS.items()) for key in cls.options]
TEACHER_CASES = [pytest.param(teacher, task, options, id=f"{teacher}-on-{task}:{_label(options)}")
                 for teacher in sorted(TEACHERS) for task, cls in sorted(TASKS.items())
                 for options in cls.conformance_options]


# -- helpers --------------------------------------------------------------------------------


@contextlib.contextmanager
def made(name: str, options: dict, seed: int = 0):
    """A task built as the registry builds it, closed afterwards."""
    task = TASKS[name](np.random.default_rng(seed), **options)
    try:
        yield task
    finally:
        task.close()


def random_actions(task, rng: np.random.Generator) -> tuple[int, ...]:
    return tuple(int(rng.integers(spec.num_values)) for spec in task.action_spec())


def check_observations(task, observations) -> None:
    obs_specs = task.observation_spec()
    assert len(observations) == task.n_robots, "one observation per robot"
    for i, (obs, spec) in enumerate(zip(observations, obs_specs)):
        assert isinstance(obs, dict), f"robot {i}: an observation is a dict of arrays"
        assert set(obs) == set(spec), f"robot {i}: observation keys {sorted(obs)} != spec keys {sorted(spec)}"
        for key, array_spec in spec.items():
            array_spec.validate(obs[key])


def snapshot(ts: dm_env.TimeStep) -> tuple:
    """A TimeStep as plain copies (for comparing trajectories)."""
    reward = None if ts.reward is None else np.array(ts.reward, copy=True)
    return (ts.step_type, reward, ts.discount,
            tuple({k: np.array(v, copy=True) for k, v in obs.items()} for obs in ts.observation))


def same(a: tuple, b: tuple) -> bool:
    if a[0] != b[0] or a[2] != b[2] or (a[1] is None) != (b[1] is None):
        return False
    if a[1] is not None and not np.array_equal(a[1], b[1]):
        return False
    return all(x.keys() == y.keys() and all(np.array_equal(x[k], y[k]) for k in x) for x, y in zip(a[3], b[3]))


@contextlib.contextmanager
def scrambled(seed: int):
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


def rollout(name: str, options: dict, seed: int, steps: int, scramble: int, action_seed: int = 99) -> list[tuple]:
    """reset() and ``steps`` step()s with random actions; the global RNGs are seeded with
    ``scramble``, so that a task that draws from them is not deterministic."""
    actions = np.random.default_rng(action_seed)
    with scrambled(scramble), made(name, options, seed) as task:
        out = [snapshot(task.reset())]
        for _ in range(steps):
            out.append(snapshot(task.step(random_actions(task, actions))))
    return out


def problem_length(task) -> int:
    return int(task.max_steps)  # the contract: every problem ends within max_steps steps


# -- tasks ----------------------------------------------------------------------------------


def test_the_registry_finds_the_shipped_plugins():
    assert {"woods2", "wall_follow"} <= set(TASKS)
    assert {"none", "oracle", "noisy", "sparse", "wall_follower", "overseer"} <= set(TEACHERS)
    for name, cls in TASKS.items():
        assert cls.name == name and cls.conformance_options, name


@pytest.mark.parametrize("name, options", TASK_CASES)
def test_specs_are_valid(name, options):
    with made(name, options) as task:
        n = task.n_robots
        assert n >= 1 and len({r.name for r in task.robots}) == n, "robots need distinct names"
        obs_specs = task.observation_spec()
        assert isinstance(obs_specs, tuple) and len(obs_specs) == n
        for i, (spec, robot) in enumerate(zip(obs_specs, task.robots)):
            assert isinstance(spec, dict) and "bits" in spec, f"robot {i}: observation spec needs bits"
            for key, array_spec in spec.items():
                assert isinstance(array_spec, specs.Array), f"robot {i}: {key} is not a dm_env spec"
                array_spec.validate(array_spec.generate_value())
            bits = spec["bits"]
            assert isinstance(bits, specs.BoundedArray) and bits.dtype == np.uint8
            assert bits.shape == (robot.n_bits,) and np.all(bits.minimum == 0) and np.all(bits.maximum == 1)
        action_specs = task.action_spec()
        assert isinstance(action_specs, tuple) and len(action_specs) == n
        for spec, robot in zip(action_specs, task.robots):
            assert isinstance(spec, specs.DiscreteArray) and spec.num_values == robot.n_actions >= 1
            spec.validate(spec.generate_value())
        reward = task.reward_spec()
        assert isinstance(reward, specs.Array) and reward.shape == (n,) and np.issubdtype(reward.dtype, np.floating)
        discount = task.discount_spec()
        assert isinstance(discount, specs.BoundedArray) and discount.shape == ()
        assert 0.0 <= float(discount.minimum) and float(discount.maximum) <= 1.0
        discount.validate(discount.generate_value())


@pytest.mark.parametrize("name, options", TASK_CASES)
def test_steps_follow_the_dm_env_contract(name, options):
    rng = np.random.default_rng(5)
    with made(name, options) as task:
        before = (task.observation_spec(), task.action_spec(), task.reward_spec(), task.discount_spec())
        limit = problem_length(task)
        ts = task.reset()
        assert ts.step_type == dm_env.StepType.FIRST and ts.reward is None and ts.discount is None
        check_observations(task, ts.observation)
        kept = [(ts.observation, snapshot(ts))]
        lasts, length = 0, 0
        for _ in range(2 * limit + 5):
            previous = ts
            ts = task.step(random_actions(task, rng))
            kept.append((ts.observation, snapshot(ts)))
            check_observations(task, ts.observation)
            if previous.last():
                assert ts.step_type == dm_env.StepType.FIRST, "step() after LAST starts a new problem"
                assert ts.reward is None and ts.discount is None
                length = 0
                continue
            assert ts.step_type in (dm_env.StepType.MID, dm_env.StepType.LAST)
            task.reward_spec().validate(ts.reward)
            task.discount_spec().validate(ts.discount)
            length += 1
            assert length <= limit, f"a problem ran past max_steps={limit}"
            if ts.mid():
                assert ts.discount == 1.0
            else:
                assert ts.discount in (0.0, 1.0), "LAST: 0 at a goal, 1 at the step limit"
                lasts += 1
        assert lasts >= 1, f"no problem ended within {2 * limit + 5} steps (max_steps={limit})"
        after = (task.observation_spec(), task.action_spec(), task.reward_spec(), task.discount_spec())
        assert repr(before) == repr(after), "specs must not change while the task runs"
        for k, (returned, copy) in enumerate(kept):  # a learner or a recorder may keep an observation
            for robot, (obs, saved) in enumerate(zip(returned, copy[3])):
                for key in saved:
                    assert np.array_equal(obs[key], saved[key]), \
                        f"step {k}: robot {robot}'s {key} changed after later steps; return a fresh array"


@pytest.mark.parametrize("name, options", TASK_CASES)
def test_step_on_a_fresh_task_starts_a_problem(name, options):
    with made(name, options) as task:
        ts = task.step(random_actions(task, np.random.default_rng(0)))
        assert ts.step_type == dm_env.StepType.FIRST and ts.reward is None and ts.discount is None
        check_observations(task, ts.observation)
        with made(name, options) as fresh:  # the action is not taken: the same start as reset() gives
            assert same(snapshot(ts), snapshot(fresh.reset()))
        ts = task.step(random_actions(task, np.random.default_rng(1)))
        assert ts.step_type in (dm_env.StepType.MID, dm_env.StepType.LAST)


@pytest.mark.parametrize("name, options", TASK_CASES)
def test_a_seed_fixes_the_trajectory(name, options):
    with made(name, options) as task:
        steps = problem_length(task) + 5  # across the end of a problem
    first = rollout(name, options, seed=3, steps=steps, scramble=1)
    again = rollout(name, options, seed=3, steps=steps, scramble=2)
    for k, (a, b) in enumerate(zip(first, again)):
        assert same(a, b), f"same seed, same actions: the trajectories differ at step {k}"
    other = rollout(name, options, seed=4, steps=steps, scramble=1)
    assert not all(same(a, b) for a, b in zip(first, other)), "a different seed gave the same trajectory"


@pytest.mark.parametrize("name, options", TASK_CASES)
def test_bad_actions_are_input_errors(name, options):
    with made(name, options) as task:
        task.reset()
        good = random_actions(task, np.random.default_rng(0))
        for i, spec in enumerate(task.action_spec()):
            for bad in (spec.num_values, -1, 0.5):
                actions = list(good)
                actions[i] = bad
                with pytest.raises(InputError):
                    task.step(actions)
        for wrong in (good + (0,), good[:-1]):
            with pytest.raises(InputError):
                task.step(wrong)
        ts = task.step(good)  # a rejected step changes nothing
        assert ts.step_type in (dm_env.StepType.MID, dm_env.StepType.LAST)
        rejected = snapshot(ts)
    with made(name, options) as fresh:  # the same seed without the rejected steps: the same step
        fresh.reset()
        assert same(snapshot(fresh.step(good)), rejected), "a rejected step changed the task's state or its random stream"


@pytest.mark.parametrize("name", sorted(TASKS))
def test_options_are_declared_as_the_constructor_takes_them(name):
    cls = TASKS[name]
    params = inspect.signature(cls).parameters
    for key, spec in cls.options.items():
        assert key in params, f"option {key} is not a parameter of {cls.__name__}()"
        default = params[key].default
        assert default is not inspect.Parameter.empty and default == spec.default, \
            f"option {key}: declared default {spec.default!r}, constructor default {default!r}"
        if spec.default is not None:
            assert isinstance(spec.default, spec.type), f"option {key}: default is not a {spec.type.__name__}"
    with pytest.raises(IcsLabError, match="no_such_option"):
        task_options(name, ["no_such_option=1"])
    for options in cls.conformance_options:  # each set is one the command line can give
        assert task_options(name, [f"{k}={v}" for k, v in options.items()]) == options


@pytest.mark.parametrize("name, key", OPTION_CASES)
def test_a_bad_option_value_is_an_error_naming_the_option(name, key):
    cls = TASKS[name]
    spec = cls.options[key]
    base = dict(cls.conformance_options[0])
    checked = False
    if spec.type in (int, float):  # the parser rejects what is not a number
        with pytest.raises(IcsLabError, match=re.escape(key)):
            task_options(name, [f"{key}=not-a-number"])
        checked = True
    if spec.type is bool:
        with pytest.raises(IcsLabError, match=re.escape(key)):
            task_options(name, [f"{key}=perhaps"])
        checked = True
    if spec.choices:  # the parser and the constructor (for callers from Python) reject other values
        with pytest.raises(IcsLabError, match=re.escape(key)):
            task_options(name, [f"{key}=no-such-choice"])
        with pytest.raises(IcsLabError, match=re.escape(key)):
            cls(np.random.default_rng(0), **{**base, key: "no-such-choice"})
        checked = True
    if spec.type is str and not spec.choices:  # only the task can tell a good string from a bad one
        with pytest.raises(IcsLabError, match=re.escape(key)):
            cls(np.random.default_rng(0), **{**base, key: "no/such,value=?"}).close()
        checked = True
    if not checked:
        pytest.skip(f"no generic bad value for a {spec.type.__name__} option")


# -- teachers -------------------------------------------------------------------------------


def _build(teacher: str, task, robot: int, seed: int):
    """The teacher for one robot, or None where it does not apply (a ConfigError)."""
    try:
        return plugins.parse_teacher(teacher).build(task, np.random.default_rng([seed, robot]), robot=robot)
    except ConfigError:
        return None


def teach(teacher: str, name: str, options: dict, seed: int, scramble: int) -> list | None:
    """Every robot's advice at every step of a few problems driven by random actions (None if
    the teacher applies to no robot of the task); the global RNGs are seeded with ``scramble``."""
    actions = np.random.default_rng([seed, 99])
    with scrambled(scramble), made(name, options, seed) as task:
        teachers = {i: t for i in range(task.n_robots) if (t := _build(teacher, task, i, seed)) is not None}
        if not teachers:
            return None
        advice = []
        with contextlib.ExitStack() as stack:
            for t in teachers.values():
                assert stack.enter_context(t) is t, "with teacher: gives the teacher"
            for _ in range(PROBLEMS):
                ts = task.reset()
                for t in teachers.values():
                    t.reset()
                step = 0
                while not ts.last():
                    for i, t in teachers.items():
                        obs = ts.observation[i]
                        view = View(i, obs["bits"], obs, task.world(i) if t.sees == "world" else None, step,
                                    task.alarm(i))
                        a = t.advise(view)
                        n_actions = task.robots[i].n_actions
                        assert a is None or (isinstance(a, (int, np.integer)) and not isinstance(a, bool)
                                             and 0 <= a < n_actions), \
                            f"robot {i}, step {step}: advice {a!r} is not None or an action in 0..{n_actions - 1}"
                        if not t.teaches:
                            assert a is None, "a teacher with teaches=False never advises"
                        advice.append((i, step, None if a is None else int(a)))
                    ts = task.step(random_actions(task, actions))
                    step += 1
    return advice


def skip_unattended(teacher: str) -> None:
    """A teacher that needs a person at a device, or a file, cannot be asked here on its own:
    its class says why (``Teacher.unattended``), and its own tests check it."""
    reason = TEACHERS[teacher].unattended
    if reason:
        pytest.skip(f"teacher {teacher!r}: {reason}")


def test_the_teachers_a_person_or_a_file_drives_say_where_they_are_checked():
    for name in ("keyboard", "gamepad", "replay"):
        assert "tests/" in TEACHERS[name].unattended or "stand-in" in TEACHERS[name].unattended, name
    assert not any(TEACHERS[name].unattended for name in ("none", "oracle", "noisy", "sparse", "wall_follower"))


@pytest.mark.parametrize("teacher", sorted(TEACHERS))
def test_every_teacher_applies_to_some_task(teacher):
    skip_unattended(teacher)
    accepted = []
    for name, cls in sorted(TASKS.items()):
        with made(name, cls.conformance_options[0]) as task:
            built = _build(teacher, task, 0, 0)
            if built is not None:
                assert built.spec == teacher and built.robot == 0
                assert built.sees in ("sensors", "world"), f"sees={built.sees!r}: use sensors or world"
                accepted.append(name)
    assert accepted, f"teacher {teacher!r} applies to no task ({', '.join(sorted(TASKS))})"


@pytest.mark.parametrize("teacher, name, options", TEACHER_CASES)
def test_teacher_advice_is_valid_and_deterministic(teacher, name, options):
    skip_unattended(teacher)
    first = teach(teacher, name, options, seed=11, scramble=1)
    if first is None:
        pytest.skip(f"teacher {teacher!r} does not apply to {name}")
    again = teach(teacher, name, options, seed=11, scramble=2)
    assert first == again, "same seeds: the teacher's advice differs"
    cls = TEACHERS[teacher]
    if cls.__module__.startswith("ics_lab.teachers.") and cls.teaches:  # a shipped teacher that teaches says something
        assert any(a is not None for _, _, a in first), f"{teacher} gave no advice in {PROBLEMS} problems"
        for robot in {i for i, _, _ in first}:  # and teaches every robot it was built for
            assert any(a is not None for i, _, a in first if i == robot), (teacher, robot)


@pytest.mark.parametrize("teacher", sorted(TEACHERS))
def test_teacher_parameters_are_checked_by_name(teacher):
    cls = TEACHERS[teacher]
    with pytest.raises(IcsLabError, match="no_such_param"):
        plugins.parse_teacher(f"{teacher}:no_such_param=1")
    for key, spec in cls.params.items():
        bad = {int: "not-a-number", float: "not-a-number", bool: "perhaps"}.get(spec.type)
        if spec.choices:
            bad = "no-such-choice"
        if bad is not None:
            with pytest.raises(IcsLabError, match=re.escape(key)):
                plugins.parse_teacher(f"{teacher}:{key}={bad}")


# -- plug-ins from installed packages (entry points) --------------------------------------

DEMO = '''
import numpy as np
from ics_lab.task import LIMIT, Robot, Task
from ics_lab.teacher import Teacher


class Coin(Task):
    name = "ep_coin"
    summary = "a coin toss (entry-point demo)"
    robots = (Robot("robot0", ("heads",), ("tails", "heads")),)
    max_steps = 3

    def __init__(self, rng):
        self.rng = rng
        self.steps = 0

    def observation_spec(self):
        return ({"bits": self.bits_spec(0)},)

    def _observe(self):
        return ({"bits": np.array([self.rng.integers(2)], dtype=np.uint8)},)

    def _reset(self):
        self.steps = 0
        return self._observe()

    def _step(self, actions):
        self.steps += 1
        return self._observe(), (float(actions[0]),), LIMIT if self.steps >= self.max_steps else None


class Heads(Teacher):
    name = "ep_heads"

    def advise(self, view):
        return int(view.bits[0])
'''

PROBE = '''
import json, sys
import numpy as np
from ics_lab import plugins
from ics_lab.errors import IcsLabError
from ics_lab.teacher import View
try:
    tasks, teachers = plugins.tasks(), plugins.teachers()
except IcsLabError as exc:
    print(json.dumps({"error": str(exc)}))
    sys.exit(0)
out = {"tasks": sorted(tasks), "teachers": sorted(teachers)}
if "ep_coin" in tasks:
    task = plugins.load_task("ep_coin")(np.random.default_rng(0))
    ts = task.reset()
    teacher = plugins.parse_teacher("ep_heads").build(task, np.random.default_rng(0))
    out["advice"] = teacher.advise(View(0, ts.observation[0]["bits"], ts.observation[0], None, 0))
    out["bit"] = int(ts.observation[0]["bits"][0])
print(json.dumps(out))
'''


def install(root: Path, dist: str, entry_points: str, demo: bool = True) -> Path:
    """A package installed in ``root`` as pip would: the module and a ``*.dist-info`` folder."""
    root.mkdir(parents=True, exist_ok=True)
    if demo:
        (root / "ics_demo_plugin.py").write_text(DEMO)
    info = root / f"{dist.replace('-', '_')}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(textwrap.dedent(entry_points).lstrip())
    return root


def probe(root: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(root), str(REPO)]))
    proc = subprocess.run([sys.executable, "-c", PROBE], env=env, cwd=root, capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_plugins_declared_by_entry_points_are_found(tmp_path):
    root = install(tmp_path / "site", "ics-demo", """
        [ics_lab.tasks]
        coin = ics_demo_plugin

        [ics_lab.teachers]
        heads = ics_demo_plugin:Heads
    """)
    found = probe(root)
    assert "ep_coin" in found["tasks"] and "woods2" in found["tasks"] and "wall_follow" in found["tasks"]
    assert "ep_heads" in found["teachers"] and "oracle" in found["teachers"]
    assert found["advice"] in (0, 1) and found["advice"] == found["bit"]  # Heads advises the bit it sees


def test_a_broken_entry_point_is_a_clear_error(tmp_path):
    missing = probe(install(tmp_path / "a", "ics-broken-demo", """
        [ics_lab.tasks]
        broken = no_such_module_for_ics_lab:Thing
    """, demo=False))["error"]
    for part in ("'broken'", "no_such_module_for_ics_lab:Thing", "ics-broken-demo", "ModuleNotFoundError",
                 "fix or reinstall"):
        assert part in missing, (part, missing)
    wrong = probe(install(tmp_path / "b", "ics-wrong-demo", """
        [ics_lab.tasks]
        wrong = ics_demo_plugin:Heads
    """))["error"]
    assert "ics-wrong-demo" in wrong and "not a Task subclass" in wrong
    root = install(tmp_path / "c", "ics-twice-demo", """
        [ics_lab.tasks]
        again = ics_demo_plugin:Again
    """)
    (root / "ics_demo_plugin.py").write_text(DEMO + "\n\nclass Again(Coin):\n    name = 'woods2'\n")
    twice = probe(root)["error"]
    assert "two tasks are named 'woods2'" in twice and "tasks/woods2.py" in twice and "ics-twice-demo" in twice
