"""Recordings: a run recorded with --record holds every entity, readable with rerun's own reader."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ics_lab.display.rerun as rerun_recorder
from ics_lab.display.read import Recording
from ics_lab.runs.run import RunSpec, run
from ics_lab.sim.world import SimulationError

ROOT = Path(__file__).resolve().parents[1]
WOODS2 = RunSpec("woods2", "oracle", seed=0, problems=4)
ROBOT = RunSpec("wall_follow", "wall_follower", seed=0, problems=1, teachings=3, steps_per_teaching=5,
                task_options={"episode_steps": 40})
PER_PROBLEM = ("steps", "reward", "system_error", "macro_size", "micro_size", "teachings")
# the IR sensors of models/diffdrive/diffdrive.xml in IR_NAMES order: place (x, y) on the robot, direction (x, y)
IR_SITES = ((0.0, 0.036, 0.0, 1.0), (0.0255, 0.0255, 0.7071, 0.7071), (0.0355, 0.0063, 0.9848, 0.1736),
            (0.0355, -0.0063, 0.9848, -0.1736), (0.0255, -0.0255, 0.7071, -0.7071), (0.0, -0.036, 0.0, -1.0),
            (-0.0338, -0.0123, -0.9397, -0.3420), (-0.0338, 0.0123, -0.9397, 0.3420))


@pytest.fixture(scope="module")
def woods2_recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("woods2")
    result = run(WOODS2, out, record=True)
    return Recording(out / "run.rrd"), result


@pytest.fixture(scope="module")
def robot_recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("robot")
    result = run(ROBOT, out, record=True, image_interval=10)
    return Recording(out / "run.rrd"), result


def _decisions(rec: Recording) -> list[str]:
    return [v[0] for v in rec.values("/robot0/decision", "TextLog:text")]


def test_woods2_recording_has_every_entity_per_step(woods2_recording):
    rec, result = woods2_recording
    steps = sum(result.columns["steps"])
    for entity in ("/robot0/rules/match_set", "/robot0/decision", "/robot0/bits", "/world/robot0",
                   "/plots/reward/robot0", "/robot0/rules/prediction_array"):
        assert rec.rows[entity] == steps, entity
    assert rec.rows["/world/grid"] == 1 and rec.rows["/robot0/bit_names"] == 1  # static
    assert rec.rows["/world/path/robot0"] == steps  # the trail: a position per step
    assert rec.rows["/world/robot0/body"] == 1 and rec.rows["/world/robot0/body/heading"] == 1  # static
    for mode in ("explore", "exploit"):
        for name in PER_PROBLEM:  # one point per problem where the figure is defined (not NaN)
            defined = [v for v, m in zip(result.columns[name], result.columns["mode"]) if m == mode and v == v]
            assert len(rec.values(f"/plots/{mode}/robot0/{name}", "Scalars:scalars")) == len(defined) > 0, (mode, name)
    exploit_steps = [s for s, m in zip(result.columns["steps"], result.columns["mode"]) if m == "exploit"]
    assert [v[0] for v in rec.values("/plots/exploit/robot0/steps", "Scalars:scalars", order_by="problem")] == exploit_steps
    assert [v[0] for v in rec.values("/plots/explore/robot0/teachings", "Scalars:scalars", order_by="problem")] == \
        [t for t, m in zip(result.columns["teachings"], result.columns["mode"]) if m == "explore"]
    bits = rec.values("/robot0/bits", "bits")
    assert [len(b) for b in bits] == [24] * steps and {x for b in bits for x in b} <= {0, 1}
    assert len(rec.values("/robot0/bit_names", "TextDocument:text")[0][0].splitlines()) == 24
    assert [len(p) for p in rec.values("/robot0/rules/prediction_array", "Scalars:scalars")] == [8] * steps


def test_tasks_without_things_record_the_same_world_entities(woods2_recording, robot_recording):
    """Tasks that give no things (Task.things) and no robot colours record what they did before
    (wall following, its band too)."""
    rec, _ = woods2_recording
    robot = ["/world/path/robot0", "/world/robot0", "/world/robot0/body", "/world/robot0/body/heading"]
    assert sorted(e for e in rec.rows if e.startswith("/world/")) == sorted(["/world/grid", *robot])
    colours = {(c >> 24, (c >> 16) & 255, (c >> 8) & 255) for (c,) in rec.values("/world/path/robot0", "Points3D:colors")}
    assert colours == {rerun_recorder.ROBOT_COLOURS[0]}  # the trail in the body's colour, the recorder's own
    rec, _ = robot_recording
    assert sorted(e for e in rec.rows if e.startswith("/world/")) == \
        sorted(["/world/walls", "/world/ir/robot0", "/world/ir_hits/robot0", "/world/band/robot0", *robot])


def test_woods2_match_sets_and_decisions_are_plausible(woods2_recording):
    rec, result = woods2_recording
    decisions = _decisions(rec)
    assert all(" by " in d for d in decisions)
    assert sum(d.endswith("by teacher") for d in decisions) == result.columns["taught_steps"][-1]
    names = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")
    column = {name: rec.values("/robot0/rules/match_set", name)
              for name in ("id", "condition", "action", "prediction", "error", "fitness", "numerosity",
                           "in_action_set")}
    bits = rec.values("/robot0/bits", "bits")
    for i, decision in enumerate(decisions):
        chosen = names.index(decision.split(" by ")[0])
        assert len(set(len(column[name][i]) for name in column)) == 1  # one value per classifier
        assert len(set(column["id"][i])) == len(column["id"][i])
        for text, bit in zip(column["condition"][i], [bits[i]] * len(column["id"][i])):
            assert len(text) == 24 and all(c == "#" or int(c) == b for c, b in zip(text, bit))  # it matches
        assert all(n >= 1 for n in column["numerosity"][i]) and all(0 < f <= 1 for f in column["fitness"][i])
        assert all(e >= 0 for e in column["error"][i])
        assert [a == chosen for a in column["action"][i]] == [bool(x) for x in column["in_action_set"][i]]
    events = [v[0] for v in rec.values("/robot0/events", "TextLog:text")]
    assert re.match(r"teaching started \(\d+ left\)", events[0]) and "taught rule inserted" in events
    # the events add up to the run's own counts: a start per teaching, with the budget (50) left
    # after it, and an event per taught rule, inserted or incremented
    teachings = result.columns["teachings"][-1]
    assert [e for e in events if e.startswith("teaching started")] == \
        [f"teaching started ({50 - k} left)" for k in range(1, teachings + 1)] and teachings > 1
    assert events.count("taught rule inserted") == sum(result.columns["rules_inserted"]) > 0
    assert events.count("taught rule: numerosity +1") == sum(result.columns["rules_incremented"])
    # the prediction array of each step the learner chose (greedy, exploring or at random), from
    # its recorded match set: per action the fitness-weighted mean prediction of its rules (0
    # where none advocates it: the recording's value for an empty entry)
    arrays = rec.values("/robot0/rules/prediction_array", "Scalars:scalars")
    learner = 0
    for i, decision in enumerate(decisions):
        name, who = decision.split(" by ")
        if who == "teacher":
            continue
        expected = []
        for a in range(8):
            mine = [k for k, action in enumerate(column["action"][i]) if action == a]
            weight = sum(column["fitness"][i][k] for k in mine)
            expected.append(sum(column["prediction"][i][k] * column["fitness"][i][k] for k in mine) / weight
                            if mine else 0.0)
        assert arrays[i] == pytest.approx(expected, rel=1e-5, abs=1e-4), i
        if who == "learner":  # greedy: the chosen action is one of the best
            learner += 1
            assert arrays[i][names.index(name)] == max(arrays[i])
        if who == "random":  # nothing matched: no rule, a uniformly random move
            assert column["id"][i] == [] and arrays[i] == [0.0] * 8
    assert learner > 0


def test_recorded_match_sets_are_the_learners_at_each_step(tmp_path, monkeypatch):
    """The recorder gathers rules straight from the population: each step's rows equal a
    copy taken at that step, across sends and grown rule columns."""
    monkeypatch.setattr(rerun_recorder, "FLUSH_STEPS", 5)
    seen = []
    step = rerun_recorder.RerunRecorder.step

    def spy(self, record):
        seen.append(record.rules.columns())
        first = not arrays or arrays[-1][4] != record.problem
        arrays.append((np.array(record.prediction_array, copy=True), record.chosen_by, record.action,
                       record.mode == "exploit" or first, record.problem))
        step(self, record)

    arrays = []

    monkeypatch.setattr(rerun_recorder.RerunRecorder, "step", spy)
    run(RunSpec("woods2", "none", seed=3, problems=10), tmp_path, record=True)
    rec = Recording(tmp_path / "run.rrd")
    column = {name: rec.values("/robot0/rules/match_set", name)
              for name in ("id", "condition", "action", "prediction", "error", "fitness", "numerosity")}
    assert len(seen) == len(column["id"]) > 100
    assert max(len(s["id"]) for s in seen) > 1
    for i, copy in enumerate(seen):
        for name in ("id", "action", "numerosity"):
            assert list(column[name][i]) == copy[name].tolist(), (i, name)
        for name in ("prediction", "error", "fitness"):
            assert np.array_equal(np.array(column[name][i], dtype=np.float32), copy[name].astype(np.float32))
        texts = [bytes(row).decode() for row in copy["condition"]]
        assert list(column["condition"][i]) == texts
    # Each step's prediction array is the fitness-weighted mean prediction per action of the match
    # set the recorder copied (NaN where no rule advocates the action), and what the learner chose
    # from: greedy steps take a best action, exploring ones (p_explr 1) any advocated one. The
    # values agree where act() updated no rule after choosing: in exploit steps (no learning) and
    # at a problem's first step (no previous action set to pay); at other explore steps act() pays
    # the previous action set, whose rules may be in this match set too, after the array was made.
    recorded = rec.values("/robot0/rules/prediction_array", "Scalars:scalars")
    kinds, compared = set(), 0
    for copy, (pa, chosen_by, action, unchanged, _), values in zip(seen, arrays, recorded):
        expected = np.full(8, np.nan)
        for a in set(copy["action"].tolist()):
            mine = copy["action"] == a
            expected[a] = (copy["prediction"][mine] * copy["fitness"][mine]).sum() / copy["fitness"][mine].sum()
        assert (np.isnan(pa) == np.isnan(expected)).all()  # the actions advocated
        assert np.allclose(values, np.nan_to_num(pa), rtol=1e-6)  # as recorded (float32, 0 for NaN)
        if unchanged:
            assert np.allclose(pa, expected, rtol=1e-9, equal_nan=True)
            compared += len(copy["id"]) > 0
        kinds.add(chosen_by)
        if chosen_by == "learner":
            assert pa[action] == np.nanmax(pa)
        elif chosen_by in ("explore", "covering"):
            assert not np.isnan(pa[action])
    assert {"learner", "explore"} <= kinds and compared > 10


def test_robot_recording_has_rays_camera_and_blueprint(robot_recording):
    rec, result = robot_recording
    steps = 80  # one explore and one exploit episode of 40 steps
    for entity in ("/world/ir/robot0", "/world/ir_hits/robot0", "/robot0/rules/match_set", "/world/robot0",
                   "/world/path/robot0", "/robot0/bits"):
        assert rec.rows[entity] == steps, entity
    assert rec.rows["/robot0/camera"] == steps // 10  # a frame every 10 steps
    assert rec.values("/robot0/camera", "Image:format")[0][0]["width"] == 64
    assert len(rec.values("/robot0/camera", "Image:buffer")[0][0]) == 64 * 48 * 3
    assert rec.rows["/world/walls"] == 1
    rays = rec.values("/world/ir/robot0", "Arrows3D:vectors")
    assert all(len(r) == 8 for r in rays)  # one ray per IR sensor
    assert all(0.0 <= (x * x + y * y + z * z) ** 0.5 <= 0.1 + 1e-6 for r in rays for x, y, z in r)  # IR range
    hits = rec.values("/world/ir_hits/robot0", "Points3D:positions")
    assert all(len(h) <= 8 for h in hits)
    origins = rec.values("/world/ir/robot0", "Arrows3D:origins")
    positions = rec.values("/world/path/robot0", "Points3D:positions")
    for origin, position in zip(origins, positions):  # rays start on the robot's rim, in world coordinates
        assert all(0.03 < math.hypot(o[0] - position[0][0], o[1] - position[0][1]) < 0.04 for o in origin)
    assert len({tuple(o[0]) for o in origins}) > steps // 2  # each step's own rays
    # Each ray from its sensor's place on the robot, along its sensor's direction, by hand from
    # models/diffdrive/diffdrive.xml, turned by the step's recorded heading (the body pitches a
    # little as it speeds up and brakes: a few mm and degrees of slack)
    yaws = [2 * math.atan2(q[2], q[3]) for (q,) in rec.values("/world/robot0", "Transform3D:quaternion")]
    for origin, vector, (position,), yaw in zip(origins, rays, positions, yaws):
        c, s = math.cos(yaw), math.sin(yaw)
        for (sx, sy, dx, dy), o, v in zip(IR_SITES, origin, vector):
            assert math.hypot(o[0] - (position[0] + c * sx - s * sy), o[1] - (position[1] + s * sx + c * sy)) < 0.004
            assert abs(o[2] - 0.045) < 0.004
            n, m = np.linalg.norm(v), math.hypot(dx, dy)
            if n > 0:  # a ray of length 0 (a sensor pressed against a wall) shows no direction
                assert np.linalg.norm(np.array(v) / n - [(c * dx - s * dy) / m, (s * dx + c * dy) / m, 0.0]) < 0.1
    # a hit is where a ray shorter than the 0.1 m range ends, and lies on a wall: in the square
    # room on the walls' inner faces |x| = 0.49 or |y| = 0.49; a ray that starts inside a wall (a
    # sensor pressed against it, see test_sim's test of a sensor touching a wall) reads 0, and
    # its hit is its start, inside the wall (0.49 to 0.51)
    pressed = 0
    for origin, vector, hit in zip(origins, rays, hits):
        short = [(o, v) for o, v in zip(origin, vector) if np.linalg.norm(v) < 0.1 - 1e-6]
        ends = np.reshape([np.add(o, v) for o, v in short], (-1, 3))
        assert len(hit) == len(short) and np.allclose(np.reshape(hit, (-1, 3)), ends, atol=1e-6)
        for (x, y, _), (o, v) in zip(hit, short):
            if max(abs(o[0]), abs(o[1])) > 0.49:
                pressed += 1
                assert np.linalg.norm(v) == 0.0 and 0.49 < max(abs(x), abs(y)) < 0.51, (x, y, o)
            else:
                assert abs(max(abs(x), abs(y)) - 0.49) < 1e-4, (x, y, o)
    assert pressed > 0  # this run presses a sensor against a wall (a ray that read the far face before)
    assert sum(len(h) for h in hits) > steps  # the robot went along the wall: rays met it
    for mode, row in (("explore", 0), ("exploit", 1)):  # the task's metrics, per problem: the run's
        for name in ("in_band", "along_wall", "collisions", "perimeter"):
            values = rec.values(f"/plots/{mode}/robot0/{name}", "Scalars:scalars", order_by="problem")
            assert values == [[pytest.approx(result.columns[name][row])]], (mode, name)
    assert result.columns["in_band"][0] > 0.0  # a taught episode along the wall
    assert rec.blueprints, "the blueprint is sent once with the recording"


def test_every_field_of_a_step_is_of_one_state(woods2_recording, robot_recording):
    """The bits, the pose and the IR rays of a recorded step all belong to the state in which
    its action was chosen (the pose of a Woods2 step is the cell its bits describe; the rays'
    lengths of a robot step encode to its bits)."""
    from ics_lab.plugins import load_task

    rec, _ = woods2_recording
    woods2 = load_task("woods2")(np.random.default_rng(0))
    bits = rec.values("/robot0/bits", "bits")
    cells = [(int(round(-y)), int(round(x))) for (x, y, _), in rec.values("/world/robot0", "Transform3D:translation")]
    assert len(cells) == len(bits) > 50
    assert all(woods2._observations[cell][0]["bits"].tolist() == list(b) for cell, b in zip(cells, bits))
    rec, _ = robot_recording
    task = load_task("wall_follow")(np.random.default_rng(0))
    bits = rec.values("/robot0/bits", "bits")
    vectors = rec.values("/world/ir/robot0", "Arrows3D:vectors")
    assert len(vectors) == len(bits) == 80
    for vector, b in zip(vectors, bits):
        ranges = np.linalg.norm(np.array(vector), axis=1)
        assert task.encoder.encode(ranges).tolist() == list(b)


def test_default_image_interval(tmp_path):
    run(ROBOT, tmp_path, record=True)
    assert Recording(tmp_path / "run.rrd").rows["/robot0/camera"] == 80 // rerun_recorder.DEFAULT_IMAGE_INTERVAL


def test_recordings_are_deterministic_and_independent_of_buffering(tmp_path, monkeypatch, woods2_recording):
    rec, _ = woods2_recording
    monkeypatch.setattr(rerun_recorder, "FLUSH_STEPS", 7)  # many sends, rule columns that must grow
    run(WOODS2, tmp_path, record=True)
    again = Recording(tmp_path / "run.rrd")
    for entity, column in (("/robot0/rules/match_set", "condition"), ("/robot0/rules/match_set", "prediction"),
                           ("/robot0/rules/match_set", "numerosity"), ("/robot0/bits", "bits"),
                           ("/robot0/decision", "TextLog:text"), ("/robot0/events", "TextLog:text")):
        assert _by_step(again, entity, column) == _by_step(rec, entity, column), entity


def _by_step(rec: Recording, entity: str, column: str) -> list:
    """An entity's values in step order, those of one step (several events) sorted: rows of one
    step keep the order of the batches the rerun SDK cut, and its flush timer cuts them by the
    clock as well as by FLUSH_STEPS, so that order changes with the machine's load."""
    steps = rec.values(entity, "step")
    values = rec.values(entity, column)
    assert len(steps) == len(values) and steps == sorted(steps), entity
    return sorted(zip(steps, map(repr, values)))


