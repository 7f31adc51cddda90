"""Soccer recordings: the ball and the scripted side as things, the robots in their team colours."""

from __future__ import annotations

import numpy as np
import pytest

import ics_lab.display.rerun as rerun_recorder
from ics_lab.display.read import Recording
from ics_lab.errors import IcsLabError
from ics_lab.runs.run import RunSpec, run
from ics_lab.plugins import load_task
from ics_lab.sensing.soccer_vision import TEAM_RGBA

SOCCER = RunSpec("soccer", "striker", seed=0, problems=1, task_options={"episode_steps": 40})  # 1 vs 1, scripted


def _rgb(rgba) -> tuple[int, int, int]:
    return tuple(int(round(255 * c)) for c in rgba[:3])


def _unpack(colour: int) -> tuple[int, int, int]:
    """A recorded colour (rerun's 0xRRGGBBAA) as RGB."""
    return colour >> 24, (colour >> 16) & 255, (colour >> 8) & 255


@pytest.fixture(scope="module")
def soccer_recording(tmp_path_factory):
    """A recorded 1 vs 1 run (two episodes of 40 steps, sent in batches of 7 steps) and, read from
    the simulation before each step (the state its actions were chosen in), the ball's centre and
    the scripted opponent's position."""
    soccer = load_task("soccer")
    seen = []
    step = soccer._step

    def spy(self, actions):
        seen.append((self.sim.ball_position(), self.sim.pose(1)[:2]))
        return step(self, actions)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(soccer, "_step", spy)
        patch.setattr(rerun_recorder, "FLUSH_STEPS", 7)
        out = tmp_path_factory.mktemp("soccer")
        run(SOCCER, out, record=True)
    return Recording(out / "run.rrd"), seen


def test_the_ball_and_the_scripted_opponent_are_recorded_at_every_step(soccer_recording):
    rec, seen = soccer_recording
    assert len(seen) == 80
    world = sorted(e for e in rec.rows if e.startswith("/world/"))
    assert [e for e in world if e.startswith("/world/things/")] == ["/world/things/ball", "/world/things/yellow_player"]
    assert "/world/yellow_player" not in world  # not a task robot: a thing
    for entity, k, radius in (("/world/things/ball", 0, 0.0213), ("/world/things/yellow_player", 1, 0.035)):
        positions = rec.values(entity, "Points3D:positions")
        assert len(positions) == len(seen) == rec.rows[entity] - 1  # a point per step, and the static colour
        recorded = np.array([p[0] for p in positions])
        expected = np.array([s[k] for s in seen])
        assert np.allclose(recorded[:, :2], expected, atol=1e-12) and (recorded[:, 2] == 0).all(), entity
        assert rec.values(entity, "Points3D:radii") == [[pytest.approx(radius)]] * len(seen)
    ball = np.array([s[0] for s in seen])
    assert np.ptp(ball, axis=0).max() > 0.01  # the ball moved: the positions are each step's own
    assert [_unpack(c) for (c,) in rec.values("/world/things/ball", "Points3D:colors")] == [(255, 115, 0)]  # pitch.xml
    assert [_unpack(c) for (c,) in rec.values("/world/things/yellow_player", "Points3D:colors")] == \
        [_rgb(TEAM_RGBA["yellow"])]
    assert rec.values("/world/things/ball", "labels") == [["ball"]]


def test_robots_wear_their_team_colours(soccer_recording):
    rec, _ = soccer_recording
    magenta = _rgb(TEAM_RGBA["blue"])
    for entity, column in (("/world/blue_player/body", "Boxes3D:colors"),
                           ("/world/blue_player/body/heading", "Arrows3D:colors"),
                           ("/world/path/blue_player", "Points3D:colors")):
        assert {_unpack(c) for (c,) in rec.values(entity, column)} == {magenta}, entity
    assert len(rec.values("/world/path/blue_player", "Points3D:colors")) == 80  # sent with every position
    task = load_task("soccer")(np.random.default_rng(0), team_size=2, opponents="learners", episode_steps=5)
    try:
        layout = task.layout()
        assert layout["robot_colours"] == [magenta, magenta, _rgb(TEAM_RGBA["yellow"]), _rgb(TEAM_RGBA["yellow"])]
        task.reset()
        assert list(task.things()) == list(layout["things"]) == ["ball"]  # every robot is a task robot
    finally:
        task.close()


def test_robot_colours_and_things_are_checked(tmp_path, monkeypatch):
    wall_follow = load_task("wall_follow")
    layout = wall_follow.layout
    spec = RunSpec("wall_follow", "wall_follower", seed=0, problems=1, task_options={"episode_steps": 5})
    monkeypatch.setattr(wall_follow, "layout", lambda self: {**layout(self), "robot_colours": [(1, 2, 3)] * 2})
    with pytest.raises(IcsLabError, match="gives 2 colours for 1 robots"):
        run(spec, tmp_path / "colours", record=True)
    monkeypatch.setattr(wall_follow, "layout", layout)
    names = iter([{"ball": (0.0, 0.0, 0.02)}] + [{"other": (0.0, 0.0, 0.02)}] * 20)
    monkeypatch.setattr(wall_follow, "things", lambda self: next(names), raising=False)
    with pytest.raises(IcsLabError, match="give the same things at every step"):
        run(spec, tmp_path / "things", record=True)
