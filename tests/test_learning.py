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
    # The wall-following figures of docs/wall-following.md, seed 0: 150 episode pairs in the square room. Since
    # the IR contact fix the taught learner beats random by more than 5x in both rooms but
    # stays below its teacher (0.264 and 0.268 against 0.487 and 0.400; before the fix it
    # matched the teacher, a gain the faulty contact reading made).
    from ics_lab.populations.evaluate import evaluate

    spec = RunSpec("wall_follow", "wall_follower", seed=0, problems=150, teachings=200, steps_per_teaching=10,
                   covering="similar")
    run(spec, tmp_path)
    population = str(tmp_path / "population.npz")
    readme = {"square": (0.264, 0.487, 0.038), "lshape": (0.268, 0.400, 0.046)}  # learned, teacher, random
    for arena, figures in readme.items():
        task = RunSpec("wall_follow", task_options={"arena": arena})
        learned = evaluate(task, population, episodes=4)["robot0"]["in_band"]
        teacher = evaluate(task, "wall_follower", episodes=4)["robot0"]["in_band"]
        random = evaluate(task, "random", episodes=4)["robot0"]["in_band"]
        assert (round(learned, 3), round(teacher, 3), round(random, 3)) == figures, arena
        assert 5 * random < learned < teacher, (arena, learned, teacher, random)
