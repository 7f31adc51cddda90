"""What differs between learned populations: the seed's soccer section, the ICS "extracts the
difference of acquired rules because of cooperative and competitive behaviours".

Two kinds of difference, each written with the task's bit and action names:

Rules held by some learners and not by others. Only *reliable* rules count, by the learner's
own test of a classifier it would trust to subsume others (Butz & Wilson): experience above
``theta_sub`` and prediction error below ``epsilon_0``, each learner by its own configuration
(``Reliability`` changes either threshold). Rules are macroclassifiers compared by
(condition, action): a rule that one learner holds reliably differs when another does not;
what the other has instead is said per learner: the same rule not yet reliable
(``unreliable``), a reliable rule of the same action whose condition is more general and
covers it (``general``), or nothing (``absent``). Differences are ranked by weight, the
largest numerosity x fitness among the learners that hold the rule (the share of the
population's fitness it carries), then by condition and action.

The same situation answered differently. On a set of input states (sampled from the task,
or, when none are given, one state per reliable rule's condition, unspecified bits 0), each
learner's greedy actions as ``ics_lab.mining.agreement.greedy_actions`` gives them (every
tied best action; the coverer's suggestion where nothing matches; ``None``: no rule). A
state differs when the learners' sets are not all equal. Such states are grouped by the
answers (one group per tuple of action sets); a group's condition is the bits its states
all share, and its predictions are each learner's mean prediction for its chosen action
over the group's states. Groups are ranked by how often their states were met, then by
their number of states, then by condition.

Summaries are short (``--full``: every bit). A group is written by the few shared bits that
tell it apart from the other states compared: every shared bit that is 1, then shared 0-bits
chosen greedily (the one that rules out the most other states that still fit, ties to the
lower bit) until no state outside the group fits, or none of the group's shared bits rules
out more; then the other shared bits of a term below are added where that writes it shorter.
A rule is written with its 1-bits first and its other 0-bits counted. Both group bits
where their names show the encoding (``short_condition_text``): the thermometer code of an
IR sensor, ``ir_right<0.06=1 ir_right<0.09=1`` -> ``ir_right<0.06``, ``ir_right<0.06=0`` ->
``ir_right>=0.06``; and a soccer camera object, ``ball.seen=1 ball.centre=1 ball.left=0`` ->
``ball seen centre``, ``own_goal.seen=0 ...=0`` -> ``own_goal unseen``. Those terms drop only
bits the encoding implies (a range below 0.06 m is below 0.09 m; an object in the centre
third is in no other third, an unseen one has every bit 0), so they are exact on any state
the encoder gives.

Everything is deterministic: no randomness is drawn.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ics_lab.analysis.stats import benjamini_hochberg, exact_apart, holm
from ics_lab.errors import InputError
from ics_lab.mining.agreement import distinct_states, greedy_actions
from ics_lab.xcs import XCS
from ics_lab.xcs.population import condition_to_text

HELD, UNRELIABLE, GENERAL, ABSENT = "held", "unreliable", "general", "absent"


@dataclass(frozen=True)
class Reliability:
    """Which rules count. ``min_experience``: a rule needs at least this experience (None:
    more than the learner's ``theta_sub``); ``max_error``: its error must be below this
    (None: the learner's ``epsilon_0``)."""

    min_experience: int | None = None
    max_error: float | None = None

    def __post_init__(self) -> None:
        if self.min_experience is not None and self.min_experience < 0:
            raise InputError(f"min_experience={self.min_experience}: use an integer >= 0")
        if self.max_error is not None and not self.max_error > 0:
            raise InputError(f"max_error={self.max_error}: use a number > 0 (a rule's error is below it)")

    def thresholds(self, xcs: XCS) -> tuple[int, float]:
        """(least experience, error bound) for this learner."""
        experience = xcs.config.theta_sub + 1 if self.min_experience is None else self.min_experience
        error = xcs.config.epsilon_0 if self.max_error is None else self.max_error
        return experience, error


@dataclass(frozen=True)
class Rule:
    """One macroclassifier of a learner: condition as care/value bitmasks, and its parameters."""

    care: int
    value: int
    action: int
    prediction: float
    error: float
    fitness: float
    numerosity: int
    experience: int
    reliable: bool

    @property
    def weight(self) -> float:
        return self.numerosity * self.fitness


@dataclass(frozen=True)
class RuleDifference:
    """A rule (condition, action) that some learners hold reliably and others do not.
    ``status[i]``: HELD, UNRELIABLE, GENERAL or ABSENT for learner i; ``rules[i]``: learner
    i's own copy of the rule (None if it has none)."""

    care: int
    value: int
    action: int
    status: tuple[str, ...]
    rules: tuple[Rule | None, ...]

    @property
    def weight(self) -> float:
        return max(r.weight for r, s in zip(self.rules, self.status) if s == HELD)


@dataclass(frozen=True)
class StateDifference:
    """States the learners answer differently, grouped by the answers. ``care``/``value``:
    the bits all the group's states share; ``short_care``/``short_value``: the few of them that
    tell the group apart from the other states compared (module docstring); ``actions[i]``:
    learner i's greedy actions (None: no rule); ``predictions[i]``: its mean prediction for
    them (NaN where no rule matches)."""

    care: int
    value: int
    actions: tuple[frozenset[int] | None, ...]
    predictions: tuple[float, ...]
    states: int  # distinct states in the group
    visits: int  # how often they were met
    short_care: int = 0
    short_value: int = 0


@dataclass(frozen=True)
class Differences:
    """What ``differences`` found, with the names to write it in."""

    labels: tuple[str, ...]
    bit_names: tuple[str, ...]
    action_names: tuple[str, ...]
    reliable: tuple[int, ...]  # reliable rules per learner
    rules: tuple[RuleDifference, ...]
    states: tuple[StateDifference, ...]
    n_states: int  # distinct states compared
    n_visits: int
    differing_states: int  # distinct states answered differently
    differing_visits: int

    def condition(self, care: int, value: int) -> str:
        return condition_text(care, value, self.bit_names)

    def rule_condition(self, d: RuleDifference, full: bool = False) -> str:
        """The rule's condition: short (1-bits first, 0-bits counted), or with ``full`` every bit."""
        if full:
            return self.condition(d.care, d.value)
        return short_condition_text(d.care, d.value, self.bit_names, count_zeros=True)

    def state_condition(self, d: StateDifference, full: bool = False) -> str:
        """The group's condition: the bits that tell it apart, or with ``full`` every bit its states share."""
        if full:
            return self.condition(d.care, d.value)
        return short_condition_text(d.short_care, d.short_value, self.bit_names)

    def actions_text(self, actions: frozenset[int] | None) -> str:
        return action_text(actions, self.action_names)

    def rule_summary(self, d: RuleDifference, full: bool = False) -> str:
        """E.g. "ball seen centre near, own_goal unseen -> forward: #1 held (prediction 812, error 3.0,
        fitness 0.91, numerosity 5, experience 40), #2 absent" (``full``: every bit of the condition)."""
        parts = []
        for label, status, rule in zip(self.labels, d.status, d.rules):
            if status in (HELD, UNRELIABLE):
                parts.append(f"{label} {status} (prediction {rule.prediction:.0f}, error {rule.error:.1f}, "
                             f"fitness {rule.fitness:.2f}, numerosity {rule.numerosity}, experience {rule.experience})")
            else:
                parts.append(f"{label} {status}")
        return f"{self.rule_condition(d, full)} -> {self.action_names[d.action]}: " + ", ".join(parts)

    def state_summary(self, d: StateDifference, full: bool = False) -> str:
        """E.g. "ball seen centre near, own_goal unseen: #1 forward (prediction 812), #2 spin_left (640)
        [3 states, met 17 times]" (``full``: every bit the states share)."""
        parts, named = [], False
        for label, actions, prediction in zip(self.labels, d.actions, d.predictions):
            figure = ""
            if actions is not None and not np.isnan(prediction):
                figure = f" ({'' if named else 'prediction '}{prediction:.0f})"  # the first figure says what it is
                named = True
            parts.append(f"{label} {self.actions_text(actions)}{figure}")
        where = f"{d.states} state{'s' if d.states != 1 else ''}, met {d.visits} time{'s' if d.visits != 1 else ''}"
        text = ", ".join(parts)
        return f"{self.state_condition(d, full)}: {text} [{where}]"


def condition_text(care: int, value: int, bit_names: Sequence[str]) -> str:
    """A condition written with bit names, only its specified bits, e.g. "ball.near=1 own_goal.seen=0"
    ("any input" where it specifies none)."""
    parts = [f"{name}={(value >> i) & 1}" for i, name in enumerate(bit_names) if (care >> i) & 1]
    return " ".join(parts) if parts else "any input"


_LEVEL = re.compile(r"^(?P<sensor>.+)<(?P<bound>[0-9]*\.?[0-9]+(?:e-?[0-9]+)?)$")  # an IR level, "ir_left<0.03"
_CAMERA = ("seen", "left", "centre", "right", "near")  # a soccer camera object's bits, "ball.seen"
_PLACES = ("left", "centre", "right")


def _encodings(bit_names: Sequence[str]) -> tuple[dict[str, list[tuple[float, str, int]]], dict[str, dict[str, int]]]:
    """What the bit names show of the encoding: thermometer-coded sensors (sensor -> its levels as
    (threshold, threshold as written, bit), by threshold) and camera objects (object -> bit -> bit
    index: names "<object>.<bit>" of the camera bits, a ``seen`` bit among them)."""
    sensors: dict[str, list[tuple[float, str, int]]] = {}
    dotted: dict[str, dict[str, int]] = {}
    for i, name in enumerate(bit_names):
        level = _LEVEL.match(name)
        if level:
            sensors.setdefault(level["sensor"], []).append((float(level["bound"]), level["bound"], i))
        elif "." in name:
            obj, _, part = name.rpartition(".")
            dotted.setdefault(obj, {})[part] = i
    objects = {o: bits for o, bits in dotted.items() if "seen" in bits and set(bits) <= set(_CAMERA)}
    return {s: sorted(levels) for s, levels in sensors.items()}, objects


def short_condition_text(care: int, value: int, bit_names: Sequence[str], count_zeros: bool = False) -> str:
    """A condition written short and exact on the states the encoder gives (module docstring):
    terms with a 1-bit first, in bit order, e.g. "ir_right<0.06" (the thermometer bits of a
    sensor), "0.03<=ir_left<0.06", "ball seen centre near", "mate seen not near", "N.b0=1"; then
    the terms of 0-bits only, e.g. "ir_*>=0.03" (every IR sensor; "ir_left/ir_right>=0.03" for
    some), "own_goal/opp unseen", "ball not near", "N.b1=0"; or, with ``count_zeros``, the
    other 0-bits counted ("and 3 bits 0"). Bits that contradict the encoding are written one
    by one. "any input" where the condition specifies no bit."""
    if not care:
        return "any input"
    sensors, objects = _encodings(bit_names)
    specified = {i: (value >> i) & 1 for i in range(len(bit_names)) if (care >> i) & 1}
    positive: list[tuple[int, str]] = []
    negative: list[tuple[int, str]] = []
    below: dict[str, list[tuple[int, str]]] = {}  # a lower bound only -> the sensors
    unseen: list[tuple[int, str]] = []
    done: set[int] = set()
    for sensor, levels in sensors.items():
        mine = [(t, text, i) for t, text, i in levels if i in specified]
        ones = [(t, text) for t, text, i in mine if specified[i]]
        zeros = [(t, text) for t, text, i in mine if not specified[i]]
        if not mine or (ones and zeros and max(zeros)[0] >= min(ones)[0]):
            continue
        first = mine[0][2]
        done |= {i for _, _, i in mine}
        if ones:
            low = f"{max(zeros)[1]}<=" if zeros else ""
            positive.append((first, f"{low}{sensor}<{min(ones)[1]}"))
        else:
            below.setdefault(max(zeros)[1], []).append((first, sensor))
    for obj, bits in objects.items():
        mine = {part: specified[i] for part, i in bits.items() if i in specified}
        ones = [part for part in _CAMERA if mine.get(part) == 1]
        places = [part for part in ones if part in _PLACES]
        if not mine or len(places) > 1 or (mine.get("seen") == 0 and ones):
            continue
        first = min(bits[part] for part in mine)
        done |= {bits[part] for part in mine}
        if mine.get("seen") == 0:
            unseen.append((first, obj))
            continue
        zeros = [part for part in _CAMERA if mine.get(part) == 0 and not (places and part in _PLACES)]
        words = ones + ([f"not {'/'.join(zeros)}"] if zeros else [])
        (positive if ones else negative).append((first, f"{obj} {' '.join(words)}"))
    others = [i for i in specified if i not in done]
    positive += [(i, f"{bit_names[i]}=1") for i in others if specified[i]]
    zeros = [i for i in others if not specified[i]]
    every = sorted(sensors)
    for bound, which in below.items():
        names = [sensor for _, sensor in which]
        prefix = os.path.commonprefix(every)
        merged = f"{prefix}*" if len(names) > 1 and sorted(names) == every and prefix else "/".join(names)
        negative.append((which[0][0], f"{merged}>={bound}"))
    if unseen:
        negative.append((unseen[0][0], f"{'/'.join(obj for _, obj in unseen)} unseen"))
    if not count_zeros:
        negative += [(i, f"{bit_names[i]}=0") for i in zeros]
    text = ", ".join(t for _, t in sorted(positive) + sorted(negative))
    if count_zeros and zeros:
        counted = f"{len(zeros)} bit{'s' if len(zeros) != 1 else ''} 0"
        text = f"{text} and {counted}" if text else counted
    return text


def action_text(actions: frozenset[int] | None, action_names: Sequence[str]) -> str:
    """Greedy actions by name: one, tied ones joined by "|", or "no rule"."""
    if actions is None:
        return "no rule"
    return "|".join(action_names[a] for a in sorted(actions))


def rules_of(xcs: XCS, reliability: Reliability = Reliability()) -> dict[tuple[int, int, int], Rule]:
    """Every live macroclassifier of the learner by (care, value, action), marked reliable or not."""
    pop = xcs.pop
    if pop is None:
        return {}
    least, bound = reliability.thresholds(xcs)
    out = {}
    for slot in pop.slots():
        care, value, action = pop.keys[slot]
        experience, error = int(pop.experience[slot]), float(pop.error[slot])
        out[(care, value, action)] = Rule(care, value, action, float(pop.prediction[slot]), error,
                                          float(pop.fitness[slot]), int(pop.numerosity[slot]), experience,
                                          experience >= least and error < bound)
    return out


def _more_general(rule: tuple[int, int, int], others: Sequence[Rule]) -> bool:
    """A reliable rule of the same action whose condition is more general than ``rule``'s."""
    care, value, action = rule
    return any(o.reliable and o.action == action and o.care != care and (o.care & ~care) == 0
               and (value & o.care) == o.value for o in others)


def rule_differences(learners: Sequence[XCS], reliability: Reliability = Reliability()
                     ) -> tuple[list[RuleDifference], list[int]]:
    """Rules that some learners hold reliably and the others do not, ranked (module docstring),
    and the number of reliable rules of each learner."""
    populations = [rules_of(x, reliability) for x in learners]
    reliable = [[r for r in p.values() if r.reliable] for p in populations]
    keys = sorted({k for p in populations for k, r in p.items() if r.reliable})
    out = []
    for key in keys:
        status, own = [], []
        for p, mine in zip(populations, reliable):
            rule = p.get(key)
            own.append(rule)
            if rule is not None and rule.reliable:
                status.append(HELD)
            elif rule is not None:
                status.append(UNRELIABLE)
            else:
                status.append(GENERAL if _more_general(key, mine) else ABSENT)
        if any(s != HELD for s in status):
            out.append(RuleDifference(*key, tuple(status), tuple(own)))
    n_bits = max((x.n_bits or 0) for x in learners)
    out.sort(key=lambda d: (-d.weight, condition_to_text(d.care, d.value, n_bits), d.action))
    return out, [len(r) for r in reliable]


def condition_states(learners: Sequence[XCS], reliability: Reliability = Reliability()) -> list[np.ndarray]:
    """One input state per distinct condition of the learners' reliable rules: its specified
    bits, the others 0 (in a fixed order, so the list is the same for the same rules)."""
    n_bits = _n_bits(learners)
    values = sorted({r.value for x in learners for r in rules_of(x, reliability).values() if r.reliable})
    return [np.array([(v >> i) & 1 for i in range(n_bits)], dtype=np.uint8) for v in values]


def _n_bits(learners: Sequence[XCS]) -> int:
    sizes = {x.n_bits for x in learners if x.n_bits is not None}
    if len(sizes) > 1:
        raise InputError(f"the learners have {' and '.join(map(str, sorted(sizes)))} input bits: compare populations "
                         "of one task")
    if not sizes:
        raise InputError("none of the learners has seen an input: no rules to compare")
    return sizes.pop()


def _telling_bits(every: np.ndarray, block: np.ndarray, shared: np.ndarray) -> list[int]:
    """Of the bits ``shared`` by the group's states ``block``, the few that tell it apart from the
    other states in ``every``: each shared 1-bit, then shared 0-bits one at a time, the one that
    rules out the most other states still fitting (ties to the lower bit), while one rules out any."""
    ones = [int(i) for i in shared if block[0, i]]
    zeros = [int(i) for i in shared if not block[0, i]]
    inside = {row.tobytes() for row in block}
    outside = np.array([row.tobytes() not in inside for row in every], dtype=bool)
    fitting = outside & (every[:, ones] == 1).all(axis=1) if len(every) else outside
    chosen = list(ones)
    while fitting.any() and zeros:
        ruled_out = [int((fitting & (every[:, i] == 1)).sum()) for i in zeros]
        best = int(np.argmax(ruled_out))  # the first of the most: the lowest bit
        if ruled_out[best] == 0:
            break
        chosen.append(zeros.pop(best))
        fitting &= every[:, chosen[-1]] == 0
    return sorted(chosen)


def _rounded(chosen: list[int], block: np.ndarray, shared: np.ndarray, bit_names: Sequence[str]) -> list[int]:
    """``chosen`` with the other shared bits of a sensor, of every IR sensor or of a camera object
    added where that writes it shorter (``ir_*>=0.03`` for five sensors of six, ``own_goal
    unseen`` for some of its 0-bits): still bits every state of the group has."""
    sensors, objects = _encodings(bit_names)
    units = [[i for levels in sensors.values() for _, _, i in levels]]
    units += [[i for _, _, i in levels] for levels in sensors.values()] + [list(bits.values()) for bits in objects.values()]
    common = {int(i) for i in shared}

    def text(bits: set[int]) -> str:
        return short_condition_text(sum(1 << i for i in bits), sum(1 << i for i in bits if block[0, i]), bit_names)

    best = set(chosen)
    for unit in units:
        trial = best | (set(unit) & common)
        if len(text(trial)) < len(text(best)):
            best = trial
    return sorted(best)


def state_differences(learners: Sequence[XCS], states: Sequence[np.ndarray], bit_names: Sequence[str] | None = None
                      ) -> tuple[list[StateDifference], tuple[int, int, int, int]]:
    """States answered differently, grouped and ranked (module docstring), and (distinct states,
    visits, distinct differing states, their visits)."""
    distinct, counts = distinct_states(states)
    groups: dict[tuple, list[tuple[np.ndarray, int, list[float]]]] = {}
    differing = differing_visits = 0
    for bits, count in zip(distinct, counts):
        answers = tuple(greedy_actions(x, bits) for x in learners)
        if all(a == answers[0] for a in answers[1:]):
            continue
        differing += 1
        differing_visits += count
        predictions = []
        for x, actions in zip(learners, answers):
            pa = x.prediction_array(bits)
            predictions.append(float("nan") if actions is None else float(pa[min(actions)]))
        key = tuple(None if a is None else tuple(sorted(a)) for a in answers)
        groups.setdefault(key, []).append((bits, count, predictions))
    out = []
    every = np.stack(distinct) if distinct else np.zeros((0, 0), dtype=np.uint8)
    for key, members in groups.items():
        block = np.stack([bits for bits, _, _ in members])
        shared = np.flatnonzero((block == block[0]).all(axis=0))
        care = sum(1 << int(i) for i in shared)
        value = sum(1 << int(i) for i in shared if block[0, i])
        short = _telling_bits(every, block, shared)
        if bit_names is not None:
            short = _rounded(short, block, shared, bit_names)
        short_care = sum(1 << int(i) for i in short)
        short_value = sum(1 << int(i) for i in short if block[0, i])
        weights = np.array([count for _, count, _ in members], dtype=float)
        table = np.array([p for _, _, p in members])
        predictions = tuple(float("nan") if np.isnan(table[:, i]).all() else
                            float(np.average(table[:, i], weights=weights)) for i in range(len(learners)))
        out.append(StateDifference(care, value, tuple(None if a is None else frozenset(a) for a in key),
                                   predictions, len(members), int(weights.sum()), short_care, short_value))
    n_bits = len(distinct[0]) if distinct else 0
    out.sort(key=lambda d: (-d.visits, -d.states, condition_to_text(d.care, d.value, n_bits),
                            tuple((-1,) if a is None else tuple(sorted(a)) for a in d.actions)))
    return out, (len(distinct), int(sum(counts)), differing, differing_visits)


def differences(learners: Sequence[XCS], bit_names: Sequence[str], action_names: Sequence[str],
                states: Sequence[np.ndarray] | None = None, labels: Sequence[str] | None = None,
                reliability: Reliability = Reliability()) -> Differences:
    """What differs between two or more learners of one task (module docstring): the rules that
    some hold reliably and others do not, and the states (given, or one per reliable rule's
    condition) that they answer differently."""
    if len(learners) < 2:
        raise InputError(f"differences need two or more learners to compare, got {len(learners)}")
    labels = tuple(labels) if labels is not None else tuple(f"#{i + 1}" for i in range(len(learners)))
    if len(labels) != len(learners):
        raise InputError(f"{len(labels)} labels for {len(learners)} learners: give one label per learner")
    n_bits = _n_bits(learners)
    if len(bit_names) != n_bits:
        raise InputError(f"{len(bit_names)} bit names for learners of {n_bits} bits: give one name per input bit")
    for label, x in zip(labels, learners):
        if x.n_actions != len(action_names):
            raise InputError(f"{label} has {x.n_actions} actions but {len(action_names)} action names are given: "
                             "compare populations of one task")
    if states is None:
        states = condition_states(learners, reliability)
    for k, s in enumerate(states):
        if np.shape(s) != (n_bits,):
            raise InputError(f"state {k} has shape {np.shape(s)}: give states of {n_bits} bits")
    rules, reliable = rule_differences(learners, reliability)
    groups, (n_states, n_visits, differing, differing_visits) = state_differences(learners, states, bit_names)
    return Differences(labels, tuple(bit_names), tuple(action_names), tuple(reliable), tuple(rules), tuple(groups),
                       n_states, n_visits, differing, differing_visits)


def report(found: Differences, limit: int = 10, full: bool = False) -> str:
    """A text report: the counts, then the top ``limit`` differences of each kind, their
    conditions short (module docstring) or with ``full`` every bit."""
    lines = ["learners: " + ", ".join(f"{label} ({n} reliable rules)" for label, n in zip(found.labels, found.reliable))]
    lines.append(f"rules held reliably by some and not all: {len(found.rules)}")
    lines.append(f"states answered differently: {found.differing_states} of {found.n_states} distinct states "
                 f"({found.differing_visits} of {found.n_visits} visits), in {len(found.states)} groups")
    if found.rules:
        lines += ["", f"rules that differ (top {min(limit, len(found.rules))} of {len(found.rules)}, by numerosity x "
                  "fitness):"]
        lines += [f"  {found.rule_summary(d, full)}" for d in found.rules[:limit]]
    if found.states:
        told = "every bit their states share" if full else "the shared bits that tell them from the other states"
        lines += ["", f"situations answered differently (top {min(limit, len(found.states))} of {len(found.states)} "
                  f"groups, by visits; by {told}):"]
        lines += [f"  {found.state_summary(d, full)}" for d in found.states[:limit]]
    return "\n".join(lines)


# -- between two groups of learners ---------------------------------------------------------------
#
# Two learners of different seeds differ in many states and rules by chance: a difference between
# two conditions (cooperative and competitive rewards, say) means something only where the answers
# of learners of different conditions differ more than those of learners of one condition. So each
# state (and each rule) is tested on its own: the learners' answers there (a state: the set of
# greedy actions, or no rule; a rule: held reliably or not) in a 2 x k table of condition by
# answer. With the table's margins fixed, the share of the pairs of learners of different
# conditions that answer differently ("between"), less the share of pairs of one condition that do
# ("within"), falls as the number of between pairs that agree grows; the test is the exact law of
# that number when the condition labels are exchanged among the learners (``exact_apart``; a
# permutation test, computed exactly). The p-values are corrected (Holm, or Benjamini-Hochberg) for
# the number of states (and, apart, rules) tested: those that not every learner answers alike (one
# that all answer alike has p = 1 under any labelling, so leaving it out leaves the correction
# valid). The smallest p a table can reach is reported too: with few seeds a group it is above
# the level, and nothing can be found. The seeds are not paired across the conditions.

CORRECTIONS = ("holm", "bh")


@dataclass(frozen=True)
class GroupTest:
    """One state or rule compared between two groups. ``answers``: per learner (the first group's,
    then the second's), the greedy actions (a state; None: no rule) or whether it holds the rule
    reliably (a rule); ``between``/``within``: the share of the pairs of learners of different
    groups / of one group whose answers differ; ``p``: the exact permutation test (``exact_apart``);
    ``least``: the smallest p its margins allow; ``adjusted``: after the
    correction; ``visits``: how often a state was met (a rule: 0)."""

    care: int
    value: int
    action: int | None  # a rule's action; None for a state
    answers: tuple
    between: float
    within: float
    p: float
    adjusted: float
    visits: int = 0
    least: float = 0.0  # the smallest p any table of these margins can have


@dataclass(frozen=True)
class GroupDifferences:
    """What ``group_differences`` found, with the names to write it in."""

    groups: tuple[str, str]
    sizes: tuple[int, int]
    bit_names: tuple[str, ...]
    action_names: tuple[str, ...]
    correction: str
    alpha: float
    n_states: int  # distinct states compared
    n_visits: int
    states: tuple[GroupTest, ...]  # the states tested (answered differently by some learners), ranked
    n_rules: int  # rules held reliably by at least one learner
    rules: tuple[GroupTest, ...]  # the rules tested (held reliably by some, not all), ranked

    def significant(self, tests: Sequence[GroupTest]) -> list[GroupTest]:
        """Tests below ``alpha`` after the correction, where pairs of different groups differ more."""
        return [t for t in tests if t.adjusted < self.alpha and t.between > t.within]

    def answers_text(self, test: GroupTest) -> str:
        """E.g. "cooperative: spin_left 7, forward 3; competitive: back 6, spin_left 4" (a state) or
        "cooperative 8 of 10, competitive 0 of 10" (a rule)."""
        first = self.sizes[0]
        halves = (test.answers[:first], test.answers[first:])
        if test.action is not None:
            return ", ".join(f"{g} {sum(h)} of {len(h)}" for g, h in zip(self.groups, halves))
        parts = []
        for group, half in zip(self.groups, halves):
            counts: dict[str, int] = {}
            for answer in half:
                text = action_text(answer, self.action_names)
                counts[text] = counts.get(text, 0) + 1
            ranked = sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))
            parts.append(f"{group}: " + ", ".join(f"{text} {n}" for text, n in ranked))
        return "; ".join(parts)

    def test_summary(self, test: GroupTest, full: bool = False) -> str:
        if test.action is None:
            what = condition_text(test.care, test.value, self.bit_names) if full else \
                short_condition_text(test.care, test.value, self.bit_names)
            where = f" [met {test.visits} time{'s' if test.visits != 1 else ''}]"
        else:
            what = (condition_text(test.care, test.value, self.bit_names) if full else
                    short_condition_text(test.care, test.value, self.bit_names, count_zeros=True))
            what += f" -> {self.action_names[test.action]}"
            where = ""
        return (f"{what}: {self.answers_text(test)}; pairs differing between {test.between:.2f}, within "
                f"{test.within:.2f}; p {test.p:.2g} (smallest possible {test.least:.2g}), adjusted "
                f"{test.adjusted:.2g}{where}")


