"""Learning figures of the docs, measured by the same code as `ics-lab reproduce`: minutes of learning
runs, in the CI-only tier (scripts/test --ci)."""

from __future__ import annotations

import pytest

from ics_lab.store.results import to_arrow
from ics_lab.runs.run import RunSpec, run
from ics_lab.analysis.summary import curves, final_means

pytestmark = [pytest.mark.slow, pytest.mark.ci]


def table(teacher: str, seeds, problems: int):
    import pyarrow as pa

    return pa.concat_tables([to_arrow(run(RunSpec("woods2", teacher, seed=s, problems=problems)).columns)
                             for s in seeds])


def test_teaching_halves_the_steps_at_problem_50():
    # 10 seeds, as the paper; "steps at problem 50" is the mean over exploit problems 1-50.
    none = curves(table("none", range(10), 50), "steps")["none"][:, 49].mean()
    oracle = curves(table("oracle", range(10), 50), "steps")["oracle"][:, 49].mean()
    assert oracle <= 0.5 * none, (oracle, none)


@pytest.mark.parametrize("seed", [0, 7])
def test_no_teaching_reaches_near_optimal_steps(seed):
    # Known optimum 1.6875; the peers reach 1.67. Problems 4001-5000 of a 5000-problem run.
    means = final_means(table("none", [seed], 5000), last=1000)["none"]
    assert means.max() <= 1.75, means


def test_taught_robot_keeps_the_wall_more_than_random_also_in_a_new_room(tmp_path):
    # The wall-following figures of docs/wall-following.md from before the robot study, seed 0: 150
    # episode pairs in the square room, with the settings of then (the robot and teaching studies'
    # changes are options set back). Since the IR contact fix the taught learner beats random by more than 5x in both
    # rooms but stays below its teacher (0.264 and 0.268 against 0.487 and 0.400).
    from ics_lab.populations.evaluate import evaluate

    spec = RunSpec("wall_follow", "wall_follower:law=reactive", seed=0, problems=150, teachings=200,
                   steps_per_teaching=10, covering="similar", task_options={"reward": "band"},
                   xcs={"gamma": 0.7, "p_explr": 0.3, "condense_after": 0, "ga_in_teaching": True, "taught_margin": 0.0,
                        "taught_floor": 0})
    run(spec, tmp_path)
    population = str(tmp_path / "population.npz")
    readme = {"square": (0.264, 0.487, 0.038), "lshape": (0.268, 0.400, 0.046)}  # learned, teacher, random
    for arena, figures in readme.items():
        task = RunSpec("wall_follow", task_options={"arena": arena})
        learned = evaluate(task, population, episodes=4)["robot0"]["in_band"]
        teacher = evaluate(task, "wall_follower:law=reactive", episodes=4)["robot0"]["in_band"]
        random = evaluate(task, "random", episodes=4)["robot0"]["in_band"]
        assert (round(learned, 3), round(teacher, 3), round(random, 3)) == figures, arena
        assert 5 * random < learned < teacher, (arena, learned, teacher, random)


def test_an_untaught_robot_learns_to_follow_the_wall_on_a_held_out_seed(tmp_path):
    # docs/wall-following.md, the robot study's held-out table, seed 300: after 150 episodes with
    # the task's defaults the untaught learner makes 1.02 of the teacher's progress in 10 greedy
    # episodes of evaluation seed 4242 (3.152 m against 3.104 m), its population condensed to
    # 0.321 macro per micro, and it follows the walls of lshape too (3.018 m, the teacher 3.041 m).
    from ics_lab.populations.evaluate import evaluate

    result = run(RunSpec("wall_follow", "none", seed=300, problems=150), tmp_path)
    population = str(tmp_path / "population.npz")
    square = RunSpec("wall_follow")
    learned = evaluate(square, population, episodes=10, seed=4242)["robot0"]["progress"]
    teacher = evaluate(square, "wall_follower", episodes=10, seed=4242)["robot0"]["progress"]
    assert (round(learned, 3), round(teacher, 3)) == (3.152, 3.104)
    macro, micro = result.columns["macro_size"][-1], result.columns["micro_size"][-1]
    assert round(macro / micro, 3) == 0.321
    lshape = RunSpec("wall_follow", task_options={"arena": "lshape"})
    assert round(evaluate(lshape, population, episodes=10, seed=4242)["robot0"]["progress"], 3) == 3.018


def test_a_taught_robot_follows_the_wall_from_its_first_episodes_on_a_held_out_seed():
    # docs/wall-following.md, teaching that is kept, seed 300: with the task's defaults (200
    # teachings of 10 steps by the wall follower, no GA in taught steps, taught_margin 3) the
    # taught learner's exploit episodes 1-5 make 3.131 m an episode, 1.01 of the teacher's 3.104 m
    # (10 greedy episodes of evaluation seed 4242); every one of them makes more than 3 m, and the
    # teacher drove all 1500 explore steps before them.
    columns = run(RunSpec("wall_follow", "wall_follower", seed=300, problems=5)).columns
    progress = [p for p, mode in zip(columns["progress"], columns["mode"]) if mode == "exploit"]
    assert round(sum(progress) / 5, 3) == 3.131 and min(progress) > 3.0
    assert columns["taught_steps"][-1] == 1500  # the teacher drove every explore step of episodes 1-5
