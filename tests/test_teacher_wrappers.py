"""Teachers that behave like people: wrappers that compose (``a/b/base``), a reaction delay,
a random share of requests answered, wrong advice, each wrapper's own random stream, and
``person_like``, the three together."""

from __future__ import annotations

import numpy as np
import pytest

from ics_lab.errors import ConfigError
from ics_lab.plugins import load_task, parse_teacher
from ics_lab.teacher import View
from teachers.noisy import own_stream


@pytest.fixture(scope="module")
def wall():
    task = load_task("wall_follow")(np.random.default_rng(0))
    yield task
    task.close()


class _Seedless(np.random.PCG64):
    """A bit generator without a seed sequence, as one restored from a saved state may be."""

    @property
    def seed_seq(self):
        return None


def _views(task, n, seed=0):
    """n views of a wall_follow episode driven by random actions."""
    rng = np.random.default_rng(seed)
    ts = task.reset()
    out = []
    for step in range(n):
        obs = ts.observation[0]
        out.append(View(0, obs["bits"], obs, None, step))
        ts = task.step((int(rng.integers(5)),))
    return out


def _advice(teacher, views):
    teacher.reset()
    answers = []
    for view in views:
        teacher.observe(view)
        answers.append(teacher.advise(view))
    return answers


def test_a_chain_of_wrappers_is_the_same_teacher_as_the_base_parameters_nested(wall):
    chained = parse_teacher("noisy:0.3/wall_follower")
    assert chained.name == "noisy" and chained.params == {"rate": 0.3, "base": "wall_follower"}
    views = _views(wall, 200)
    by_slash = _advice(chained.build(wall, np.random.default_rng(4)), views)
    by_base = _advice(parse_teacher("noisy:0.3:base=wall_follower").build(wall, np.random.default_rng(4)), views)
    assert by_slash == by_base
    three = parse_teacher("noisy:0.1/sparse:share=0.5/delayed:0.2/wall_follower").build(wall, np.random.default_rng(4))
    kinds = []
    t = three
    while hasattr(t, "inner"):
        kinds.append(t.name)
        t = t.inner
    assert kinds + [t.name] == ["noisy", "sparse", "delayed", "wall_follower"]
    assert three.sees == "sensors"
    # base= takes the rest of the spec, colons and all: a base with parameters of its own.
    assert parse_teacher("noisy:0.1:base=sparse:3").params == {"rate": 0.1, "base": "sparse:3"}
    assert parse_teacher("noisy:rate=0.1:base=replay:runs/a/teaching.jsonl").params["base"] == \
        "replay:runs/a/teaching.jsonl"
    nested = parse_teacher("noisy:0.1:base=sparse:3").build(wall, np.random.default_rng(4))
    assert nested.inner.name == "sparse" and nested.inner.every == 3 and nested.seed is None


def test_chains_teach_robots_in_multi_robot_specs():
    from ics_lab.plugins import parse_teachers

    specs = parse_teachers("noisy:0.1/wall_follower+delayed:0.4/wall_follower:law=reactive", ["robot0", "robot1"])
    assert [(s.name, s.params) for s in specs] == [
        ("noisy", {"rate": 0.1, "base": "wall_follower"}),
        ("delayed", {"delay": 0.4, "base": "wall_follower:law=reactive"})]
    named = parse_teachers("robot1=person_like/wall_follower,robot0=none", ["robot0", "robot1"])
    assert [s.name for s in named] == ["none", "person_like"] and named[1].params == {"base": "wall_follower"}


def test_a_delayed_teacher_answers_for_the_view_it_saw_that_many_control_steps_ago(wall):
    views = _views(wall, 120)
    base = _advice(parse_teacher("wall_follower").build(wall, np.random.default_rng(0)), views)
    late = parse_teacher("delayed:0.3/wall_follower").build(wall, np.random.default_rng(0))
    assert late.steps == 3  # 0.3 s at 10 Hz
    assert _advice(late, views) == [None] * 3 + base[:-3]
    assert _advice(late, views) == [None] * 3 + base[:-3]  # reset() forgets the last problem's views
    assert len(set(base)) > 1  # the random drive meets more than one situation
    # Rounded to the nearest step, half a step up: 0.15 s is 2 steps, 0.14 s one, 0 none.
    for delay, steps in ((0.15, 2), (0.14, 1), (0.25, 3), (0.0, 0)):
        assert parse_teacher(f"delayed:{delay}").build(wall, np.random.default_rng(0)).steps == steps
    # Asked without observe() first, it takes the view as seen now.
    asked = parse_teacher("delayed:0.3").build(wall, np.random.default_rng(0))
    assert [asked.advise(v) for v in views] == [None] * 3 + base[:-3]