def _pair_shares(answers: Sequence, first: int) -> tuple[float, float]:
    """The share of the pairs of learners from different groups, and from one group, whose answers differ."""
    n = len(answers)
    between = within = nb = nw = 0
    for i in range(n):
        for j in range(i + 1, n):
            differ = answers[i] != answers[j]
            if (i < first) != (j < first):
                between, nb = between + differ, nb + 1
            else:
                within, nw = within + differ, nw + 1
    return between / nb if nb else 0.0, within / nw if nw else 0.0


def _table(answers: Sequence, first: int) -> tuple[list[int], list[int]]:
    kinds = list(dict.fromkeys(answers))
    return ([sum(a == k for a in answers[:first]) for k in kinds],
            [sum(a == k for a in answers[first:]) for k in kinds])


def _adjust(pvalues: list[float], correction: str) -> np.ndarray:
    if not pvalues:
        return np.zeros(0)
    return holm(pvalues) if correction == "holm" else benjamini_hochberg(pvalues)


def group_differences(first: Sequence[XCS], second: Sequence[XCS], bit_names: Sequence[str],
                      action_names: Sequence[str], states: Sequence[np.ndarray], groups: tuple[str, str] = ("A", "B"),
                      reliability: Reliability = Reliability(), correction: str = "holm",
                      alpha: float = 0.05) -> GroupDifferences:
    """The states and rules whose answers differ between two groups of learners more than within
    them (the comment above): each tested by the exact permutation test and corrected (``holm`` or
    ``bh``, Benjamini-Hochberg) over the states, and apart over the rules, tested; ranked by the
    adjusted p-value, then by how much more the pairs between the groups differ than those within."""
    if correction not in CORRECTIONS:
        raise InputError(f"correction {correction!r} is unknown: use one of {', '.join(CORRECTIONS)}")
    if len(first) < 2 or len(second) < 2:
        raise InputError(f"comparing two groups needs two or more learners in each (seeds of one condition), got "
                         f"{len(first)} and {len(second)}")
    learners = list(first) + list(second)
    n_bits = _n_bits(learners)
    if len(bit_names) != n_bits:
        raise InputError(f"{len(bit_names)} bit names for learners of {n_bits} bits: give one name per input bit")
    for x in learners:
        if x.n_actions != len(action_names):
            raise InputError(f"a learner has {x.n_actions} actions but {len(action_names)} action names are given: "
                             "compare populations of one task")
    k = len(first)
    distinct, counts = distinct_states(states)
    state_rows = []
    for bits, count in zip(distinct, counts):
        answers = tuple(greedy_actions(x, bits) for x in learners)
        if all(a == answers[0] for a in answers[1:]):
            continue
        care = (1 << n_bits) - 1
        value = sum(1 << i for i in range(n_bits) if bits[i])
        state_rows.append((care, value, None, answers, int(count)))
    populations = [rules_of(x, reliability) for x in learners]
    keys = sorted({key for p in populations for key, r in p.items() if r.reliable})
    rule_rows = []
    for care, value, action in keys:
        answers = tuple(bool(p.get((care, value, action)) is not None and p[(care, value, action)].reliable)
                        for p in populations)
        if all(answers) or not any(answers):
            continue
        rule_rows.append((care, value, action, answers, 0))

    def tested(rows: list) -> tuple[GroupTest, ...]:
        found = [exact_apart(*_table(answers, k)) for *_, answers, _ in rows]
        adjusted = _adjust([p for p, _ in found], correction)
        out = [GroupTest(care, value, action, answers, *_pair_shares(answers, k), p, float(adj), visits, least)
               for (care, value, action, answers, visits), (p, least), adj in zip(rows, found, adjusted)]
        out.sort(key=lambda t: (t.adjusted, -(t.between - t.within), -t.visits, t.value, t.care,
                                -1 if t.action is None else t.action))
        return tuple(out)

    return GroupDifferences(groups, (len(first), len(second)), tuple(bit_names), tuple(action_names), correction,
                            alpha, len(distinct), int(sum(counts)), tested(state_rows), len(keys), tested(rule_rows))


