"""Teaching that lasts, the learner's part: ties within XCSConfig.tie_tolerance, a taught
step crediting the taught rule alone (taught_credit="rule"), taught rules protected from
deletion until they have been tried (protect_taught), taught rules left out of the GA's
niches (breed_taught), and the task's teaching defaults
(Task.teaching_defaults, RunSpec.trigger None).

Conventions as in tests/test_xcs_algorithm.py: character i of a condition string (and of
an input string given to ``bits``) is input bit i; ``QUIET`` switches off the GA and both
subsumptions so that a test sees only the mechanism it is about.
"""

from __future__ import annotations

import numpy as np
import pytest

from ics_lab import cli
from ics_lab.errors import ConfigError, UnknownNameError
from ics_lab.runs.run import RunSpec, default_trigger, run
from ics_lab.mining.agreement import greedy_action, greedy_actions
from ics_lab.plugins import load_task
from ics_lab.task import Task
from ics_lab.xcs import XCS, XCSConfig, text_to_condition
from ics_lab.xcs.population import ORIGIN_CODE

QUIET = dict(theta_GA=1e9, doActionSetSubsumption=False, doGASubsumption=False)


def bits(text: str) -> np.ndarray:
    return np.array([int(c) for c in text], dtype=np.uint8)


def make(n_bits: int = 4, n_actions: int = 3, seed: int = 0, **cfg) -> XCS:
    return XCS(XCSConfig(**{**QUIET, **cfg}), n_actions=n_actions, n_bits=n_bits, seed=seed)


def add(xcs: XCS, text: str, action: int, *, prediction: float = 10.0, error: float = 0.0,
        fitness: float = 0.01, experience: int = 0, origin: str = "covering") -> int:
    care, value = text_to_condition(text)
    return xcs.pop.add(care, value, action, prediction=prediction, error=error, fitness=fitness,
                       time_stamp=0, experience=experience, origin=origin)


def greedy_choices(xcs: XCS, x: np.ndarray, times: int = 200) -> set[int]:
    """The actions greedy (exploit, no learning) steps took at ``x`` over ``times`` steps."""
    seen = set()
    for _ in range(times):
        seen.add(xcs.act(x, explore=False))
        xcs.reward(0.0, terminal=True)
    return seen


# ---------------------------------------------------------------------------
# 1. ties within tie_tolerance
# ---------------------------------------------------------------------------

TIE_INPUT = bits("1011")


def rounding_tie(**cfg) -> XCS:
    """Every rule predicts 10 (p_I), but the fitness-weighted means of actions 0 and 1 differ
    by rounding: action 0 has one rule, action 1 three rules of fitness 0.01 (their mean is
    10.000000000000002); action 2 predicts clearly less."""
    xcs = make(**cfg)
    add(xcs, "####", 0)
    for condition in ("1###", "#0##", "##1#"):  # all match 1011
        add(xcs, condition, 1)
    add(xcs, "####", 2, prediction=5.0)
    return xcs


def test_rounding_makes_equal_predictions_unequal_in_the_prediction_array():
    pa = rounding_tie().prediction_array(TIE_INPUT)
    assert pa[0] != pa[1]  # else the tie tests below would test nothing
    assert abs(pa[0] - 10.0) < 1e-12 and abs(pa[1] - 10.0) < 1e-12
    assert pa[2] == 5.0


def test_the_default_tie_tolerance_is_1e_9():
    assert XCSConfig().tie_tolerance == 1e-9


def test_predictions_equal_but_for_rounding_are_ties_and_greedy_steps_take_both():
    xcs = rounding_tie()
    pa = xcs.prediction_array(TIE_INPUT)
    assert xcs.best_actions(pa) == [0, 1]
    assert greedy_choices(xcs, TIE_INPUT) == {0, 1}
    assert xcs.last.chosen_by == "learner"


def test_exact_comparison_lets_rounding_noise_pick_one_action_every_time():
    xcs = rounding_tie(tie_tolerance=0.0)
    pa = xcs.prediction_array(TIE_INPUT)
    winner = int(np.nanargmax(pa))
    assert winner in (0, 1)
    assert xcs.best_actions(pa) == [winner]
    assert greedy_choices(xcs, TIE_INPUT) == {winner}


