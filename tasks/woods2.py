"""Wilson's Woods2 (1995), the multi-step environment of the paper's own experiment.

A toroidal grid of blanks ``.``, rocks ``O``/``Q`` and food ``F``/``G``. The
animat senses its 8 neighbours, north first and clockwise, 3 bits each (``.``
000, ``O`` 010, ``Q`` 011, ``F`` 110, ``G`` 111): 24 bits. Actions 0..7 move
north, north-east, ..., north-west. Moving into a rock leaves the animat where
it is; moving onto food pays 1000 and ends the problem (discount 0). A problem
starts on a uniformly random blank cell and is cut after ``max_steps`` steps
(discount 1). The observation is the animat's ``bits`` and its ``position`` (row,
column). The shipped map is the Woods2 of Wilson (1995); its optimum is
1.6875 mean steps to food.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np
from dm_env import specs

from ics_lab.errors import ConfigError, FileFormatError
from ics_lab.options import OptionSpec
from ics_lab.task import GOAL, LIMIT, Robot, Task

MAP = Path(__file__).with_name("woods2.txt")
CODES = {".": (0, 0, 0), "O": (0, 1, 0), "Q": (0, 1, 1), "F": (1, 1, 0), "G": (1, 1, 1)}
ROCKS = frozenset("OQ")
FOOD = frozenset("FG")
MOVES = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))  # (drow, dcol), N first, clockwise
DIRECTIONS = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")
FOOD_REWARD = 1000.0
MAX_MAP_BYTES = 16 * 2**20  # far more than any grid a learner can use; keeps /dev/zero and the like out


def read_map(path: Path) -> list[str]:
    """The grid rows of a Woods map file, checked: text, rectangular, known cells, food that
    every blank cell can reach (a problem may start on any blank)."""
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_MAP_BYTES + 1)
    except OSError as exc:
        raise FileFormatError(f"{path}: cannot read the map ({exc.strerror}); pass an existing file") from None
    if len(data) > MAX_MAP_BYTES:
        raise FileFormatError(f"{path}: larger than {MAX_MAP_BYTES // 2**20} MiB, not a map; a map is a small text "
                              "file of rows of . O Q F G")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FileFormatError(f"{path}: not a text file (byte {data[exc.start]:#04x} at offset {exc.start} is not "
                              "UTF-8); a map is a text file of rows of . O Q F G") from None
    if "\0" in text:
        raise FileFormatError(f"{path}: not a text file (it holds a NUL byte at offset {text.index(chr(0))}); "
                              "a map is a text file of rows of . O Q F G")
    lines = [(n + 1, line.rstrip("\r")) for n, line in enumerate(text.splitlines()) if line.strip()]
    rows = [row for _, row in lines]

    def where(r: int) -> str:  # blank lines are skipped, so a row's line in the file may differ
        return f"row {r + 1}" if lines[r][0] == r + 1 else f"row {r + 1} (line {lines[r][0]})"

    if not rows:
        raise FileFormatError(f"{path}: the map is empty; a map is rows of . O Q F G")
    width = len(rows[0])
    for r, row in enumerate(rows):
        if len(row) != width:
            raise FileFormatError(f"{path}: {where(r)} has {len(row)} cells, row 1 has {width}; "
                                  "rows must be equally long")
        bad = set(row) - set(CODES)
        if bad:
            ch = min(bad)
            raise FileFormatError(f"{path}: {where(r)}, column {row.index(ch) + 1} has {ch!r}; a map uses only . O Q F G")
    if not any(ch in FOOD for row in rows for ch in row):
        raise FileFormatError(f"{path}: the map has no food; put at least one F or G in it")
    if "." not in "".join(rows):
        raise FileFormatError(f"{path}: the map has no blank cell to start from; make at least one cell '.'")
    distance = food_distances(rows)
    stranded = [(r, c) for r, row in enumerate(rows) for c, ch in enumerate(row) if ch == "." and (r, c) not in distance]
    if stranded:
        r, c = stranded[0]
        others = len(stranded) - 1
        more = f" (and {others} more blank cell{'s' if others > 1 else ''})" if others else ""
        raise FileFormatError(f"{path}: the blank cell at {where(r)}, column {c + 1}{more} has no "
                              "path to food, so a problem starting there could never reach its goal; use a map where "
                              "every blank reaches food (open a way through the rocks, or fill the cell with O)")
    return rows


def food_distances(grid: list[str]) -> dict[tuple[int, int], int]:
    """Breadth-first steps from every blank cell of ``grid`` (a torus) to the nearest food;
    food cells are at 0, and blanks that cannot reach food are left out."""
    height, width = len(grid), len(grid[0])
    dist: dict[tuple[int, int], int] = {}
    frontier = deque()
    for r in range(height):
        for c in range(width):
            if grid[r][c] in FOOD:
                dist[(r, c)] = 0
                frontier.append((r, c))
    while frontier:  # moves are symmetric, so search outwards from the food
        r, c = frontier.popleft()
        for dr, dc in MOVES:
            n = ((r + dr) % height, (c + dc) % width)
            if n not in dist and grid[n[0]][n[1]] == ".":
                dist[n] = dist[(r, c)] + 1
                frontier.append(n)
    return dist


class Woods2(Task):
    """Woods2: one animat, 24 sensor bits, 8 moves; see the module docstring."""

    name = "woods2"
    summary = "Wilson's Woods2 grid world (the paper's experiment): find food in few steps"
    default_teacher = "oracle"
    options = {
        "map": OptionSpec(str, None, "a Woods map file (rows of . O Q F G); default: the shipped Woods2"),
        "max_steps": OptionSpec(int, 50, "steps after which a problem is cut"),
    }
    xcs_defaults = {"N": 800, "beta": 0.2, "gamma": 0.71, "theta_GA": 25, "epsilon_0": 10.0,
                    "chi": 0.8, "mu": 0.04, "P_hash": 0.33, "p_explr": 1.0,
                    "doActionSetSubsumption": False,
                    # Teaching that lasts (measured: the teaching table of docs/woods2.md): a taught step pays
                    # the taught rule alone, taught rules stay until they have been tried, and the GA
                    # does not copy them (their copies held room the general rules needed).
                    "taught_credit": "rule", "protect_taught": True, "breed_taught": False}
    # The teacher teaches from the first step while its budget lasts: with exploit steps that cover
    # (--xcs cover_without_learning=true) the paper's timing skips every state an exploit step
    # covered; without them the two teach alike (tests/test_ics.py).
    teaching_defaults = {"trigger": "any"}
    conformance_options = ({"max_steps": 20},)
    robots = (Robot("robot0", tuple(f"{d}.{b}" for d in DIRECTIONS for b in ("b0", "b1", "b2")), DIRECTIONS),)

    def reward_scale(self, gamma: float) -> float:
        return FOOD_REWARD  # whatever gamma: a problem ends at food

    def __init__(self, rng: np.random.Generator, map: str | None = None, max_steps: int = 50) -> None:
        if max_steps < 1:
            raise ConfigError(f"max_steps={max_steps} is invalid: use an integer >= 1")
        self.rng = rng
        self.max_steps = int(max_steps)
        self.grid = read_map(MAP if map is None else Path(map))
        self.height, self.width = len(self.grid), len(self.grid[0])
        self.blanks = [(r, c) for r in range(self.height) for c in range(self.width) if self.grid[r][c] == "."]
        self._observations = {}  # one read-only observation per blank cell, made once
        for r, c in self.blanks:
            bits = np.array([b for dr, dc in MOVES for b in CODES[self.cell(r + dr, c + dc)]], dtype=np.uint8)
            position = np.array([r, c], dtype=np.int64)
            bits.flags.writeable = position.flags.writeable = False
            self._observations[(r, c)] = ({"bits": bits, "position": position},)
        self.distance = self._food_distances()
        self.position = self.blanks[0]
        self.steps = 0
        self.start_distance = 0

    def cell(self, r: int, c: int) -> str:
        return self.grid[r % self.height][c % self.width]

    def _food_distances(self) -> dict[tuple[int, int], int]:
        """Breadth-first steps from every blank cell to the nearest food (every blank reaches it: read_map checks)."""
        return food_distances(self.grid)

    def best_actions(self, position: tuple[int, int] | None = None) -> list[int]:
        """The moves that shorten the way to the nearest food most (what an oracle teacher does)."""
        r, c = self.position if position is None else position
        here = self.distance.get((r, c))
        if here is None:
            return []
        best = []
        for a, (dr, dc) in enumerate(MOVES):
            n = ((r + dr) % self.height, (c + dc) % self.width)
            if self.distance.get(n) == here - 1:
                best.append(a)
        return best

    def observation_spec(self) -> tuple[dict[str, specs.Array], ...]:
        return ({"bits": self.bits_spec(0),
                 "position": specs.BoundedArray((2,), np.int64, 0, (self.height - 1, self.width - 1),
                                                name="robot0/position")},)

    def _reset(self):
        self.position = self.blanks[int(self.rng.integers(len(self.blanks)))]
        self.steps = 0
        self.start_distance = self.distance[self.position]
        return self._observations[self.position]

    def _step(self, actions: tuple[int, ...]):
        (action,) = actions
        dr, dc = MOVES[action]
        r, c = self.position
        n = ((r + dr) % self.height, (c + dc) % self.width)
        cell = self.grid[n[0]][n[1]]
        self.steps += 1
        if cell in FOOD:
            # The animat eats; the problem ends, so no observation of the food cell is needed.
            return self._observations[self.position], (FOOD_REWARD,), GOAL
        if cell not in ROCKS:
            self.position = n
        return self._observations[self.position], (0.0,), LIMIT if self.steps >= self.max_steps else None

    def world(self, robot: int = 0) -> Woods2:
        return self

    def states(self, robot: int = 0) -> list[np.ndarray]:
        """The bits sensed on every blank cell (where a problem may start or pass), row by row."""
        return [self._observations[cell][0]["bits"] for cell in self.blanks]

    def problem_metrics(self, robot: int = 0) -> dict[str, float]:
        return {"optimal_steps": float(self.start_distance)}

    def layout(self) -> dict[str, list]:
        kinds = {"O": "rock", "Q": "rock", "F": "food", "G": "food"}
        return {"cells": [(float(c), float(-r), kinds[ch]) for r, row in enumerate(self.grid)
                          for c, ch in enumerate(row) if ch in kinds], "robot_radius": 0.3}

    def pose(self, robot: int = 0) -> tuple[float, float, float]:
        r, c = self.position
        return float(c), float(-r), 0.0
