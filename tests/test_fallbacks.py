"""Behaviours that used to fall back silently, now explicit: each test fails on the old code."""

from __future__ import annotations

import numpy as np
import pytest

from ics_lab.errors import ConfigError, UsageError
from ics_lab.runs.run import RunSpec, build
from ics_lab.ics.session import Session
from ics_lab.plugins import load_task
from ics_lab.task import LIMIT, Robot, Task
from ics_lab.xcs import XCS, XCSConfig


# -- the reward scale follows the learner's gamma ---------------------------------------


def _scales(spec: RunSpec) -> tuple[float | None, float]:
    task, sessions, _ = build(spec)
    try:
        return sessions[0].rules.prediction, sessions[0].reward_scale
    finally:
        task.close()


def test_wall_follow_reward_scale_follows_gamma():
    """A reward of 100 at every step is worth 100 / (1 - gamma): 1000 at the default 0.9,
    333.3 at 0.7 (the default before the robot study; the code before that kept 333.3 whatever
    gamma)."""
    default = _scales(RunSpec("wall_follow", task_options={"episode_steps": 5}))
    assert default == (100.0 / (1 - 0.9), 100.0 / (1 - 0.9))
    taught, scale = _scales(RunSpec("wall_follow", xcs={"gamma": 0.7}, task_options={"episode_steps": 5}))
    assert (taught, scale) == (100.0 / (1 - 0.7), 100.0 / (1 - 0.7))
    # an explicit --taught-prediction still wins; the system error keeps the task's scale
    taught, scale = _scales(RunSpec("wall_follow", xcs={"gamma": 0.9}, taught_prediction=50.0,
                                    task_options={"episode_steps": 5}))
    assert taught == 50.0 and scale == pytest.approx(1000.0)


def test_woods2_reward_scale_is_the_food_whatever_gamma():
    """Woods2 pays once, at food, where the problem ends: its scale is 1000 at any gamma."""
    assert _scales(RunSpec("woods2")) == (1000.0, 1000.0)
    assert _scales(RunSpec("woods2", xcs={"gamma": 0.9})) == (1000.0, 1000.0)


def test_the_session_reports_the_system_error_in_units_of_its_scale():
    """A learner that predicts 0 and is paid 200 at a goal has error 200: 0.2 of a scale of 1000."""
    stats = []
    for scale in (1000.0, None):
        xcs = XCS(XCSConfig(N=20, p_I=0.0), n_actions=2, n_bits=2, seed=0)
        session = Session(xcs, reward_scale=scale)
        session.begin_problem(explore=True)
        session.step(_View(np.array([0, 1], dtype=np.uint8)))
        session.reward(200.0, terminal=True)
        stats.append(session.end_problem(terminal=True).system_error)
    assert stats == [pytest.approx(0.2), pytest.approx(200.0)]
    for bad in (0.0, -1.0, float("inf"), float("nan")):
        with pytest.raises(ConfigError, match="reward_scale"):
            Session(XCS(XCSConfig(N=20), n_actions=2, n_bits=2, seed=0), reward_scale=bad)


class _View:
    def __init__(self, bits):
        self.bits = bits


class _Flat(Task):
    """One robot, one bit, two actions; paid 1 per step; cut after 3 steps."""

    name = "test-flat"
    robots = (Robot("robot0", ("b",), ("a", "b")),)
    max_steps = 3

    def __init__(self, rng):
        self.rng = rng
        self.steps = 0

    def observation_spec(self):
        return ({"bits": self.bits_spec(0)},)

    def _reset(self):
        self.steps = 0
        return ({"bits": np.zeros(1, dtype=np.uint8)},)

    def _step(self, actions):
        self.steps += 1
        return ({"bits": np.zeros(1, dtype=np.uint8)},), (1.0,), LIMIT if self.steps >= 3 else None


def test_a_task_without_a_scale_says_so_and_a_bad_scale_is_an_error():
    task = _Flat(np.random.default_rng(0))
    assert task.checked_reward_scale(0.7) is None  # the documented default: no scale

    class OldStyle(_Flat):
        reward_scale = 500.0  # the contract before reward_scale became a method of gamma

    with pytest.raises(ConfigError, match=r"'test-flat' \(.*OldStyle\): reward_scale is 500.0, not a method.*"
                                          r"def reward_scale\(self, gamma\)"):
        OldStyle(np.random.default_rng(0)).checked_reward_scale(0.7)

    class Negative(_Flat):
        def reward_scale(self, gamma):
            return -1.0

    with pytest.raises(ConfigError, match=r"reward_scale\(0.7\) returned -1.0; return a positive finite number"):
        Negative(np.random.default_rng(0)).checked_reward_scale(0.7)


