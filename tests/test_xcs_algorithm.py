"""Unit tests of the XCS learner (ics_lab.xcs), against values worked out by hand.

Conventions used throughout: character i of a condition string (and of an input
string given to ``bits``) is input bit i, so "01#" specifies bit0=0, bit1=1.
``QUIET`` switches off the GA and both subsumptions so that a test sees only the
mechanism it is about; tests that need them switch them back on.
"""

from __future__ import annotations

import numpy as np
import pytest

from ics_lab.errors import ConfigError, InputError, UsageError
from ics_lab.xcs import XCS, Population, RandomCovering, XCSConfig, condition_to_text, text_to_condition
from ics_lab.xcs.population import COLUMNS, ORIGIN_CODE, int_to_words, words_to_int

QUIET = dict(theta_GA=1e9, doActionSetSubsumption=False, doGASubsumption=False)


def bits(text: str) -> np.ndarray:
    return np.array([int(c) for c in text], dtype=np.uint8)


def make(n_bits: int = 4, n_actions: int = 1, seed: int | np.random.Generator = 0, **cfg) -> XCS:
    return XCS(XCSConfig(**{**QUIET, **cfg}), n_actions=n_actions, n_bits=n_bits, seed=seed)


def add(xcs: XCS, text: str, action: int = 0, *, prediction: float = 10.0, error: float = 0.0,
        fitness: float = 0.01, time_stamp: int = 0, **kw) -> int:
    care, value = text_to_condition(text)
    return xcs.pop.add(care, value, action, prediction=prediction, error=error, fitness=fitness,
                       time_stamp=time_stamp, **kw)


def text(xcs: XCS, slot: int) -> str:
    return xcs.pop.condition_text(int(slot))


def matches(cond: str, inp: str) -> bool:
    return all(c == "#" or c == b for c, b in zip(cond, inp))


def live_by_text(xcs: XCS) -> dict[tuple[str, int], int]:
    """(condition, action) -> slot of every live classifier."""
    return {(text(xcs, s), int(xcs.pop.action[s])): int(s) for s in xcs.pop.slots()}


# ---------------------------------------------------------------------------
# 1. matching and the ternary text form
# ---------------------------------------------------------------------------


def test_text_to_condition_by_hand():
    # "01#": bit0 specified 0, bit1 specified 1, bit2 '#': care=0b011, value=0b010
    assert text_to_condition("01#") == (0b011, 0b010)
    assert text_to_condition("####") == (0, 0)
    assert text_to_condition("1111") == (0b1111, 0b1111)
    assert condition_to_text(0b011, 0b010, 3) == "01#"
    # value bits outside care are not shown (they are '#')
    assert condition_to_text(0b001, 0b111, 3) == "1##"


@pytest.mark.parametrize("length", [1, 5, 63, 64, 65, 70, 130])
def test_condition_text_round_trip(length):
    rng = np.random.default_rng(length)
    for _ in range(20):
        t = "".join(rng.choice(list("01#"), size=length))
        care, value = text_to_condition(t)
        assert condition_to_text(care, value, length) == t


def test_text_to_condition_rejects_other_characters():
    with pytest.raises(ValueError, match="position 2"):
        text_to_condition("01x")


def test_ternary_matching_one_word():
    xcs = make(n_bits=4, n_actions=2)
    a = add(xcs, "01#1")
    b = add(xcs, "####", 1)
    c = add(xcs, "1###")
    d = add(xcs, "0101")
    # input 0111: "01#1" yes (bit2 is #), "####" yes, "1###" no (bit0), "0101" no (bit2 is 1, wants 0)
    assert sorted(xcs.match_set(bits("0111")).tolist()) == sorted([a, b])
    # input 0101: all but "1###"
    assert sorted(xcs.match_set(bits("0101")).tolist()) == sorted([a, b, d])
    # input 1000: only "####" and "1###"
    assert sorted(xcs.match_set(bits("1000")).tolist()) == sorted([b, c])
    # a removed classifier matches nothing, even though its empty slot has care=0
    xcs.pop.remove(b)
    assert sorted(xcs.match_set(bits("1000")).tolist()) == [c]


def test_matching_exactly_64_bits_uses_the_top_bit():
    xcs = make(n_bits=64)
    assert xcs.pop.n_words == 1
    top = add(xcs, "#" * 63 + "1")  # bit 63 (the sign bit of a 64-bit word) must be 1
    low = add(xcs, "0" + "#" * 63)  # bit 0 must be 0
    x = np.zeros(64, dtype=np.uint8)
    assert xcs.match_set(x).tolist() == [low]
    x[63] = 1
    assert sorted(xcs.match_set(x).tolist()) == sorted([top, low])
    x[0] = 1
    assert xcs.match_set(x).tolist() == [top]
    xcs.pop.check()


def test_matching_70_bits_uses_both_words():
    xcs = make(n_bits=70)
    assert xcs.pop.n_words == 2 and xcs.pop.care.shape[1] == 2
    # bit 3 must be 1 (word 0) and bit 67 must be 0 (word 1, bit 3 of it)
    cond = "###1" + "#" * 63 + "0" + "##"
    assert len(cond) == 70 and cond[67] == "0"
    s = add(xcs, cond)
    rng = np.random.default_rng(0)
    full_input = rng.integers(0, 2, 70).astype(np.uint8)
    full = add(xcs, "".join(map(str, full_input)))  # fully specific for that input
    x = np.zeros(70, dtype=np.uint8)
    x[3] = 1
    assert xcs.match_set(x).tolist() == [s]
    x[67] = 1  # only the second word differs now
    assert xcs.match_set(x).tolist() == []
    x[67], x[3] = 0, 0  # only the first word differs
    assert xcs.match_set(x).tolist() == []
    both = full_input[3] == 1 and full_input[67] == 0
    assert sorted(xcs.match_set(full_input).tolist()) == (sorted([s, full]) if both else [full])
    flipped = full_input.copy()
    flipped[69] ^= 1  # the very last bit, top word
    assert full not in xcs.match_set(flipped).tolist()
    assert text(xcs, s) == cond
    xcs.pop.check()


def test_encoding_bit_i_is_integer_bit_i():
    xcs = make(n_bits=70)
    x = np.zeros(70, dtype=np.uint8)
    x[0] = x[65] = 1
    state, words = xcs.encode(x)
    assert state == 1 + (1 << 65)
    assert words.tolist() == [1, 2]
    assert words_to_int(int_to_words(state, 2)) == state


# ---------------------------------------------------------------------------
# 2. covering
# ---------------------------------------------------------------------------


def test_covering_gives_every_action_and_matches_input():
    xcs = XCS(XCSConfig(), n_actions=4, seed=3)
    inp = "011010"
    a = xcs.act(bits(inp))
    m = xcs.last.match_set
    assert sorted(set(xcs.pop.action[m].tolist())) == [0, 1, 2, 3]
    # covering only creates missing actions: exactly one classifier per action
    assert xcs.pop.macro_size == 4 and len(m) == 4
    for s in m:
        assert matches(text(xcs, s), inp)
    assert 0 <= a < 4 and xcs.last.chosen_by == "covering"


def test_covering_adds_only_missing_actions():
    xcs = make(n_bits=4, n_actions=4)
    add(xcs, "0###", 0)
    add(xcs, "#1##", 2)
    add(xcs, "1###", 1)  # does not match 0110: action 1 is still missing
    xcs.act(bits("0110"))
    m = xcs.last.match_set
    new = [s for s in m if xcs.pop.origin[s] == ORIGIN_CODE["covering"] and xcs.pop.id[s] >= 3]
    assert sorted(xcs.pop.action[new].tolist()) == [1, 3]
    assert xcs.pop.macro_size == 5


def test_covering_with_P_hash_0_is_fully_specific():
    xcs = XCS(XCSConfig(P_hash=0.0), n_actions=3, seed=1)
    xcs.act(bits("10110"))
    for s in xcs.pop.slots():
        assert text(xcs, s) == "10110"


def test_covering_with_P_hash_1_is_fully_general():
    xcs = XCS(XCSConfig(P_hash=1.0), n_actions=3, seed=1)
    xcs.act(bits("10110"))
    for s in xcs.pop.slots():
        assert text(xcs, s) == "#####"


def test_covered_classifier_initial_parameters():
    xcs = XCS(XCSConfig(p_I=7.5, epsilon_I=2.0, F_I=0.05), n_actions=2, seed=2)
    xcs.act(bits("0101"))
    pop = xcs.pop
    s = pop.slots()
    assert len(s) == 2
    # p_I, epsilon_I, F_I; experience 0, numerosity 1, action set size 1, time stamp = t = 1
    assert pop.prediction[s].tolist() == [7.5, 7.5]
    assert pop.error[s].tolist() == [2.0, 2.0]
    assert pop.fitness[s].tolist() == [0.05, 0.05]
    assert pop.experience[s].tolist() == [0, 0]
    assert pop.numerosity[s].tolist() == [1, 1]
    assert pop.action_set_size[s].tolist() == [1.0, 1.0]
    assert pop.time_stamp[s].tolist() == [1, 1]
    assert all(pop.origin[s] == ORIGIN_CODE["covering"])


