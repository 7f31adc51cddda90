"""Pictures of what robots did (ics-lab picture): the arena, the paths, the same bytes for the same episode."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ics_lab.analysis.pictures import REWARDED
from ics_lab.populations.evaluate import evaluate
from ics_lab.populations.pictures import picture
from ics_lab.runs.run import RunSpec

from commands import command  # tests/commands.py

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "pictures"


def _rgb(hex_colour: str) -> np.ndarray:
    return np.array([int(hex_colour[i:i + 2], 16) for i in (1, 3, 5)])


def _pixels(path: Path, colour: np.ndarray) -> int:
    import cv2

    image = cv2.imread(str(path))[:, :, ::-1].astype(int)
    return int((np.abs(image - colour).max(axis=2) <= 10).sum())


def test_a_picture_is_the_evaluated_episode_and_the_same_bytes_in_another_process(tmp_path):
    spec = RunSpec("wall_follow", task_options={"episode_steps": 120})
    path, title = picture(spec, "wall_follower", tmp_path / "a.png", seed=7)
    figures = evaluate(spec, "wall_follower", episodes=1, seed=7)["robot0"]
    assert f"progress {figures['progress']:.2f}" in title and f"in band {figures['in_band']:.2f}" in title
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert _pixels(path, _rgb(REWARDED)) > 100  # the path in the band
    again = subprocess.run([sys.executable, "-m", "ics_lab.cli", "picture", "wall_follow", "--policy", "wall_follower",
                            "--seed", "7", "--option", "episode_steps=120", "--out", str(tmp_path / "b.png")],
                           capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=120)
    assert again.returncode == 0, again.stderr
    assert (tmp_path / "b.png").read_bytes() == path.read_bytes()
    other, _ = picture(spec, "wall_follower", tmp_path / "c.png", seed=8)  # another episode, another picture
    assert other.read_bytes() != path.read_bytes()


def test_a_game_shows_the_ball_and_both_sides(tmp_path):
    from ics_lab.plugins import load_task

    spec = RunSpec("soccer", task_options={"team_size": 2, "episode_steps": 40})
    path, title = picture(spec, "striker", tmp_path / "game.png")
    assert "goal difference" in title
    task = load_task("soccer")(np.random.default_rng(0), team_size=2)
    layout = task.layout()
    task.close()
    for colour in [layout["things"]["ball"], layout["robot_colours"][0], *layout["things"].values()]:
        assert _pixels(path, np.array(colour)) > 20, colour  # the ball, the learners' side and the scripted one
    assert _pixels(path, _rgb(REWARDED)) == 0  # soccer's paths are in the sides' colours, not by reward


@pytest.mark.parametrize("args, message", [
    (["--out", "x.jpg"], "--out x.jpg: a picture is a PNG file"),
    (["--seed", "-1", "--out", "x.png"], "--seed -1: use an integer >= 0"),
])
def test_bad_picture_options_are_one_line_errors(args, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    done = command("picture", "wall_follow", "--policy", "wall_follower", *args)
    assert done.returncode == 2 and message in done.stderr and "Traceback" not in done.stderr
    assert not list(tmp_path.iterdir())  # nothing written


def test_the_docs_pictures_are_what_the_command_draws(tmp_path):
    """docs/pictures/square-wall_follower.png, as docs/wall-following.md's command makes it."""
    done = command("picture", "wall_follow", "--policy", "wall_follower", "--seed", "9301",
                   "--out", str(tmp_path / "square.png"))
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "square.png").read_bytes() == (DOCS / "square-wall_follower.png").read_bytes()
