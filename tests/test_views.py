"""Every view of a recording's blueprint shows data: checked against the recording itself.

The blueprint a viewer shows is the last one a recording holds (the recorder sends it again
at the end, without the views that got no data). Each of its views must show entities of
the recording that hold what that kind of view draws, on the ``step`` timeline a viewer
opens with (or static, for the arena), and the seed's "rule activations" view must be there.
"""

from __future__ import annotations

import pytest

from ics_lab.display.read import Recording
from ics_lab.runs.run import RunSpec, run

# what a kind of view draws: a component of one of these archetypes
DRAWS = {"3D": ("Points3D", "Arrows3D", "LineStrips3D", "Boxes3D"), "2D": ("Image",), "TimeSeries": ("Scalars",),
         "TextLog": ("TextLog",), "TextDocument": ("TextDocument",)}
STATIC_OK = {"3D"}  # the walls of an arena are data for a 3D view; the others draw along the timeline

RUNS = {
    "wall_follow": RunSpec("wall_follow", "wall_follower", problems=2, task_options={"episode_steps": 60}),
    "soccer, 2 vs 2": RunSpec("soccer", "striker", problems=2, task_options={"team_size": 2, "episode_steps": 30}),
    "woods2": RunSpec("woods2", "oracle", problems=4),
}


@pytest.fixture(scope="module", params=sorted(RUNS))
def recording(request, tmp_path_factory):
    out = tmp_path_factory.mktemp("views")
    run(RUNS[request.param], out, record=True, image_interval=5)
    return request.param, Recording(out / "run.rrd")


def _drawn(rec: Recording, entity: str, kind: str) -> bool:
    timelines = {"step", ""} if kind in STATIC_OK else {"step"}
    return any(component.split(":")[0] in DRAWS[kind] and timelines & on
               for component, on in rec.components[entity].items())


def test_every_view_of_the_blueprint_shows_data(recording):
    name, rec = recording
    views = rec.views()
    assert views, name
    for view in views:
        assert view["kind"] in DRAWS, (name, view)
        shown = [entity for entity in rec.shown_by(view) if _drawn(rec, entity, view["kind"])]
        assert shown, f"{name}: view {view['name']!r} ({view['kind']}, {view['origin']}) shows nothing"


def test_the_views_a_person_needs_are_there(recording):
    name, rec = recording
    names = [view["name"] for view in rec.views()]
    robots = sorted(entity.split("/")[1] for entity in rec.components if entity.endswith("/now"))
    assert len(robots) == (2 if "2 vs 2" in name else 1), (name, robots)  # the scripted side has no learners
    for robot in robots:  # the seed's rule activations: the match set, by bit name, at each step
        assert f"{robot}: now (what it senses, its rules, who chose)" in names, (name, names)
        assert f"{robot}: decisions and events" in names
    assert "world (from above)" in names and "reward per step" in names
    has_camera = not name.startswith("woods2")
    assert any(view["kind"] == "2D" for view in rec.views()) == has_camera, name
    assert any(n.startswith("exploit problems") for n in names) and any(n.startswith("explore problems") for n in names)


def test_the_now_document_names_the_rules_bits(recording):
    name, rec = recording
    robot = min(entity for entity in rec.components if entity.endswith("/now"))
    document = rec.values(robot, "TextDocument:text")
    steps = rec.values(robot.replace("/now", "/decision"), "TextLog:text")
    assert len(document) == len(steps) > 0
    text = document[-1][0]
    assert text.startswith("**step ") and "| action | condition | prediction | error | fitness | n |" in text
    assert "chosen by" in text and "senses (the bits that are 1)" in text


def test_a_view_without_data_is_left_out_of_the_finished_recording(tmp_path, monkeypatch):
    """A run whose exploit problems sent no figures (as a teaching session's, which has none):
    the blueprint sent at the start has the exploit view, the one at the end has not."""
    import ics_lab.display.rerun as recorder

    end_problem = recorder.RerunRecorder.end_problem
    monkeypatch.setattr(recorder.RerunRecorder, "end_problem", lambda self, problem, mode, figures: None
                        if mode == "exploit" else end_problem(self, problem, mode, figures))
    run(RUNS["wall_follow"], tmp_path, record=True)
    rec = Recording(tmp_path / "run.rrd")
    names = [view["name"] for view in rec.views()]
    assert not any(n.startswith("exploit problems") for n in names) and any(n.startswith("explore") for n in names)
    assert len(rec.blueprints) == 2  # the first, sent as the run began, had every view
    test_every_view_of_the_blueprint_shows_data(("exploit figures left out", rec))


def test_ir_rays_are_coloured_by_the_encoders_level(recording):
    """Near and far at a glance: a ray's colour is the level of the IR encoder its range falls in."""
    import numpy as np

    from ics_lab.display.rerun import RAY_FAR, RAY_LEVEL_COLOURS, RAY_NOTHING

    name, rec = recording
    if name != "wall_follow":
        pytest.skip("the wall_follow recording's rays (levels 0.02, 0.04, 0.06, 0.09)")
    vectors = [v for step in rec.values("/world/ir/robot0", "Arrows3D:vectors") for v in step]
    colours = [c for step in rec.values("/world/ir/robot0", "Arrows3D:colors") for c in step]
    assert len(vectors) == len(colours) > 100
    lengths = np.linalg.norm(np.array(vectors), axis=1)
    rgb = [(c >> 24, (c >> 16) & 255, (c >> 8) & 255) for c in colours]
    levels = (0.02, 0.04, 0.06, 0.09)
    seen = set()
    for length, colour in zip(lengths, rgb):
        if length >= 0.1 - 1e-6:
            expected = RAY_NOTHING
        elif length >= levels[-1]:
            expected = RAY_FAR
        else:
            expected = tuple(int(v) for v in RAY_LEVEL_COLOURS[sum(length >= t for t in levels)])
        if abs(length - min(levels, key=lambda t: abs(t - length))) > 1e-4:  # float32 vectors: not at an edge
            assert colour == tuple(expected), (length, colour)
            seen.add(tuple(expected))
    assert len(seen) >= 3  # the band's levels and the open room