def test_exploit_steps_do_not_cover():
    xcs = XCS(XCSConfig(), n_actions=3, seed=4)
    a = xcs.act(bits("0110"), explore=False)  # nothing matches, nothing may be learned
    assert 0 <= a < 3 and xcs.last.chosen_by == "random"
    assert xcs.pop.macro_size == 0 and xcs.time == 0
    assert np.isnan(xcs.last.prediction_array).all()
    xcs.reward(0.0, True)
    y = XCS(XCSConfig(cover_without_learning=True), n_actions=3, seed=4)
    y.act(bits("0110"), explore=False)
    assert y.pop.macro_size == 3 and y.time == 0


def test_a_coverer_may_set_initial_parameters():
    from ics_lab.xcs import Cover

    class Specific(RandomCovering):
        def cover(self, xcs, state, missing):
            # value bits outside care are dropped by the learner: state | 0b1000 -> "011#"... care 0b0111
            return Cover(0b0111, state | 0b1000, int(missing[0]), prediction=42.0, fitness=0.5)

    xcs = XCS(XCSConfig(), n_actions=2, n_bits=4, seed=0, coverer=Specific())
    xcs.act(bits("0110"))
    pop = xcs.pop
    s = pop.slots()
    assert [text(xcs, k) for k in s] == ["011#", "011#"] and sorted(pop.action[s].tolist()) == [0, 1]
    assert pop.prediction[s].tolist() == [42.0, 42.0] and pop.fitness[s].tolist() == [0.5, 0.5]
    assert pop.error[s].tolist() == [0.0, 0.0]  # None: epsilon_I
    pop.check()


def test_theta_mna_smaller_than_n_actions():
    xcs = XCS(XCSConfig(theta_mna=2), n_actions=4, seed=5)
    xcs.act(bits("0011"))
    # covering stops as soon as 2 distinct actions are present: 2 classifiers, 2 actions
    assert xcs.pop.macro_size == 2
    assert len(set(xcs.pop.action[xcs.last.match_set].tolist())) == 2
    xcs.reward(0.0, True)
    # theta_mna > n_actions is clamped; two actions present already: nothing is covered
    assert XCS(XCSConfig(theta_mna=10), n_actions=4).theta_mna == 4
    y = make(n_bits=4, n_actions=4, theta_mna=2)
    add(y, "####", 0)
    add(y, "####", 3)
    y.act(bits("0110"))
    assert y.pop.macro_size == 2


# ---------------------------------------------------------------------------
# 3. prediction array
# ---------------------------------------------------------------------------


def test_prediction_array_fitness_weighted_mean():
    xcs = make(n_bits=3, n_actions=3, theta_mna=2)
    add(xcs, "0##", 0, prediction=100.0, fitness=0.5, numerosity=5)
    add(xcs, "01#", 0, prediction=0.0, fitness=0.25)
    add(xcs, "#1#", 1, prediction=40.0, fitness=0.1)
    add(xcs, "1##", 2, prediction=999.0, fitness=1.0)  # does not match 010
    # action 0: (100*0.5 + 0*0.25) / (0.5 + 0.25) = 66.666...; numerosity does not weigh (F is macro)
    # action 1: 40*0.1/0.1 = 40;  action 2: nobody advocates it -> NaN
    pa = xcs.prediction_array(bits("010"))
    assert pa[0] == pytest.approx(200.0 / 3.0)
    assert pa[1] == pytest.approx(40.0)
    assert np.isnan(pa[2])
    a = xcs.act(bits("010"), explore=False)  # exploit: the best action, 0
    assert a == 0 and xcs.last.chosen_by == "learner"
    np.testing.assert_allclose(xcs.last.prediction_array, pa)
    assert xcs.pop.macro_size == 4  # theta_mna=2 is met: no covering


# ---------------------------------------------------------------------------
# 4. updates with MAM, single- and multi-step payoff
# ---------------------------------------------------------------------------


def test_mam_updates_prediction_and_error():
    xcs = make(n_bits=4, n_actions=1)
    s = add(xcs, "01##", prediction=10.0, error=0.0, fitness=0.01, numerosity=3)
    pop = xcs.pop
    x = bits("0100")
    # Hand computation, beta = 0.2, rate = 1/exp for exp < 1/beta = 5, else beta;
    # error uses the prediction before the payoff: diff = P - p_old.
    # exp1 P=100 rate 1:   diff=90   p=100            e=90
    # exp2 P=0   rate 1/2: diff=-100 p=50             e=90+(100-90)/2=95
    # exp3 P=100 rate 1/3: diff=50   p=50+50/3=66.667 e=95+(50-95)/3=80
    # exp4 P=0   rate 1/4: diff=-66.667 p=50          e=80+(66.667-80)/4=76.667
    # exp5 P=100 rate 1/5: diff=50   p=60             e=76.667+(50-76.667)/5=71.333
    # exp6 P=0   rate 0.2: diff=-60  p=48             e=71.333+0.2*(60-71.333)=69.0667
    #           (rate 1/6 would give p=50, e=69.444)
    expected = {1: (100.0, 90.0), 2: (50.0, 95.0), 6: (48.0, 69.06666666666666)}
    for k, payoff in enumerate([100.0, 0.0, 100.0, 0.0, 100.0, 0.0], start=1):
        xcs.act(x)
        xcs.reward(payoff, terminal=True)
        assert pop.experience[s] == k
        if k in expected:
            p, e = expected[k]
            assert pop.prediction[s] == pytest.approx(p, abs=1e-9), k
            assert pop.error[s] == pytest.approx(e, abs=1e-9), k
        if k == 1:
            # action set size: 1 + 1*(3 - 1) = 3 (sum of numerosities of [A])
            assert pop.action_set_size[s] == pytest.approx(3.0)


def test_mam_updates_action_set_size():
    xcs = make(n_bits=4, n_actions=1)
    s = add(xcs, "01##", numerosity=3, action_set_size=1.0)
    x = bits("0100")
    xcs.act(x)
    xcs.reward(10.0, True)
    # exp1, rate 1: as = 1 + (3 - 1) = 3
    assert xcs.pop.action_set_size[s] == pytest.approx(3.0)
    add(xcs, "####", numerosity=2)  # [A] numerosity is now 3 + 2 = 5
    xcs.act(x)
    xcs.reward(10.0, True)
    # exp2, rate 1/2: as = 3 + (5 - 3)/2 = 4
    assert xcs.pop.action_set_size[s] == pytest.approx(4.0)
    for _ in range(4):
        xcs.act(x)
        xcs.reward(10.0, True)
    # exp3: 4 + (5-4)/3 = 4.3333; exp4: +(5-4.3333)/4 = 4.5; exp5: +(0.5)/5 = 4.6; exp6 (beta): +0.2*0.4 = 4.68
    assert xcs.pop.action_set_size[s] == pytest.approx(4.68)


def test_single_step_reward_pays_the_action_set_once():
    xcs = make(n_bits=2, n_actions=1)
    s = add(xcs, "0#", prediction=10.0)
    xcs.act(bits("00"))
    xcs.reward(30.0, terminal=True)
    # exp1: p = 30, e = |30 - 10| = 20
    assert (xcs.pop.experience[s], xcs.pop.prediction[s], xcs.pop.error[s]) == (1, 30.0, 20.0)
    t = add(xcs, "1#", prediction=0.0)
    xcs.act(bits("10"))  # a new problem: the terminal step must not be paid again
    assert xcs.pop.experience[s] == 1 and xcs.pop.prediction[s] == 30.0
    xcs.reward(0.0, True)
    assert xcs.pop.experience[t] == 1


def _two_state_world(xcs: XCS) -> dict[str, int]:
    """s1=00 and s2=11 share no classifier; see test_multi_step_payoff."""
    return {
        "s1a0": add(xcs, "0#", 0, prediction=10.0, fitness=1.0),
        "s1a1": add(xcs, "0#", 1, prediction=0.0, fitness=1.0),
        "s2a0": add(xcs, "1#", 0, prediction=50.0, fitness=1.0),
        "s2a1": add(xcs, "1#", 1, prediction=20.0, fitness=1.0),
        "s2a1b": add(xcs, "#1", 1, prediction=80.0, fitness=3.0),
    }


