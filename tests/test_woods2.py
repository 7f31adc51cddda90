"""Woods2: the map, the sensors, the moves, the optimum, and determinism."""

from __future__ import annotations

import dm_env
import numpy as np
import pytest

from ics_lab.errors import FileFormatError
from ics_lab.plugins import load_task

Woods2 = load_task("woods2")


@pytest.fixture
def task():
    return Woods2(np.random.default_rng(0))


def test_known_figures(task):
    # shared data README: 288 blank cells, 70 distinct inputs, 90 cells at distance 1, 198 at 2.
    assert task.height == 15 and task.width == 30
    assert len(task.blanks) == 288
    assert len({task._observations[c][0]["bits"].tobytes() for c in task.blanks}) == 70
    distances = [task.distance[c] for c in task.blanks]
    assert distances.count(1) == 90 and distances.count(2) == 198
    assert np.mean(distances) == pytest.approx(1.6875)


def test_sensor_bits_north_first_clockwise(task):
    # Cell (1, 1) is row 1 col 1 = 'Q'; the blank (0, 1) above it sees: N = (14, 1) '.',
    # NE = (14, 2) '.', E = (0, 2) '.', SE = (1, 2) 'Q', S = (1, 1) 'Q', SW = (1, 0) '.', W = (0, 0) '.', NW = (14, 0) '.'
    bits = task._observations[(0, 1)][0]["bits"]
    expected = [0, 0, 0] * 3 + [0, 1, 1, 0, 1, 1] + [0, 0, 0] * 3
    assert bits.tolist() == expected
    (robot,) = task.robots
    assert robot.n_bits == 24 and robot.bit_names[0] == "N.b0" and robot.action_names[0] == "N"


def test_rock_leaves_animat_in_place_and_food_ends(task):
    task.reset()
    task.position = (0, 1)
    ts = task.step((4,))  # south is the Q at (1, 1)
    assert task.position == (0, 1) and ts.step_type == dm_env.StepType.MID and ts.reward.tolist() == [0.0]
    task.position = (0, 3)  # (1, 3) is F
    ts = task.step((4,))
    assert ts.last() and ts.discount == 0.0 and ts.reward.tolist() == [1000.0]


def test_toroidal_edges(task):
    task.reset()
    task.position = (0, 0)
    task.step((0,))  # north from row 0 wraps to row 14, a blank row
    assert task.position == (14, 0)
    task.step((6,))  # west from column 0 wraps to column 29
    assert task.position == (14, 29)


def test_step_limit_truncates(task):
    task = Woods2(np.random.default_rng(0), max_steps=3)
    task.reset()
    task.position = (4, 0)  # a blank row: moving east stays on blanks
    for _ in range(2):
        assert not task.step((2,)).last()
    ts = task.step((2,))
    assert ts.last() and ts.discount == 1.0


def test_best_actions_shorten_the_way(task):
    for cell in task.blanks:
        for a in task.best_actions(cell):
            from ics_lab.tasks.woods2 import MOVES

            n = ((cell[0] + MOVES[a][0]) % 15, (cell[1] + MOVES[a][1]) % 30)
            assert task.distance.get(n, 99) == task.distance[cell] - 1


def test_same_seed_same_starts():
    a, b = Woods2(np.random.default_rng(5)), Woods2(np.random.default_rng(5))
    assert [a.reset() and a.position for _ in range(50)] == [b.reset() and b.position for _ in range(50)]


@pytest.mark.parametrize("text,fix", [
    ("", "empty"),
    ("..\n...\n", "equally long"),
    ("..X\n...\n", "'X'"),
    ("...\n.O.\n", "no food"),
])
def test_bad_map_files(tmp_path, text, fix):
    path = tmp_path / "map.txt"
    path.write_text(text)
    with pytest.raises(FileFormatError, match=fix) as err:
        Woods2(np.random.default_rng(0), map=str(path))
    assert str(path) in str(err.value)


def test_missing_map_file(tmp_path):
    with pytest.raises(FileFormatError, match="cannot read"):
        Woods2(np.random.default_rng(0), map=str(tmp_path / "nope.txt"))
