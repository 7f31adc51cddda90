"""Old results unchanged: one-robot runs give the numbers of the single-robot loop that came
before the multi-robot one (tables, populations, evaluations and sampled states:
tests/data/before_multi_robot_loop.json).

How they are compared (``_equal``): every count, action, step, string and id exactly, so
every decision of a run is the old one (a single different decision draws other random
numbers, and the counts part at once); every float value by value, within ``RTOL`` (1e-12) of
the largest magnitude of its column. Not bit for bit: a float's last bits are the
arithmetic's, and changing how a value is computed (an order of additions, a power by
multiplications) moves them without changing a decision. A population is compared column by
column, rows in the order of their ids (its table's order breaks ties of fitness by
position). The learner itself gives the same bits on every CPU: ``tests/test_cross_cpu.py``
runs this module again with numpy's vector loops switched off level by level.

The Woods2 figures were taken with the old loop. The wall_follow ones were too, and were then
re-taken, with this loop, after the IR contact fix (the IR sites moved inside the body, so that
a sensor pressed against a wall reads 0 instead of the distance to the wall's far face), which
changes the readings at contacts and so the runs; the old loop with the same fix gave the same
figures, bit for bit. They were re-taken once more with the robot study's defaults (the reward
that pays progress, the teachers' new laws, the learner's and the teaching's defaults of
wall_follow), which change every wall_follow run on purpose. The data's "taken_with" says so,
and how its populations came to be held column by column. ``take_wall_follow`` below makes
those parts (``_take_run`` a run's entry, checked on the Woods2 runs); to re-take them into the
file:

    python tests/test_golden.py "why they were re-taken"
"""

from __future__ import annotations

import hashlib
import json
import sys
import tempfile
from importlib.metadata import version
from pathlib import Path

import ics_lab.sim  # noqa: F401  (MUJOCO_GL=egl, before the first test imports mujoco: run alone, the camera run renders)
import numpy as np
import pytest

from ics_lab.populations.evaluate import compare_populations, evaluate, sample_states
from ics_lab.runs.run import RunSpec, run

PATH = Path(__file__).parent / "data" / "before_multi_robot_loop.json"
DATA = json.loads(PATH.read_text())
RUNS = [name for name, entry in DATA.items() if isinstance(entry, dict) and "columns" in entry]

# The learner's choices that came after the data was taken, set as they were then: exact ties,
# taught steps crediting their action set, no protection of taught rules, and the paper's
# trigger (Woods2's defaults changed with the teaching study; the robot tasks keep these).
OLD_WOODS2 = {"tie_tolerance": 0.0, "taught_credit": "action_set", "protect_taught": False, "breed_taught": True}
# What the data holds: runs of both tasks, ...
TAKEN_RUNS = {
    "woods2-none": RunSpec("woods2", "none", seed=5, problems=40, trigger="paper", xcs=OLD_WOODS2),
    "woods2-oracle": RunSpec("woods2", "oracle", seed=6, problems=40, trigger="paper", xcs=OLD_WOODS2),
    "woods2-noisy": RunSpec("woods2", "noisy:0.2", seed=7, problems=40, covering="similar", trigger="paper",
                            xcs=OLD_WOODS2),
    "woods2-sparse-any": RunSpec("woods2", "sparse:2", seed=8, problems=30, trigger="any", teachings=20,
                                 xcs=OLD_WOODS2),
    "wall_follow-teacher": RunSpec("wall_follow", "wall_follower", seed=1, problems=3, teachings=20,
                                   steps_per_teaching=10, task_options={"episode_steps": 80}),
    "wall_follow-overseer-camera": RunSpec("wall_follow", "overseer", seed=2, problems=2, teachings=10,
                                           steps_per_teaching=5, covering="similar",
                                           task_options={"episode_steps": 60, "encoder": "ir+camera",
                                                         "arena": "lshape"}),
    "wall_follow-none": RunSpec("wall_follow", "none", seed=3, problems=2,
                                task_options={"episode_steps": 60, "side": "left"}),
}
NEW_COLUMNS = {"robot", "robot_teacher", "robot_contacts"}  # the multi-robot loop's: not in the data
MEASURED_LATER: set[str] = set()  # wall_follow's metrics added after the data was last taken (none since the robot study)
# ... and of wall_follow: evaluations of the policies (episodes, seed) and of a taught population,
# and sampled sensor states (the Woods2 evaluations and agreement: test_evaluations_... below)
ROBOT = RunSpec("wall_follow", task_options={"episode_steps": 60})
WALL_POLICIES = ("random", "wall_follower", "overseer")
WALL_FIGURES = ("steps", "in_band", "along_wall", "progress", "collisions", "perimeter")  # robot_contacts came with
# the new loop
WALL_RUN = RunSpec("wall_follow", "wall_follower", seed=1, problems=2, teachings=20, steps_per_teaching=10,
                   task_options={"episode_steps": 60})
