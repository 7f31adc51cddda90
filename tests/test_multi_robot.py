"""Several robots in one arena: per-robot learners, teachers, rows, populations and recordings."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from ics_lab.display.read import Recording
from ics_lab.errors import ConfigError, UnknownNameError
from ics_lab.cli.report import compare_text
from ics_lab.sweeps.compare import compare
from ics_lab.populations.evaluate import evaluate, sample_states
from ics_lab.runs.run import RunSpec, build, computed_with, init_rules_files, run
from ics_lab.store.populations import load_population
from ics_lab.sweeps.sweep import Sweep
from ics_lab.plugins import load_task, parse_teachers
from ics_lab.task import LIMIT, Robot, Task

from commands import command  # tests/commands.py

from greedy import greedy_episodes  # tests/greedy.py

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
    assert task.sim.robot_gaps()[0, 1] == pytest.approx(0.12 - 2 * 0.035)
    # By hand (models/diffdrive/diffdrive.xml): front_left sits at (0.0355, 0.0063) and looks along
    # (0.9848, 0.1736); its ray meets the other robot's 0.035 m body, a circle about (0.12, 0), at
    # 0.0540 m; front_right mirrors it, and robot1 sees robot0 the same way. Nothing else in range.
    ahead = _ray_to_circle((0.0355, 0.0063), (0.9848, 0.1736), (0.12, 0.0), 0.035)
    assert ahead == pytest.approx(0.0540, abs=1e-4)
    for i in range(2):
        assert task.sim.ir(i).tolist() == pytest.approx([0.1, 0.1, ahead, ahead, 0.1, 0.1, 0.1, 0.1], abs=1e-5)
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


def _ray_to_circle(start, direction, centre, radius) -> float:
    """How far a ray from ``start`` along ``direction`` (normalised here) meets a circle."""
    n = np.hypot(*direction)
    dx, dy = direction[0] / n, direction[1] / n
    ox, oy = start[0] - centre[0], start[1] - centre[1]
    b = ox * dx + oy * dy
    return float(-b - np.sqrt(b * b - (ox * ox + oy * oy - radius * radius)))


def test_start_poses_are_distinct_and_too_many_robots_is_a_clear_error():
    task = WallFollow(np.random.default_rng(3), robots=4)
    for _ in range(5):
        task.reset()
        poses = np.array([task.pose(i)[:2] for i in range(4)])
        gaps = np.hypot(*(poses[:, None] - poses[None]).transpose(2, 0, 1))
        assert gaps[np.triu_indices(4, 1)].min() > 0.1
        starts = np.array([start[:2] for start in task.sim.starts])  # each robot on one of the arena's start sites
        chosen = [int(np.flatnonzero(np.hypot(*(starts - p).T) < 1e-9)[0]) for p in poses]
        assert len(set(chosen)) == 4
        assert all(task.pose(i)[2] == pytest.approx(task.sim.starts[k][2]) for i, k in enumerate(chosen))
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
    judged = {**TWO, "reward": "band"}  # paid 100 at every in-band step: in_band counts them
    figures = evaluate(RunSpec("wall_follow", task_options=judged), str(tmp_path), episodes=2)
    assert list(figures) == ["robot0", "robot1"]
    # each robot follows its own population, in one arena with the other
    expected = greedy_episodes(judged, [tmp_path / "population-robot0.npz", tmp_path / "population-robot1.npz"], 2)
    for name, mine in zip(("robot0", "robot1"), expected):
        assert figures[name] == {k: v for k, v in mine.items() if k != "paid"}, name
        assert figures[name]["steps"] == 40.0 and figures[name]["in_band"] == pytest.approx(mine["paid"] / 40, rel=1e-12)


def test_init_rules_give_each_robot_its_own(tmp_path):
    """A run folder of several robots starts each robot from its namesake's rules; robot=FILE
    parts give robots their own sources (robots not named start empty); each source is an input
    of the run's provenance."""
    run(SPEC, tmp_path / "a")
    held = {name: load_population(tmp_path / "a", name).population.columns() for name in ("robot0", "robot1")}

    def rules(spec: RunSpec) -> list:
        task, sessions, _ = build(spec)
        task.close()
        return [sorted(zip(s.xcs.population.columns()["condition"], s.xcs.population.columns()["action"]))
                for s in sessions]

    def wanted(name: str) -> list:
        return sorted(zip(held[name]["condition"], held[name]["action"]))

    assert wanted("robot0") != wanted("robot1")  # taught and untaught: different rules
    spec = RunSpec("wall_follow", task_options=TWO, init_rules=str(tmp_path / "a"))
    assert rules(spec) == [wanted("robot0"), wanted("robot1")]
    one = str(tmp_path / "a" / "population-robot0.npz")
    assert rules(RunSpec("wall_follow", task_options=TWO, init_rules=f"robot1={one}")) == [[], wanted("robot0")]
    both = f"robot0={tmp_path / 'a' / 'population-robot1.npz'}+robot1={one}"
    assert rules(RunSpec("wall_follow", task_options=TWO, init_rules=both)) == [wanted("robot1"), wanted("robot0")]
    assert rules(RunSpec("wall_follow", task_options=TWO, init_rules=one)) == [wanted("robot0")] * 2
    inputs = computed_with(RunSpec("wall_follow", task_options=TWO, init_rules=both))["inputs"]
    assert {"init_rules.robot0", "init_rules.robot1"} <= set(inputs) and "init_rules" not in inputs
    with pytest.raises(UnknownNameError, match="no robot named 'robot7'; this task's robots are robot0, robot1"):
        build(RunSpec("wall_follow", task_options=TWO, init_rules=f"robot7={one}"))
    with pytest.raises(ConfigError, match="names robot 'robot1' twice"):
        build(RunSpec("wall_follow", task_options=TWO, init_rules=f"robot1={one}+robot1={one}"))
    renamed = tmp_path / "b"  # a run of robots named otherwise: which starts from which is not plain
    shutil.copytree(tmp_path / "a", renamed)
    meta = json.loads((renamed / "run.json").read_text())
    for record, name in zip(meta["robots"], ("left", "right")):
        (renamed / record["population"]).rename(renamed / f"population-{name}.npz")
        record["name"], record["population"] = name, f"population-{name}.npz"
    (renamed / "run.json").write_text(json.dumps(meta))
    with pytest.raises(ConfigError, match="a run of robots left, right, none named 'robot0': say which robot"):
        build(RunSpec("wall_follow", init_rules=str(renamed)))
    # a folder whose name holds + and = is one source, not robots' parts
    odd = tmp_path / "striker+none-task.reward=band"
    shutil.copytree(tmp_path / "a", odd)
    assert init_rules_files(str(odd)) == {None: str(odd)}
    assert rules(RunSpec("wall_follow", task_options=TWO, init_rules=str(odd))) == [wanted("robot0"), wanted("robot1")]