@pytest.mark.parametrize("spec, fix", [
    ("delayed:0.01", "less than half of the 0.1 s control step of task wall_follow"),
    ("delayed:-0.1", "use seconds >= 0"),
    ("delayed:0.3/overseer", "sees the world"),
    ("noisy:0.1/", "ends with /"),
    ("noisy:0.1:base=overseer/wall_follower", "overseer wraps no teacher"),
    ("wall_follower/noisy:0.1", "wall_follower wraps no teacher.*noisy:0.1/wall_follower"),
    ("sparse:every=3:share=0.3", "give one"),
    ("sparse:share=1.5", "out of range"),
    ("noisy:0.2:seed=-2", "seed=-2 is invalid"),
    ("person_like:answers=2", "out of range"),
    ("noisy:0.1/none", "never teaches"),
    ("noisy:0.1:seed=4/sparse:share=0.5:seed=4", "seed=4 is given to two wrappers"),
    ("person_like/noisy:0.2:seed=1/wall_follower", "seed=1 is given to two wrappers"),
    ("person_like:wrong=2", "person_like: wrong=2.0 is out of range"),
    ("person_like:delay=0.01", "give person_like:delay= at least 0.05 s"),
])
def test_wrong_wrapper_specs_are_errors_that_say_what_to_give(wall, spec, fix):
    with pytest.raises(ConfigError, match=fix.replace("(", r"\(")):
        parse_teacher(spec).build(wall, np.random.default_rng(0))


def test_sparse_with_a_share_answers_that_share_of_requests(wall):
    views = _views(wall, 60)
    full = _advice(parse_teacher("wall_follower").build(wall, np.random.default_rng(0)), views)
    sparse = parse_teacher("sparse:share=0.3").build(wall, np.random.default_rng(5))
    answered = []
    for _ in range(50):  # 3000 requests
        got = _advice(sparse, views)
        assert all(a is None or a == b for a, b in zip(got, full))
        answered += [a is not None for a in got]
    assert abs(np.mean(answered) - 0.3) < 0.03  # 3 binomial standard deviations: 0.025
    again = parse_teacher("sparse:share=0.3").build(wall, np.random.default_rng(5))
    assert [a is not None for _ in range(50) for a in _advice(again, views)] == answered


def test_a_wrapper_with_a_seed_of_its_own_draws_the_same_whatever_else_draws(wall):
    views = _views(wall, 300)
    # The inner wrapper draws from the run's stream; the outer one, with its own seed, does not
    # see those draws: it leaves the same requests unanswered for either inner rate.
    def unanswered(inner_rate):
        outer = parse_teacher(f"sparse:share=0.5:seed=3/noisy:{inner_rate}").build(wall, np.random.default_rng(8))
        return [a is None for a in _advice(outer, views)]
    assert unanswered(0.1) == unanswered(0.6)
    # Without its own seed, the two share one stream, and the inner draws move the outer ones.
    def shared(inner_rate):
        outer = parse_teacher(f"sparse:share=0.5/noisy:{inner_rate}").build(wall, np.random.default_rng(8))
        return [a is None for a in _advice(outer, views)]
    assert shared(0.1) != shared(0.6)
    # The own stream comes from the run's seed, not from its draws: another run seed, another stream.
    rng = np.random.default_rng(8)
    first = own_stream(rng, 3).random(4)
    rng.random(100)
    assert np.array_equal(own_stream(rng, 3).random(4), first)
    assert not np.array_equal(own_stream(rng, 4).random(4), first)
    assert not np.array_equal(own_stream(np.random.default_rng(9), 3).random(4), first)
    assert not np.array_equal(own_stream(rng, 3, robot=1).random(4), first)  # each robot its own
    with pytest.raises(ConfigError, match="seed sequence"):
        own_stream(np.random.Generator(np.random.MT19937()).__class__(_Seedless()), 3)


def test_person_like_is_late_answers_a_share_and_errs(wall):
    views = _views(wall, 300)
    person = parse_teacher("person_like").build(wall, np.random.default_rng(2))
    assert (person.delay, person.answers, person.wrong) == (0.3, 0.3, 0.1)
    spelled = parse_teacher("noisy:rate=0.1:seed=1/sparse:share=0.3:seed=2/delayed:delay=0.3/wall_follower")
    got = _advice(person, views)
    assert got == _advice(spelled.build(wall, np.random.default_rng(2)), views)
    late = _advice(parse_teacher("delayed:0.3/wall_follower").build(wall, np.random.default_rng(2)), views)
    answered = [(a, b) for a, b in zip(got, late) if a is not None]
    assert got[:3] == [None] * 3
    assert 0.2 < len(answered) / 297 < 0.4
    wrong = np.mean([a != b for a, b in answered])
    assert 0.02 < wrong < 0.25  # 10% of about 90 answers


def test_a_session_shows_the_teacher_every_step_even_where_it_does_not_ask(wall):
    """The delay counts control steps, not requests: the session calls observe() at every step."""
    from ics_lab.ics.session import Session
    from ics_lab.xcs import XCS, XCSConfig

    seen = []

    class Watching(type(parse_teacher("wall_follower").build(wall, np.random.default_rng(0)))):
        def observe(self, view):
            seen.append(view.step)

    teacher = Watching(wall, np.random.default_rng(0))
    xcs = XCS(XCSConfig(N=200), n_actions=5, n_bits=24, seed=0)
    session = Session(xcs, teacher)
    session.begin_problem(explore=False)  # no teaching in an exploit problem: advise is never asked
    for view in _views(wall, 12):
        session.step(view)
        session.reward(0.0, terminal=False)
    session.end_problem(terminal=False, bits=None)
    assert seen == list(range(12))