def test_a_failed_run_keeps_its_recording_with_the_reason(tmp_path, monkeypatch):
    from ics_lab.tasks.wall_follow import WallFollow

    step = WallFollow.step

    def failing(self, actions):
        if self.steps == 25:
            raise SimulationError("MuJoCo warned at t=2.50 s: [('mjWARN_BADQACC', 1)]")
        return step(self, actions)

    monkeypatch.setattr(WallFollow, "step", failing)
    with pytest.raises(SimulationError):
        run(ROBOT, tmp_path, record=True)
    rec = Recording(tmp_path / "run.rrd")
    # 26 steps: the 26th was decided (and recorded in the state it was decided in) when the task failed
    assert rec.rows["/robot0/rules/match_set"] == 26
    assert math.isnan(rec.values("/plots/reward/robot0", "Scalars:scalars")[-1][0])  # it earned no reward
    assert rec.values("/robot0/events", "TextLog:text")[-1][0].startswith("run stopped: SimulationError: MuJoCo")
    assert not (tmp_path / "run.json").exists()  # the run itself is not complete


def test_rays_without_a_reach_are_a_clear_error(tmp_path, monkeypatch):
    from ics_lab.errors import IcsLabError
    from ics_lab.plugins import load_task

    task = load_task("wall_follow")
    layout = task.layout
    monkeypatch.setattr(task, "layout", lambda self: {k: v for k, v in layout(self).items() if k != "ray_reach"})
    with pytest.raises(IcsLabError, match="gives IR rays but no layout\\(\\)\\['ray_reach'\\]"):
        run(ROBOT, tmp_path, record=True)