def test_a_run_folder_is_judged_in_the_options_it_was_run_with(tmp_path, capsys):
    """``evaluate`` and ``agree`` read a run folder's task options from its run.json (a
    two-robot run needs no --option robots=2); --option changes the world it is judged in,
    not its robots (an error naming both values); runs of other options are not judged
    together."""
    from ics_lab import cli

    run(SPEC, tmp_path / "two")
    two = str(tmp_path / "two")
    assert cli.main(["evaluate", "wall_follow", "--policy", two, "--episodes", "1"]) == 0
    out = capsys.readouterr().out
    assert "robot0" in out and "robot1" in out
    expected = evaluate(RunSpec("wall_follow", task_options=TWO), two, episodes=1)
    assert f"{expected['robot1']['in_band']:.3f}" in out
    assert cli.main(["evaluate", "wall_follow", "--policy", two, "--episodes", "1", "--option", "arena=lshape"]) == 0
    capsys.readouterr()
    assert cli.main(["agree", "wall_follow", f"{two}/population-robot0.npz", f"{two}/population-robot1.npz",
                     "--episodes", "1"]) == 0
    assert "agreement of greedy actions" in capsys.readouterr().out
    for argv, names in ((["evaluate", "wall_follow", "--policy", two, "--option", "robots=1"],
                         ("--option robots=1", "robots=2", two)),):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert all(name in err for name in names) and len(err.strip().splitlines()) == 1, err
    run(RunSpec("wall_follow", problems=1, task_options={"episode_steps": 40}), tmp_path / "one")
    assert cli.main(["evaluate", "wall_follow", "--policy", two, str(tmp_path / "one")]) == 2
    err = capsys.readouterr().err
    assert "other task options (robots=2 and 1)" in err and "--option robots=VALUE" in err