def test_a_real_difference_beyond_the_tolerance_is_not_a_tie():
    xcs = rounding_tie()
    (slot,) = [s for s in xcs.pop.slots() if xcs.pop.action[s] == 0]
    xcs.pop.prediction[slot] = 10.0 - 1e-7  # 1e-8 relative, above 1e-9
    pa = xcs.prediction_array(TIE_INPUT)
    assert xcs.best_actions(pa) == [1]
    assert greedy_choices(xcs, TIE_INPUT) == {1}


def test_the_tolerance_is_relative_to_the_best_prediction_and_at_least_absolute():
    xcs = make()
    # At 1000 the tolerance is 1e-6: 5e-7 below ties, 5e-6 below does not.
    assert xcs.best_actions(np.array([1000.0, 1000.0 - 5e-7, np.nan])) == [0, 1]
    assert xcs.best_actions(np.array([1000.0, 1000.0 - 5e-6, np.nan])) == [0]
    # Near 0 it is 1e-9 absolute (relative to max(|best|, 1)).
    assert xcs.best_actions(np.array([np.nan, 0.0, -5e-10])) == [1, 2]
    assert xcs.best_actions(np.array([np.nan, 0.0, -5e-9])) == [1]
    # Negative predictions: the best is the largest.
    assert xcs.best_actions(np.array([-100.0, -100.0 + 5e-8, -100.0 - 5e-8])) == [0, 1, 2]
    assert xcs.best_actions(np.array([np.nan, np.nan, np.nan])) == []
    exact = make(tie_tolerance=0.0)
    assert exact.best_actions(np.array([1000.0, 1000.0 - 5e-7, 1000.0])) == [0, 2]


def test_greedy_actions_of_agreement_takes_its_ties_from_the_learner():
    tolerant, exact = rounding_tie(), rounding_tie(tie_tolerance=0.0)
    for xcs in (tolerant, exact):
        pa = xcs.prediction_array(TIE_INPUT)
        assert greedy_actions(xcs, TIE_INPUT) == frozenset(xcs.best_actions(pa))
    assert greedy_actions(tolerant, TIE_INPUT) == frozenset({0, 1})
    winner = int(np.nanargmax(exact.prediction_array(TIE_INPUT)))
    assert greedy_actions(exact, TIE_INPUT) == frozenset({winner})
    assert greedy_action(exact, TIE_INPUT) == winner
    # greedy_action breaks the tolerant learner's tie among both actions.
    assert {greedy_action(tolerant, TIE_INPUT, np.random.default_rng(k)) for k in range(40)} == {0, 1}


@pytest.mark.parametrize("value", [-1, -1e-12, 1, 1.0, 2.5, float("nan"), "small"])
def test_a_tie_tolerance_outside_0_to_1_is_a_config_error(value):
    with pytest.raises(ConfigError, match="tie_tolerance"):
        XCSConfig(tie_tolerance=value)


def test_a_tie_tolerance_of_0_or_just_below_1_is_accepted():
    assert XCSConfig(tie_tolerance=0.0).tie_tolerance == 0.0
    assert XCSConfig(tie_tolerance=0.5).tie_tolerance == 0.5


# ---------------------------------------------------------------------------
# 2. taught_credit: the action set or the taught rule alone
# ---------------------------------------------------------------------------

TAUGHT = bits("1011")
ELSEWHERE = bits("0100")


def taught_with_a_general_rule(credit: str) -> tuple[XCS, int, int]:
    """A learner with a general rule #### -> 1, taught 1011 -> 1: (learner, general, taught)."""
    xcs = make(N=50, taught_credit=credit)
    general = add(xcs, "####", 1, prediction=10.0)
    add(xcs, "####", 0, prediction=10.0)  # another action of the match set, never credited
    taught = xcs.teach(TAUGHT, 1)
    assert taught >= 0 and taught != general
    assert xcs.pop.condition_text(taught) == "1011" and int(xcs.pop.origin[taught]) == 2  # "taught"
    return xcs, general, taught