# -- wall_follow: a camera size the encoder would ignore ----------------------------------


def test_a_camera_size_without_the_camera_encoder_is_an_error():
    """camera=128x96 with the ir encoder used to be dropped for 64x48 without a word."""
    WallFollow = load_task("wall_follow")
    with pytest.raises(ConfigError, match=r"camera='128x96' is used only by encoder=ir\+camera, and "
                                          r"encoder='ir' does not look at the camera: set encoder=ir\+camera"):
        WallFollow(np.random.default_rng(0), camera="128x96")
    task = WallFollow(np.random.default_rng(0), camera="64X48")  # the default size, however written: fine
    task.close()
    task = WallFollow(np.random.default_rng(0), camera="32x24", encoder="ir+camera", episode_steps=2)
    try:
        assert task.reset().observation[0]["camera"].shape == (24, 32, 3)  # the option does what it says
    finally:
        task.close()


# -- plug-in classes without a name ------------------------------------------------------

_CONCRETE = '''
    robots = ()
    max_steps = 1

    def observation_spec(self):
        return ()

    def _reset(self):
        return ()

    def _step(self, actions):
        return (), (), "limit"
'''


def _plugin_package(tmp_path, monkeypatch, files: dict[str, str]) -> str:
    """A throw-away plug-in folder (a package) with the given modules; returns its name."""
    import sys

    package = f"fallback_plugins_{abs(hash(tuple(files.items()))) % 10**8}"
    folder = tmp_path / package
    folder.mkdir()
    (folder / "__init__.py").write_text("")
    for name, text in files.items():
        (folder / f"{name}.py").write_text(text)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(sys, "dont_write_bytecode", True)
    return package


def test_a_plugin_class_without_a_name_is_an_error_naming_file_and_class(tmp_path, monkeypatch):
    from ics_lab import plugins
    from ics_lab.errors import FileFormatError

    package = _plugin_package(tmp_path, monkeypatch, {"maze": (
        "from ics_lab.task import Task\n\n\nclass MazeRunner(Task):\n    summary = 'forgot its name'\n" + _CONCRETE)})
    with pytest.raises(FileFormatError, match=rf"^{package}/maze.py: class MazeRunner \(a Task subclass\) has no "
                                              r"name, so it could never be chosen; give it a class attribute "
                                              r'name = "maze_runner"'):
        plugins._classes.__wrapped__(package, Task)


def test_imported_and_helper_classes_are_not_flagged(tmp_path, monkeypatch):
    """Task itself, a task imported from elsewhere, an abstract base and a _private helper
    are left alone; the named task is found."""
    from ics_lab import plugins

    package = _plugin_package(tmp_path, monkeypatch, {"grid": (
        "import abc\n"
        "from ics_lab.task import Task\n"
        "from ics_lab.plugins import load_task\n"
        "Woods2 = load_task('woods2')\n\n\n"
        "class _Helper(Task):\n" + _CONCRETE + "\n\n"
        "class AbstractGrid(Task):\n    @abc.abstractmethod\n    def cells(self): ...\n\n\n"
        "class Grid(_Helper):\n    name = 'grid'\n")})
    found = plugins._classes.__wrapped__(package, Task)
    assert list(found) == ["grid"] and found["grid"].__module__ == f"{package}.grid"


def test_an_entry_point_module_with_a_nameless_class_is_an_error(tmp_path, monkeypatch):
    import importlib.metadata

    from ics_lab import plugins
    from ics_lab.errors import FileFormatError

    (tmp_path / "fallback_ep_module.py").write_text(
        "from ics_lab.task import Task\n\n\nclass Lost(Task):\n" + _CONCRETE)
    monkeypatch.syspath_prepend(str(tmp_path))
    ep = importlib.metadata.EntryPoint("lost", "fallback_ep_module", "ics_lab.tasks")
    with pytest.raises(FileFormatError, match=r"entry point 'lost' = 'fallback_ep_module' \(group ics_lab.tasks\).*"
                                              r"fallback_ep_module.py\): class Lost \(a Task subclass\) has no name.*"
                                              r'name = "lost"'):
        plugins._from_entry_point(ep, Task)


