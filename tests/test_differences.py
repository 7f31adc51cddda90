"""What differs between learned populations: rules held by one and not another, and states
answered differently, written with bit and action names; and ``ics-lab differences``."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from ics_lab import cli
from ics_lab.errors import InputError
from ics_lab.runs.run import RunSpec, run
from ics_lab.mining.differences import (
    ABSENT,
    GENERAL,
    HELD,
    UNRELIABLE,
    Reliability,
    condition_states,
    condition_text,
    differences,
    group_differences,
    group_report,
    report,
    short_condition_text,
)
from ics_lab.xcs import XCS, XCSConfig

BITS = ("ball.centre", "ball.near", "own_goal.seen")
ACTIONS = ("forward", "spin_left", "spin_right")


def _learner(rules: list[tuple]) -> XCS:
    """A learner holding exactly these rules: (care, value, action, prediction, error, fitness,
    numerosity, experience); bit i of care/value is BITS[i]. Reliable by default: experience
    above theta_sub=20, error below epsilon_0=10."""
    xcs = XCS(XCSConfig(N=100), n_actions=len(ACTIONS), n_bits=len(BITS), seed=0)
    for care, value, action, prediction, error, fitness, numerosity, experience in rules:
        xcs.pop.add(care, value, action, prediction=prediction, error=error, fitness=fitness, time_stamp=0,
                    numerosity=numerosity, experience=experience)
    return xcs


def _state(text: str) -> np.ndarray:
    """'110': ball.centre=1 ball.near=1 own_goal.seen=0."""
    return np.array([int(c) for c in text], dtype=np.uint8)


CENTRE_NEAR = (0b011, 0b011)  # ball.centre=1 ball.near=1
ANY = (0b000, 0b000)


def test_a_condition_is_written_with_the_names_of_its_specified_bits_only():
    assert condition_text(0b101, 0b001, BITS) == "ball.centre=1 own_goal.seen=0"
    assert condition_text(0, 0, BITS) == "any input"


def test_a_rule_only_in_one_learner_is_reported_with_bit_and_action_names():
    a = _learner([(*CENTRE_NEAR, 0, 812.0, 1.0, 0.9, 3, 30),
                  (*ANY, 1, 500.0, 2.0, 0.5, 1, 40)])  # held by both: no difference
    b = _learner([(*ANY, 1, 480.0, 3.0, 0.4, 2, 50)])
    found = differences([a, b], BITS, ACTIONS, states=[], labels=["robot0", "robot1"])
    assert found.reliable == (2, 1)
    assert len(found.rules) == 1
    (d,) = found.rules
    assert (d.care, d.value, d.action, d.status) == (*CENTRE_NEAR, 0, (HELD, ABSENT))
    assert d.weight == pytest.approx(3 * 0.9)
    assert found.rule_summary(d) == ("ball.centre=1, ball.near=1 -> forward: robot0 held (prediction 812, error 1.0, "
                                     "fitness 0.90, numerosity 3, experience 30), robot1 absent")
    text = report(found)
    assert "rules held reliably by some and not all: 1" in text
    assert "ball.centre=1, ball.near=1 -> forward: robot0 held" in text
    assert "ball.centre=1 ball.near=1 -> forward: robot0 held" in report(found, full=True)


def test_what_the_other_learner_has_instead_unreliable_general_absent():
    """A's three reliable rules: B holds the first but not reliably (too little experience), the
    second is covered by B's more general reliable rule of the same action, the third B lacks.
    Ranked by numerosity x fitness."""
    a = _learner([(0b111, 0b011, 0, 800.0, 1.0, 0.9, 1, 30),  # weight 0.9
                  (0b011, 0b001, 2, 700.0, 1.0, 0.5, 4, 30),  # weight 2.0
                  (0b100, 0b100, 1, 600.0, 1.0, 0.3, 5, 30)])  # weight 1.5
    b = _learner([(0b111, 0b011, 0, 800.0, 1.0, 0.9, 1, 3),  # experience 3: not reliable
                  (0b001, 0b001, 2, 650.0, 2.0, 0.8, 1, 40)])  # ball.centre=1 -> spin_right, more general
    found = differences([a, b], BITS, ACTIONS, states=[])
    assert [(d.care, d.value, d.action, d.status) for d in found.rules] == [
        (0b011, 0b001, 2, (HELD, GENERAL)),
        (0b100, 0b100, 1, (HELD, ABSENT)),
        (0b111, 0b011, 0, (HELD, UNRELIABLE)),
        (0b001, 0b001, 2, (ABSENT, HELD)),  # B's general rule, which A lacks
    ]
    assert found.rule_summary(found.rules[0]).endswith("#2 general")
    # short: the 1-bits, the other 0-bits counted; full: every specified bit
    assert found.rule_summary(found.rules[0]).startswith("ball.centre=1 and 1 bit 0 -> spin_right: #1 held")
    assert found.rule_summary(found.rules[0], full=True).startswith("ball.centre=1 ball.near=0 -> spin_right: #1 held")
    assert found.rule_summary(found.rules[1]).startswith("own_goal seen -> spin_left: #1 held")
    assert found.rule_summary(found.rules[2]).startswith("ball.centre=1, ball.near=1, own_goal unseen -> forward:")
    assert "#2 unreliable (prediction 800, error 1.0, fitness 0.90, numerosity 1, experience 3)" in \
        found.rule_summary(found.rules[2])
    # the thresholds are parameters: with no experience needed, B's first rule counts
    relaxed = differences([a, b], BITS, ACTIONS, states=[], reliability=Reliability(min_experience=0))
    assert (0b111, 0b011, 0) not in [(d.care, d.value, d.action) for d in relaxed.rules]
    # and an error bound of 1.5 leaves B's general rule (error 2) out: A's rule is absent in B
    strict = differences([a, b], BITS, ACTIONS, states=[], reliability=Reliability(max_error=1.5))
    assert strict.reliable == (3, 0)
    assert [d.status for d in strict.rules][0] == (HELD, ABSENT)


def test_the_same_state_answered_differently_is_reported_and_grouped():
    a = _learner([(*ANY, 0, 812.0, 1.0, 0.9, 1, 30)])  # forward everywhere
    b = _learner([(*CENTRE_NEAR, 1, 640.0, 1.0, 0.9, 1, 30),  # spin_left where the ball is centred and near
                  (*ANY, 0, 500.0, 1.0, 0.9, 1, 30)])
    states = [_state("110"), _state("110"), _state("111"), _state("000"), _state("100")]
    found = differences([a, b], BITS, ACTIONS, states=states, labels=["robot0", "robot1"])
    assert (found.n_states, found.n_visits, found.differing_states, found.differing_visits) == (4, 5, 2, 3)
    (d,) = found.states  # 110 and 111: one group, the same answers
    assert d.actions == (frozenset({0}), frozenset({1}))
    assert (d.states, d.visits) == (2, 3)
    assert (d.care, d.value) == CENTRE_NEAR  # the bits the two states share
    assert d.predictions == (pytest.approx(812.0), pytest.approx(640.0))
    assert (d.short_care, d.short_value) == CENTRE_NEAR  # both 1: no other state has them
    assert found.state_summary(d) == ("ball.centre=1, ball.near=1: robot0 forward (prediction 812), robot1 spin_left "
                                      "(640) [2 states, met 3 times]")
    assert found.state_summary(d, full=True).startswith("ball.centre=1 ball.near=1: robot0 forward")
    assert "states answered differently: 2 of 4 distinct states (3 of 5 visits), in 1 groups" in report(found)


def test_ties_and_no_rule_are_answers_too():
    a = _learner([(0b001, 0b001, 0, 700.0, 1.0, 0.9, 1, 30), (0b001, 0b001, 1, 700.0, 1.0, 0.9, 1, 30)])
    b = _learner([(0b001, 0b001, 1, 700.0, 1.0, 0.9, 1, 30)])
    found = differences([a, b], BITS, ACTIONS, states=[_state("100"), _state("000")])
    (d,) = found.states  # 000: neither has a rule, alike
    assert (d.care, d.value, d.short_care, d.short_value) == (0b111, 0b001, 0b001, 0b001)
    assert found.state_summary(d) == "ball.centre=1: #1 forward|spin_left (prediction 700), #2 spin_left (700) " \
        "[1 state, met 1 time]"  # ball.centre=1 tells 100 from 000
    assert found.state_summary(d, full=True) == "ball.centre=1 ball.near=0 own_goal.seen=0: #1 forward|spin_left " \
        "(prediction 700), #2 spin_left (700) [1 state, met 1 time]"
    c = _learner([])
    (d,) = differences([a, c], BITS, ACTIONS, states=[_state("100")]).states
    assert d.actions == (frozenset({0, 1}), None)
    assert "#2 no rule" in differences([a, c], BITS, ACTIONS, states=[_state("100")]).state_summary(d)


def test_identical_populations_give_no_differences():
    rules = [(*CENTRE_NEAR, 0, 812.0, 1.0, 0.9, 3, 30), (*ANY, 1, 500.0, 2.0, 0.5, 1, 40)]
    a, b = _learner(rules), _learner(rules)
    states = [_state(f"{i:03b}") for i in range(8)]
    for found in (differences([a, b], BITS, ACTIONS, states=states), differences([a, b, a], BITS, ACTIONS)):
        assert found.rules == () and found.states == () and found.differing_states == 0
    assert "rules held reliably by some and not all: 0" in report(found)


def test_without_states_the_rules_conditions_are_compared_and_the_result_repeats():
    a = _learner([(*ANY, 0, 812.0, 1.0, 0.9, 1, 30)])
    b = _learner([(*CENTRE_NEAR, 1, 640.0, 1.0, 0.9, 1, 30), (*ANY, 0, 500.0, 1.0, 0.9, 1, 30)])
    assert [s.tolist() for s in condition_states([a, b])] == [[0, 0, 0], [1, 1, 0]]
    first = differences([a, b], BITS, ACTIONS)
    assert first.differing_states == 1 and first.states[0].actions == (frozenset({0}), frozenset({1}))
    assert report(differences([a, b], BITS, ACTIONS)) == report(first)


WALL = tuple(f"{sensor}<{t}" for sensor in ("ir_left", "ir_right") for t in ("0.03", "0.06", "0.09"))  # wall_follow's
SOCCER = tuple(f"ir_{s}<0.03" for s in ("left", "left45", "front_left", "front_right", "right45", "right")) + tuple(
    f"{obj}.{bit}" for obj in ("ball", "own_goal", "opp_goal", "mate", "opp")
    for bit in ("seen", "left", "centre", "right", "near"))  # the soccer robot's bits, 2 vs 2
NO_IR = {name: 0 for name in SOCCER[:6]}


def _bits(names: tuple[str, ...], bits: dict[str, int]) -> tuple[int, int]:
    """(care, value) of a condition given by bit name."""
    care = value = 0
    for key, bit in bits.items():
        i = names.index(key)
        care, value = care | 1 << i, value | bit << i
    return care, value


def _short(names: tuple[str, ...], bits: dict[str, int], count_zeros: bool = False) -> str:
    return short_condition_text(*_bits(names, bits), names, count_zeros=count_zeros)


def test_a_sensors_thermometer_bits_are_one_term():
    assert _short(WALL, {"ir_right<0.06": 1, "ir_right<0.09": 1}) == "ir_right<0.06"
    assert _short(WALL, {"ir_right<0.03": 0, "ir_right<0.06": 1, "ir_right<0.09": 1}) == "0.03<=ir_right<0.06"
    assert _short(WALL, {"ir_left<0.09": 0, "ir_right<0.03": 0}) == "ir_left>=0.09, ir_right>=0.03"
    assert _short(WALL, {"ir_left<0.06": 0, "ir_right<0.03": 0, "ir_right<0.06": 0}) == "ir_*>=0.06"  # every sensor
    assert _short(WALL, {"ir_left<0.03": 0, "ir_right<0.06": 1}) == "ir_right<0.06, ir_left>=0.03"  # 1-bits first
    # bits no range gives (below 0.03 m but not below 0.09 m) are written one by one
    assert _short(WALL, {"ir_left<0.03": 1, "ir_left<0.09": 0}) == "ir_left<0.03=1, ir_left<0.09=0"
    assert short_condition_text(0, 0, WALL) == "any input"


def test_a_soccer_camera_objects_bits_are_one_term():
    assert _short(SOCCER, {"ball.seen": 1, "ball.left": 0, "ball.centre": 1, "ball.right": 0, "ball.near": 1}) == \
        "ball seen centre near"
    assert _short(SOCCER, {"ball.seen": 1, "ball.centre": 0, "ball.right": 0, "ball.near": 0}) == \
        "ball seen not centre/right/near"
    assert _short(SOCCER, {"own_goal.seen": 0, "own_goal.left": 0, "mate.seen": 0, "opp.near": 0}) == \
        "own_goal/mate unseen, opp not near"
    assert _short(SOCCER, {"mate.near": 1, "opp.seen": 0, "ir_right45<0.03": 0, "ir_left<0.03": 1}) == \
        "ir_left<0.03, mate near, ir_right45>=0.03, opp unseen"
    # the rule of the soccer issue: no IR bit set, the ball seen on the left, the own goal seen left
    rule = {**NO_IR, "ball.seen": 1, "ball.centre": 0, "ball.right": 0, "ball.near": 0, "own_goal.seen": 1,
            "own_goal.left": 1, "own_goal.centre": 0, "own_goal.right": 0, "own_goal.near": 0, "opp_goal.seen": 0,
            "opp_goal.near": 0}
    assert _short(SOCCER, rule, count_zeros=True) == \
        "ball seen not centre/right/near, own_goal seen left not near, ir_*>=0.03, opp_goal unseen"
    # bits the camera does not give (unseen but near; in two thirds) are written one by one; others are counted
    assert _short(SOCCER, {"ball.seen": 0, "ball.near": 1}) == "ball.near=1, ball.seen=0"
    assert _short(SOCCER, {"ball.left": 1, "ball.right": 1, "opp.centre": 0}, count_zeros=True) == \
        "ball.left=1, ball.right=1, opp not centre"
    assert _short(BITS, {"ball.centre": 1, "ball.near": 0}, count_zeros=True) == "ball.centre=1 and 1 bit 0"
    assert _short(BITS, {"ball.centre": 0, "ball.near": 0}, count_zeros=True) == "2 bits 0"
    assert _short(BITS, {"ball.centre": 0, "ball.near": 0}) == "ball.centre=0, ball.near=0"


def _soccer_learner(rules: list[tuple]) -> XCS:
    xcs = XCS(XCSConfig(N=100), n_actions=len(ACTIONS), n_bits=len(SOCCER), seed=0)
    for care, value, action, prediction, numerosity in rules:
        xcs.pop.add(care, value, action, prediction=prediction, error=1.0, fitness=0.9, time_stamp=0,
                    numerosity=numerosity, experience=30)
    return xcs


def _soccer_state(*ones: str) -> np.ndarray:
    state = np.zeros(len(SOCCER), dtype=np.uint8)
    state[[SOCCER.index(name) for name in ones]] = 1
    return state


def test_a_soccer_situation_is_told_by_the_few_bits_that_set_it_apart():
    """The striker A pushes where the ball is centred and near and its own goal is out of sight;
    B spins left there. The group is told apart by the ball's three 1-bits and own_goal.seen=0
    (which rules out the same ball with the own goal seen, before own_goal.left, a higher bit)."""
    pushes = _bits(SOCCER, {**NO_IR, "ball.seen": 1, "ball.centre": 1, "ball.near": 1, "own_goal.seen": 0})
    a = _soccer_learner([(*pushes, 0, 812.0, 4), (0, 0, 1, 300.0, 1)])
    b = _soccer_learner([(0, 0, 1, 640.0, 2)])
    ball = ("ball.seen", "ball.centre", "ball.near")
    states = [_soccer_state(*ball, "opp_goal.seen", "opp_goal.right"), _soccer_state(*ball), _soccer_state(*ball),
              _soccer_state(*ball, "own_goal.seen", "own_goal.left"), _soccer_state("ball.seen", "ball.left"),
              _soccer_state()]
    found = differences([a, b], SOCCER, ACTIONS, states=states, labels=["A", "B"])
    (d,) = found.states
    assert (d.states, d.visits) == (2, 3)
    assert found.state_summary(d) == "ball seen centre near, own_goal unseen: A forward (prediction 812), B spin_left " \
        "(640) [2 states, met 3 times]"
    assert found.state_summary(d, full=True) == (
        "ir_left<0.03=0 ir_left45<0.03=0 ir_front_left<0.03=0 ir_front_right<0.03=0 ir_right45<0.03=0 "
        "ir_right<0.03=0 ball.seen=1 ball.left=0 ball.centre=1 ball.right=0 ball.near=1 own_goal.seen=0 "
        "own_goal.left=0 own_goal.centre=0 own_goal.right=0 own_goal.near=0 opp_goal.left=0 opp_goal.centre=0 "
        "opp_goal.near=0 mate.seen=0 mate.left=0 mate.centre=0 mate.right=0 mate.near=0 opp.seen=0 opp.left=0 "
        "opp.centre=0 opp.right=0 opp.near=0: A forward (prediction 812), B spin_left (640) [2 states, met 3 times]")
    (rule,) = found.rules
    assert found.rule_summary(rule) == "ball seen centre near, ir_*>=0.03, own_goal unseen -> forward: A held " \
        "(prediction 812, error 1.0, fitness 0.90, numerosity 4, experience 30), B absent"
    text = report(found)
    assert "groups, by visits; by the shared bits that tell them from the other states):" in text
    assert "  ball seen centre near, own_goal unseen: A forward" in text
    full = report(found, full=True)
    assert "groups, by visits; by every bit their states share):" in full
    assert "  ir_left<0.03=0 ir_left45<0.03=0 " in full and "own_goal unseen" not in full
    # the same ranking and counts either way
    assert text.splitlines()[:3] == full.splitlines()[:3]


def test_a_term_is_completed_where_that_writes_it_shorter():
    """Five IR bits tell the ball seen left with nothing close from the same with one of five
    sensors close; the sixth sensor's 0-bit, shared too, writes them as one term."""
    a = _soccer_learner([(*_bits(SOCCER, {**NO_IR, "ball.seen": 1}), 0, 812.0, 1), (0, 0, 1, 300.0, 1)])
    b = _soccer_learner([(0, 0, 1, 640.0, 1)])
    ball = ("ball.seen", "ball.left")
    states = [_soccer_state(*ball)] + [_soccer_state(*ball, ir) for ir in SOCCER[:5]]
    (d,) = differences([a, b], SOCCER, ACTIONS, states=states, labels=["A", "B"]).states
    assert (d.short_care, d.short_value) == _bits(SOCCER, {**NO_IR, "ball.seen": 1, "ball.left": 1})
    assert differences([a, b], SOCCER, ACTIONS, states=states, labels=["A", "B"]).state_summary(d) == \
        "ball seen left, ir_*>=0.03: A forward (prediction 812), B spin_left (640) [1 state, met 1 time]"