def test_the_default_taught_credit_is_the_action_set():
    assert XCSConfig().taught_credit == "action_set"


def test_with_rule_credit_a_taught_step_pays_the_taught_rule_alone():
    xcs, general, taught = taught_with_a_general_rule("rule")
    assert xcs.last.action_set.tolist() == [taught]
    assert xcs.last.ids.tolist() == [int(xcs.pop.id[taught])]
    assert general in xcs.last.match_set.tolist()  # the match set is untouched
    xcs.reward(1000.0, terminal=True)
    assert xcs.pop.prediction[general] == 10.0 and xcs.pop.experience[general] == 0
    assert xcs.pop.prediction[taught] == pytest.approx(1000.0) and xcs.pop.experience[taught] == 1


def test_with_action_set_credit_a_taught_step_pays_every_advocate_of_the_action():
    xcs, general, taught = taught_with_a_general_rule("action_set")
    assert sorted(xcs.last.action_set.tolist()) == sorted([general, taught])
    xcs.reward(1000.0, terminal=True)
    for slot in (general, taught):
        assert xcs.pop.prediction[slot] == pytest.approx(1000.0) and xcs.pop.experience[slot] == 1
    other = [s for s in xcs.pop.slots() if xcs.pop.action[s] == 0]
    assert xcs.pop.experience[other].tolist() == [0]


def test_with_rule_credit_the_delayed_payoff_of_a_taught_step_pays_the_taught_rule_alone():
    xcs, general, taught = taught_with_a_general_rule("rule")
    xcs.reward(0.0, terminal=False)  # the taught set waits for the next step's prediction
    xcs.act(ELSEWHERE, explore=True)  # the general rule matches here too
    assert xcs.pop.experience[general] == 0 and xcs.pop.prediction[general] == 10.0
    assert xcs.pop.experience[taught] == 1
    assert xcs.pop.prediction[taught] == pytest.approx(xcs.config.gamma * 10.0)


def test_with_action_set_credit_the_delayed_payoff_of_a_taught_step_pays_the_general_rule_too():
    xcs, general, taught = taught_with_a_general_rule("action_set")
    xcs.reward(0.0, terminal=False)
    xcs.act(ELSEWHERE, explore=True)
    assert xcs.pop.experience[general] == 1 and xcs.pop.experience[taught] == 1


def test_rule_credit_leaves_ordinary_steps_crediting_their_action_set():
    xcs, general, taught = taught_with_a_general_rule("rule")
    xcs.reward(1000.0, terminal=True)
    xcs.config = xcs.config.replace(p_explr=0.0)  # a greedy step that learns
    xcs.pop.prediction[general] = 2000.0  # makes action 1 the greedy choice
    assert xcs.act(TAUGHT, explore=True) == 1 and xcs.last.chosen_by == "learner"
    assert sorted(xcs.last.action_set.tolist()) == sorted([general, taught])
    xcs.reward(0.0, terminal=True)
    assert xcs.pop.experience[general] == 1 and xcs.pop.experience[taught] == 2


@pytest.mark.parametrize("value", ["rules", "match_set", "", None])
def test_an_unknown_taught_credit_is_a_config_error_naming_the_option(value):
    with pytest.raises(ConfigError, match="taught_credit") as caught:
        XCSConfig(taught_credit=value)
    assert "action_set" in str(caught.value) and "rule" in str(caught.value)


# ---------------------------------------------------------------------------
# 3. protect_taught: taught rules stay until they have been tried
# ---------------------------------------------------------------------------

N_BITS, PROTECTED_STATE = 6, 0b101101


def state_bits(state: int) -> np.ndarray:
    return np.array([(state >> i) & 1 for i in range(N_BITS)], dtype=np.uint8)