def test_multi_step_payoff():
    xcs = make(n_bits=2, n_actions=2, gamma=0.71)
    c = _two_state_world(xcs)
    pop = xcs.pop
    assert xcs.act(bits("00"), explore=False, learn=True) == 0  # PA(00) = [10, 0]
    xcs.reward(5.0, terminal=False)
    assert pop.experience[c["s1a0"]] == 0  # not paid yet
    # PA(11): action 0 = 50; action 1 = (20*1 + 80*3)/(1+3) = 65; max = 65
    assert xcs.act(bits("11"), explore=False, learn=True) == 1
    # [A]-1 = {0# -> 0} is paid 5 + 0.71*65 = 51.15: p = 51.15, e = |51.15 - 10| = 41.15
    assert pop.experience[c["s1a0"]] == 1
    assert pop.prediction[c["s1a0"]] == pytest.approx(51.15)
    assert pop.error[c["s1a0"]] == pytest.approx(41.15)
    assert pop.experience[c["s1a1"]] == 0  # not in [A]-1
    assert pop.experience[c["s2a1"]] == 0  # the current set waits for its own payoff
    xcs.reward(0.0, terminal=True)
    # terminal: [A] = {1# -> 1, #1 -> 1} gets 0: p = 0, e = 20 and 80
    assert pop.prediction[c["s2a1"]] == 0.0 and pop.error[c["s2a1"]] == 20.0
    assert pop.prediction[c["s2a1b"]] == 0.0 and pop.error[c["s2a1b"]] == 80.0
    assert pop.experience[c["s2a0"]] == 0
    assert pop.experience[c["s1a0"]] == 1  # the chain was cleared: not paid twice


def test_step_without_learning_breaks_the_payoff_chain():
    xcs = make(n_bits=2, n_actions=2)
    c = _two_state_world(xcs)
    xcs.act(bits("00"), explore=False, learn=True)
    xcs.reward(5.0, terminal=False)
    xcs.act(bits("11"), explore=False, learn=False)
    assert xcs.pop.experience[c["s1a0"]] == 0
    assert xcs.time == 1  # only learning steps count


# ---------------------------------------------------------------------------
# 5. fitness
# ---------------------------------------------------------------------------


def test_fitness_two_classifier_action_set():
    xcs = make(n_bits=4, n_actions=1, alpha=0.1, epsilon_0=10.0, nu=5.0, beta=0.2)
    c1 = add(xcs, "0###", prediction=100.0, error=0.0, fitness=0.5, numerosity=1, experience=10)
    c2 = add(xcs, "#1##", prediction=40.0, error=20.0, fitness=0.3, numerosity=2, experience=10)
    xcs.act(bits("0100"))
    xcs.reward(100.0, True)
    pop = xcs.pop
    # exp 11 -> rate beta = 0.2.
    # c1: diff 0, p=100, e=0 < 10 -> kappa 1
    # c2: diff 60, p=40+12=52, e=20+0.2*(60-20)=28 -> kappa = 0.1*(28/10)^-5 = 0.1/172.10368 = 5.81045e-4
    # relative (numerosity weighted): c1 = 1*1/(1 + 2*5.81045e-4) = 0.998839, c2 = 2*5.81045e-4/... = 0.00116074
    # F1 = 0.5 + 0.2*(0.998839 - 0.5) = 0.599768;  F2 = 0.3 + 0.2*(0.00116074 - 0.3) = 0.240232
    assert pop.prediction[c2] == pytest.approx(52.0) and pop.error[c2] == pytest.approx(28.0)
    assert pop.fitness[c1] == pytest.approx(0.599768, abs=1e-6)
    assert pop.fitness[c2] == pytest.approx(0.240232, abs=1e-6)
    # action set size: 1 + 0.2*(3 - 1) = 1.4
    assert pop.action_set_size[c1] == pytest.approx(1.4)


def test_accuracy_at_and_below_epsilon_0():
    xcs = make(n_bits=4, n_actions=1)
    c1 = add(xcs, "0###", prediction=10.0, error=12.5, fitness=0.5, experience=10)
    c2 = add(xcs, "#1##", prediction=10.0, error=10.0, fitness=0.5, experience=10)
    xcs.act(bits("0100"))
    xcs.reward(10.0, True)
    # diff 0 for both: e = 0.8 e -> c1: 10.0 (not below epsilon_0: kappa = 0.1*(1)^-5 = 0.1),
    # c2: 8.0 (below: kappa = 1). relative 0.1/1.1 and 1/1.1.
    # F1 = 0.5 + 0.2*(0.090909 - 0.5) = 0.418182; F2 = 0.5 + 0.2*(0.909091 - 0.5) = 0.581818
    assert xcs.pop.error[c1] == 10.0 and xcs.pop.error[c2] == pytest.approx(8.0)
    assert xcs.pop.fitness[c1] == pytest.approx(0.4181818, abs=1e-6)
    assert xcs.pop.fitness[c2] == pytest.approx(0.5818182, abs=1e-6)


def test_the_accuracy_power_is_the_c_librarys_pow_element_by_element():
    """numpy's vector power is the CPU's (SVML with AVX-512: tests/test_cross_cpu.py); the
    learner's is the C library's pow, which numpy calls on every other CPU."""
    import math

    from ics_lab.xcs.xcs import inverse_power

    x = np.random.default_rng(0).uniform(1.0, 100.0, 1000)
    assert inverse_power(x, 5.0).tolist() == [math.pow(v, -5.0) for v in x.tolist()]
    assert inverse_power(x, 2.5).tolist() == [math.pow(v, -2.5) for v in x.tolist()]
    assert np.allclose(inverse_power(x, 5.0), x ** -5.0, rtol=1e-15, atol=0.0)
    assert inverse_power(x[:0], 5.0).dtype == float and inverse_power(x[:0], 5.0).size == 0


# ---------------------------------------------------------------------------
# 6. the GA
# ---------------------------------------------------------------------------


def test_ga_runs_only_when_mean_time_stamp_is_old_enough():
    xcs = make(n_bits=4, n_actions=1, theta_GA=5.0, chi=0.0, mu=0.0)
    a = add(xcs, "0###", time_stamp=0, numerosity=3)
    b = add(xcs, "#1##", time_stamp=8, numerosity=1)
    pop = xcs.pop
    # numerosity-weighted mean stamp = (0*3 + 8*1)/4 = 2 (the plain mean would be 4)
    xcs.time = 6
    xcs.act(bits("0100"))  # t = 7: 7 - 2 = 5, not > 5
    xcs.reward(0.0, True)
    assert pop.micro_size == 4 and pop.time_stamp[[a, b]].tolist() == [0, 8]
    xcs.act(bits("0100"))  # t = 8: 8 - 2 = 6 > 5: GA (with the plain mean 8 - 4 = 4: no GA)
    xcs.reward(0.0, True)
    # chi = mu = 0: two copies of parents, inserted as +1 numerosity; every stamp of [A] set to 8
    assert pop.micro_size == 6 and pop.macro_size == 2
    assert pop.time_stamp[[a, b]].tolist() == [8, 8]


def test_roulette_selection_is_proportional_to_fitness():
    xcs = make(n_bits=4, n_actions=1, seed=11, selection="roulette")
    slots = [add(xcs, "0###", fitness=0.1, numerosity=5), add(xcs, "#1##", fitness=0.3),
             add(xcs, "##1#", fitness=0.6)]
    niche = np.array(slots)
    picks = np.array([xcs._select_parents(niche) for _ in range(3000)]).ravel()
    freq = np.array([(picks == s).mean() for s in slots])
    # expected 0.1 : 0.3 : 0.6 (macro fitness, numerosity does not count again);
    # uniform would be 1/3 each, numerosity-weighted 0.357 : 0.214 : 0.429
    np.testing.assert_allclose(freq, [0.1, 0.3, 0.6], atol=0.025)


def test_tournament_prefers_high_micro_fitness():
    xcs = make(n_bits=4, n_actions=1, seed=12, selection="tournament", tau=0.4)
    slots = [add(xcs, t, fitness=f) for t, f in (("0###", 0.1), ("#1##", 0.2), ("##1#", 0.3), ("###0", 0.4))]
    niche = np.array(slots)
    picks = np.array([xcs._select_parents(niche) for _ in range(3000)]).ravel()
    freq = np.array([(picks == s).mean() for s in slots])
    # each classifier enters with prob 0.4; the best entrant wins; redraw if nobody entered:
    # P(4th) = 0.4/(1-0.6^4) = 0.4596, P(3rd) = 0.6*0.4/0.8704 = 0.2757, P(2nd) = 0.1654, P(1st) = 0.0993
    np.testing.assert_allclose(freq, [0.0993, 0.1654, 0.2757, 0.4596], atol=0.03)