def test_the_shipped_plugins_still_load():
    from ics_lab import plugins

    assert {"woods2", "wall_follow"} <= set(plugins._classes.__wrapped__("ics_lab.tasks", Task))
    from ics_lab.teacher import Teacher

    assert {"none", "oracle", "noisy", "sparse", "wall_follower", "overseer"} <= set(
        plugins._classes.__wrapped__("ics_lab.teachers", Teacher))


def test_a_plugin_asked_for_by_name_imports_its_own_file_only(tmp_path, monkeypatch):
    """The look-up reads the folder's source for the name and imports that file alone: a
    broken file beside it stays unimported (the full search still says it is broken)."""
    import sys

    from ics_lab import plugins
    from ics_lab.errors import IcsLabError

    package = _plugin_package(tmp_path, monkeypatch, {
        "coin": "from ics_lab.task import Task\n\n\nclass Coin(Task):\n    name = 'coin'\n" + _CONCRETE,
        "heavy": "raise ImportError('this file needs a library that is not installed')\n"
                 "from ics_lab.task import Task\n\n\nclass Heavy(Task):\n    name = 'heavy'\n" + _CONCRETE,
        "computed": "from ics_lab.task import Task\nNAME = 'dice'\n\n\nclass Dice(Task):\n    name = NAME\n"
                    + _CONCRETE})
    assert plugins._folder_index(package) == {"coin": ("coin", "Coin"), "heavy": ("heavy", "Heavy")}
    found = plugins._find(package, Task, "coin")
    assert found.name == "coin" and f"{package}.coin" in sys.modules and f"{package}.heavy" not in sys.modules
    with pytest.raises(IcsLabError, match=r"heavy.py failed to import \(ImportError: this file needs"):
        plugins._find(package, Task, "heavy")
    with pytest.raises(IcsLabError, match=r"heavy.py failed to import"):  # a name the source does not show
        plugins._find(package, Task, "dice")  # is looked up by the full search, which imports every file


