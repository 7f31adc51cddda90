"""Compaction: a learned population turned into a small rule set that acts the same.

Both methods judge a rule set on a set of input states (every state of Woods2; sensor
states sampled on the robot) by its *greedy answer* at each state: the set of actions of
the highest fitness-weighted prediction among the rules that match it (every tied one;
"no rule" where none matches), as ``XCS.act`` chooses greedily. A state *agrees* when the
compacted set's answer is the full population's; the agreement is the share of the
states that agree (weighted by how often each was met, where states repeat).

- ``cra``: Wilson's compact ruleset algorithm (2002, "Compact rulesets from XCSI"),
  with agreement with the full population in place of correct classification:
  1. order the rules by numerosity, then experience, then fitness (descending);
  2. find the smallest n whose first n rules M(n) reach the population's own agreement
     (1 by construction, up to ties of exactly equal predictions);
  3. drop from M(n) every rule whose addition to M(k-1) did not raise the agreement;
  4. from the rules left, build the final set greedily: add the rule that makes the most
     states agree (ties: the order of step 1) until the set agrees as M(n) does; where no
     rule of step 3 adds any, add the rules of M(n) that do, in order (interactions
     between rules can make step 3 drop one that is needed); last, drop every rule (the
     last added first) whose removal loses no agreement.
- ``filter``: a quick filter: drop inexperienced and inaccurate rules (experience at
  least ``min_experience``, error below ``max_error``: by default the learner's own test
  of a subsumer, more than theta_sub and below epsilon_0), then keep, at every state,
  the strongest remaining rule (numerosity x fitness, then prediction) of each action
  the remaining rules answer there: the best rule of each niche met.

Everything is deterministic. Ties in a prediction array are found with a relative
tolerance of 1e-9 (sums in another order differ in the last bits); the agreement
reported to a user is measured again with the learner itself
(``ics_lab.mining.agreement.greedy_actions``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ics_lab.errors import InputError
from ics_lab.mining.agreement import distinct_states, greedy_actions
from ics_lab.mining.rules import NamedRule, RuleTable
from ics_lab.xcs import XCS

METHODS = ("cra", "filter")
_TIE = 1e-9


@dataclass(frozen=True)
class Compacted:
    """A compaction's outcome: the compacted table and how it was reached."""

    method: str
    table: RuleTable
    agreement: float  # by the compaction's own evaluation (module docstring)
    steps: dict[str, int]  # rules after each step (cra: ordered, M(n), step 3, final; filter: reliable, final)