def crowded_taught_rule(seed: int, protect: bool, experience: int | None = None,
                        rounds: int = 300) -> tuple[bool, XCS]:
    """A learner of N=20 taught one fully specific rule, then covering many other inputs
    (never the taught one), which deletes hundreds of rules: (whether the taught rule lived, learner)."""
    xcs = make(n_bits=N_BITS, n_actions=2, seed=seed, N=20, protect_taught=protect)
    slot = xcs.teach(state_bits(PROTECTED_STATE), 0)
    xcs.reward(0.0, terminal=True)
    taught_id = int(xcs.pop.id[slot])
    assert xcs.pop.experience[slot] == 1 and int(xcs.pop.origin[slot]) == 2  # "taught"
    if experience is not None:
        xcs.pop.experience[slot] = experience
    rng = np.random.default_rng(1000 + seed)
    first_id = xcs.pop.next_id
    for _ in range(rounds):
        state = int(rng.integers(1 << N_BITS))
        if state == PROTECTED_STATE:
            continue
        xcs.act(state_bits(state), explore=True)
        xcs.reward(float(rng.choice([0.0, 1000.0])), terminal=True)
    assert xcs.pop.next_id - first_id > 5 * xcs.config.N  # many more rules made than fit: many deletions
    assert xcs.pop.micro_size <= xcs.config.N
    xcs.pop.check()
    return bool(xcs.pop.alive[slot] and xcs.pop.id[slot] == taught_id), xcs


def test_protect_taught_is_off_by_default():
    assert XCSConfig().protect_taught is False


def test_a_protected_taught_rule_survives_hundreds_of_deletions():
    for seed in range(5):
        alive, _ = crowded_taught_rule(seed, protect=True)
        assert alive, seed


def test_an_unprotected_taught_rule_is_deleted_like_any_rule():
    assert not all(crowded_taught_rule(seed, protect=False)[0] for seed in range(5))


def test_a_taught_rule_is_protected_up_to_theta_del_updates_and_not_beyond():
    theta_del = XCSConfig().theta_del
    for seed in range(5):
        assert crowded_taught_rule(seed, protect=True, experience=theta_del)[0], seed
    assert not all(crowded_taught_rule(seed, protect=True, experience=theta_del + 1)[0] for seed in range(5))


def test_protection_is_for_taught_rules_only():
    # Covering rules of experience 0 are deleted even with protection on: a full population
    # of them (and a protected taught rule) keeps N microclassifiers.
    xcs = make(n_bits=N_BITS, n_actions=2, seed=0, N=20, protect_taught=True)
    taught = add(xcs, "1" * N_BITS, 0, origin="taught")
    for k in range(30):
        add(xcs, format(k, f"0{N_BITS}b"), 1)
    xcs._delete_until_full()
    assert xcs.pop.micro_size == 20 and xcs.pop.alive[taught]
    assert int((xcs.pop.origin[xcs.pop.slots()] == 0).sum()) == 19  # "covering"


def test_protect_taught_must_be_a_boolean():
    with pytest.raises(ConfigError, match="protect_taught"):
        XCSConfig(protect_taught="yes")
    assert XCSConfig(protect_taught=True).protect_taught is True


# ---------------------------------------------------------------------------
# 4. the tasks' defaults and the trigger a run takes from its task
# ---------------------------------------------------------------------------


def test_woods2_teaches_at_any_step_unless_told_otherwise():
    assert RunSpec("woods2").trigger == "any"
    assert RunSpec("woods2", "oracle", seed=3).trigger == "any"
    assert RunSpec("woods2", trigger="paper").trigger == "paper"
    assert RunSpec("woods2", trigger="covering").trigger == "covering"
    assert RunSpec("woods2").to_dict()["trigger"] == "any"  # run.json names the trigger used
    assert default_trigger("woods2") == "any"


def test_other_tasks_keep_the_papers_trigger():
    assert RunSpec("wall_follow").trigger == "paper"
    assert RunSpec("soccer").trigger == "paper"
    assert RunSpec("wall_follow", trigger="any").trigger == "any"
    assert Task.teaching_defaults == {}
    assert load_task("wall_follow").teaching_defaults["trigger"] == "paper"  # the robot study's, at the paper's trigger
    # soccer's budget (the teaching study's), at the paper's trigger
    assert load_task("soccer").teaching_defaults == {"teachings": 300, "steps_per_teaching": 10}
    assert RunSpec("soccer").teachings == 300 and RunSpec("soccer").steps_per_teaching == 10