WALL_PARTS = (*[name for name in TAKEN_RUNS if name.startswith("wall_follow")], "evaluate", "sample_states",
              "evaluate_population_wall")


RTOL = 1e-12  # a float's tolerance, relative to the largest magnitude of its column


def _population(xcs) -> dict[str, list]:
    """The population's printable table as lists, rows in the order of their ids."""
    columns = xcs.population.columns()
    order = np.argsort(columns["id"], kind="stable")
    return {name: np.asarray(column)[order].tolist() for name, column in columns.items()}


def _equal(old: list, new: list) -> bool:
    """Counts, actions and strings exactly; floats within RTOL of the column's largest
    magnitude (NaN equal to NaN)."""
    old, new = np.asarray(old), np.asarray(new)
    if old.dtype.kind == "f" or new.dtype.kind == "f":
        old, new = old.astype(float), new.astype(float)
        if old.shape != new.shape:
            return False
        nan, inf = np.isnan(old), np.isinf(old)
        if (nan != np.isnan(new)).any() or (inf != np.isinf(new)).any() or (old[inf] != new[inf]).any():
            return False
        finite = ~(nan | inf)
        scale = float(np.abs(old[finite]).max(initial=0.0))
        return bool((np.abs(old[finite] - new[finite]) <= RTOL * scale).all())
    return old.tolist() == new.tolist()


def _same_columns(old: dict, new: dict) -> bool:
    """The same column names, in the same order, each column ``_equal``."""
    return list(old) == list(new) and all(_equal(old[k], new[k]) for k in old)


def _same_figures(old: dict, new: dict) -> bool:
    """The same figures, each number ``_equal`` (relative to itself)."""
    return list(old) == list(new) and all(_equal([old[k]], [new[k]]) for k in old)


def _wall_figures(policy: str, episodes: int, seed: int) -> dict[str, float]:
    got = evaluate(ROBOT, policy, episodes=episodes, seed=seed)["robot0"]
    return {k: got[k] for k in WALL_FIGURES}


def _wall_states() -> list[list[int]]:
    return [s.tolist() for s in sample_states(ROBOT, episodes=2, seed=3)[::7]]


def _take_run(name: str) -> dict:
    """A run's entry in the data: its spec, its table without the multi-robot loop's columns,
    and its population."""
    spec = TAKEN_RUNS[name]
    result = run(spec)
    return {"spec": spec.to_dict(),
            "columns": {k: v for k, v in result.columns.items() if k not in NEW_COLUMNS | MEASURED_LATER},
            "population": _population(result.xcs)}


def take_wall_follow() -> dict:
    """The wall_follow parts of the data, taken with the code at hand, in the data's structure."""
    out = {name: _take_run(name) for name in WALL_PARTS if name in TAKEN_RUNS}
    out["evaluate"] = {policy: _wall_figures(policy, 2, 11) for policy in WALL_POLICIES}
    out["sample_states"] = _wall_states()
    with tempfile.TemporaryDirectory() as tmp:
        run(WALL_RUN, Path(tmp) / "c")
        out["evaluate_population_wall"] = _wall_figures(str(Path(tmp) / "c"), 2, 5)
    return {name: out[name] for name in WALL_PARTS}


def retake_wall_follow(note: str) -> None:
    """Take the wall_follow parts again into the data file, leaving the rest byte for byte as it
    is, and add ``note`` to its "taken_with"; only with the releases the rest was taken with."""
    data = json.loads(PATH.read_text())
    installed = {name: version(name.replace("_", "-")) for name in ("mujoco", "dm_control", "numpy")}
    taken = {name: data["taken_with"][name] for name in installed}
    if installed != taken:
        raise SystemExit(f"the data was taken with {taken}, {installed} is installed: install those releases")
    data.update(take_wall_follow())  # the keys are there: their order is kept
    data["taken_with"]["notes"] = [*data["taken_with"].get("notes", []), note]
    PATH.write_text(json.dumps(data, indent=0))


def test_the_physics_engine_is_the_one_the_numbers_were_taken_with():
    """The robot's numbers depend on MuJoCo's rounding, not only on the loop: pyproject.toml
    pins the release the data was taken with."""
    import mujoco

    assert mujoco.__version__ == DATA["taken_with"]["mujoco"], (
        f"the data was taken with mujoco {DATA['taken_with']['mujoco']}, {mujoco.__version__} is installed: "
        "install the pinned release (scripts/setup does)")