def test_the_command_line_two_robot_run_and_its_recording(tmp_path):
    out = tmp_path / "two"
    proc = command("run", "wall_follow", "--option", "robots=2", "--option", "episode_steps=30", "--teacher",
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
    shown = command("population", str(out), "--robot", "robot1", "--limit", "3")
    assert shown.returncode == 0 and "macroclassifiers" in shown.stdout, shown.stderr
    robot1 = load_population(out, "robot1")
    assert shown.stdout.splitlines()[0].startswith(f"population: {robot1.pop.macro_size} macroclassifiers, "
                                                   f"{robot1.pop.micro_size} microclassifiers")
    assert robot1.pop.macro_size != load_population(out, "robot0").pop.macro_size  # robot1's, not robot0's
    for args, needle in [
        (["population", str(out)], "name one (--robot robot0)"),
        (["population", str(out), "--robot", "robot9"], "no population of robot 'robot9'"),
        (["run", "wall_follow", "--option", "robots=2", "--teacher", "a,b,c", "--problems", "1", "--out",
          str(tmp_path / "x")], "gives 3 teachers for 2 robots"),
        (["agree", "wall_follow", str(out), str(out), "--option", "robots=2", "--robot", "robot5"], "robot5"),
        (["compare", "wall_follow", "--option", "robots=2", "--teachers", "none,a+b+c", "--seeds", "1", "--out",
          str(tmp_path / "cmp")], "--teachers 'a+b+c' gives 3 teachers for 2 robots"),
    ]:
        bad = command(*args)
        assert bad.returncode == 2 and needle in bad.stderr and "Traceback" not in bad.stderr, (args, bad.stderr)
    agree = command("agree", "wall_follow", str(out), str(out), "--option", "robots=2", "--robot", "robot1",
                 "--episodes", "1")
    assert agree.returncode == 0, agree.stderr
    # robot1's population against itself: per sampled state (robot1's, 30 of one episode: the
    # run's episodes, read from its run.json, as its robots=2 is), the
    # chance that two greedy steps that break ties at random take the same action, 1/|A| for the
    # set A of its best actions (1 where no rule matches: the random coverer suggests nothing)
    states = sample_states(RunSpec("wall_follow", task_options={"robots": 2, "episode_steps": 30}), episodes=1,
                           robot=1)
    chances = []
    for bits in states:
        pa = robot1.prediction_array(bits)
        advocated = ~np.isnan(pa)
        chances.append(1.0 if not advocated.any() else 1.0 / (advocated & (pa == pa[advocated].max())).sum())
    title, _, first, second = agree.stdout.splitlines()
    assert title == f"agreement of greedy actions on {len(states)} sampled sensor states" and len(states) == 30
    agreed = f"{np.mean(chances):.2f}"
    assert first.split()[-2:] == [agreed, agreed] and second.split()[-2:] == [agreed, agreed], agree.stdout


@pytest.mark.slow  # a sweep of four two-robot runs
def test_compare_summarises_each_robot(tmp_path):
    sweep = Sweep(RunSpec("wall_follow", problems=2, teachings=10, steps_per_teaching=5,
                          task_options={"robots": 2, "episode_steps": 30}),
                  ("wall_follower+none", "none"), 2)
    text = compare_text(compare(sweep, tmp_path, workers=1, quiet=True))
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
    # Each summary line from the table by hand: at k=2, per run the mean of the robot's exploit
    # problems 1..2, then the mean over the runs; the effort is what the robot's teacher had
    # used by problem 2 (the table's teachings and taught_steps count up), averaged over the runs.
    rows = [dict(zip(results, values)) for values in zip(*results.values())]
    lines = [dict(zip(summary, values)) for values in zip(*summary.values())]
    checked = set()
    for line in lines:
        if line["metric"] not in ("in_band", "perimeter", "collisions", "along_wall"):
            continue
        assert line["problem"] == 2
        mine = [r for r in rows if r["teacher"] == line["teacher"] and r["robot"] == line["group"]]
        runs = sorted({r["run_id"] for r in mine})
        per_run = [np.mean([r[line["metric"]] for r in mine if r["run_id"] == run_id and r["mode"] == "exploit"
                            and r["problem"] <= 2]) for run_id in runs]
        assert len(runs) == 2 and line["mean"] == pytest.approx(np.mean(per_run), rel=1e-12), line
        assert min(per_run) - 1e-12 <= line["ci_low"] <= line["mean"] <= line["ci_high"] <= max(per_run) + 1e-12
        for effort in ("teachings", "taught_steps"):
            used = [max(r[effort] for r in mine if r["run_id"] == run_id and r["problem"] <= 2) for run_id in runs]
            assert line[effort] == pytest.approx(np.mean(used)), (line, effort)
        checked.add((line["teacher"], line["group"], line["metric"]))
    assert {(t, g) for t, g, _ in checked} == units and {m for _, _, m in checked} >= {"in_band", "perimeter"}
    taught = [line for line in lines if line["teacher"] == "wall_follower+none" and line["metric"] == "in_band"]
    assert {line["group"]: line["teachings"] for line in taught} == {"robot0": 10.0, "robot1": 0.0}  # the budget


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
    from ics_lab.display.records import RunDescription
    from ics_lab.display.rerun import RerunRecorder
    from ics_lab.runs.driver import Driver
    from ics_lab.ics.session import Session
    from ics_lab.xcs import XCS, XCSConfig

    task = _Mixed(np.random.default_rng(0))
    sessions = [Session(XCS(XCSConfig(N=50), n_actions=r.n_actions, n_bits=r.n_bits, seed=i))
                for i, r in enumerate(task.robots)]
    recorder = RerunRecorder(tmp_path / "mixed.rrd")
    recorder.begin_run(task, RunDescription("test-mixed"))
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
    for robot in task.robots:  # each robot paid by its own rule: 100 where its action equals its first bit
        bits = rec.values(f"/{robot.name}/bits", "bits")
        actions = [robot.action_names.index(d[0].split(" by ")[0]) for d in rec.values(f"/{robot.name}/decision",
                                                                                        "TextLog:text")]
        paid = [v[0] for v in rec.values(f"/plots/reward/{robot.name}", "Scalars:scalars")]
        assert paid == [100.0 * (a == b[0]) for a, b in zip(actions, bits)] and len(paid) == 18, robot.name
        assert 0 < paid.count(100.0) < 18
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
    assert all(alarm == f"proximity alarm: an obstacle {100 * near:.1f} cm away" for _, alarm, near in seen if alarm)


def test_robots_of_one_role_are_pooled_per_run():
    """Summaries by role (a task's group_by) average the robots of that role within each run,
    so that a run counts once; by robot, each robot is its own line."""
    import pyarrow as pa

    from ics_lab.analysis.summary import curves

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


def test_grouping_by_several_columns_keeps_the_columns_that_vary():
    """Soccer groups by (team, role): by role alone while one side learns, by side and role
    when both do, so that the two sides' strikers are never pooled into one line."""
    import pyarrow as pa

    from ics_lab.analysis.summary import groups

    one_side = pa.table({"robot": ["blue_striker", "blue_goalkeeper"], "team": ["blue", "blue"],
                         "role": ["striker", "goalkeeper"]})
    assert groups(one_side, ("team", "role")) == ["striker", "goalkeeper"]
    both = pa.table({"robot": ["blue_striker", "yellow_striker"], "team": ["blue", "yellow"],
                     "role": ["striker", "striker"]})
    assert groups(both, ("team", "role")) == ["blue", "yellow"]  # the roles do not vary
    four = pa.table({"robot": ["b_s", "b_g", "y_s", "y_g"], "team": ["blue", "blue", "yellow", "yellow"],
                     "role": ["striker", "goalkeeper", "striker", "goalkeeper"]})
    assert groups(four, ("team", "role")) == ["blue striker", "blue goalkeeper", "yellow striker", "yellow goalkeeper"]
    alone = pa.table({"robot": ["blue_player"], "team": ["blue"], "role": ["player"]})
    assert groups(alone, ("team", "role")) == [""]
    assert groups(pa.table({"robot": ["r0", "r1"]}), ("team", "role")) == ["r0", "r1"]  # no such columns: by robot