def test_tournament_uses_fitness_per_microclassifier():
    xcs = make(n_bits=4, n_actions=1, seed=13, selection="tournament", tau=0.4)
    big = add(xcs, "0###", fitness=0.8, numerosity=8)  # micro fitness 0.1
    small = add(xcs, "#1##", fitness=0.2, numerosity=1)  # micro fitness 0.2
    picks = np.array([xcs._select_parents(np.array([big, small])) for _ in range(3000)]).ravel()
    # small wins whenever its one microclassifier enters: 0.4/(1 - 0.6^9) = 0.4041
    # (by macro fitness it would win only when none of big's 8 enters: 0.0068)
    assert (picks == small).mean() == pytest.approx(0.4041, abs=0.03)


P1, P2 = "01#01#01", "#01#01#0"  # differ at every position


def _cross(xcs: XCS) -> tuple[str, str]:
    c1 = [*text_to_condition(P1), 0]
    c2 = [*text_to_condition(P2), 0]
    xcs._crossover(c1, c2)
    return condition_to_text(c1[0], c1[1], 8), condition_to_text(c2[0], c2[1], 8)


def test_two_point_crossover_swaps_one_block():
    xcs = make(n_bits=8, seed=21, crossover="two_point")
    seen_partial = 0
    for _ in range(200):
        t1, t2 = _cross(xcs)
        swapped = [i for i in range(8) if t1[i] == P2[i]]
        for i in range(8):  # every position from one parent, the other child gets the other one
            assert {t1[i], t2[i]} == {P1[i], P2[i]}
        if swapped:
            assert swapped == list(range(swapped[0], swapped[-1] + 1))  # one contiguous block
            seen_partial += len(swapped) < 8
    assert seen_partial > 50


def test_uniform_crossover_swaps_each_position_with_probability_half():
    xcs = make(n_bits=8, seed=22, crossover="uniform")
    counts = np.zeros(8)
    non_contiguous = 0
    for _ in range(400):
        t1, t2 = _cross(xcs)
        for i in range(8):
            assert {t1[i], t2[i]} == {P1[i], P2[i]}
        swapped = [i for i in range(8) if t1[i] == P2[i]]
        counts[swapped] += 1
        non_contiguous += bool(swapped) and swapped != list(range(swapped[0], swapped[-1] + 1))
    np.testing.assert_allclose(counts / 400, 0.5, atol=0.1)
    assert non_contiguous > 50


def test_mutation_with_mu_1_flips_every_attribute_towards_the_input_and_the_action():
    xcs = make(n_bits=4, n_actions=3, seed=23, mu=1.0)
    state, _ = xcs.encode(bits("0110"))
    actions = set()
    for _ in range(50):
        child = [*text_to_condition("01##"), 0]
        xcs._mutate(child, state)
        # specified -> '#', '#' -> the input's bit: "01##" with input 0110 -> "##10"
        assert condition_to_text(child[0], child[1], 4) == "##10"
        actions.add(child[2])
    assert actions == {1, 2}  # always a different action, both others occur


def test_mutation_keeps_the_child_matching_the_input():
    xcs = make(n_bits=4, n_actions=2, seed=24, mu=0.3)
    inp = "0110"
    state, _ = xcs.encode(bits(inp))
    flips = np.zeros(4)
    for _ in range(1000):
        child = [*text_to_condition("01#0"), 0]
        xcs._mutate(child, state)
        t = condition_to_text(child[0], child[1], 4)
        assert matches(t, inp)
        flips += [t[i] != "01#0"[i] for i in range(4)]
    np.testing.assert_allclose(flips / 1000, 0.3, atol=0.05)  # each attribute mutates with prob mu


def test_ga_children_match_the_ga_input_in_a_run():
    xcs = XCS(XCSConfig(N=200, theta_GA=0.0, mu=0.5, chi=0.8), n_actions=3, seed=25)
    rng = np.random.default_rng(26)
    made = 0
    for _ in range(150):
        x = rng.integers(0, 2, 6).astype(np.uint8)
        xcs.act(x)
        first_new = xcs.pop.next_id
        xcs.reward(float(rng.choice([0.0, 1000.0])), True)
        for s in xcs.pop.slots():
            if xcs.pop.id[s] >= first_new:
                assert xcs.pop.origin[s] == ORIGIN_CODE["ga"]
                assert matches(text(xcs, s), "".join(map(str, x)))
                made += 1
    assert made > 50


@pytest.mark.parametrize("reduction", [0.1, 0.5])
def test_child_parameters_from_parent(reduction):
    xcs = make(n_bits=4, n_actions=1, theta_GA=0.0, chi=0.0, mu=1.0, fitness_reduction=reduction,
               error_reduction=0.25)
    parent = add(xcs, "01##", prediction=10.0, error=20.0, fitness=0.5, experience=10)
    xcs.act(bits("0110"))
    xcs.reward(10.0, True)
    # parent update: diff 0, p=10, e = 20 + 0.2*(0-20) = 16, kappa<1 but alone: relative 1,
    # F = 0.5 + 0.2*(1 - 0.5) = 0.6. GA (t=1 - 0 > 0): both children mutate (mu=1) to "##10";
    # the first is added with p=10, e=16*0.25=4, F=0.6*reduction; the second raises its numerosity.
    pop = xcs.pop
    assert pop.fitness[parent] == pytest.approx(0.6)
    kids = [s for s in pop.slots() if s != parent]
    assert len(kids) == 1
    k = kids[0]
    assert text(xcs, k) == "##10"
    assert pop.prediction[k] == pytest.approx(10.0)
    assert pop.error[k] == pytest.approx(4.0)
    assert pop.fitness[k] == pytest.approx(0.6 * reduction)
    assert (pop.numerosity[k], pop.experience[k], pop.time_stamp[k]) == (2, 0, 1)
    assert pop.origin[k] == ORIGIN_CODE["ga"]
    assert pop.numerosity[parent] == 1 and pop.time_stamp[parent] == 1


def test_crossover_children_average_their_parents():
    # seed 5: the crossover points swap exactly one of bits 0, 1 (so the children are new)
    xcs = make(n_bits=4, n_actions=1, seed=5, theta_GA=0.0, chi=1.0, mu=0.0)
    p1 = add(xcs, "0###", prediction=10.0, error=0.0, fitness=0.4, experience=10)
    p2 = add(xcs, "#1##", prediction=30.0, error=20.0, fitness=0.2, experience=10)
    xcs._select_parents = lambda niche: (p1, p2)
    xcs.act(bits("0110"))
    xcs.reward(10.0, True)
    # updates: p1 p=10 e=0 kappa 1; p2 diff -20: p=26, e=20+0.2*(20-20)=20, kappa=0.1*2^-5=0.003125
    # F1 = 0.4+0.2*(1/1.003125-0.4) = 0.519377, F2 = 0.2+0.2*(0.003125/1.003125-0.2) = 0.160623
    # children: p=(10+26)/2=18, e=(0+20)/2*0.25=2.5, F=(F1+F2)/2*0.1 = 0.034
    pop = xcs.pop
    assert pop.prediction[p2] == pytest.approx(26.0)
    kids = [s for s in pop.slots() if pop.origin[s] == ORIGIN_CODE["ga"]]
    # every bit from one of "0###" and "#1##", and complementary: "01##" and "####"
    assert sorted(text(xcs, k) for k in kids) == ["####", "01##"]
    for k in kids:
        assert pop.prediction[k] == pytest.approx(18.0)
        assert pop.error[k] == pytest.approx(2.5)
        assert pop.fitness[k] == pytest.approx(0.034)


def test_condensation_copies_the_parents_after_condense_after_steps():
    """XCSConfig.condense_after: from the learning step after it on, the GA's children are its
    parents unchanged (no crossover, no mutation, though chi = mu = 1), so each joins its
    parent (numerosity + 1) and no new rule is made; until then the same GA makes new rules."""
    def run(condense_after: int) -> tuple[XCS, int, int]:
        xcs = make(n_bits=4, n_actions=1, seed=3, theta_GA=0.0, chi=1.0, mu=1.0, N=100,
                   doGASubsumption=False, condense_after=condense_after)
        p1 = add(xcs, "0###", prediction=10.0, error=0.0, fitness=0.4, experience=10)
        p2 = add(xcs, "#1##", prediction=30.0, error=20.0, fitness=0.2, experience=10)
        xcs._select_parents = lambda niche: (p1, p2)
        xcs.act(bits("0110"))
        xcs.reward(10.0, True)
        return xcs, p1, p2

    xcs, p1, p2 = run(condense_after=0)  # never condenses: crossover and mutation make new rules
    assert xcs.pop.macro_size > 2 and xcs.pop.numerosity[[p1, p2]].tolist() == [1, 1]
    xcs, p1, p2 = run(condense_after=5)  # the first step (time 1) is before condensing
    assert xcs.pop.macro_size > 2
    xcs = make(n_bits=4, n_actions=1, seed=3, theta_GA=0.0, chi=1.0, mu=1.0, N=100, doGASubsumption=False,
               condense_after=1)
    p1 = add(xcs, "0###", prediction=10.0, error=0.0, fitness=0.4, experience=10)
    p2 = add(xcs, "#1##", prediction=30.0, error=20.0, fitness=0.2, experience=10)
    xcs._select_parents = lambda niche: (p1, p2)
    for _ in range(3):  # learning steps at times 1, 2 (condensing from here) and 3
        xcs.act(bits("0110"))
        xcs.reward(10.0, True)
    made = [s for s in xcs.pop.slots() if s not in (p1, p2)]
    kids = int(xcs.pop.numerosity[made].sum())
    assert kids == 2  # the first step's two children: new rules
    assert xcs.pop.numerosity[[p1, p2]].tolist() == [3, 3]  # then each step's copies join their parents
    with pytest.raises(ConfigError, match="condense_after"):
        XCSConfig(condense_after=-1)