def test_an_unknown_task_takes_the_papers_trigger_and_building_the_run_says_why():
    spec = RunSpec("no_such_task")
    assert spec.trigger == "paper" and default_trigger("no_such_task") == "paper"
    with pytest.raises(UnknownNameError, match="no_such_task"):
        run(RunSpec("no_such_task", problems=1))


def test_the_tasks_xcs_defaults_for_teaching_that_lasts():
    woods2 = load_task("woods2")
    assert woods2.teaching_defaults == {"trigger": "any"}
    assert woods2.xcs_defaults["taught_credit"] == "rule" and woods2.xcs_defaults["protect_taught"] is True
    assert woods2.xcs_defaults["breed_taught"] is False
    assert "tie_tolerance" not in woods2.xcs_defaults  # Woods2 keeps the default tolerance
    for name in ("wall_follow", "soccer"):  # the robot tasks compare exactly, as their figures were measured
        defaults = load_task(name).xcs_defaults
        assert defaults["tie_tolerance"] == 0.0, name
        assert not {"taught_credit", "protect_taught", "breed_taught"} & set(defaults), name


def test_ics_lab_tasks_prints_a_tasks_teaching_defaults(capsys):
    assert cli.main(["tasks"]) == 0
    out = capsys.readouterr().out
    sections: dict[str, list[str]] = {}
    for line in out.splitlines():
        if line and not line[0].isspace():
            sections[line.split()[0]] = []
        elif sections:
            sections[list(sections)[-1]].append(line.strip())
    assert "teaching defaults: --trigger any" in sections["woods2"]
    assert "teaching defaults: --trigger paper, --teachings 200, --steps-per-teaching 10, --covering similar" in \
        sections["wall_follow"]
    assert "teaching defaults: --teachings 300, --steps-per-teaching 10" in sections["soccer"]


# ---------------------------------------------------------------------------
# 5. a Woods2 run with the new defaults
# ---------------------------------------------------------------------------


def test_woods2_runs_with_the_new_defaults_are_repeatable_and_spend_teachings():
    spec = RunSpec("woods2", "oracle", seed=3, problems=15)
    first, second = run(spec), run(RunSpec("woods2", "oracle", seed=3, problems=15))
    assert first.columns == second.columns
    assert first.columns["teachings"][-1] > 0
    assert first.spec.trigger == "any"
    config = first.learners[0].config
    assert (config.tie_tolerance, config.taught_credit, config.protect_taught, config.breed_taught) == (
        1e-9, "rule", True, False)
    # The defaults matter: the old choices give another run.
    old = run(RunSpec("woods2", "oracle", seed=3, problems=15, trigger="paper",
                      xcs={"tie_tolerance": 0.0, "taught_credit": "action_set", "protect_taught": False,
                           "breed_taught": True}))
    assert old.columns != first.columns


# -- ga_in_teaching ---------------------------------------------------------------------------


@pytest.mark.parametrize("ga_in_teaching", [True, False])
def test_without_ga_in_teaching_no_child_is_bred_from_a_taught_step(ga_in_teaching):
    """theta_GA = 0: every learning step may run the GA, whose two children (here copies of the
    taught rule, so each adds one numerosity) grow the population; a taught step's set runs it
    only with ga_in_teaching, and the learner's own steps run it either way."""
    xcs = make(theta_GA=0, p_explr=0.0, ga_in_teaching=ga_in_teaching)  # its own step: the taught action
    bits = np.array([1, 0, 1, 1], dtype=np.uint8)
    for _ in range(5):
        xcs.teach(bits, 1)
        xcs.reward(1000.0, terminal=True)
    assert (xcs.pop.micro_size > 5) == ga_in_teaching  # five teachings: numerosity 5 without the GA
    before = xcs.pop.micro_size
    xcs.act(bits, explore=True)  # covers the two other actions, takes the taught one
    xcs.reward(0.0, terminal=True)
    assert xcs.pop.micro_size == before + 2 + 2  # the covering rules, and the GA's two children


def test_ga_in_teaching_must_be_a_boolean():
    with pytest.raises(ConfigError, match="ga_in_teaching"):
        XCSConfig(ga_in_teaching="no")


