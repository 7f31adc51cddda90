"""Several robots in one arena: per-robot learners, teachers, rows, populations and recordings."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from ics_lab.display.read import Recording
from ics_lab.errors import ConfigError, UnknownNameError
from ics_lab.experiments.compare import compare
from ics_lab.experiments.evaluate import evaluate
from ics_lab.experiments.run import RunSpec, load_population, run
from ics_lab.experiments.sweep import Sweep
from ics_lab.plugins import load_task, parse_teachers
from ics_lab.task import LIMIT, Robot, Task

ROOT = Path(__file__).resolve().parents[1]
WallFollow = load_task("wall_follow")
TWO = {"robots": 2, "episode_steps": 40}
SPEC = RunSpec("wall_follow", "wall_follower,none", seed=1, problems=2, teachings=10, steps_per_teaching=5,
               task_options=TWO)


def _cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ics_lab.cli", *args], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


def test_robots_see_each_other_and_their_touches_are_counted():
    task = WallFollow(np.random.default_rng(0), robots=2)
    assert [r.name for r in task.robots] == ["robot0", "robot1"]
    task.reset()
    task.sim.reset([(0.0, 0.0, 0.0), (0.12, 0.0, np.pi)])  # face to face in the middle of the room, 5 cm apart
    ts = task.step((0, 0))
    front = [ts.observation[i]["ir"][2:4].min() for i in range(2)]  # front_left, front_right
    assert all(f < 0.06 for f in front), front  # nothing but the other robot is that near
    for _ in range(15):  # both drive forward, into each other
        ts = task.step((0, 0))
    assert [task.problem_metrics(i)["robot_contacts"] for i in range(2)] == [1.0, 1.0]
    assert task.problem_metrics(0)["collisions"] == 0.0  # a robot is not a wall
    alone = WallFollow(np.random.default_rng(0))
    alone.reset()
    alone.sim.reset([(0.0, 0.0, 0.0)])
    assert alone.step((0,)).observation[0]["ir"][2:4].min() == pytest.approx(0.1)  # no robot ahead: nothing seen


def test_start_poses_are_distinct_and_too_many_robots_is_a_clear_error():
    task = WallFollow(np.random.default_rng(3), robots=4)
    for _ in range(5):
        task.reset()
        poses = np.array([task.pose(i)[:2] for i in range(4)])
        gaps = np.hypot(*(poses[:, None] - poses[None]).transpose(2, 0, 1))
        assert gaps[np.triu_indices(4, 1)].min() > 0.1
    with pytest.raises(ConfigError, match="robots=5: arena 'pillars' has 4 start poses"):
        WallFollow(np.random.default_rng(0), robots=5, arena="pillars")
    with pytest.raises(ConfigError, match="robots=0"):
        WallFollow(np.random.default_rng(0), robots=0)


def test_teachers_per_robot():
    robots = ["robot0", "robot1"]
    assert [s.text for s in parse_teachers("wall_follower", robots)] == ["wall_follower", "wall_follower"]
    assert [s.text for s in parse_teachers("wall_follower,none", robots)] == ["wall_follower", "none"]
    assert [s.text for s in parse_teachers("noisy:0.2+overseer", robots)] == ["noisy:0.2", "overseer"]
    assert [s.text for s in parse_teachers("robot1=noisy:rate=0.2", robots)] == ["none", "noisy:rate=0.2"]
    with pytest.raises(ConfigError, match="gives 3 teachers for 2 robots"):
        parse_teachers("none,none,none", robots)
    with pytest.raises(UnknownNameError, match="no robot named 'robot7'"):
        parse_teachers("robot7=none", robots)
    with pytest.raises(ConfigError, match="names robot0 twice"):
        parse_teachers("robot0=none+robot0=overseer", robots)
    with pytest.raises(ConfigError, match="empty part"):
        parse_teachers("none,,none", robots)
    assert RunSpec("wall_follow", "wall_follower, none").teacher == "wall_follower+none"


def test_a_two_robot_run_has_rows_populations_and_metadata_per_robot(tmp_path):
    result = run(SPEC, tmp_path)
    table = pq.read_table(tmp_path / "results.parquet").to_pydict()
    assert len(table["robot"]) == 2 * 2 * 2  # problems x modes x robots
    assert table["robot"][:4] == ["robot0", "robot1", "robot0", "robot1"]
    assert set(table["teacher"]) == {"wall_follower+none"}
    assert table["robot_teacher"][:2] == ["wall_follower", "none"]
    taught = {r: max(t for t, rr in zip(table["taught_steps"], table["robot"]) if rr == r) for r in ("robot0", "robot1")}
    assert taught["robot0"] > 0 and taught["robot1"] == 0  # each robot learns from its own teacher
    assert "robot_contacts" in table
    meta = json.loads((tmp_path / "run.json").read_text())
    assert [(r["name"], r["teacher"], r["population"]) for r in meta["robots"]] == [
        ("robot0", "wall_follower", "population-robot0.npz"), ("robot1", "none", "population-robot1.npz")]
    assert not (tmp_path / "population.npz").exists()
    for i, name in enumerate(("robot0", "robot1")):
        loaded = load_population(tmp_path, name)
        assert loaded.pop.macro_size == result.learners[i].pop.macro_size
    with pytest.raises(ConfigError, match="a run of 2 robots"):
        load_population(tmp_path)
    again = run(SPEC).columns
    assert again == result.columns  # same seed, same numbers
    other = run(RunSpec(**{**SPEC.__dict__, "seed": 2})).columns
    assert other["in_band"] != result.columns["in_band"]
    figures = evaluate(RunSpec("wall_follow", task_options=TWO), str(tmp_path), episodes=1)
    assert list(figures) == ["robot0", "robot1"] and 0.0 <= figures["robot1"]["in_band"] <= 1.0


def test_the_command_line_two_robot_run_and_its_recording(tmp_path):
    out = tmp_path / "two"
    proc = _cli("run", "wall_follow", "--option", "robots=2", "--option", "episode_steps=30", "--teacher",
                "wall_follower,none", "--problems", "2", "--out", str(out), "--record", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert "wall_follower+none robot0" in proc.stdout and "wall_follower+none robot1" in proc.stdout
    assert "population-robot0.npz, population-robot1.npz" in proc.stdout
    rec = Recording(out / "run.rrd")
    for robot in ("robot0", "robot1"):
        for entity in (f"/{robot}/rules/match_set", f"/{robot}/decision", f"/world/{robot}", f"/world/ir/{robot}",
                       f"/plots/reward/{robot}"):
            assert rec.rows[entity] == 2 * 2 * 30, entity
        assert rec.rows[f"/world/{robot}/body"] == 1 and rec.rows[f"/{robot}/bit_names"] == 1
    taught = [d[0] for d in rec.values("/robot1/decision", "TextLog:text") if d[0].endswith("by teacher")]
    assert not taught and any(d[0].endswith("by teacher") for d in rec.values("/robot0/decision", "TextLog:text"))
    shown = _cli("population", str(out), "--robot", "robot1", "--limit", "3")
    assert shown.returncode == 0 and "macroclassifiers" in shown.stdout, shown.stderr
    for args, needle in [
        (["population", str(out)], "name one (--robot robot0)"),
        (["population", str(out), "--robot", "robot9"], "no population of robot 'robot9'"),
        (["run", "wall_follow", "--option", "robots=2", "--teacher", "a,b,c", "--problems", "1", "--out",
          str(tmp_path / "x")], "gives 3 teachers for 2 robots"),
        (["agree", "wall_follow", str(out), str(out), "--option", "robots=2", "--robot", "robot5"], "robot5"),
        (["compare", "wall_follow", "--option", "robots=2", "--teachers", "none,a+b+c", "--seeds", "1", "--out",
          str(tmp_path / "cmp")], "--teachers 'a+b+c' gives 3 teachers for 2 robots"),
    ]:
        bad = _cli(*args)
        assert bad.returncode == 2 and needle in bad.stderr and "Traceback" not in bad.stderr, (args, bad.stderr)
    agree = _cli("agree", "wall_follow", str(out), str(out), "--option", "robots=2", "--robot", "robot1",
                 "--episodes", "1")
    assert agree.returncode == 0 and "1.00" in agree.stdout, agree.stderr


def test_compare_summarises_each_robot(tmp_path):
    sweep = Sweep(RunSpec("wall_follow", problems=2, teachings=10, steps_per_teaching=5,
                          task_options={"robots": 2, "episode_steps": 30}),
                  ("wall_follower+none", "none"), 2)
    text = compare(sweep, tmp_path, workers=1, quiet=True)
    summary = pq.read_table(tmp_path / "summary.parquet").to_pydict()
    units = set(zip(summary["teacher"], summary["group"]))
    assert units == {("wall_follower+none", "robot0"), ("wall_follower+none", "robot1"), ("none", "robot0"),
                     ("none", "robot1")}
    assert set(summary["runs"]) == {2}  # each robot of each of the 2 runs once
    assert "wall_follower+none robot1" in text and (tmp_path / "curves.png").is_file()
    tests = pq.read_table(tmp_path / "tests.parquet").to_pydict()
    # one family per robot: each robot's teachers against each other, never robot0 against robot1
    assert set(zip(tests["group"], tests["teacher_a"], tests["teacher_b"])) == {
        ("robot0", "wall_follower+none", "none"), ("robot1", "wall_follower+none", "none")}
    assert "robot1: wall_follower+none vs none" in text
    results = pq.read_table(tmp_path / "results.parquet").to_pydict()
    assert len(results["robot"]) == 2 * 2 * 2 * 2 * 2  # teachers x seeds x problems x modes x robots


class _Mixed(Task):
    """Two robots that differ: one senses 3 bits and has 2 actions, the other 5 bits and 4 actions.
    A robot is paid when its action equals its first bit; problems last 6 steps."""

    name = "test-mixed"

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.robots = (Robot("scout", ("a", "b", "c"), ("left", "right")),
                       Robot("keeper", tuple("vwxyz"), ("n", "e", "s", "w")))
        self.max_steps = 6
        self.steps = 0

    def observation_spec(self):
        return tuple({"bits": self.bits_spec(i)} for i in range(2))

    def _observe(self):
        return tuple({"bits": self.rng.integers(0, 2, robot.n_bits).astype(np.uint8)} for robot in self.robots)

    def _reset(self):
        self.steps = 0
        self._last = self._observe()
        return self._last

    def _step(self, actions):
        self.steps += 1
        rewards = [100.0 * (a == int(obs["bits"][0])) for a, obs in zip(actions, self._last)]
        self._last = self._observe()
        return self._last, rewards, LIMIT if self.steps >= self.max_steps else None


def test_robots_may_differ_in_bits_and_actions(tmp_path):
    from ics_lab.display.rerun import RerunRecorder
    from ics_lab.experiments.driver import Driver
    from ics_lab.ics.session import Session
    from ics_lab.xcs import XCS, XCSConfig

    task = _Mixed(np.random.default_rng(0))
    sessions = [Session(XCS(XCSConfig(N=50), n_actions=r.n_actions, n_bits=r.n_bits, seed=i))
                for i, r in enumerate(task.robots)]
    recorder = RerunRecorder(tmp_path / "mixed.rrd")
    recorder.begin_run(task, RunSpec("test-mixed"))
    driver = Driver(task, sessions, recorder)
    for problem in range(1, 4):
        outcome = driver.run_problem(explore=True, problem=problem)
        assert outcome.steps == 6 and [s.steps for s in outcome.stats] == [6, 6]
    recorder.close()
    assert [s.xcs.n_bits for s in sessions] == [3, 5] and [s.xcs.n_actions for s in sessions] == [2, 4]
    rec = Recording(tmp_path / "mixed.rrd")
    assert [len(b) for b in rec.values("/scout/bits", "bits")] == [3] * 18
    assert [len(b) for b in rec.values("/keeper/bits", "bits")] == [5] * 18
    assert {len(p) for p in rec.values("/keeper/rules/prediction_array", "Scalars:scalars")} == {4}
    with pytest.raises(ConfigError, match="2 robots but 1 controllers"):
        Driver(task, sessions[:1])


def test_every_robot_teacher_is_opened_once_and_closed_even_when_the_run_fails(monkeypatch):
    from ics_lab.sim.world import SimulationError
    from ics_lab.teachers.wall import WallFollower

    calls = []
    monkeypatch.setattr(WallFollower, "open", lambda self: calls.append(("open", self.robot)))
    monkeypatch.setattr(WallFollower, "close", lambda self: calls.append(("close", self.robot)))
    spec = RunSpec("wall_follow", "wall_follower", problems=1, task_options={"robots": 2, "episode_steps": 10})
    run(spec)
    assert sorted(calls) == [("close", 0), ("close", 1), ("open", 0), ("open", 1)]
    assert [c for c, _ in calls[:2]] == ["open", "open"]
    calls.clear()
    step = WallFollow.step

    def failing(self, actions):
        if self.steps == 5:
            raise SimulationError("MuJoCo warned")
        return step(self, actions)

    calls.clear()
    evaluate(RunSpec("wall_follow", task_options={"robots": 2, "episode_steps": 10}), "wall_follower", episodes=1)
    assert sorted(calls) == [("close", 0), ("close", 1), ("open", 0), ("open", 1)]  # evaluation opens them too
    calls.clear()
    monkeypatch.setattr(WallFollow, "step", failing)
    with pytest.raises(SimulationError):
        run(spec)
    assert sorted(calls) == [("close", 0), ("close", 1), ("open", 0), ("open", 1)]


def test_views_carry_the_alarm_near_an_obstacle(monkeypatch):
    """A teacher's view has the task's proximity alarm of that very state (the seed's
    vibration): a teacher that always drives forward runs into walls and is warned."""
    from ics_lab.teachers.wall import WallFollower

    seen = []

    def forward(self, view):
        seen.append((view.robot, view.alarm, float(view.observation["ir"].min())))
        return 0

    monkeypatch.setattr(WallFollower, "advise", forward)
    run(RunSpec("wall_follow", "wall_follower", problems=1, teachings=None, steps_per_teaching=1000, trigger="any",
                task_options={"episode_steps": 100, "robots": 2}))
    assert {robot for robot, _, _ in seen} == {0, 1}
    assert any(alarm for _, alarm, _ in seen)
    assert all((alarm is not None) == (near < 0.01) for _, alarm, near in seen)


def test_robots_of_one_role_are_pooled_per_run():
    """Summaries by role (a task's group_by) average the robots of that role within each run,
    so that a run counts once; by robot, each robot is its own line."""
    import pyarrow as pa

    from ics_lab.experiments.summary import curves

    rows = {"run_id": [], "teacher": [], "robot": [], "role": [], "problem": [], "mode": [], "steps": []}
    for run_id, offset in (("a", 0.0), ("b", 10.0)):
        for problem in (1, 2):
            for robot, role, steps in (("robot0", "field", 1.0), ("robot1", "field", 3.0), ("robot2", "keeper", 7.0)):
                for name, value in zip(rows, (run_id, "t", robot, role, problem, "exploit", steps + offset)):
                    rows[name].append(value)
    table = pa.table(rows)
    by_role = curves(table, "steps", window=1, group_by="role")
    assert by_role["t field"].tolist() == [[2.0, 2.0], [12.0, 12.0]]  # 2 runs, each the mean of its 2 robots
    assert by_role["t keeper"].tolist() == [[7.0, 7.0], [17.0, 17.0]]
    by_robot = curves(table, "steps", window=1)
    assert sorted(by_robot) == ["t robot0", "t robot1", "t robot2"] and by_robot["t robot1"].shape == (2, 2)