def test_a_group_no_bit_tells_apart_is_written_with_what_it_shares():
    """1-state groups 100 and 111 (answered alike: one group) share ball.centre=1; 101, answered
    otherwise, shares it too, and no shared 0-bit is left to rule it out."""
    a = _learner([(*ANY, 0, 800.0, 1.0, 0.9, 1, 30)])
    b = _learner([(0b111, 0b101, 0, 700.0, 1.0, 0.9, 1, 30), (*ANY, 1, 600.0, 1.0, 0.9, 1, 30)])
    found = differences([a, b], BITS, ACTIONS, states=[_state("100"), _state("111"), _state("101")])
    (d,) = found.states
    assert (d.care, d.value, d.short_care, d.short_value) == (0b001, 0b001, 0b001, 0b001)
    assert found.state_summary(d) == "ball.centre=1: #1 forward (prediction 800), #2 spin_left (600) " \
        "[2 states, met 2 times]"


def test_learners_of_other_shapes_are_refused():
    a = _learner([])
    with pytest.raises(InputError, match="two or more"):
        differences([a], BITS, ACTIONS)
    with pytest.raises(InputError, match="2 bit names for learners of 3 bits"):
        differences([a, a], BITS[:2], ACTIONS)
    four = XCS(XCSConfig(N=100), n_actions=4, n_bits=3, seed=0)
    with pytest.raises(InputError, match="#2 has 4 actions"):
        differences([a, four], BITS, ACTIONS)