# -- breed_taught ------------------------------------------------------------------------------


def niche_with_a_taught_rule(breed_taught: bool, seed: int = 0) -> tuple[XCS, int, int]:
    """An input whose action 1 has a taught rule (specific, fit) and one of the learner's own
    (general, barely fit); theta_GA = 0 and no crossover or mutation, so that each GA run adds
    two copies of its parents, and greedy steps take action 1 (the other actions cover at p_I)."""
    xcs = make(theta_GA=0, chi=0.0, mu=0.0, p_explr=0.0, breed_taught=breed_taught, seed=seed)
    taught = add(xcs, "1011", 1, prediction=1000.0, fitness=0.99, experience=30, origin="taught")
    own = add(xcs, "1###", 1, prediction=1000.0, fitness=0.01, experience=30)
    return xcs, taught, own


def explore_steps(xcs: XCS, x: np.ndarray, times: int) -> None:
    for _ in range(times):
        xcs.act(x, explore=True)
        xcs.reward(1000.0, terminal=True)


def test_taught_rules_are_bred_by_default():
    assert XCSConfig().breed_taught is True


def test_a_fit_taught_rule_is_the_gas_usual_parent_and_its_copies_join_it():
    xcs, taught, own = niche_with_a_taught_rule(breed_taught=True)
    explore_steps(xcs, bits("1011"), 10)
    assert xcs.pop.numerosity[taught] > 10  # most of the 20 children were copies of the taught rule


def test_without_breed_taught_the_ga_breeds_from_the_learners_own_rules_only():
    xcs, taught, own = niche_with_a_taught_rule(breed_taught=False)
    explore_steps(xcs, bits("1011"), 10)
    assert xcs.pop.numerosity[taught] == 1  # never a parent, so no copy joined it
    assert xcs.pop.numerosity[own] == 1 + 2 * 10  # each GA run: two copies of the own rule


def test_without_breed_taught_a_niche_of_taught_rules_alone_runs_no_ga():
    xcs = make(theta_GA=0, chi=0.0, mu=0.0, p_explr=0.0, breed_taught=False)
    taught = add(xcs, "1011", 1, prediction=1000.0, fitness=0.99, experience=30, origin="taught")
    for action in (0, 2):  # the other actions are there, so that no step covers
        add(xcs, "1011", action, prediction=0.0)
    explore_steps(xcs, bits("1011"), 5)
    assert xcs.pop.micro_size == 3 and xcs.pop.numerosity[taught] == 1


def test_breed_taught_must_be_a_boolean():
    with pytest.raises(ConfigError, match="breed_taught"):
        XCSConfig(breed_taught=1)


@pytest.mark.parametrize("breed_taught", [True, False])
def test_on_woods2_unbred_taught_rules_hold_no_more_than_the_teachers_copies(breed_taught):
    """The mechanism the default is for: bred, the taught rules' numerosity grows past the
    copies the teacher made (the GA's unmutated children join them); unbred, it cannot."""
    result = run(RunSpec("woods2", "oracle", seed=3, problems=150, xcs={"breed_taught": breed_taught}))
    pop = result.learners[0].pop
    slots = pop.slots()
    taught = int(pop.numerosity[slots][pop.origin[slots] == ORIGIN_CODE["taught"]].sum())
    taught_steps = result.columns["taught_steps"][-1]
    assert taught_steps > 50
    assert (taught > taught_steps) == breed_taught


def test_with_rule_credit_and_unbred_taught_rules_the_ga_in_taught_steps_changes_nothing():
    """A taught step's action set is then the taught rule alone, which is no parent: the GA has
    nothing to breed from there, so ga_in_teaching gives the same run (as docs/woods2.md says).
    Bred, the taught rule is a parent and the option matters."""
    def columns(**xcs):
        return run(RunSpec("woods2", "oracle", seed=3, problems=60, xcs=xcs)).columns

    assert columns(ga_in_teaching=False) == columns(ga_in_teaching=True)
    assert columns(ga_in_teaching=False, breed_taught=True) != columns(ga_in_teaching=True, breed_taught=True)