def group_report(found: GroupDifferences, limit: int = 10, full: bool = False) -> str:
    """A text report of ``group_differences``: the test, the counts, then the top ``limit`` states
    and rules by adjusted p-value."""
    a, b = found.groups
    how = "Holm" if found.correction == "holm" else "Benjamini-Hochberg"
    n1, n2 = found.sizes
    best = math.comb(n1 + n2, n1) // (2 if n1 == n2 else 1)
    lines = [f"{a} ({n1} learners) against {b} ({n2} learners)",
             "test: per state (its greedy answers) and per rule (held reliably or not), the exact permutation test "
             "of the group labels on the number of pairs of learners of different groups that answer alike (fewer: "
             f"the groups answer more apart); {how}-adjusted over the states tested, and apart over the rules "
             f"tested; significant: adjusted p < {found.alpha:g} with pairs between the groups differing more than "
             "pairs within"]
    if 1 / best >= found.alpha:
        lines.append(f"warning: with {n1} and {n2} learners no state or rule can reach p < {found.alpha:g} (the "
                     f"smallest p is {1 / best:.2g}): compare more seeds a group")
    for kind, tests, of in (("states", found.states,
                             f"{found.n_states} distinct states compared ({found.n_visits} visits)"),
                            ("rules", found.rules, f"{found.n_rules} rules held reliably by some learner")):
        significant = found.significant(tests)
        majority = sum(t.between > 0.5 for t in tests)
        both = sum(t.between > 0.5 for t in significant)
        lines.append(f"{kind}: {of}; tested (not answered alike by all): {len(tests)}; significant: "
                     f"{len(significant)}; differing in more than half of the pairs between the groups: {majority}; "
                     f"both: {both}")
    for kind, tests in (("states", found.states), ("rules", found.rules)):
        if tests:
            lines += ["", f"{kind} by adjusted p (top {min(limit, len(tests))} of {len(tests)}):"]
            lines += [f"  {found.test_summary(t, full)}" for t in tests[:limit]]
    return "\n".join(lines)
