"""The Interactive Classifier System: rule generation, triggers, budget, session, teachers."""

from __future__ import annotations

import numpy as np
import pytest

from ics_lab.errors import ConfigError, UnknownNameError
from ics_lab.ics.covering import SimilarityCovering
from ics_lab.ics.rgc import RuleGeneration
from ics_lab.ics.session import Session
from ics_lab.ics.triggers import TRIGGERS, AnyStep, Covering, Empty, PaperEmpty, PaperTiming, TeachingBudget, make_trigger
from ics_lab.plugins import load_task, parse_teacher
from ics_lab.teacher import Teacher, View
from ics_lab.xcs import XCS, XCSConfig

BITS = np.array([1, 0, 1, 1], dtype=np.uint8)
VIEW = View(0, BITS, {"bits": BITS}, None, 0)


def learner(**changes) -> XCS:
    return XCS(XCSConfig(N=50, **changes), n_actions=3, n_bits=4, seed=0)


def test_rgc_inserts_then_increments():
    xcs = learner()
    rules = RuleGeneration()
    slot, inserted = rules.teach(xcs, BITS, 2)
    xcs.reward(0.0, terminal=True)
    assert inserted and xcs.pop.numerosity[slot] == 1
    assert xcs.pop.condition_text(slot) == "1011" and xcs.pop.action[slot] == 2
    again, inserted_again = rules.teach(xcs, BITS, 2)
    xcs.reward(0.0, terminal=True)
    assert again == slot and not inserted_again and xcs.pop.numerosity[slot] == 2
    assert xcs.pop.macro_size == 1 and xcs.pop.micro_size == 2
    other, new = rules.teach(xcs, BITS, 1)  # same condition, other action: a new rule
    assert new and other != slot and xcs.pop.macro_size == 2


def test_rgc_taught_parameters_and_general_condition():
    xcs = learner(P_hash=1.0)
    slot, _ = RuleGeneration(condition="general", prediction=500.0, fitness=0.3).teach(xcs, BITS, 0)
    assert xcs.pop.condition_text(slot) == "####"
    assert xcs.pop.prediction[slot] == 500.0 and xcs.pop.fitness[slot] == 0.3
    with pytest.raises(ConfigError, match="taught condition"):
        RuleGeneration(condition="vague")


def test_taught_action_is_executed_and_credited():
    xcs = learner(beta=0.5)
    slot, _ = RuleGeneration().teach(xcs, BITS, 1)
    assert xcs.last.action == 1 and xcs.last.chosen_by == "teacher"
    xcs.reward(100.0, terminal=True)
    # MAM: the first update sets the prediction to the payoff.
    assert xcs.pop.prediction[slot] == pytest.approx(100.0) and xcs.pop.experience[slot] == 1


def test_paper_timing():
    xcs = learner(epsilon_0=10.0)
    trigger = PaperTiming()
    assert trigger.should_teach(xcs, BITS)  # empty population: covering would happen
    xcs.act(BITS)  # covering fills all 3 actions
    xcs.reward(0.0, terminal=True)
    m = xcs.match_set(BITS)
    xcs.pop.error[m] = 50.0  # every matching rule inaccurate
    assert trigger.should_teach(xcs, BITS)
    xcs.pop.error[m[0]] = 1.0  # one accurate, experienced rule: no teaching
    xcs.pop.experience[m[0]] = 3
    assert not trigger.should_teach(xcs, BITS)
    assert not Covering().should_teach(xcs, BITS) and AnyStep().should_teach(xcs, BITS)
    with pytest.raises(UnknownNameError, match="did you mean"):
        make_trigger("papr")


OTHER = np.array([0, 1, 0, 0], dtype=np.uint8)


def add_rule(xcs: XCS, condition: str, action: int, error: float = 0.0, experience: int = 0) -> int:
    """A hand-made rule: condition over 0, 1, # (character i: input bit i)."""
    care = int("".join("0" if c == "#" else "1" for c in reversed(condition)), 2)
    value = int("".join("1" if c == "1" else "0" for c in reversed(condition)), 2)
    return xcs.pop.add(care, value, action, prediction=10.0, error=error, fitness=0.1, time_stamp=0,
                       experience=experience)


def fires(xcs: XCS) -> dict[str, bool]:
    return {name: cls().should_teach(xcs, BITS) for name, cls in TRIGGERS.items()}