# ---------------------------------------------------------------------------
# taught_margin: a greedy choice keeps a taught action until the evidence says otherwise
# ---------------------------------------------------------------------------

MARGIN_INPUT = bits("1010")


def taught_against_learned(margin: float, learned: float, learned_error: float = 20.0,
                           taught_error: float = 5.0) -> XCS:
    """At 1010 a taught rule advocates action 0 (prediction 900, error ``taught_error``), a
    learned rule action 1 (``learned``, error ``learned_error``), a covering rule action 2
    (400)."""
    xcs = make(taught_margin=margin)
    add(xcs, "1010", 0, prediction=900.0, error=taught_error, fitness=0.5, experience=30, origin="taught")
    add(xcs, "1###", 1, prediction=learned, error=learned_error, fitness=0.5, experience=60)
    add(xcs, "##1#", 2, prediction=400.0, error=1.0, fitness=0.5, experience=60)
    return xcs


@pytest.mark.parametrize("margin, learned, kept", [
    (0.0, 910.0, False),  # the plain greedy choice: 910 > 900
    (1.0, 910.0, True),  # 10 better, within the errors added (25)
    (1.0, 930.0, False),  # 30 better: beyond them
    (2.0, 930.0, True),  # within twice them (50)
    (1e9, 5000.0, True),  # a large margin keeps the taught action whatever the others predict
    (1.0, 880.0, True),  # the taught action is the best anyway
])
def test_a_greedy_choice_keeps_the_taught_action_unless_another_is_better_by_more_than_the_margin(
        margin, learned, kept):
    xcs = taught_against_learned(margin, learned)
    want = {0} if kept else {1}
    assert greedy_choices(xcs, MARGIN_INPUT) == want
    assert set(xcs.greedy_actions(MARGIN_INPUT)) == want
    assert greedy_actions(xcs, MARGIN_INPUT) == frozenset(want)  # the same-program test sees the same choice
    # The payoff a step is updated with is still the best prediction, the taught action kept or not.
    xcs.act(MARGIN_INPUT, explore=False)
    assert xcs._max_pa == max(900.0, learned, 400.0)


def test_the_margin_counts_each_actions_fitness_weighted_error():
    xcs = taught_against_learned(1.0, 930.0, learned_error=40.0)  # 30 better, errors 45: kept
    assert greedy_choices(xcs, MARGIN_INPUT) == {0}
    slot = next(s for s in xcs.pop.slots() if xcs.pop.action[s] == 1)
    add(xcs, "#0##", 1, prediction=930.0, error=0.0, fitness=4.5, experience=60)  # action 1's error: 4
    assert abs(xcs._error_array(xcs.match_set(MARGIN_INPUT), xcs.pop.action[xcs.match_set(MARGIN_INPUT)])[1]
               - 40.0 * 0.5 / 5.0) < 1e-9
    assert greedy_choices(xcs, MARGIN_INPUT) == {1}  # 30 better, errors 9: it wins
    assert slot in xcs.match_set(MARGIN_INPUT)  # the less sure rule of action 1 is still there


def test_of_actions_tied_for_the_best_the_surest_decides_whatever_their_order():
    for first, second in ((1, 2), (2, 1)):
        xcs = make(taught_margin=1.0)
        add(xcs, "1010", 0, prediction=900.0, error=5.0, fitness=0.5, origin="taught")
        add(xcs, "1###", first, prediction=930.0, error=40.0, fitness=0.5)  # 30 better, errors 45: not enough
        add(xcs, "##1#", second, prediction=930.0, error=4.0, fitness=0.5)  # 30 better, errors 9: enough
        assert greedy_choices(xcs, MARGIN_INPUT) == {1, 2}, (first, second)