def test_a_woods2_run_imports_no_physics_and_no_camera_library(tmp_path):
    """ics-lab run woods2 loads the Woods2 task and its teacher only: no MuJoCo, dm_control,
    OpenCV (nor scipy, which only statistics of many runs need)."""
    import subprocess
    import sys

    code = ("import sys\nfrom ics_lab.cli import main\n"
            f"code = main(['run', 'woods2', '--teacher', 'noisy:0.2', '--problems', '2', '--out', {str(tmp_path / 'r')!r}])\n"
            "print(sorted(m for m in ('mujoco', 'dm_control', 'cv2', 'scipy', 'rerun') if m in sys.modules), code)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "[] 0", proc.stdout
    assert (tmp_path / "r" / "run.json").is_file()


def test_python_dash_m_ics_lab_is_the_command():
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "ics_lab", "tasks"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "woods2" in proc.stdout and "wall_follow" in proc.stdout, proc.stderr
    proc = subprocess.run([sys.executable, "-m", "ics_lab", "run", "woods2", "--out", "x", "--no-such-flag"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "--no-such-flag" in proc.stderr and "Traceback" not in proc.stderr


# -- greedy ties: agreement judges the policy the learner follows ---------------------------


def _learner(rules, n_actions=3):
    xcs = XCS(XCSConfig(N=20), n_actions=n_actions, n_bits=2, seed=0)
    for care, value, action, prediction in rules:
        xcs.pop.add(care, value, action, prediction=prediction, error=0, fitness=0.1, time_stamp=0)
    return xcs


def test_agreement_breaks_ties_as_the_learner_does():
    """At input 00, a ties actions 0 and 1, b has 1 alone, c ties 0 and 1 as a does. Taking
    the lowest tied action (the old rule) gave a-b 0 and a-c 1; the learner takes 0 or 1
    with probability 1/2 each, so a-b is 1/2 and a-c 1/4 + 1/4 = 1/2."""
    from ics_lab.mining.agreement import agreement_matrix, agreement_with_actions, greedy_action, greedy_actions

    state = np.array([0, 0])
    a = _learner([(0b11, 0b00, 0, 500.0), (0b11, 0b00, 1, 500.0), (0b11, 0b00, 2, 100.0)])
    b = _learner([(0b11, 0b00, 1, 500.0), (0b11, 0b00, 0, 400.0)])
    c = _learner([(0b00, 0b00, 0, 700.0), (0b00, 0b00, 1, 700.0)])
    assert greedy_actions(a, state) == {0, 1} and greedy_actions(b, state) == {1}
    # on the diagonal a learner against itself: a and c tie two actions, so two of their greedy steps meet by 1/2
    assert agreement_matrix([a, b, c], [state]).tolist() == [[0.5, 0.5, 0.5], [0.5, 1.0, 0.5], [0.5, 0.5, 0.5]]
    # against a teacher's action t: [t in A] / |A|
    assert agreement_with_actions(a, [state], [1]) == 0.5 and agreement_with_actions(a, [state], [2]) == 0.0
    assert agreement_with_actions(b, [state], [1]) == 1.0
    # the learner's own exploit steps (what evaluate runs) take 0 and 1 about equally often
    taken = []
    for _ in range(2000):
        taken.append(a.act(state, explore=False))
        a.reward(0.0, terminal=True)
    assert set(taken) == {0, 1} and abs(np.mean(taken) - 0.5) < 0.05
    # one greedy action, drawn by the same rule, repeatable and without touching the learner
    before = a.rng.bit_generator.state
    draws = {greedy_action(a, state, np.random.default_rng(seed)) for seed in range(20)}
    assert draws == {0, 1} and greedy_action(a, state) == greedy_action(a, state)
    assert a.rng.bit_generator.state == before


def test_a_state_without_a_rule_agrees_only_with_one_without_a_rule():
    from ics_lab.mining.agreement import agreement_matrix

    states = [np.array([0, 0]), np.array([1, 1])]
    a = _learner([(0b11, 0b00, 0, 10.0)])  # no rule for 11
    b = _learner([(0b11, 0b00, 0, 10.0)])
    c = _learner([(0b11, 0b00, 0, 10.0), (0b11, 0b11, 2, 10.0)])
    assert agreement_matrix([a, b, c], states).tolist() == [[1.0, 1.0, 0.5], [1.0, 1.0, 0.5], [0.5, 0.5, 1.0]]


def test_agreement_with_a_teacher_is_on_the_states_it_advised_when_it_drove(tmp_path, capsys):
    # A converged Woods2 population does what the oracle does; one of two problems does not. The
    # command prints what agree_with_teacher computes, on the states the oracle met and advised.
    from pathlib import Path

    from ics_lab import cli
    from ics_lab.mining.agreement import agreement_with_actions
    from ics_lab.populations.evaluate import advice_met, agree_with_teacher
    from ics_lab.store.populations import load_population

    converged = str(Path(__file__).parent / "data" / "woods2_converged")
    young = tmp_path / "young"
    assert cli.main(["run", "woods2", "--problems", "2", "--quiet", "--out", str(young)]) == 0
    spec = RunSpec("woods2")
    found = agree_with_teacher(spec, [converged, str(young)], "oracle", episodes=20)
    states, advice = advice_met(spec, "oracle", episodes=20)
    assert found.n_states == len(states) == len(advice) > 20 and found.n_distinct <= found.n_states
    assert found.agreement == (agreement_with_actions(load_population(converged), states, advice),
                               agreement_with_actions(load_population(young), states, advice))
    assert found.agreement[0] > 0.75 and found.agreement[1] < 0.5  # 0.83 (ties of optimal moves) and 0.32
    capsys.readouterr()
    assert cli.main(["agree", "woods2", converged, str(young), "--teacher", "oracle", "--episodes", "20"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"agreement with oracle's advice on the {found.n_states} steps it advised")
    assert [line.split()[-1] for line in lines[2:4]] == [f"{v:.2f}" for v in found.agreement]
    assert "agreement of greedy actions" in lines[5]  # two populations: their matrix follows
    for argv, needle in [(["--teacher", "none"], "gave no advice"), (["--teacher", converged], "is not a teacher"),
                         (["--teacher", "orakle"], "orakle")]:
        assert cli.main(["agree", "woods2", converged, *argv]) == 2
        assert needle in capsys.readouterr().err


# -- GA deletion: after both children (default) or after each (Butz & Wilson) -----------------


def _full_population(deletion: str, subsumption: bool = False) -> XCS:
    config = XCSConfig(N=6, theta_GA=0, chi=0.0, mu=0.0, doGASubsumption=subsumption, ga_deletion=deletion)
    xcs = XCS(config, n_actions=2, n_bits=4, seed=0)
    for care in range(6):  # six different rules for action 0, all matching input 0000
        xcs.pop.add(care, 0, 0, prediction=10.0, error=0.0, fitness=0.1, time_stamp=0)
    xcs.time = 100
    return xcs


@pytest.mark.parametrize("deletion, seen", [("after_both", [8]), ("after_each_child", [7, 7])])
def test_ga_deletion_runs_after_both_children_or_after_each(deletion, seen):
    """With N=6 full, the GA's two children take the population to 8 microclassifiers before
    one deletion pass, or to 7 before each of two."""
    xcs = _full_population(deletion)
    sizes = []
    delete = xcs._delete_until_full

    def recording():
        sizes.append(xcs.pop.micro_size)
        delete()

    xcs._delete_until_full = recording
    slots = xcs.pop.slots()
    xcs._run_ga(slots, slots, 0)
    assert sizes == seen and xcs.pop.micro_size == 6
    xcs.pop.check()


def test_a_parent_deleted_before_the_second_child_cannot_subsume_it():
    """after_each_child: if the deletion after the first child removes a parent that would
    have subsumed the second child, the second child is inserted instead (its numerosity is
    not given to a rule that is gone)."""
    xcs = _full_population("after_each_child", subsumption=True)
    pop = xcs.pop
    general = pop.find(0, 0, 0)  # '####': subsumes the others once experienced and accurate
    pop.experience[general] = 50
    specific = pop.find(0b11, 0, 0)
    xcs._select_parents = lambda niche: (general, specific)
    delete, calls = xcs._delete_until_full, []

    def delete_the_general_parent_first():
        calls.append(1)
        if len(calls) == 1:
            pop.remove(general)  # as if the deletion vote had picked it
        delete()

    xcs._delete_until_full = delete_the_general_parent_first
    slots = pop.slots()
    xcs._run_ga(slots, slots, 0)
    assert pop.find(0, 0, 0) == -1  # the general parent is gone for good
    assert pop.numerosity[specific] == 2 and len(calls) == 2  # the copy of the specific parent went in
    pop.check()
    with pytest.raises(ConfigError, match="ga_deletion='before'.*after_both, after_each_child"):
        XCSConfig(ga_deletion="before")


# -- the last transition of a problem cut at its step limit --------------------------------


class _Spy(Session):
    """A session that, at the end of each problem, checks how the learner credited the last
    action set against the MAM update it should have made (the GA is kept from running)."""

    def __init__(self, xcs):
        super().__init__(xcs)
        self.checked = {"goal": 0, "limit": 0, "limit_bootstrapped": 0}

    def _snapshot(self, slots):
        pop = self.xcs.pop
        return slots.copy(), pop.prediction[slots].copy(), pop.experience[slots].copy()

    def _expected(self, snapshot, target):
        slots, p, exp = snapshot
        rate = np.maximum(1.0 / (exp + 1), self.xcs.config.beta)
        return p + rate * (target - p)

    def reward(self, r, terminal):
        before = self._snapshot(self.xcs.last.action_set) if terminal and self._explore else None
        super().reward(r, terminal)
        if before is not None:  # at a goal: toward r alone
            assert np.allclose(self.xcs.pop.prediction[before[0]], self._expected(before, r))
            self.checked["goal"] += 1

    def end_problem(self, terminal, bits=None):
        xcs = self.xcs
        if terminal or xcs._previous is None:
            return super().end_problem(terminal, bits)
        slots, *_, r = xcs._previous
        before = self._snapshot(slots)
        pa = xcs.prediction_array(bits)  # the state reached, before the update
        stats = super().end_problem(terminal, bits)
        now = xcs.pop.prediction[slots]
        if xcs.config.truncation == "forget" or np.isnan(pa).all():
            # dropped (forget), or no classifier matches the state reached (no estimate to bootstrap
            # from, and the problem is over, so nothing is covered): not updated, r not credited
            assert np.array_equal(now, before[1])
        else:
            target = r + xcs.config.gamma * np.nanmax(pa)  # bootstrapped, not r alone
            assert np.allclose(now, self._expected(before, target))
            if not np.allclose(now, self._expected(before, r)):
                self.checked["limit_bootstrapped"] += 1
        self.checked["limit"] += 1
        return stats


@pytest.mark.parametrize("truncation", ["forget", "bootstrap"])
def test_the_last_action_set_at_a_limit_and_at_a_goal(truncation):
    """Woods2 cut after 3 steps: at a goal the last action set is updated toward r = 1000;
    at the limit (discount 1) it is bootstrapped toward r + gamma * max PA(state reached),
    or, with truncation=forget (the default, the old behaviour), left as it was."""
    from ics_lab.runs.driver import Driver

    task = load_task("woods2")(np.random.default_rng(1), max_steps=3)
    config = XCSConfig().replace(**{**task.xcs_defaults, "theta_GA": 1e9, "truncation": truncation})
    spy = _Spy(XCS(config, n_actions=8, n_bits=24, seed=2))
    with Driver(task, [spy]) as driver:
        for _ in range(60):
            driver.run_problem(explore=True)
    assert spy.checked["goal"] >= 3 and spy.checked["limit"] >= 20
    if truncation == "bootstrap":
        assert spy.checked["limit_bootstrapped"] >= 20


def test_bootstrap_needs_the_state_reached_and_counts_the_last_error():
    bits = np.array([0, 1])
    xcs = XCS(XCSConfig(N=20, p_I=0.0, truncation="bootstrap"), n_actions=2, n_bits=2, seed=0)
    xcs.act(bits)
    xcs.reward(5.0, terminal=False)
    with pytest.raises(UsageError, match=r"truncation='bootstrap' needs the state the last action reached: "
                                         r"pass end_problem\(bits\)"):
        xcs.end_problem()
    xcs.end_problem(bits)  # now it may close
    # the session counts the last step of a cut problem against its bootstrapped target
    errors = {}
    for truncation in ("forget", "bootstrap"):
        xcs = XCS(XCSConfig(N=20, p_I=100.0, truncation=truncation, gamma=0.5), n_actions=2, n_bits=2, seed=0)
        session = Session(xcs)
        session.begin_problem(explore=True)  # covering makes both actions, each predicting p_I = 100
        session.step(_View(bits))
        session.reward(5.0, terminal=False)
        errors[truncation] = session.end_problem(terminal=False, bits=bits).system_error
    assert np.isnan(errors["forget"])  # no target: not counted
    assert errors["bootstrap"] == pytest.approx(abs(100.0 - (5.0 + 0.5 * 100.0)))
    with pytest.raises(ConfigError, match="truncation='cut'.*forget, bootstrap"):
        XCSConfig(truncation="cut")


# -- a teaching cut short by the end of its problem -------------------------------------------


def test_a_teaching_the_problem_ends_is_logged_as_ended():
    """The oracle's teachings often reach food before their 3 steps are over: every teaching
    that starts is logged as ended, at the problem's last step when the problem cut it short."""
    from ics_lab.display.records import Recorder
    from ics_lab.runs.driver import Driver

    class Events(Recorder):
        active = True

        def __init__(self) -> None:
            self.log: list[tuple[int, str]] = []

        def step(self, record) -> None:
            self.log += [(record.step, e) for e in record.events if e.startswith("teaching")]
            self.last = record.step

        def events(self, robot: int, texts: list[str]) -> None:
            self.log += [(self.last, t) for t in texts]

    task, sessions, _ = build(RunSpec("woods2", "oracle", seed=2, problems=1, teachings=30))
    recorder = Events()
    with Driver(task, sessions, recorder) as driver:
        for problem in range(1, 40):
            driver.run_problem(explore=True, problem=problem)
    started = [s for s, e in recorder.log if e.startswith("teaching started")]
    ended = [s for s, e in recorder.log if e.startswith("teaching ended")]
    cut = [s for s, e in recorder.log if e == "teaching ended (the problem ended)"]
    assert len(started) == sessions[0].teachings == 30 and len(ended) == 30
    assert cut, "some teachings reach food before their last step"
    texts = [e for _, e in recorder.log]  # they alternate: no teaching ends twice or starts inside another
    assert all(a.startswith("teaching started") and b.startswith("teaching ended") for a, b in zip(texts[::2], texts[1::2]))