def test_the_two_readings_of_covering_would_occur():
    xcs = learner(epsilon_0=10.0)  # 3 actions: theta_mna is 3
    xcs.encode(BITS)
    assert fires(xcs) == dict.fromkeys(TRIGGERS, True)  # no rule at all: every trigger fires
    add_rule(xcs, "0100", 0)  # a rule for another input does not apply here
    assert Empty().should_teach(xcs, BITS) and not Empty().should_teach(xcs, OTHER)
    slot = add_rule(xcs, "1#11", 1)  # one applicable rule, one action of 3: only XCS's reading holds
    assert xcs.pop.condition_text(slot) == "1#11"
    assert not Empty().should_teach(xcs, BITS) and Covering().should_teach(xcs, BITS)
    add_rule(xcs, "####", 0)
    add_rule(xcs, "1##1", 0)  # three rules, two distinct actions: still fewer than theta_mna
    assert not Empty().should_teach(xcs, BITS) and Covering().should_teach(xcs, BITS)
    add_rule(xcs, "10##", 2)  # 3 distinct actions: neither reading holds
    assert not Empty().should_teach(xcs, BITS) and not Covering().should_teach(xcs, BITS)
    assert Empty().should_teach(xcs, np.array([0, 0, 1, 0], dtype=np.uint8)) is False  # "####" applies


def test_covering_reading_follows_theta_mna():
    xcs = learner(theta_mna=2)
    xcs.encode(BITS)
    add_rule(xcs, "1011", 1)
    assert Covering().should_teach(xcs, BITS)  # 1 action < theta_mna = 2
    add_rule(xcs, "1###", 2)
    assert not Covering().should_teach(xcs, BITS)
    one = learner(theta_mna=1)  # with theta_mna = 1 the two readings agree
    one.encode(BITS)
    assert Covering().should_teach(one, BITS) and Empty().should_teach(one, BITS)
    add_rule(one, "1011", 1)
    assert not Covering().should_teach(one, BITS) and not Empty().should_teach(one, BITS)


def test_paper_empty_decides_by_accuracy_wherever_a_rule_applies():
    xcs = learner(epsilon_0=10.0)
    xcs.encode(BITS)
    assert PaperEmpty().should_teach(xcs, BITS)  # empty match set: no accurate rule
    slot = add_rule(xcs, "1011", 1, error=0.0, experience=0)
    assert PaperEmpty().should_teach(xcs, BITS)  # accurate-looking but never updated
    xcs.pop.experience[slot] = 1
    # One accurate, updated rule: the paper's trigger in the paper's reading stops; `paper`
    # (XCS's reading) still teaches, since 1 action of 3 means covering would occur.
    assert not PaperEmpty().should_teach(xcs, BITS) and PaperTiming().should_teach(xcs, BITS)
    xcs.pop.error[slot] = 10.0  # error not below epsilon_0: inaccurate
    assert PaperEmpty().should_teach(xcs, BITS)
    xcs.pop.error[slot] = 9.5
    add_rule(xcs, "####", 0, error=500.0, experience=20)  # one accurate rule is enough
    assert not PaperEmpty().should_teach(xcs, BITS)
    assert PaperEmpty(min_experience=2).should_teach(xcs, BITS)  # the accurate one has 1 update