def test_the_recording_example_of_the_docs_runs(tmp_path, robot_recording):
    text = (ROOT / "docs" / "recording.md").read_text()
    block = re.search(r"<!-- example: recording -->\s*```python\n(.*?)```", text, re.S)
    assert block, "docs/recording.md lost its example of reading a recording"
    run(ROBOT, tmp_path / "runs" / "wf-rec", record=True)
    proc = subprocess.run([sys.executable, "-c", block.group(1)], cwd=tmp_path, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 0, proc.stderr
    assert "80" in proc.stdout and "by teacher" in proc.stdout
    # it prints what it says: the steps (2 episodes of 40), the first three decisions (the teacher:
    # the learner knows nothing yet), and the first step's match set
    rec = Recording(tmp_path / "runs" / "wf-rec" / "run.rrd")
    conditions = rec.values("/robot0/rules/match_set", "condition")
    decisions = rec.values("/robot0/decision", "TextLog:text")[:3]
    assert proc.stdout.splitlines() == [
        "80", repr(decisions), f"{len(conditions[0])} rules matched at the first step, e.g. {conditions[0][0]}"]
    assert decisions[0][0].endswith(" by teacher") and len(conditions[0][0]) == 24


def test_view_command_and_errors(tmp_path, woods2_recording):
    proc = subprocess.run([sys.executable, "-m", "ics_lab.cli", "view", str(tmp_path / "none")],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "no recording there" in proc.stderr and "Traceback" not in proc.stderr
    (tmp_path / "sweep").mkdir()
    (tmp_path / "sweep" / "sweep.json").write_text("{}")
    proc = subprocess.run([sys.executable, "-m", "ics_lab.cli", "view", str(tmp_path / "sweep")],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "a comparison's folder; view one of its runs" in proc.stderr
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(b"not a recording")
    from ics_lab.errors import FileFormatError

    with pytest.raises(FileFormatError):
        Recording(bad)
    with pytest.raises(Exception, match="image interval -1"):
        rerun_recorder.RerunRecorder(tmp_path / "x.rrd", image_interval=-1)


def test_one_of_each_id_and_the_inverse_match_numpy_unique():
    rng = np.random.default_rng(0)
    ids = rng.integers(5, 60, 500)
    one, inverse = rerun_recorder._one_of_each(ids)
    unique, inverse_np = np.unique(ids, return_inverse=True)
    assert (ids[one] == unique).all() and (inverse == inverse_np).all()
    assert all(len(part) == 0 for part in rerun_recorder._one_of_each(ids[:0]))


def test_rerun_verifies_the_recordings(tmp_path):
    """rerun's own checker reads every chunk of the recordings against rerun's schemas."""
    from ics_lab.display.viewer import rerun_binary

    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    subprocess.run([rerun_binary(), "analytics", "disable"], env=env, capture_output=True, check=False)
    out = tmp_path / "w"
    run(WOODS2, out, record=True)
    run(ROBOT, tmp_path / "r", record=True)
    two = RunSpec("wall_follow", "wall_follower,none", problems=1, task_options={"episode_steps": 20, "robots": 2})
    run(two, tmp_path / "two", record=True)  # a blueprint with a tab per robot, entities of both
    soccer = RunSpec("soccer", "striker", problems=1, task_options={"episode_steps": 10})
    run(soccer, tmp_path / "soccer", record=True)  # things (the ball, the scripted side) and the task's robot colours
    files = [str(out / "run.rrd"), str(tmp_path / "r" / "run.rrd"), str(tmp_path / "two" / "run.rrd"),
             str(tmp_path / "soccer" / "run.rrd")]
    proc = subprocess.run([rerun_binary(), "rrd", "verify", *files], env=env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0 and "4 files verified without error" in proc.stdout + proc.stderr, proc.stderr


def _small_file_system(folder: Path, size: str = "1m") -> bool:
    """Mount a tmpfs of ``size`` on ``folder`` where this process may (root, with mount); False where not."""
    folder.mkdir()
    try:
        made = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
                              capture_output=True, timeout=10).returncode == 0
    except (OSError, subprocess.SubprocessError):
        return False
    return made


def test_a_recording_on_a_full_file_system_ends_the_run_with_an_error_naming_it(tmp_path):
    """A full disk under a recording (a real 1 MB file system) ends the run soon after, with
    an error naming the recording and the free space, exit status 2, no traceback and no half
    recording left: a run of 3000 problems (some 15 minutes) that went on to its end would
    overrun the two minutes it is given."""
    small = tmp_path / "small"
    if not _small_file_system(small):
        pytest.skip("no tmpfs can be mounted here (not root, or no mount): the injected failure below stands in")
    try:
        proc = subprocess.run([sys.executable, "-m", "ics_lab.cli", "run", "wall_follow", "--teacher", "wall_follower",
                               "--problems", "3000", "--record", "--out", str(small / "D")],  # 15 min if it went on
                              capture_output=True, text=True, timeout=120, env={**os.environ, "RERUN_ANALYTICS": "0"})
        left = sorted(p.name for p in small.rglob("*"))
    finally:
        subprocess.run(["umount", str(small)], capture_output=True, timeout=10)
    said = proc.stderr
    assert proc.returncode == 2 and "Traceback" not in said, said[-2000:]
    assert f"--record {small / 'D' / 'run.rrd'}: writing the recording failed (no space left on device" in said, said
    assert "MB free on its file system" in said and "is removed" in said, said[-2000:]
    assert "run.rrd" not in left and ".run.rrd.tmp" not in left, left


def test_a_recording_whose_writes_fail_ends_the_run_with_an_error_naming_it(tmp_path, monkeypatch):
    """The same by injection, wherever the suite runs: the sink's flush fails as rerun's does
    when its file-writer thread has died."""
    rr = rerun_recorder.import_rerun()

    def failing(self, *args, **kwargs):
        raise RuntimeError("File-writer thread shut down prematurely")

    monkeypatch.setattr(rr.RecordingStream, "flush", failing)
    monkeypatch.setattr(rerun_recorder, "SINK_CHECK_SECONDS", 0.0)  # asked at once
    monkeypatch.setattr(rerun_recorder, "FLUSH_CHECK_SECONDS", 0.0)
    with pytest.raises(rerun_recorder.IcsLabError, match=r"--record .*run\.rrd: writing the recording failed \(the "
                       r"writer stopped: File-writer thread shut down prematurely; [0-9.]+ MB free\)"):
        run(RunSpec("wall_follow", "wall_follower", problems=300), tmp_path / "D", record=True)
    assert not (tmp_path / "D" / "run.rrd").exists() and not (tmp_path / "D" / ".run.rrd.tmp").exists()


def test_a_run_whose_files_cannot_be_written_names_the_file_and_leaves_no_half_run(tmp_path, monkeypatch):
    """A full disk when a run saves its files: an error naming the file and the free space, and
    none of the run's files left (no results without run.json). On a real small file system
    where one can be mounted, and by injection everywhere."""
    import ics_lab.runs.run as run_module
    from ics_lab.errors import IcsLabError

    small = tmp_path / "small"
    if _small_file_system(small, "40k"):  # less than a 300-problem run's files
        try:
            proc = subprocess.run([sys.executable, "-m", "ics_lab.cli", "run", "woods2", "--problems", "300", "--out",
                                   str(small / "W")], capture_output=True, text=True, timeout=120)
            left = sorted(p.name for p in small.rglob("*") if p.is_file())
        finally:
            subprocess.run(["umount", str(small)], capture_output=True, timeout=10)
        assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
        assert re.search(r"ics-lab: error: \S+/W/results\.parquet: cannot write it \(.*No space left on device\); "
                         r"[0-9.]+ MB free on its file system; the run's results are not saved", proc.stderr), proc.stderr
        assert left == [], left

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(run_module.XCS, "save", full)  # the results table is written, then a population fails
    with pytest.raises(IcsLabError, match=r"population\.npz: cannot write it \(No space left on device\); [0-9.]+ MB "
                       r"free on its file system; the run's results are not saved"):
        run(RunSpec("woods2", problems=3), tmp_path / "w")
    w = tmp_path / "w"  # a folder the run made goes with its files; one that was there is left empty
    assert not w.exists() or sorted(p.name for p in w.iterdir()) == [], list(w.iterdir())