def test_the_data_covers_both_tasks_and_every_figure():
    """The checks below compare what the data holds: runs of both tasks, of several teachers,
    and every figure the evaluations give (not a subset that would leave the rest unchecked)."""
    assert {DATA[name]["spec"]["task"] for name in RUNS} == {"woods2", "wall_follow"} and len(RUNS) >= 6
    assert len({DATA[name]["spec"]["teacher"] for name in RUNS}) >= 4
    assert RUNS == list(TAKEN_RUNS) and all(DATA[name]["spec"] == spec.to_dict()
                                            for name, spec in TAKEN_RUNS.items())  # the runs _take_run takes
    wall = set(WALL_FIGURES)
    assert all(set(figures) == wall for figures in DATA["evaluate"].values()) and len(DATA["evaluate"]) == 3
    assert set(DATA["evaluate_population_wall"]) == wall
    assert all(set(figures) == {"steps", "optimal_steps"} for figures in DATA["evaluate_woods2"].values())
    assert len(DATA["sample_states"]) > 10 and DATA["agree"]["states"] > 0


def bits(result) -> str:
    """A digest of a run's every bit: its table and its population's columns exactly (for
    tests/test_cross_cpu.py, which compares runs of one machine, not with the data)."""
    digest = hashlib.sha256()
    for columns in (result.columns, _population(result.xcs)):
        for name in sorted(columns):
            digest.update(name.encode() + repr(list(columns[name])).encode())
    return digest.hexdigest()


def check_run(name: str):
    """Run the data's run ``name`` and check it against the data; returns its result."""
    entry = DATA[name]
    result = run(RunSpec(**entry["spec"]))
    for column, values in entry["columns"].items():
        assert _equal(values, result.columns[column]), (name, column)
    assert set(result.columns["robot"]) == {"robot0"}
    assert _same_columns(entry["population"], _population(result.xcs)), name
    # every column of the table is compared, but for those the multi-robot loop added, which a
    # single robot fills trivially
    new = set(result.columns) - set(entry["columns"])
    assert new == (NEW_COLUMNS | MEASURED_LATER if entry["spec"]["task"] == "wall_follow"
                   else NEW_COLUMNS - {"robot_contacts"}), new
    assert result.columns["robot_teacher"] == [entry["spec"]["teacher"]] * len(result.columns["robot"])
    assert set(result.columns.get("robot_contacts", [0.0])) == {0.0}
    return result


@pytest.mark.parametrize("name", RUNS)
def test_one_robot_runs_give_the_old_numbers(name):
    check_run(name)


def test_evaluations_and_sampled_states_are_the_old_ones(tmp_path):
    assert list(DATA["evaluate"]) == list(WALL_POLICIES)
    for policy, figures in DATA["evaluate"].items():
        assert _same_figures(figures, _wall_figures(policy, 2, 11)), policy
    assert _wall_states() == DATA["sample_states"]
    woods2 = RunSpec("woods2", xcs=OLD_WOODS2)
    for policy, figures in DATA["evaluate_woods2"].items():
        assert _same_figures(figures, evaluate(woods2, policy, episodes=3, seed=4)["robot0"]), policy
    specs = {name: RunSpec(**DATA[name]["spec"]) for name in ("woods2-oracle", "woods2-none")}
    run(specs["woods2-oracle"], tmp_path / "a")
    run(specs["woods2-none"], tmp_path / "b")
    assert _same_figures(DATA["evaluate_population"], evaluate(woods2, str(tmp_path / "a"), episodes=5, seed=9)["robot0"])
    n, matrix = compare_populations(woods2, [str(tmp_path / "a"), str(tmp_path / "b")], episodes=2)
    # the pair's agreement is the old one; the diagonal was 1 by decree then, and is now each
    # population against itself by the same rule (below 1 where it has ties)
    assert n == DATA["agree"]["states"] and matrix[0, 1] == matrix[1, 0]
    assert _equal([DATA["agree"]["matrix"][0][1]], [matrix[0, 1]])
    from ics_lab.store.populations import load_population
    from ics_lab.mining.agreement import greedy_actions

    states = sample_states(woods2, episodes=2)
    for i, folder in enumerate(("a", "b")):
        learner = load_population(tmp_path / folder)
        sets = [greedy_actions(learner, bits) for bits in states]
        assert matrix[i, i] == np.mean([1.0 if s is None else 1.0 / len(s) for s in sets])
    run(WALL_RUN, tmp_path / "c")
    assert _same_figures(DATA["evaluate_population_wall"], _wall_figures(str(tmp_path / "c"), 2, 5))