def test_without_a_taught_rule_in_the_match_set_the_margin_changes_nothing():
    xcs = make(taught_margin=1e9)
    add(xcs, "1###", 0, prediction=500.0, error=50.0, fitness=0.5)
    add(xcs, "##1#", 1, prediction=510.0, error=50.0, fitness=0.5)
    assert greedy_choices(xcs, MARGIN_INPUT) == {1}
    # In explore steps the random share of actions stays random.
    explorer = taught_against_learned(1e9, 5000.0)
    explorer = XCS(explorer.config.replace(p_explr=1.0), n_actions=3, n_bits=4, seed=1)
    add(explorer, "1010", 0, prediction=900.0, error=5.0, fitness=0.5, origin="taught")
    add(explorer, "1###", 1, prediction=5000.0, error=5.0, fitness=0.5)
    seen = set()
    for _ in range(100):
        seen.add(explorer.act(MARGIN_INPUT, explore=True, learn=False))
        explorer.reward(0.0, terminal=True)
    assert seen == {0, 1}


def test_taught_margin_must_be_a_number_at_least_0():
    with pytest.raises(ConfigError, match="taught_margin=-1.*>= 0"):
        XCSConfig(taught_margin=-1)
    assert XCSConfig().taught_margin == 0.0


# ---------------------------------------------------------------------------
# taught_floor: deletion leaves a taught rule its last copies
# ---------------------------------------------------------------------------


def crowded_taught_copies(seed: int, floor: int, copies: int = 12, rounds: int = 300) -> tuple[int, XCS]:
    """A learner of N=20 taught one state ``copies`` times, then covering many other inputs
    (never the taught one): (the taught rule's numerosity left, 0 if it is gone; learner)."""
    xcs = make(n_bits=N_BITS, n_actions=2, seed=seed, N=20, taught_floor=floor)
    for _ in range(copies):
        slot = xcs.teach(state_bits(PROTECTED_STATE), 0)
        xcs.reward(0.0, terminal=True)
    taught_id = int(xcs.pop.id[slot])
    assert xcs.pop.numerosity[slot] == copies
    rng = np.random.default_rng(2000 + seed)
    for _ in range(rounds):
        state = int(rng.integers(1 << N_BITS))
        if state == PROTECTED_STATE:
            continue
        xcs.act(state_bits(state), explore=True)
        xcs.reward(float(rng.choice([0.0, 1000.0])), terminal=True)
    assert xcs.pop.micro_size <= xcs.config.N
    xcs.pop.check()
    alive = bool(xcs.pop.alive[slot] and xcs.pop.id[slot] == taught_id)
    return (int(xcs.pop.numerosity[slot]) if alive else 0), xcs


def test_taught_floor_is_off_by_default_and_taught_copies_go_like_any():
    assert XCSConfig().taught_floor == 0
    assert not all(crowded_taught_copies(seed, floor=0)[0] for seed in range(5))


@pytest.mark.parametrize("floor", [1, 3])
def test_deletion_takes_taught_copies_down_to_the_floor_and_no_further(floor):
    for seed in range(5):
        left, _ = crowded_taught_copies(seed, floor=floor)
        assert left == floor, seed  # the copies above the floor went; the floor stayed


def test_the_floor_is_for_taught_rules_only():
    # A full population of covering rules at the floor's numerosity is deleted from as usual;
    # when only the floor's taught copies have a vote of zero, deletion still finds others.
    xcs = make(n_bits=N_BITS, n_actions=2, seed=0, N=20, taught_floor=1)
    taught = add(xcs, "1" * N_BITS, 0, origin="taught")
    for k in range(30):
        add(xcs, format(k, f"0{N_BITS}b"), 1)
    xcs.pop.action_set_size[:] = 0.0  # every vote zero: the uniform choice must spare the floor too
    xcs._delete_until_full()
    assert xcs.pop.micro_size == 20 and xcs.pop.alive[taught]


def test_a_population_of_floor_copies_alone_is_still_kept_to_n():
    xcs = make(n_bits=N_BITS, n_actions=2, seed=0, N=5, taught_floor=1)
    for k in range(8):
        add(xcs, format(k, f"0{N_BITS}b"), 0, origin="taught")
    xcs._delete_until_full()
    assert xcs.pop.micro_size == 5


@pytest.mark.parametrize("value", [-1, 1.5, True, "1"])
def test_taught_floor_must_be_an_integer_at_least_0(value):
    with pytest.raises(ConfigError, match="taught_floor"):
        XCSConfig(taught_floor=value)
