"""Conformance of every task and every teacher the registry finds.

The checks are ``ics_lab.checks``' (a researcher calls them on a plug-in of their own),
parametrized here over ``plugins.tasks()`` and ``plugins.teachers()``: a new plug-in, in a
folder or installed through an entry point, is checked without a test of its own. A task
is run with each of its ``conformance_options`` (keep them short); a teacher on every task
(option set) it applies to, for every robot. The command line's option parser is checked
here too (``task_options``).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ics_lab import checks, plugins
from ics_lab.errors import IcsLabError
from ics_lab.runs.run import task_options

REPO = Path(__file__).resolve().parents[1]
TASKS = plugins.tasks()
TEACHERS = plugins.teachers()


def _label(options: dict) -> str:
    return ",".join(f"{k}={v}" for k, v in options.items()) or "defaults"


TASK_CASES = [pytest.param(name, options, id=f"{name}:{_label(options)}")
              for name, cls in sorted(TASKS.items()) for options in cls.conformance_options]
OPTION_CASES = [pytest.param(name, key, id=f"{name}:{key}")
                for name, cls in sorted(TASKS.items()) for key in cls.options]
# Every teacher on every option set of every task; beyond a task's first set (its quick one)
# the cases are slow: four robots with cameras and the like.
TEACHER_CASES = [pytest.param(teacher, task, options, id=f"{teacher}-on-{task}:{_label(options)}",
                              marks=[pytest.mark.slow] if k else [])
                 for teacher in sorted(TEACHERS) for task, cls in sorted(TASKS.items())
                 for k, options in enumerate(cls.conformance_options)]


# -- tasks: the checks of ics_lab.checks, one test each -----------------------------------


def test_the_registry_finds_the_shipped_plugins():
    assert {"woods2", "wall_follow"} <= set(TASKS)
    assert {"none", "oracle", "noisy", "sparse", "wall_follower", "overseer"} <= set(TEACHERS)
    for name, cls in TASKS.items():
        assert cls.name == name and cls.conformance_options, name


@pytest.mark.parametrize("name, options", TASK_CASES)
def test_specs_are_valid(name, options):
    checks.check_specs(name, options)


@pytest.mark.parametrize("name, options", TASK_CASES)
def test_steps_follow_the_dm_env_contract(name, options):
    checks.check_steps(name, options)


@pytest.mark.parametrize("name, options", TASK_CASES)
def test_step_on_a_fresh_task_starts_a_problem(name, options):
    checks.check_fresh_step(name, options)


@pytest.mark.parametrize("name, options", TASK_CASES)
def test_a_seed_fixes_the_trajectory(name, options):
    checks.check_seed(name, options)


@pytest.mark.parametrize("name, options", TASK_CASES)
def test_bad_actions_are_input_errors(name, options):
    checks.check_bad_actions(name, options)


@pytest.mark.parametrize("name", sorted(TASKS))
def test_options_are_declared_as_the_constructor_takes_them(name):
    checks.check_declared_options(name)
    cls = TASKS[name]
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
        with checks.made(cls, cls.conformance_options[0]) as task:
            built = checks._build(teacher, task, 0, 0)
            if built is not None:
                assert built.spec == teacher and built.robot == 0
                assert built.sees in ("sensors", "world"), f"sees={built.sees!r}: use sensors or world"
                accepted.append(name)
    assert accepted, f"teacher {teacher!r} applies to no task ({', '.join(sorted(TASKS))})"


@pytest.mark.parametrize("teacher, name, options", TEACHER_CASES)
def test_teacher_advice_is_valid_and_deterministic(teacher, name, options):
    skip_unattended(teacher)
    given = checks.check_teacher_on(teacher, name, options)
    if given is None:
        pytest.skip(f"teacher {teacher!r} does not apply to {name}")
    cls = TEACHERS[teacher]
    if cls.__module__.startswith("ics_lab.teachers.") and cls.teaches:  # a shipped teacher that teaches says something
        assert any(a is not None for _, _, a in given), f"{teacher} gave no advice in {checks.PROBLEMS} problems"
        for robot in {i for i, _, _ in given}:  # and teaches every robot it was built for
            assert any(a is not None for i, _, a in given if i == robot), (teacher, robot)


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


# -- the checks as a researcher calls them on a plug-in of their own ------------------------


def test_the_checks_pass_a_good_plugin_and_name_what_a_bad_one_breaks():
    """check_task and check_teacher on a whole plug-in; a task that draws from the global
    random state, one that hands out an observation it later changes, and one whose bad
    actions are taken are each refused with a message naming the task and the fault."""
    checks.check_task("woods2")
    assert checks.check_teacher("oracle") == ["woods2"]
    woods2 = TASKS["woods2"]

    class GlobalDice(woods2):
        name = "global_dice"

        def _reset(self):
            self.rng = np.random.default_rng(np.random.randint(1 << 30))  # the global state: not reproducible
            return super()._reset()

    with pytest.raises(checks.ConformanceError, match=r"task 'global_dice' \(defaults\): same seed, same actions: "
                                                      r"the trajectories differ at step"):
        checks.check_seed(GlobalDice, {})

    class Careless(woods2):
        name = "careless"

        def step(self, actions):
            if list(actions) and actions[0] == 0.5:  # a fractional action taken as 0
                return super().step([0])
            return super().step(actions)

    with pytest.raises(checks.ConformanceError, match=r"task 'careless' \(defaults\): step\(\[0.5\]\) \(robot 0's "
                                                      r"action 0.5\) was taken; raise an InputError"):
        checks.check_bad_actions(Careless, {})

    class Renamed(woods2):
        name = "renamed"

        def __init__(self, rng, **options):
            super().__init__(rng, **options)
            self.robots = (replace(self.robots[0], name="mouse"),)  # robot_names still says robot0

    with pytest.raises(checks.ConformanceError, match=r"task 'renamed' \(defaults\): robot_names\(\*\*options\) "
                                                      r"gives \('robot0',\), the built task's robots are \('mouse',\)"):
        checks.check_specs(Renamed, {})
    with pytest.raises(checks.ConformanceError, match="cannot be checked unattended"):
        checks.check_teacher("keyboard")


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


def test_a_task_sets_only_the_teaching_defaults_a_run_takes(monkeypatch):
    monkeypatch.setattr(TASKS["woods2"], "teaching_defaults", {"trigger": "any", "budget": 10})
    with pytest.raises(checks.ConformanceError, match="teaching_defaults sets 'budget'; a task sets only trigger, "
                                                      "teachings, steps_per_teaching, covering"):
        checks.check_declared_options("woods2")