# The wall_follow runs as the data held them before the robot study re-took them, and what the
# study changed, set back: the reward of every in-band step, the teachers' old laws, the
# learner's old discount, exploration and no condensation, and Wilson's random covering where a
# run did not name one (the study made the task's covering "similar").
BEFORE_STUDY = json.loads((Path(__file__).parent / "data" / "before_robot_study.json").read_text())
OLD_LAWS = {"wall_follower": "wall_follower:law=reactive", "overseer": "overseer:law=nearest", "none": "none"}
# The teaching study's changes came after, and are set back too (BEFORE_TEACHING below).
OLD_TEACHING = {"ga_in_teaching": True, "taught_margin": 0.0, "taught_floor": 0}
OLD_WALL_FOLLOW = {"task_options": {"reward": "band"},
                   "xcs": {"gamma": 0.7, "p_explr": 0.3, "condense_after": 0, **OLD_TEACHING}}


@pytest.mark.parametrize("name", [name for name in BEFORE_STUDY if name.startswith("wall_follow")])
def test_the_robot_studys_changes_are_switches_that_give_the_old_runs_back(name):
    """Every change of the robot study is an option: set to the old values, the old runs come back
    (every column but the teacher's name, and the population), so the figures of the docs taken
    before the study are the code's too, with those settings (docs/wall-following.md)."""
    entry = BEFORE_STUDY[name]
    held = entry["spec"]
    spec = RunSpec(**{**held, "teacher": OLD_LAWS[held["teacher"]],
                      "task_options": {**held["task_options"], **OLD_WALL_FOLLOW["task_options"]},
                      "xcs": {**held["xcs"], **OLD_WALL_FOLLOW["xcs"]}})
    result = run(spec)
    for column, values in entry["columns"].items():
        if column not in ("run_id", "teacher"):
            assert _equal(values, result.columns[column]), (name, column)
    assert _same_columns(entry["population"], _population(result.xcs)), name


# The taught wall_follow run that the teaching study changed, as the data held it before; the
# study's changes set back (the GA in taught steps, no margin for taught actions), it comes back
# bit for bit.
BEFORE_TEACHING = json.loads((Path(__file__).parent / "data" / "before_teaching_study.json").read_text())


@pytest.mark.parametrize("name", [name for name in BEFORE_TEACHING if name.startswith("wall_follow")])
def test_the_teaching_studys_changes_are_switches_that_give_the_old_runs_back(name, tmp_path):
    entry = BEFORE_TEACHING[name]
    held = entry["spec"]
    result = run(RunSpec(**{**held, "xcs": {**held["xcs"], **OLD_TEACHING}}), tmp_path / "r")
    for column, values in entry["columns"].items():
        assert _equal(values, result.columns[column]), (name, column)
    assert _same_columns(entry["population"], _population(result.xcs)), name


@pytest.mark.parametrize("name", [name for name in TAKEN_RUNS if name.startswith("woods2")])
def test_the_data_maker_gives_the_untouched_runs_as_they_are(name):
    """_take_run, which re-took the wall_follow runs, gives the Woods2 runs' entries as the
    file holds them (taken with the old loop, never re-taken): the same spec, columns and
    population (floats as ``_equal`` compares them)."""
    taken, held = _take_run(name), DATA[name]
    assert list(taken) == list(held) and taken["spec"] == held["spec"]
    assert list(taken["columns"]) == list(held["columns"])
    assert all(_equal(held["columns"][k], v) for k, v in taken["columns"].items())
    assert _same_columns(held["population"], taken["population"])


def test_floats_are_compared_within_the_tolerance_of_their_column_and_the_rest_exactly():
    assert _equal([1000.0, float("nan"), 0.25], [1000.0, float("nan"), 0.25 + 1e-12])  # 1e-15 of 1000
    assert not _equal([1000.0, 0.25], [1000.0, 0.25 + 1e-8]) and not _equal([1.0], [1.0, 1.0])
    assert not _equal([1.0, float("nan")], [1.0, 1.0]) and not _equal([1.0, float("inf")], [1.0, 2.0])
    assert _equal([0.0, 0.0], [0.0, 0.0]) and not _equal([0.0], [1e-300])
    assert not _equal([3, 4], [3, 5]) and _equal(["a"], ["a"]) and not _equal(["a"], ["b"])
    assert _same_figures({"steps": 2.0, "x": 0.5}, {"steps": 2.0, "x": 0.5 + 1e-17})
    assert not _same_figures({"steps": 2.0}, {"steps": 2.0 + 1e-9}) and not _same_figures({"a": 1}, {"b": 1})


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit('usage: python tests/test_golden.py "why the wall_follow parts are re-taken"')
    retake_wall_follow(sys.argv[1])