# -- between two groups ------------------------------------------------------------------------


def _answering(action: int, noise: int = -1) -> XCS:
    """A learner that answers every state with ``action``, and the state 000 with ``noise`` too
    where given (a rule of its own, specific to 000, predicting more)."""
    rules = [(*ANY, action, 500.0, 1.0, 0.9, 2, 30)]
    if noise >= 0:
        rules.append((0b111, 0b000, noise, 900.0, 1.0, 0.9, 1, 30))
    return _learner(rules)


def test_a_state_two_groups_answer_apart_is_significant_and_seed_noise_is_not():
    """Five seeds a group: all of the first answer forward, all of the second spin_left (a
    difference between the conditions); at the state 000 each learner of both groups answers
    its own way (seed noise). Fisher's exact test with Holm's correction over the states tested
    finds the first, not the second; the pairs between the groups differ in all pairs there."""
    first = [_answering(0, noise) for noise in (0, 1, 2, 1, 0)]
    second = [_answering(1, noise) for noise in (2, 0, 1, 2, 0)]
    states = [_state("100"), _state("110"), _state("000")]
    found = group_differences(first, second, BITS, ACTIONS, states, groups=("coop", "comp"))
    assert (found.n_states, found.n_visits) == (3, 3) and len(found.states) == 3
    best = found.states[0]
    assert best.between == 1.0 and best.within == 0.0
    assert best.p == pytest.approx(2 / 252)  # Fisher's exact test of [[5, 0], [0, 5]]: 2 of C(10, 5) tables
    assert best.adjusted == pytest.approx(min(1.0, 3 * 2 / 252))  # Holm over three states
    noisy = next(t for t in found.states if t.value == 0)
    assert noisy.p > 0.5 and noisy.adjusted > 0.5 and noisy not in found.significant(found.states)
    assert len(found.significant(found.states)) == 2
    assert found.answers_text(best) == "coop: forward 5; comp: spin_left 5"
    # the rules: every learner holds its ANY rule reliably, so forward-anywhere is 5 of 5 against 0 of 5
    assert found.n_rules == 5 and [t.action for t in found.rules[:2]] == [0, 1]
    assert found.answers_text(found.rules[0]) == "coop 5 of 5, comp 0 of 5"
    text = group_report(found)
    assert text.startswith("coop (5 learners) against comp (5 learners)")
    assert "Holm-adjusted" in text and "states: 3 distinct states compared (3 visits); tested" in text
    assert "significant: 2" in text and "p 0.0079 (smallest possible 0.0079)" in text
    assert "warning" not in text  # five a group can reach 2 / 252
    bh = group_differences(first, second, BITS, ACTIONS, states, groups=("coop", "comp"), correction="bh")
    assert bh.states[0].adjusted <= best.adjusted and "Benjamini-Hochberg" in group_report(bh)
    again = group_differences(first, second, BITS, ACTIONS, states, groups=("coop", "comp"))
    assert again == found  # nothing random