def test_ga_in_the_match_set_niche():
    xcs = make(n_bits=4, n_actions=2, theta_GA=0.0, chi=0.0, mu=0.0, ga_niche="match")
    a0 = add(xcs, "0###", 0, prediction=100.0, fitness=0.5)
    a1 = add(xcs, "#1##", 1, prediction=0.0, fitness=0.5)
    xcs._select_parents = lambda niche: (int(niche[0]), int(niche[-1]))
    assert xcs.act(bits("0100"), explore=False) == 0
    # learn explicitly (act with explore=False does not learn by default)
    xcs.reward(0.0, True)
    assert xcs.pop.micro_size == 2  # no learning step, no GA
    xcs.act(bits("0100"), explore=False, learn=True)
    xcs.reward(100.0, True)
    # niche = [M] = both; parents copied without change: each gains one numerosity,
    # although only a0 was in [A]
    assert xcs.pop.numerosity[[a0, a1]].tolist() == [2, 2]
    assert xcs.pop.experience[[a0, a1]].tolist() == [1, 0]


# ---------------------------------------------------------------------------
# 7. subsumption
# ---------------------------------------------------------------------------


def _ga_subsumption_setup(experience: int, error: float, **cfg) -> tuple[XCS, int]:
    xcs = make(n_bits=4, n_actions=1, theta_GA=0.0, chi=0.0, mu=0.0, doGASubsumption=True, **cfg)
    g = add(xcs, "0###", prediction=10.0, error=error, fitness=0.5, experience=experience)

    def to_specific(child, state):  # a deterministic 'mutation' to a more specific condition
        child[0], child[1] = text_to_condition("01#0")

    xcs._mutate = to_specific
    xcs.act(bits("0110"))
    xcs.reward(10.0, True)
    return xcs, g


def test_ga_subsumption_by_experienced_accurate_parent():
    xcs, g = _ga_subsumption_setup(experience=20, error=0.0)
    # after the update exp = 21 > theta_sub = 20, e = 0 < 10; "0###" is more general than "01#0":
    # both children are absorbed: numerosity 1 + 2 = 3, no new macroclassifier
    assert xcs.pop.macro_size == 1
    assert xcs.pop.numerosity[g] == 3


def test_no_ga_subsumption_by_inexperienced_parent():
    xcs, g = _ga_subsumption_setup(experience=19, error=0.0)  # exp becomes 20, not > 20
    assert xcs.pop.macro_size == 2 and xcs.pop.numerosity[g] == 1
    kid = live_by_text(xcs)[("01#0", 0)]
    assert xcs.pop.numerosity[kid] == 2


def test_no_ga_subsumption_by_inaccurate_parent():
    xcs, g = _ga_subsumption_setup(experience=30, error=50.0)  # e becomes 40 >= 10
    assert xcs.pop.macro_size == 2 and xcs.pop.numerosity[g] == 1


def test_no_ga_subsumption_when_switched_off():
    xcs, g = _ga_subsumption_setup(experience=30, error=0.0, doActionSetSubsumption=False)
    assert xcs.pop.macro_size == 1  # sanity: switched on it subsumes
    y = make(n_bits=4, n_actions=1, theta_GA=0.0, chi=0.0, mu=0.0, doGASubsumption=False)
    add(y, "0###", prediction=10.0, fitness=0.5, experience=30)
    y._mutate = lambda child, state: child.__setitem__(slice(0, 2), list(text_to_condition("01#0")))
    y.act(bits("0110"))
    y.reward(10.0, True)
    assert y.pop.macro_size == 2


def test_ga_subsumption_after_crossover_without_patching():
    xcs = make(n_bits=4, n_actions=1, seed=31, theta_GA=0.0, chi=1.0, mu=0.0, doGASubsumption=True)
    g = add(xcs, "0###", prediction=10.0, fitness=0.5, experience=30)
    add(xcs, "0110", prediction=10.0, fitness=0.5)
    grew = 0
    for step in range(1, 9):
        before = int(xcs.pop.numerosity[g])
        xcs.act(bits("0110"))
        xcs.reward(10.0, True)
        # a child of "0###" x "0110" is "0###" (inserted as +1), "0110" (+1 to either) or in between
        # ("01##", "0#10", ...): absorbed by "0###". Never a new macroclassifier; 2 micro per GA.
        assert xcs.pop.macro_size == 2
        assert xcs.pop.micro_size == 2 + 2 * step
        grew += int(xcs.pop.numerosity[g]) - before
    assert grew >= 8  # "0###" took most of them


def _as_subsumption_setup(g_experience: int, g_error: float, n_bits: int = 4) -> tuple[XCS, dict]:
    xcs = make(n_bits=n_bits, n_actions=1, doActionSetSubsumption=True)
    pad = "#" * (n_bits - 4)
    c = {
        "G": add(xcs, "0###" + pad, error=g_error, numerosity=2, experience=g_experience),
        "S1": add(xcs, "01##" + pad, numerosity=3),
        "S2": add(xcs, "0110" + pad, numerosity=1, experience=30),  # experienced, accurate, but specific
        "O": add(xcs, "#1##" + pad, numerosity=1),  # as general as G, not more specific: stays
    }
    xcs.act(bits("0110" + "0" * (n_bits - 4)))
    xcs.reward(10.0, True)  # = every prediction: errors of accurate classifiers stay 0
    return xcs, c


@pytest.mark.parametrize("n_bits", [4, 70])
def test_action_set_subsumption_merges_into_most_general(n_bits):
    xcs, c = _as_subsumption_setup(30, 0.0, n_bits)  # 70: the same conditions padded with '#'
    pop = xcs.pop
    # G (exp 31 > 20, e = 0) is the most general able one; S1, S2 are more specific: merged
    assert pop.numerosity[c["G"]] == 2 + 3 + 1
    assert not pop.alive[c["S1"]] and not pop.alive[c["S2"]]
    assert pop.alive[c["O"]] and pop.numerosity[c["O"]] == 1
    assert pop.macro_size == 2 and pop.micro_size == 7
    pop.check()


def test_action_set_subsumption_70_bits_checks_the_second_word():
    xcs = make(n_bits=70, n_actions=1, doActionSetSubsumption=True)
    w = "#" * 62
    g = add(xcs, "0###" + w + "##0#", numerosity=1, experience=30)  # bits 0 and 68 specified
    s1 = add(xcs, "01##" + w + "0#0#", numerosity=2)  # adds bits 1 and 66: subsumed
    s2 = add(xcs, "0110" + w + "####", numerosity=4)  # more specific, but leaves bit 68 open: kept
    x = bits("0110" + "0" * 66)
    xcs.act(x)
    xcs.reward(10.0, True)
    pop = xcs.pop
    assert pop.numerosity[g] == 3 and not pop.alive[s1]
    assert pop.alive[s2] and pop.numerosity[s2] == 4
    pop.check()


def test_no_action_set_subsumption_by_inexperienced():
    xcs, c = _as_subsumption_setup(19, 0.0)  # G exp becomes 20, not > 20; S2 is able but subsumes nobody
    assert xcs.pop.macro_size == 4
    assert xcs.pop.numerosity[[c["G"], c["S1"], c["S2"], c["O"]]].tolist() == [2, 3, 1, 1]


def test_no_action_set_subsumption_by_inaccurate():
    xcs, c = _as_subsumption_setup(30, 100.0)  # G error becomes 100 + 0.2*(0-100) = 80 >= 10
    assert xcs.pop.error[c["G"]] == pytest.approx(80.0)
    assert xcs.pop.macro_size == 4


# ---------------------------------------------------------------------------
# 8. deletion
# ---------------------------------------------------------------------------