def woods2_runs(trigger: str, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A Woods2 run's exploit steps and teachings started in each explore problem."""
    from ics_lab.runs.run import RunSpec, run

    columns = run(RunSpec("woods2", "oracle", seed=seed, problems=120, trigger=trigger)).columns
    mode = np.array(columns["mode"])
    taught = np.array(columns["teachings"])[mode == "explore"]
    return np.array(columns["steps"])[mode == "exploit"], np.diff(taught, prepend=0)


@pytest.mark.slow  # Woods2 runs under every trigger
@pytest.mark.parametrize("seed", [0, 1])
def test_triggers_on_woods2_differ_where_they_should(seed):
    any_steps, any_teachings = woods2_runs("any", seed)
    # `any` teaches the first 50 explore problems, one teaching each (a taught problem is
    # shorter than a teaching of 3 steps); XCS's reading of covering holds all that time.
    assert any_teachings[:50].tolist() == [1] * 50 and any_teachings[50:].sum() == 0
    for trigger in ("paper", "covering"):
        steps, teachings = woods2_runs(trigger, seed)
        assert teachings.tolist() == any_teachings.tolist()
    # The paper's reading: once rules cover the world (autonomous steps cover with #), no
    # match set is empty, and the budget is not spent.
    empty_steps, empty_teachings = woods2_runs("empty", seed)
    assert 0 < empty_teachings.sum() < 50 and not np.array_equal(empty_steps, any_steps)
    # With accuracy deciding, states with an accurate rule are not taught: the 50 teachings
    # spread over more problems, some of which go untaught.
    paper_steps, paper_teachings = woods2_runs("paper_empty", seed)
    assert paper_teachings.sum() == 50 and (paper_teachings[:50] == 0).any()
    assert not np.array_equal(paper_steps, any_steps)


class Scripted(Teacher):
    name = "test-scripted"

    def __init__(self, task, rng, answer=2):
        super().__init__(task, rng)
        self.answer = answer
        self.asked = 0

    def advise(self, view: View):
        self.asked += 1
        return self.answer


def test_budget_counts_teachings_and_steps():
    xcs = learner()
    teacher = Scripted(None, np.random.default_rng(0))
    session = Session(xcs, teacher, trigger=AnyStep(), budget=TeachingBudget(teachings=2, steps_per_teaching=3))
    for _ in range(3):  # three problems of 4 steps each
        session.begin_problem(explore=True)
        for step in range(4):
            session.step(VIEW)
            session.reward(0.0, terminal=step == 3)
        session.end_problem(terminal=True)
    # Problem 1: a teaching of 3 steps, then a second one starts at step 4 and is cut by the
    # end of the problem (1 step). Then the budget is spent and the learner acts alone.
    assert session.teachings == 2 and session.taught_steps == 4 and session.budget_left == 0


def test_no_teaching_in_exploit_problems():
    xcs = learner()
    teacher = Scripted(None, np.random.default_rng(0))
    session = Session(xcs, teacher, trigger=AnyStep())
    session.begin_problem(explore=False)
    session.step(VIEW)
    session.reward(0.0, terminal=True)
    assert teacher.asked == 0 and session.teachings == 0


def test_teacher_none_means_learner_acts():
    xcs = learner()
    teacher = Scripted(None, np.random.default_rng(0), answer=None)
    session = Session(xcs, teacher, trigger=AnyStep(), budget=TeachingBudget(teachings=5))
    session.begin_problem(explore=True)
    session.step(VIEW)
    assert session.chosen_by != "teacher" and session.teachings == 0  # a teaching starts only with advice
    session.reward(0.0, terminal=True)


def test_system_error_of_a_problem():
    xcs = learner(beta=1.0, gamma=0.5)
    session = Session(xcs, None, reward_scale=10.0)
    session.begin_problem(explore=True)
    session.step(VIEW)
    pa = xcs.last.prediction_array
    a = xcs.last.action
    session.reward(4.0, terminal=True)
    stats = session.end_problem(terminal=True)
    # one terminal step: |PA(a) - r| / scale with PA(a) = p_I = 10
    assert stats.system_error == pytest.approx(abs(pa[a] - 4.0) / 10.0)


def test_similarity_covering_copies_the_nearest_rule():
    xcs = XCS(XCSConfig(N=50, theta_mna=1), n_actions=3, n_bits=4, seed=0, coverer=SimilarityCovering())
    xcs.pop.add(0b1111, 0b0011, 2, prediction=10, error=0, fitness=0.1, time_stamp=0)  # '1100' -> 2 (bit 0 first)
    xcs.pop.add(0b1111, 0b1100, 1, prediction=10, error=0, fitness=0.1, time_stamp=0)  # '0011' -> 1
    xcs.act(np.array([1, 1, 0, 1]))  # Hamming 1 from '1100', 3 from '0011'
    new = xcs.last.action_set
    assert xcs.last.action == 2 and xcs.pop.condition_text(new[0]) == "1101"


def test_noisy_teacher_error_rate_and_determinism():
    woods2 = load_task("woods2")
    task = woods2(np.random.default_rng(0))
    task.reset()
    noisy = parse_teacher("noisy:0.3").build(task, np.random.default_rng(1))
    oracle = parse_teacher("oracle").build(task, np.random.default_rng(1))
    obs = task.reset().observation[0]
    view = View(0, obs["bits"], obs, task, 0)
    best = set(task.best_actions())
    answers = [noisy.advise(view) for _ in range(4000)]
    wrong = np.mean([a not in best for a in answers])
    # A replaced advice is a random *other* action: wrong unless it lands on another best move.
    assert 0.3 * (1 - (len(best) - 1) / 7) - 0.03 < wrong < 0.3 + 0.03
    assert oracle.advise(view) in best
    again = parse_teacher("noisy:0.3").build(task, np.random.default_rng(1))
    assert [again.advise(view) for _ in range(4000)] == answers


@pytest.mark.parametrize("spec,fix", [
    ("noisy:2", "out of range"),
    ("noisy:x", "not a valid float"),
    ("noisy:0.1:oracle:3:4", "too many"),
    ("noisy:speed=3", "no parameter"),
    ("sparse:0", ">= 1"),
    ("orakel", "did you mean"),
])
def test_bad_teacher_specs(spec, fix):
    task = load_task("woods2")(np.random.default_rng(0))
    with pytest.raises((ConfigError, UnknownNameError), match=fix):
        parse_teacher(spec).build(task, np.random.default_rng(0))


def test_sparse_teacher_answers_every_kth_request():
    task = load_task("woods2")(np.random.default_rng(0))
    task.reset()
    sparse = parse_teacher("sparse:3").build(task, np.random.default_rng(2))
    assert sparse.sees == "world"  # it sees what its base (the oracle) sees
    obs = task.reset().observation[0]
    view = View(0, obs["bits"], obs, task, 0)
    answers = [sparse.advise(view) for _ in range(9)]
    assert [a is not None for a in answers] == [False, False, True] * 3
    assert all(a in task.best_actions() for a in answers if a is not None)