def test_groups_of_learners_that_differ_only_by_seed_show_nothing():
    """Both groups drawn from one condition: each learner answers its own way everywhere."""
    learners = [_answering(k % 3) for k in range(10)]
    found = group_differences(learners[::2], learners[1::2], BITS, ACTIONS, [_state("100"), _state("010")])
    assert found.significant(found.states) == [] and found.significant(found.rules) == []
    assert all(t.adjusted > 0.05 for t in found.states + found.rules)


def test_the_exact_test_and_the_corrections_match_their_definitions():
    """``exact_apart`` against brute force: every way of choosing the first group's learners
    out of all, the share of them whose number of agreeing between-group pairs is no larger."""
    from itertools import combinations
    from math import comb

    from scipy.stats import false_discovery_control

    from ics_lab.analysis.stats import benjamini_hochberg, exact_apart

    rng = np.random.default_rng(0)
    for _ in range(60):
        kinds, n = int(rng.integers(1, 5)), int(rng.integers(2, 10))
        labels = rng.integers(0, kinds, n).tolist()
        size = int(rng.integers(1, n))
        chosen = rng.choice(n, size, replace=False).tolist()

        def agreeing(group, labels=labels, kinds=kinds):
            first = [sum(labels[i] == j for i in group) for j in range(kinds)]
            return sum(a * (labels.count(j) - a) for j, a in enumerate(first))

        every = [agreeing(group) for group in combinations(range(n), size)]
        first = [sum(labels[i] == j for i in chosen) for j in range(kinds)]
        second = [labels.count(j) - a for j, a in enumerate(first)]
        p, least = exact_apart(first, second)
        assert p == pytest.approx(sum(s <= agreeing(chosen) for s in every) / comb(n, size), abs=1e-12)
        assert least == pytest.approx(every.count(min(every)) / comb(n, size), abs=1e-12)
    assert exact_apart([10, 0], [0, 10]) == pytest.approx((2 / comb(20, 10), 2 / comb(20, 10)))
    assert exact_apart([5, 5], [5, 5])[0] == 1.0
    p = [0.01, 0.04, 0.03, 0.2]
    assert benjamini_hochberg(p + [float("nan")])[:4] == pytest.approx(false_discovery_control(p))
    with pytest.raises(ValueError):
        exact_apart([1, 2], [3])