class _States:
    """The rules' contributions to the states' prediction arrays, as matrices."""

    def __init__(self, rules: Sequence[NamedRule], n_actions: int, states: Sequence[np.ndarray],
                 weights: Sequence[float] | None = None) -> None:
        if not len(states):
            raise InputError("compaction needs at least one state to judge rule sets on")
        rows, counts = distinct_states(states)
        self.states = np.stack(rows)  # (S, L)
        self.weights = np.asarray(counts, dtype=float) if weights is None else np.asarray(weights, dtype=float)
        self.n_actions = n_actions
        n_bits = self.states.shape[1]
        if rules and len(rules[0].condition) != n_bits:
            raise InputError(f"rules of {len(rules[0].condition)} bits judged on states of {n_bits} bits")
        codes = np.array([[2 if ch == "#" else int(ch) for ch in r.condition] for r in rules],
                         dtype=np.uint8).reshape(len(rules), n_bits)
        self.match = np.zeros((len(rules), len(self.states)), dtype=bool)
        for start in range(0, len(rules), 256):
            block = codes[start:start + 256, None, :]
            self.match[start:start + 256] = ((block == 2) | (block == self.states[None, :, :])).all(axis=2)
        self.action = np.array([r.action for r in rules], dtype=np.int64)
        self.fitness = np.array([r.fitness for r in rules], dtype=float)
        self.weighted = np.array([r.prediction * r.fitness for r in rules], dtype=float)
        self.matched = [np.flatnonzero(row) for row in self.match]

    def sums(self, chosen: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(fitness sums, fitness-weighted prediction sums) per state and action of the chosen rules."""
        fsa = np.zeros((len(self.states), self.n_actions))
        pw = np.zeros_like(fsa)
        for r in np.flatnonzero(chosen):
            idx = self.matched[r]
            fsa[idx, self.action[r]] += self.fitness[r]
            pw[idx, self.action[r]] += self.weighted[r]
        return fsa, pw

    @staticmethod
    def answers(fsa: np.ndarray, pw: np.ndarray, advocated: np.ndarray | None = None) -> np.ndarray:
        """Each state's greedy answer as a bitmask of actions (0: no rule); ``advocated``: where
        some rule advocates the action (default: where its fitness sum is positive)."""
        advocated = fsa > 0 if advocated is None else advocated
        pa = np.where(advocated, pw / np.where(advocated, fsa, 1.0), -np.inf)
        best = pa.max(axis=1, keepdims=True)
        tied = advocated & (pa >= best - _TIE * np.abs(best))
        return (tied.astype(np.int64) << np.arange(fsa.shape[1], dtype=np.int64)).sum(axis=1)


def _answers_of(learner: XCS, states: np.ndarray) -> np.ndarray:
    out = np.zeros(len(states), dtype=np.int64)
    for k, bits in enumerate(states):
        actions = greedy_actions(learner, bits)
        out[k] = 0 if actions is None else sum(1 << a for a in actions)
    return out


def _cra_order(rules: Sequence[NamedRule]) -> list[int]:
    return sorted(range(len(rules)), key=lambda i: (-rules[i].numerosity, -rules[i].experience, -rules[i].fitness,
                                                    rules[i].condition, rules[i].action))


class _Incremental:
    """A growing rule set's sums and agreement, one rule at a time."""

    def __init__(self, ev: _States, reference: np.ndarray) -> None:
        self.ev, self.reference = ev, reference
        self.fsa = np.zeros((len(ev.states), ev.n_actions))
        self.pw = np.zeros_like(self.fsa)
        self.count = np.zeros(self.fsa.shape, dtype=np.int64)  # rules advocating each action
        self.agree = reference == 0  # the empty set answers "no rule"
        self.score = float(ev.weights[self.agree].sum())

    def _changed(self, r: int, sign: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The states rule r matches, and their sums and counts with it added (sign 1) or removed (-1)."""
        ev = self.ev
        idx = ev.matched[r]
        fsa, pw, count = self.fsa[idx].copy(), self.pw[idx].copy(), self.count[idx].copy()
        a = ev.action[r]
        fsa[:, a] += sign * ev.fitness[r]
        pw[:, a] += sign * ev.weighted[r]
        count[:, a] += sign
        return idx, fsa, pw, count, _States.answers(fsa, pw, count > 0) == self.reference[idx]

    def gain(self, r: int, sign: int = 1) -> float:
        """How much the agreement rises with rule r added (``sign=-1``: removed)."""
        idx, _, _, _, now = self._changed(r, sign)
        if not len(idx):
            return 0.0
        return float((self.ev.weights[idx] * (now.astype(float) - self.agree[idx])).sum())

    def add(self, r: int, sign: int = 1) -> None:
        """Add rule r (``sign=-1``: remove it)."""
        idx, fsa, pw, count, now = self._changed(r, sign)
        self.fsa[idx], self.pw[idx], self.count[idx] = fsa, pw, count
        self.score += float((self.ev.weights[idx] * (now.astype(float) - self.agree[idx])).sum())
        self.agree[idx] = now


def _score(ev: _States, reference: np.ndarray, chosen: np.ndarray) -> float:
    return float(ev.weights[_States.answers(*ev.sums(chosen)) == reference].sum())


def cra(table: RuleTable, states: Sequence[np.ndarray], reference: np.ndarray | None = None) -> Compacted:
    """Wilson's compact ruleset algorithm (module docstring) on the table's rules."""
    rules = table.rules
    ev = _States(rules, len(table.actions), states)
    total = float(ev.weights.sum())
    if reference is None:
        reference = _answers_of(table.learner(), ev.states)
    order = _cra_order(rules)
    grow = _Incremental(ev, reference)
    curve = []
    for r in order:  # step 2: M(n) for every n
        grow.add(r)
        curve.append(grow.score)
    target = max(curve) if curve else grow.score
    n_star = next((n + 1 for n, s in enumerate(curve) if s >= target), 0)
    previous = float(ev.weights[reference == 0].sum())
    kept = []  # step 3: rules whose addition raised the agreement
    for n in range(n_star):
        if curve[n] > previous:
            kept.append(order[n])
        previous = curve[n]
    final = _greedy(ev, reference, kept, order[:n_star], target)
    out = [rules[i] for i in sorted(final, key=order.index)]
    agreement = _score(ev, reference, _mask(len(rules), final)) / total
    return Compacted("cra", table.with_rules(out), agreement,
                     {"rules": len(rules), "first_n": n_star, "step_3": len(kept), "final": len(final)})


def _mask(n: int, chosen: Sequence[int]) -> np.ndarray:
    mask = np.zeros(n, dtype=bool)
    mask[list(chosen)] = True
    return mask


def _greedy(ev: _States, reference: np.ndarray, candidates: Sequence[int], rest: Sequence[int],
            target: float) -> list[int]:
    """Step 4: from ``candidates``, the rule that makes the most states agree, one at a time, to
    the target; short of it, each rule of ``candidates`` left and then of ``rest`` (in order)
    that raises the agreement, and last every rule left, in order, until the target; then the
    set is pruned (the last added first) of rules it does not need."""
    grow = _Incremental(ev, reference)
    left = list(candidates)
    added: list[int] = []
    while left and grow.score < target:
        gains = [grow.gain(r) for r in left]
        best = int(np.argmax(gains))  # the first of the best: the order of step 1
        if gains[best] <= 0:
            break
        pick = left.pop(best)
        grow.add(pick)
        added.append(pick)
    given = set(candidates)
    others = left + [r for r in rest if r not in given]
    for r in others:
        if grow.score >= target:
            break
        if grow.gain(r) > 0:
            grow.add(r)
            added.append(r)
    for r in others:  # the whole of M(n) reaches the target: adding what is left, in order, does
        if grow.score >= target:
            break
        if r not in added:
            grow.add(r)
            added.append(r)
    reached = grow.score
    for r in reversed(list(added)):
        if grow.score + grow.gain(r, -1) >= reached:
            grow.add(r, -1)
            added.remove(r)
    return added


def quick_filter(table: RuleTable, states: Sequence[np.ndarray], min_experience: int, max_error: float,
                 reference: np.ndarray | None = None) -> Compacted:
    """The quick filter (module docstring)."""
    rules = table.rules
    reliable = [i for i, r in enumerate(rules) if r.experience >= min_experience and r.error < max_error]
    ev = _States(rules, len(table.actions), states)
    if reference is None:
        reference = _answers_of(table.learner(), ev.states)
    chosen = _mask(len(rules), reliable)
    fsa, pw = ev.sums(chosen)
    answers = _States.answers(fsa, pw)
    strength = np.array([r.numerosity * r.fitness for r in rules])
    prediction = np.array([r.prediction for r in rules])
    keep: set[int] = set()
    for s in range(len(ev.states)):
        here = [i for i in reliable if ev.match[i, s]]
        for a in range(ev.n_actions):
            if not (answers[s] >> a) & 1:
                continue
            niche = [i for i in here if ev.action[i] == a]
            keep.add(max(niche, key=lambda i: (strength[i], prediction[i], -i)))
    final = sorted(keep)
    agreement = _score(ev, reference, _mask(len(rules), final)) / float(ev.weights.sum())
    return Compacted("filter", table.with_rules([rules[i] for i in final]), agreement,
                     {"rules": len(rules), "reliable": len(reliable), "final": len(final)})


def agreement(full: XCS, compacted: XCS, states: Sequence[np.ndarray]) -> float:
    """The share of the states (each as often as it is given) where the compacted learner's
    greedy answer is the full one's, measured with the learners themselves."""
    if not len(states):
        raise InputError("agreement needs at least one state")
    same = [greedy_actions(full, s) == greedy_actions(compacted, s) for s in states]
    return float(np.mean(same))