def test_the_camera_shows_what_its_encoder_found(recording):
    """Over each soccer camera frame: the thirds, and the label of every camera bit that is 1
    in that third (ball.left: 'ball' in the left third)."""
    name, rec = recording
    if not name.startswith("soccer"):
        pytest.skip("the soccer recording's camera bits (wall_follow's default encoder reads the IR only)")
    robot = "blue_striker"
    assert rec.rows[f"/{robot}/camera/thirds"] == 1
    bit_names = rec.values(f"/{robot}/bit_names", "TextDocument:text")[0][0].splitlines()
    frames = rec.values(f"/{robot}/camera/found", "Points2D:labels")  # in step order
    assert len(frames) == rec.rows[f"/{robot}/camera"] > 0
    bits = rec.values(f"/{robot}/bits", "bits")
    frame_steps, every_step = _steps_with(rec, f"/{robot}/camera/found"), _steps_with(rec, f"/{robot}/bits")
    seen = 0
    for step, labels in zip(frame_steps, frames):  # a frame's labels: the objects of the camera bits that are 1
        row = bits[every_step.index(step)]
        expected = sorted(n.split(".")[0] for n, b in zip(bit_names, row)
                          if b and n.split(".")[-1] in ("left", "centre", "right"))
        assert sorted(labels or []) == expected, (step, labels, expected)
        seen += len(expected)
    assert seen > 0  # the ball, a goal or a robot was in view in some frame


def _steps_with(rec: Recording, entity: str) -> list[int]:
    """The steps at which ``entity`` has rows, in order."""
    steps = []
    for batch in rec._batches[entity]:
        if "step" in batch.schema.names:
            steps += batch.column("step").to_pylist()
    return sorted(steps)


def test_the_band_is_marked_on_the_side_ray(recording):
    """Wall following: the band (0.015-0.06 m of the right IR range) is drawn on the right ray at
    each step, and the step's document reads that range out against the band; a task without a
    band (soccer, Woods2) records none."""
    name, rec = recording
    if name != "wall_follow":
        assert not any(entity.startswith("/world/band/") for entity in rec.rows), name
        return
    _check_band(rec, ray=5, sensor="ir_right")  # IR_NAMES: the right sensor


def test_the_band_follows_the_chosen_side(tmp_path):
    run(RunSpec("wall_follow", "wall_follower", problems=1, task_options={"episode_steps": 40, "side": "left"}),
        tmp_path, record=True)
    _check_band(Recording(tmp_path / "run.rrd"), ray=0, sensor="ir_left")


def test_a_band_on_a_ray_the_robots_lack_is_a_clear_error(tmp_path, monkeypatch):
    from ics_lab.errors import IcsLabError
    from ics_lab.plugins import load_task

    task = load_task("wall_follow")
    layout = task.layout
    monkeypatch.setattr(task, "layout", lambda self: {**layout(self), "ray_band": {"ray": 8, "name": "ir_right",
                                                                                   "low": 0.015, "high": 0.06}})
    with pytest.raises(IcsLabError, match=r"layout\(\)\['ray_band'\] names ray 8, but its robots have 8 rays"):
        run(RunSpec("wall_follow", "wall_follower", problems=1, task_options={"episode_steps": 5}), tmp_path,
            record=True)


def _check_band(rec: Recording, ray: int, sensor: str) -> None:
    import re

    import numpy as np

    strips = rec.values("/world/band/robot0", "LineStrips3D:strips")
    origins = rec.values("/world/ir/robot0", "Arrows3D:origins")
    vectors = rec.values("/world/ir/robot0", "Arrows3D:vectors")
    documents = [text for (text,) in rec.values("/robot0/now", "TextDocument:text")]
    assert len(strips) == len(origins) == len(documents) >= 40
    inside = 0
    for (strip,), starts, arrows, document in zip(strips, origins, vectors, documents):
        start, direction = np.array(starts[ray]), np.array(arrows[ray])
        reading = float(np.linalg.norm(direction))  # a ray is drawn as long as its range
        direction /= reading
        assert np.allclose(strip, [start + 0.015 * direction, start + 0.06 * direction], atol=1e-5)
        if reading >= 0.1 - 1e-6:
            assert f"`{sensor}` sees nothing: range outside the band 15.0-60.0 mm" in document
            continue
        read = re.search(rf"`{sensor}` reads ([0-9.]+) mm: range (inside|outside) the band 15.0-60.0 mm", document)
        assert read, document
        assert abs(float(read.group(1)) - 1000 * reading) < 0.01  # the range drawn is the range read out
        if min(abs(reading - 0.015), abs(reading - 0.06)) > 1e-6:  # float32 vectors: not at an edge
            assert read.group(2) == ("inside" if 0.015 <= reading <= 0.06 else "outside"), (reading, document)
        inside += read.group(2) == "inside"
    assert inside > 5  # the scripted follower meets the wall within its first episode