def test_groups_too_small_or_a_correction_unknown_are_refused():
    one = [_answering(0), _answering(0)]
    with pytest.raises(InputError, match="two or more learners in each"):
        group_differences(one[:1], one, BITS, ACTIONS, [])
    with pytest.raises(InputError, match="correction 'bonferroni'"):
        group_differences(one, one, BITS, ACTIONS, [], correction="bonferroni")


# -- the command ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def woods(tmp_path_factory) -> tuple[Path, Path]:
    """Two short Woods2 runs, seeds 0 and 1."""
    root = tmp_path_factory.mktemp("woods")
    for seed in (0, 1):
        run(RunSpec("woods2", teacher="oracle", seed=seed, problems=20), root / f"s{seed}", durable=False)
    return root / "s0", root / "s1"


def test_the_command_reports_the_differences_of_two_woods2_runs(capsys, woods):
    assert cli.main(["differences", str(woods[0]), str(woods[1]), "--limit", "3", "--min-experience", "2"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("learners: s0 (")
    assert "rules held reliably by some and not all: " in out
    assert "states answered differently: " in out
    assert "situations answered differently (top 3 of" in out
    assert ".b0=" in out and "s0 " in out and "s1 " in out  # bit names, and the runs by folder name
    # the same command, the same report
    assert cli.main(["differences", str(woods[0]), str(woods[1]), "--limit", "3", "--min-experience", "2"]) == 0
    assert capsys.readouterr().out == out
    # --full: every bit, the same counts and ranking
    assert cli.main(["differences", str(woods[0]), str(woods[1]), "--limit", "3", "--min-experience", "2",
                     "--full"]) == 0
    full = capsys.readouterr().out
    assert full.splitlines()[:3] == out.splitlines()[:3] and "by every bit their states share" in full
    assert "bits 0" not in full and ".b0=0" in full


def test_the_command_compares_the_robots_of_one_wall_follow_run(capsys, tmp_path):
    out = tmp_path / "wf"
    run(RunSpec("wall_follow", teacher="wall_follower,none", problems=1,
                task_options={"robots": 2, "episode_steps": 30}), out, durable=False)
    assert cli.main(["differences", str(out), "--episodes", "1", "--min-experience", "0", "--max-error", "1000"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("learners: robot0 (") and "robot1 (" in text
    assert "ir_" in text  # the IR bits by name
    assert any(name in text for name in ("forward", "veer_left", "veer_right", "spin_left", "spin_right"))
    # its population files, given one by one, are known by their run.json: the same report
    files = [str(out / "population-robot0.npz"), str(out / "population-robot1.npz")]
    assert cli.main(["differences", *files, "--episodes", "1", "--min-experience", "0", "--max-error", "1000"]) == 0
    assert capsys.readouterr().out == text
    _fails(capsys, [str(out), "--robot", "robot1"], "two or more populations")
    _fails(capsys, [str(out), "--robot", "robot7"], "robot7", "robot0, robot1")


def _fails(capsys, argv: list[str], *names: str) -> str:
    assert cli.main(["differences", *argv]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert captured.out == "" and len(err.splitlines()) == 1 and err.startswith("ics-lab: error: ")
    for name in names:
        assert name in err
    return err


def test_bad_input_is_a_one_line_error_naming_it(capsys, woods, tmp_path):
    s0, s1 = map(str, woods)
    _fails(capsys, [s0], "two or more populations", s0)
    _fails(capsys, [s0, str(tmp_path / "missing.npz")], "missing.npz", "no such file")
    _fails(capsys, [s0, s1, "--limit", "-1"], "--limit -1")
    _fails(capsys, [s0, s1, "--episodes", "-2"], "--episodes -2")
    _fails(capsys, [s0, s1, "--max-error", "0"], "--max-error 0")
    _fails(capsys, [s0, s1, "--task", "wall_follow"], s0, "'woods2'", "'wall_follow'")
    _fails(capsys, [s0, s1, "--option", "nonsense=1"], "nonsense")


def test_populations_of_different_tasks_are_refused(capsys, woods, tmp_path):
    wf = tmp_path / "wf"
    run(RunSpec("wall_follow", problems=1, task_options={"episode_steps": 10}), wf, durable=False)
    _fails(capsys, [str(woods[0]), str(wf)], "different tasks", "woods2", "wall_follow")
    # population files without their run.json: the task's names do not fit the other file
    bare = tmp_path / "bare"
    bare.mkdir()
    shutil.copy(woods[0] / "population.npz", bare / "woods.npz")
    shutil.copy(wf / "population.npz", bare / "wall.npz")
    _fails(capsys, [str(bare / "woods.npz"), str(bare / "wall.npz")], "--task")
    _fails(capsys, [str(bare / "woods.npz"), str(bare / "wall.npz"), "--task", "woods2"], "wall.npz", "5 actions",
           "8 actions")


def test_populations_of_different_bits_say_which_bit_differs(capsys, tmp_path):
    six, two = tmp_path / "six", tmp_path / "two"
    run(RunSpec("wall_follow", problems=1, task_options={"episode_steps": 10}), six, durable=False)
    run(RunSpec("wall_follow", problems=1, task_options={"episode_steps": 10, "ir_sensors": "left,right"}), two,
        durable=False)
    _fails(capsys, [str(six), str(two)], "not of the same bits", "six has 24 bits and two 8")


def test_the_command_compares_two_groups_of_runs(capsys, tmp_path):
    runs = {}
    for teacher in ("oracle", "none"):
        runs[teacher] = []
        for seed in (0, 1, 2):
            out = tmp_path / f"{teacher}-s{seed}"
            run(RunSpec("woods2", teacher=teacher, seed=seed, problems=15), out, durable=False)
            runs[teacher].append(str(out))
    argv = ["differences", "--group", "taught", *runs["oracle"], "--group", "untaught", *runs["none"],
            "--episodes", "1", "--limit", "2", "--min-experience", "2"]
    assert cli.main(argv) == 0
    out = capsys.readouterr().out
    assert out.startswith("taught (3 learners) against untaught (3 learners)")
    assert "exact permutation test" in out and "states by adjusted p (top 2 of" in out
    assert "warning: with 3 and 3 learners no state or rule can reach p < 0.05 (the smallest p is 0.1)" in out
    assert cli.main(argv) == 0 and capsys.readouterr().out == out  # the same report again
    assert cli.main(argv + ["--correction", "bh"]) == 0 and "Benjamini-Hochberg" in capsys.readouterr().out
    _fails(capsys, ["--group", "taught", *runs["oracle"]], "--group was given 1 time")
    _fails(capsys, ["--group", "taught", runs["oracle"][0], "--group", "untaught", *runs["none"]],
           "--group taught", "two or more runs")
    _fails(capsys, ["--group", "a", *runs["oracle"], "--group", "a", *runs["none"]], "both groups are named 'a'")
    _fails(capsys, [runs["oracle"][0], "--group", "a", *runs["oracle"], "--group", "b", *runs["none"]], "not both")
    _fails(capsys, [*runs["oracle"], "--correction", "holm"], "--correction holm applies to two --group only")
    _fails(capsys, ["--group", "taught", *runs["oracle"], "--group", "again", runs["oracle"][0], runs["none"][0]],
           "in both groups")