def random_run(xcs: XCS, steps: int, seed: int, *, multistep: bool = False, teach_every: int = 0,
               check_every_step: bool = True) -> list[int]:
    rng = np.random.default_rng(seed)
    actions = []
    n_bits = xcs.n_bits
    for t in range(steps):
        x = rng.integers(0, 2, n_bits).astype(np.uint8)
        if teach_every and t % teach_every == teach_every - 1:
            xcs.teach(x, int(rng.integers(xcs.n_actions)))
            actions.append(xcs.last.action)
        else:
            actions.append(xcs.act(x, explore=bool(rng.random() < 0.8)))
        if check_every_step:
            assert xcs.pop.micro_size <= xcs.config.N
            xcs.pop.check()
        terminal = (not multistep) or bool(rng.random() < 0.3)
        xcs.reward(float(rng.choice([0.0, 1000.0])), terminal)
        if check_every_step:
            assert xcs.pop.micro_size <= xcs.config.N
            xcs.pop.check()
    return actions


def test_population_never_exceeds_N():
    xcs = XCS(XCSConfig(N=20, theta_GA=2.0), n_actions=4, n_bits=6, seed=41)
    random_run(xcs, 300, seed=42)
    assert xcs.pop.micro_size == 20  # it filled up, so deletion really ran


def _deletion_frequency(trials: int, seed: int, first: dict, second: dict) -> float:
    """How often the first of two single-micro classifiers is deleted when N=1."""
    rng = np.random.default_rng(seed)
    deleted_first = 0
    for _ in range(trials):
        xcs = make(n_bits=2, n_actions=1, seed=rng, N=1)
        a = add(xcs, "0#", **first)
        add(xcs, "1#", **second)
        xcs._delete_until_full()
        assert xcs.pop.micro_size == 1
        deleted_first += not xcs.pop.alive[a]
    return deleted_first / trials


def test_deletion_vote_favours_large_action_set_size():
    # votes as*n: 3 vs 1 -> P(first deleted) = 3/4 (uniform would be 1/2)
    f = _deletion_frequency(3000, 43, dict(action_set_size=3.0), dict(action_set_size=1.0))
    assert f == pytest.approx(0.75, abs=0.03)


def test_deletion_vote_favours_low_fitness_of_experienced():
    # mean F = (0.01 + 1)/2 = 0.505; first: F/n = 0.01 < 0.1*0.505 and exp 30 > 20:
    # vote 1 * 0.505/0.01 = 50.5 vs 1 -> P = 50.5/51.5 = 0.9806
    f = _deletion_frequency(3000, 44, dict(fitness=0.01, experience=30), dict(fitness=1.0, experience=30))
    assert f == pytest.approx(0.9806, abs=0.015)


def test_deletion_vote_ignores_fitness_of_inexperienced():
    # exp 20 is not > theta_del = 20: both vote 1 -> 1/2
    f = _deletion_frequency(3000, 45, dict(fitness=0.01, experience=20), dict(fitness=1.0, experience=20))
    assert f == pytest.approx(0.5, abs=0.03)


def test_deletion_decrements_numerosity_before_removing():
    xcs = make(n_bits=2, n_actions=1, N=3)
    s = add(xcs, "0#", numerosity=5)
    xcs._delete_until_full()
    assert (xcs.pop.numerosity[s], xcs.pop.macro_size, xcs.pop.micro_size) == (3, 1, 3)
    y = make(n_bits=2, n_actions=1, N=2)
    gone = add(y, "0#", numerosity=1, action_set_size=1.0)
    kept = add(y, "1#", numerosity=2, action_set_size=0.0)  # vote 0: never chosen
    old_id = int(y.pop.id[gone])
    y._delete_until_full()
    assert not y.pop.alive[gone] and y.pop.id[gone] == -1 and y.pop.numerosity[gone] == 0
    assert y.pop.numerosity[kept] == 2 and y.pop.macro_size == 1
    assert y.pop.find(*text_to_condition("0#"), 0) == -1
    # the free slot is reused by the next insertion, with a new id
    s2 = add(y, "11")
    assert s2 == gone and y.pop.id[s2] != old_id
    y.pop.check()


# ---------------------------------------------------------------------------
# 9. numerosity bookkeeping
# ---------------------------------------------------------------------------


def test_insert_identical_raises_numerosity():
    xcs = make(n_bits=4, n_actions=2)
    care, value = text_to_condition("01#1")
    kw = dict(prediction=1.0, error=0.0, fitness=0.1, origin="inserted")
    s = xcs.insert(care, value, 1, **kw)
    # value bits outside care do not make it different
    assert xcs.insert(care, value | 0b0100, 1, **kw) == s
    assert (xcs.pop.numerosity[s], xcs.pop.macro_size, xcs.pop.micro_size) == (2, 1, 2)
    t = xcs.insert(care, value, 0, **kw)  # other action: another classifier
    assert t != s and xcs.pop.macro_size == 2
    with pytest.raises(ValueError, match="identical"):
        xcs.pop.add(care, value, 1, prediction=0.0, error=0.0, fitness=0.1, time_stamp=0)
    xcs.pop.check()


# regression: add() used to take a free slot before rejecting a duplicate (leaking it)
def test_rejected_duplicate_add_does_not_leak_a_slot():
    pop = Population(4, 8)
    pop.add(0b1, 0b1, 0, prediction=0.0, error=0.0, fitness=0.1, time_stamp=0)
    with pytest.raises(ValueError):
        pop.add(0b1, 0b1, 0, prediction=0.0, error=0.0, fitness=0.1, time_stamp=0)
    for k in range(1, 8):  # 7 more distinct classifiers fit the 8 slots
        pop.add(0b1111, k, 0, prediction=0.0, error=0.0, fitness=0.1, time_stamp=0)
    assert pop.capacity == 8


