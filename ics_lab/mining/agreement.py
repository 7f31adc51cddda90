"""Agreement between learned populations: the seed's test of success for wall following,
"if each acquired robot program is the same, it is a solution".

One rule, the learner's own: a greedy (exploit) step of XCS takes an action of the
highest prediction in the prediction array and breaks ties uniformly at random
(``XCS.act``; ``ics-lab evaluate`` judges that policy). So at a sampled state a learner
has a set A of best actions (one, or several tied), each taken with probability 1/|A|,
and the agreement of two learners there is the probability that they take the same
action, |A ∩ B| / (|A| |B|); against a given action t (a teacher's), it is [t in A] / |A|.
The agreement is the mean over the sampled states.

Where no rule matches, the learner's coverer may suggest an action (similarity covering:
the most similar rule's): that action is its set. Where it has neither, the learner has
no rule for the state (XCS then acts at random): "no rule" agrees only with another
learner's "no rule" (1 if both have none, else 0), not with the 1/n chance of two random
actions meeting, since the measure compares programs, and two programs without a rule
for a state are alike there. The diagonal is a learner against itself by the same rule:
two greedy runs of one learner each break its ties on their own, so it is below 1 where
the learner has ties (the mean of 1/|A|), as it is for two copies of one population: a
policy that breaks ties at random does not repeat itself exactly.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ics_lab.errors import InputError
from ics_lab.xcs import XCS


def greedy_actions(xcs: XCS, bits: np.ndarray) -> frozenset[int] | None:
    """The actions the learner's greedy step chooses among (uniformly), without learning: the
    best of the prediction array, every tied one; where no rule matches, the coverer's
    suggestion; None where it has neither (no rule)."""
    greedy = xcs.greedy_actions(bits)  # ties as XCS.act compares them (XCSConfig.tie_tolerance, taught_margin)
    if not greedy:
        state, _ = xcs.encode(bits)
        suggested = xcs.coverer.suggest(xcs, state)
        return None if suggested is None else frozenset((int(suggested),))
    return frozenset(greedy)


def greedy_action(xcs: XCS, bits: np.ndarray, rng: np.random.Generator | None = None) -> int:
    """One greedy action as the learner takes it (-1: no rule and no suggestion): ties broken
    uniformly at random with ``rng`` (default: a generator seeded 0, so that the call is
    repeatable and leaves the learner's own random stream alone)."""
    actions = greedy_actions(xcs, bits)
    if actions is None:
        return -1
    ordered = sorted(actions)
    if len(ordered) == 1:
        return ordered[0]
    rng = np.random.default_rng(0) if rng is None else rng
    return ordered[int(rng.integers(len(ordered)))]


def choice_probabilities(xcs: XCS, states: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Per sampled state, the probability of each action under the learner's greedy rule
    ((n_states, n_actions), rows summing to 1, or 0 where it has no rule), and where it has
    no rule ((n_states,) booleans)."""
    probabilities = np.zeros((len(states), xcs.n_actions))
    no_rule = np.zeros(len(states), dtype=bool)
    for k, bits in enumerate(states):
        actions = greedy_actions(xcs, bits)
        if actions is None:
            no_rule[k] = True
        else:
            probabilities[k, sorted(actions)] = 1.0 / len(actions)
    return probabilities, no_rule


def agreement_matrix(learners: Sequence[XCS], states: Sequence[np.ndarray]) -> np.ndarray:
    """Pairwise agreement of several learners on the sampled states (see the module
    docstring): the mean over the states of the probability that two learners take the same
    greedy action, ties broken at random as the learner does (on the diagonal: a learner
    against itself, below 1 where it has ties)."""
    if not len(states):
        raise InputError("agreement needs at least one sampled state")
    choices = [choice_probabilities(x, states) for x in learners]
    n = len(learners)
    matrix = np.ones((n, n))
    for i in range(n):
        for j in range(i, n):
            (p, p_none), (q, q_none) = choices[i], choices[j]
            if p.shape[1] != q.shape[1]:
                raise InputError(f"learners {i} and {j} have {p.shape[1]} and {q.shape[1]} actions: "
                                 "compare populations of one task")
            per_state = (p * q).sum(axis=1) + (p_none & q_none)
            matrix[i, j] = matrix[j, i] = per_state.mean()
    return matrix


def agreement_with_actions(xcs: XCS, states: Sequence[np.ndarray], actions: Sequence[int]) -> float:
    """The agreement of a learner with given actions on the states (a teacher's advice, one
    per state): the mean of [t in A] / |A|, the probability that the learner's greedy step
    takes t (0 where it has no rule)."""
    if not len(states) or len(states) != len(actions):
        raise InputError(f"give one action per sampled state ({len(states)} states, {len(actions)} actions)")
    probabilities, _ = choice_probabilities(xcs, states)
    return float(probabilities[np.arange(len(states)), np.asarray(actions, dtype=np.int64)].mean())


def distinct_states(states: Sequence[np.ndarray]) -> tuple[list[np.ndarray], list[int]]:
    """The distinct states in order of first appearance, and how often each occurs."""
    index: dict[bytes, int] = {}
    kept: list[np.ndarray] = []
    counts: list[int] = []
    for s in states:
        arr = np.asarray(s, dtype=np.uint8)
        key = arr.tobytes()
        if key in index:
            counts[index[key]] += 1
        else:
            index[key] = len(kept)
            kept.append(arr)
            counts.append(1)
    return kept, counts