@pytest.mark.parametrize("n_bits", [4, 70])
def test_population_grows_beyond_its_capacity(n_bits):
    pop = Population(n_bits, 8)
    for k in range(20):
        # fully specific, input k % 16 (4 bits hold only 16 inputs), action k // 16: all distinct
        pop.add((1 << n_bits) - 1, k % 16, k // 16, prediction=float(k), error=0.0, fitness=0.1, time_stamp=0)
    assert pop.capacity == 32 and pop.macro_size == 20
    pop.check()
    state = int_to_words(5, pop.n_words)  # fully specific: only classifier k=5 matches input 5
    hits = pop.match(state)
    assert len(hits) == 1 and pop.prediction[hits[0]] == 5.0


@pytest.mark.parametrize("n_bits", [4, 70])
def test_check_detects_broken_bookkeeping(n_bits):
    def fresh():
        pop = Population(n_bits, 8)
        pop.add(0b11, 0b01, 0, prediction=0.0, error=0.0, fitness=0.1, time_stamp=0, numerosity=2)
        pop.check()
        return pop

    pop = fresh()
    pop.micro_size += 1
    with pytest.raises(AssertionError, match="micro size"):
        pop.check()
    pop = fresh()
    pop.numerosity[pop.slots()[0]] = 0
    pop.micro_size -= 2
    with pytest.raises(AssertionError, match="numerosity < 1"):
        pop.check()
    pop = fresh()
    pop.value[pop.slots()[0], 0] |= np.uint64(0b100)  # a value bit where care is '#'
    with pytest.raises(AssertionError, match="value bits outside care"):
        pop.check()
    pop = fresh()
    pop.add(1 << n_bits, 0, 0, prediction=0.0, error=0.0, fitness=0.1, time_stamp=0)  # bit n_bits: too far
    with pytest.raises(AssertionError, match="beyond the input length"):
        pop.check()


@pytest.mark.parametrize("variant", [
    dict(),
    dict(selection="tournament", crossover="uniform", ga_niche="match"),
    dict(doActionSetSubsumption=False, doGASubsumption=False, theta_mna=2),
])
def test_bookkeeping_invariants_after_long_random_run(variant):
    xcs = XCS(XCSConfig(N=40, theta_GA=3.0, theta_sub=5, theta_del=5, epsilon_0=50.0, **variant),
              n_actions=3, n_bits=5, seed=51)
    random_run(xcs, 400, seed=52, multistep=True, teach_every=7, check_every_step=False)
    pop = xcs.pop
    pop.check()
    assert pop.micro_size <= 40
    live = pop.slots()
    assert pop.micro_size == int(pop.numerosity.sum())
    assert len(set(pop.id[live].tolist())) == len(live)  # ids are unique
    assert (pop.id[~pop.alive] == -1).all()
    assert (pop.fitness[live] > 0).all()
    keys = {(words_to_int(pop.care[s]), words_to_int(pop.value[s]), int(pop.action[s])) for s in live}
    assert len(keys) == len(live)  # no two identical macroclassifiers


# ---------------------------------------------------------------------------
# 10. teaching
# ---------------------------------------------------------------------------


def test_teach_inserts_a_fully_specific_rule():
    xcs = XCS(XCSConfig(p_I=5.0, epsilon_I=1.0, F_I=0.02, **QUIET), n_actions=3, seed=61)
    slot = xcs.teach(bits("1011"), 2)
    pop = xcs.pop
    assert text(xcs, slot) == "1011" and pop.action[slot] == 2
    assert pop.origin[slot] == ORIGIN_CODE["taught"]
    assert (pop.prediction[slot], pop.error[slot], pop.fitness[slot]) == (5.0, 1.0, 0.02)
    assert pop.numerosity[slot] == 1 and pop.macro_size == 1  # no covering in teach
    assert xcs.last.action == 2 and xcs.last.chosen_by == "teacher"
    assert xcs.last.action_set.tolist() == [slot]
    assert xcs.time == 1
    xcs.reward(50.0, True)
    # credit assignment as after act(): exp 1, p = 50, e = |50 - 5| = 45
    assert (pop.experience[slot], pop.prediction[slot], pop.error[slot]) == (1, 50.0, 45.0)
    again = xcs.teach(bits("1011"), 2)
    assert again == slot and pop.numerosity[slot] == 2 and pop.macro_size == 1
    xcs.reward(50.0, True)
    assert pop.experience[slot] == 2


def test_teach_updates_the_whole_action_set():
    xcs = make(n_bits=4, n_actions=3)
    other = add(xcs, "1###", 2, prediction=0.0)
    wrong_action = add(xcs, "1###", 1, prediction=0.0)
    slot = xcs.teach(bits("1011"), 2, prediction=20.0)
    assert sorted(xcs.last.action_set.tolist()) == sorted([other, slot])
    xcs.reward(100.0, True)
    assert xcs.pop.prediction[other] == 100.0 and xcs.pop.prediction[slot] == 100.0
    assert xcs.pop.experience[wrong_action] == 0


def test_teach_with_a_general_condition():
    xcs = make(n_bits=4, n_actions=2)
    care, value = text_to_condition("1#1#")
    slot = xcs.teach(bits("1011"), 1, condition=(care, value))
    assert text(xcs, slot) == "1#1#"
    xcs.reward(0.0, True)
    with pytest.raises(InputError, match="does not match"):
        xcs.teach(bits("0011"), 1, condition=(care, value))
    with pytest.raises(InputError, match="beyond the 4 input bits"):
        xcs.teach(bits("1011"), 1, condition=(0b10000 | care, value))
    assert xcs.pop.macro_size == 1


def test_teach_pays_the_previous_action_set_in_multi_step():
    # [A]-1 is paid when teach() forms the next sets, as after act() (the value: next test)
    xcs = make(n_bits=2, n_actions=2)
    c = _two_state_world(xcs)
    xcs.act(bits("00"), explore=False, learn=True)
    xcs.reward(5.0, terminal=False)
    xcs.teach(bits("11"), 1)
    assert xcs.pop.experience[c["s1a0"]] == 1


# regression: teach() used to pay [A]-1 with the max PA of the last act(), not its own
def test_teach_multi_step_payoff_uses_the_taught_steps_prediction_array():
    xcs = make(n_bits=2, n_actions=2, gamma=0.71)
    s1 = add(xcs, "0#", 0, prediction=10.0, fitness=1.0)
    add(xcs, "0#", 1, prediction=0.0, fitness=1.0)
    add(xcs, "1#", 0, prediction=50.0, fitness=1.0)
    xcs.act(bits("00"), explore=False, learn=True)  # PA(00) = [10, 0] -> action 0
    xcs.reward(5.0, terminal=False)
    xcs.teach(bits("11"), 1)  # inserts "11" -> 1 with p_I = 10; PA(11) = [50, 10], max 50
    # like act(): [A]-1 is paid 5 + 0.71*50 = 40.5 (the bug pays 5 + 0.71*10 = 12.1)
    assert xcs.pop.prediction[s1] == pytest.approx(40.5)


# regression: teach() used to advance time before rejecting a non-matching condition
def test_rejected_teach_leaves_time_unchanged():
    xcs = make(n_bits=4, n_actions=2)
    with pytest.raises(InputError):
        xcs.teach(bits("0011"), 1, condition=text_to_condition("1###"))
    assert xcs.time == 0


# regression: [A] used to keep slots freed by subsumption in [A]-1 and refilled by the GA
def test_current_action_set_only_holds_its_own_classifiers_after_slot_reuse():
    xcs = make(n_bits=2, n_actions=1, theta_GA=0.0, chi=0.0, mu=1.0, gamma=0.5,
               doActionSetSubsumption=True, doGASubsumption=False)
    add(xcs, "##", prediction=0.0, error=0.0, fitness=0.5, experience=30)  # accurate, experienced
    add(xcs, "0#", prediction=0.0, error=0.0, fitness=0.5)  # in [A]-1 (input 00) and in [A] (input 01)
    xcs.act(bits("00"))
    xcs.reward(0.0, terminal=False)
    xcs.act(bits("01"))
    # learning [A]-1 merged "0#" into "##", then the GA (mu=1, input 00) added child "00" into the freed slot.
    conds = [text(xcs, s) for s in xcs.last.action_set]
    assert all(matches(c, "01") for c in conds), conds


def test_previous_match_set_niche_only_holds_its_own_classifiers_after_slot_reuse():
    xcs = make(n_bits=2, n_actions=3, N=5, theta_GA=0.0, chi=0.0, mu=0.0, ga_niche="match")
    x = add(xcs, "0#", 0, prediction=100.0, action_set_size=0.0)  # [A]-1; vote 0: never deleted
    add(xcs, "0#", 1, prediction=0.0, action_set_size=1e9)  # in [M]-1 only: deleted first
    add(xcs, "00", 2, prediction=0.0, action_set_size=0.0)  # in [M]-1, never deleted
    add(xcs, "10", 2, prediction=0.0, action_set_size=1e6)  # matches neither input: deleted second
    niches = []

    def record(niche):
        niches.append([text(xcs, s) for s in niche])
        return x, x

    xcs._select_parents = record
    assert xcs.act(bits("00"), explore=False, learn=True) == 0
    xcs.reward(0.0, terminal=False)
    # input 11 matches nothing: covering adds 3 rules for it; the 2nd and 3rd insertions exceed N=5
    # and delete "0#"->1, then "10"->2; the 2nd covering rule goes into the slot of "0#"->1
    xcs.act(bits("11"), explore=False, learn=True)
    assert len(niches) == 1
    assert all(matches(c, "00") for c in niches[0]), niches[0]


# ---------------------------------------------------------------------------
# 11. determinism
# ---------------------------------------------------------------------------


def _population_state(xcs: XCS) -> dict:
    pop = xcs.pop
    return {name: getattr(pop, name).copy() for name in COLUMNS} | {"keys": list(pop.keys), "time": xcs.time}


def _same(a: dict, b: dict) -> bool:
    return all(np.array_equal(a[k], b[k]) if isinstance(a[k], np.ndarray) else a[k] == b[k] for k in a)


def _run_for_determinism(seed) -> tuple[XCS, list[int]]:
    xcs = XCS(XCSConfig(N=60, theta_GA=3.0), n_actions=3, n_bits=6, seed=seed)
    actions = random_run(xcs, 250, seed=71, multistep=True, teach_every=9, check_every_step=False)
    return xcs, actions


def test_same_seed_same_population():
    a, acts_a = _run_for_determinism(5)
    b, acts_b = _run_for_determinism(5)
    assert acts_a == acts_b
    assert _same(_population_state(a), _population_state(b))
    c, _ = _run_for_determinism(np.random.default_rng(5))  # a Generator seeded alike is the same
    assert _same(_population_state(a), _population_state(c))


def test_different_seed_different_population():
    a, acts_a = _run_for_determinism(5)
    d, acts_d = _run_for_determinism(6)
    assert acts_a != acts_d
    assert not _same(_population_state(a), _population_state(d))


# ---------------------------------------------------------------------------
# 12. bad input
# ---------------------------------------------------------------------------


def test_wrong_bit_length():
    xcs = make(n_bits=4, n_actions=2)
    with pytest.raises(InputError, match="expected 4 bits, got 3"):
        xcs.act([0, 1, 0])
    xcs.act([0, 1, 0, 1])  # the rejected call left nothing pending
    xcs.reward(0.0, True)
    y = XCS(XCSConfig(), n_actions=2)
    y.act([0, 1, 1])  # the first input fixes the length
    y.reward(0.0, True)
    with pytest.raises(InputError, match="expected 3 bits, got 4"):
        y.act([0, 1, 1, 0])


@pytest.mark.parametrize("bad", [[0, 2, 1, 0], [0.5, 0, 1, 1], [-1, 0, 0, 0], ["a", "b", "c", "d"],
                                 [np.nan, 0, 0, 1]])
def test_bits_must_be_0_or_1(bad):
    xcs = make(n_bits=4, n_actions=2)
    with pytest.raises(InputError, match="bits must be 0 or 1"):
        xcs.act(bad)


def test_bool_and_float_bits_are_accepted():
    xcs = make(n_bits=4, n_actions=2)
    a = add(xcs, "01#1")
    assert xcs.match_set(np.array([False, True, True, True])).tolist() == [a]
    assert xcs.match_set([0.0, 1.0, 0.0, 1.0]).tolist() == [a]


def test_two_dimensional_input():
    xcs = XCS(XCSConfig(), n_actions=2)
    with pytest.raises(InputError, match="1-D"):
        xcs.act(np.zeros((2, 2), dtype=np.uint8))


# regression: the input cache used to ignore the shape, so this 2-D array was accepted
def test_two_dimensional_input_after_the_same_bytes_in_1d():
    xcs = XCS(XCSConfig(), n_actions=2, seed=0)
    xcs.act(np.array([0, 1, 0, 1]))
    xcs.reward(0.0, True)
    with pytest.raises(InputError, match="1-D"):
        xcs.act(np.array([[0, 1], [0, 1]]))


# regression: a rejected first input used to fix the input length
def test_rejected_first_input_does_not_fix_the_length():
    xcs = XCS(XCSConfig(), n_actions=2)
    with pytest.raises(InputError):
        xcs.act([0, 2, 1])
    assert xcs.n_bits is None
    xcs.act([0, 1, 1, 0])
    assert xcs.n_bits == 4


@pytest.mark.parametrize("action", [3, -1, 1.0, "1", None])
def test_teach_action_out_of_range(action):
    xcs = make(n_bits=4, n_actions=3)
    with pytest.raises(InputError, match="out of range"):
        xcs.teach([0, 1, 0, 1], action)
    assert xcs.time == 0


def test_reward_without_act():
    xcs = make(n_bits=4, n_actions=2)
    with pytest.raises(UsageError, match="reward\\(\\) must follow act\\(\\)"):
        xcs.reward(1.0, True)
    xcs.act([0, 1, 0, 1])
    xcs.reward(1.0, True)
    with pytest.raises(UsageError, match="no action to pay"):
        xcs.reward(1.0, True)  # paid already


def test_act_twice_without_reward():
    xcs = make(n_bits=4, n_actions=2)
    xcs.act([0, 1, 0, 1])
    with pytest.raises(UsageError, match="twice without reward"):
        xcs.act([0, 1, 0, 1])
    with pytest.raises(UsageError, match="twice without reward"):
        xcs.teach([0, 1, 0, 1], 0)
    xcs.end_problem()  # forgets the pending step
    xcs.act([0, 1, 0, 1])


@pytest.mark.parametrize("r", [np.nan, np.inf, -np.inf])
def test_non_finite_reward(r):
    xcs = make(n_bits=4, n_actions=2)
    xcs.act([0, 1, 0, 1])
    with pytest.raises(InputError, match="not a finite number"):
        xcs.reward(r, True)


def test_non_finite_reward_after_an_exploit_step():
    xcs = make(n_bits=4, n_actions=2)
    add(xcs, "####", 0)
    add(xcs, "####", 1)
    xcs.act([0, 1, 0, 1], explore=False)
    with pytest.raises(InputError, match="not a finite number"):
        xcs.reward(np.nan, True)


def test_rejected_reward_leaves_the_step_pending():
    xcs = make(n_bits=4, n_actions=2)
    xcs.act([0, 1, 0, 1])
    with pytest.raises(InputError):
        xcs.reward(np.nan, True)
    xcs.reward(10.0, True)  # the corrected reward pays the step
    assert (xcs.pop.experience[xcs.last.action_set] == 1).all()


def test_bad_n_actions_and_n_bits():
    with pytest.raises(InputError, match="n_actions=0"):
        XCS(XCSConfig(), n_actions=0)
    with pytest.raises(InputError, match="n_actions=2.5"):
        XCS(XCSConfig(), n_actions=2.5)
    with pytest.raises(InputError, match="n_bits=0"):
        XCS(XCSConfig(), n_actions=2, n_bits=0)


BAD_CONFIG = [
    ("N", 0), ("N", 2.5), ("beta", 0.0), ("beta", 1.5), ("alpha", 0.0), ("epsilon_0", 0.0), ("nu", -1.0),
    ("gamma", 1.0), ("gamma", -0.1), ("theta_GA", -1.0), ("chi", 1.1), ("mu", -0.1), ("theta_del", -1),
    ("delta", 2.0), ("theta_sub", -1), ("P_hash", 1.2), ("epsilon_I", -1.0), ("F_I", 0.0),
    ("p_explr", 1.5), ("theta_mna", 0), ("theta_mna", 1.5), ("selection", "best"), ("tau", 0.0),
    ("crossover", "one_point"), ("ga_niche", "population"), ("fitness_reduction", 2.0),
    ("error_reduction", -0.5), ("beta", np.nan), ("epsilon_0", np.nan),
]


@pytest.mark.parametrize("name,value", BAD_CONFIG)
def test_invalid_config_values(name, value):
    with pytest.raises(ConfigError, match=f"XCSConfig.{name}="):
        XCSConfig(**{name: value})
    with pytest.raises(ConfigError, match=f"XCSConfig.{name}="):
        XCSConfig().replace(**{name: value})


def test_config_replace_unknown_name():
    with pytest.raises(ConfigError, match="unknown XCS parameter 'bta'.*'beta'"):
        XCSConfig().replace(bta=0.3)
    with pytest.raises(ConfigError, match="unknown XCS parameter 'bogus'"):
        XCSConfig.from_dict({"bogus": 1})
    assert XCSConfig().replace(beta=0.1).beta == 0.1
    assert XCSConfig.from_dict(XCSConfig(N=99).to_dict()) == XCSConfig(N=99)


# regression: non-numbers used to raise TypeError from a bare comparison
def test_non_numeric_config_value_is_a_config_error():
    with pytest.raises(ConfigError, match="XCSConfig.gamma="):
        XCSConfig(gamma="abc")


@pytest.mark.parametrize("name,value", [("p_I", np.nan), ("p_I", np.inf), ("F_I", np.inf), ("epsilon_I", np.inf)])
def test_non_finite_initial_parameters_are_rejected(name, value):
    with pytest.raises(ConfigError, match=f"XCSConfig.{name}="):
        XCSConfig(**{name: value})


class _GuardedCovering(RandomCovering):
    """Random covering that gives up (RuntimeError) instead of looping for ever."""

    def __init__(self, limit: int = 500) -> None:
        self.calls, self.limit = 0, limit

    def cover(self, xcs, state, missing):
        self.calls += 1
        if self.calls > self.limit:
            raise RuntimeError("covering loops for ever")
        return super().cover(xcs, state, missing)


# regression: N < theta_mna used to be accepted, then covering looped for ever
def test_N_smaller_than_theta_mna_is_rejected():
    # the guarded coverer turns the old endless loop into a RuntimeError (a failure, not a hang)
    with pytest.raises(ConfigError, match="XCSConfig.N=1"):
        xcs = XCS(XCSConfig(N=1), n_actions=2, seed=0, coverer=_GuardedCovering())
        xcs.act([0, 1])
    XCS(XCSConfig(N=1, theta_mna=1), n_actions=2)  # N >= theta_mna is fine


# ---------------------------------------------------------------------------
# the example from the documentation
# ---------------------------------------------------------------------------


def test_readme_example(capsys):
    xcs = XCS(XCSConfig(N=800), n_actions=8, seed=0)
    x = [0, 1, 1, 0, 1, 0]
    a = xcs.act(x, explore=True)
    assert 0 <= a < 8
    xcs.reward(1000.0, True)
    # covering made one rule per action (8 classifiers), then teach adds "011010" -> 3
    assert xcs.pop.macro_size == 8
    slot = xcs.teach(x, 3)
    assert xcs.last.action == 3
    print(xcs.population)
    out = capsys.readouterr().out
    assert "population: " in out and "(N=800)" in out
    line = [ln for ln in out.splitlines() if "taught" in ln]
    assert len(line) == 1 and "011010" in line[0]
    assert xcs.pop.numerosity[slot] == 1  # seed 0 covered no "011010" -> 3 rule
    assert xcs.population.macro_size == xcs.pop.macro_size == 9
    rows = xcs.population.rows()
    assert {r["origin"] for r in rows} <= {"covering", "taught"}
    assert sum(r["numerosity"] for r in rows) == xcs.pop.micro_size
