"""Basic rules: the rules that recur across runs (seeds, teachers, arenas) of one task, the
seed's "extracts basic rules in each environment from acquired rules".

Each run contributes its rules as a rule table (all of its rules, or only its reliable ones:
``min_experience``, ``max_error``; or a compacted set). A candidate is any rule of any run,
its condition and action; a run *supports* it when the run holds a rule of the same action
whose condition is the candidate's or more general than it (matches every state the
candidate matches): that run acts as the candidate says wherever the candidate applies, as
far as that rule goes. Candidates supported by at least ``min_support`` runs are the basic
rules; of two basic rules of one action and the same support where one's condition
generalises the other's, only the more general is reported. They are ranked by support,
then generality (fewer specified bits), then the supporting rules' summed numerosity, then
condition. Support is counted ``exact`` (the same condition) and ``general`` (by a more
general rule). Deterministic.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ics_lab.errors import InputError
from ics_lab.mining.rules import NamedRule, RuleTable


@dataclass(frozen=True)
class BasicRule:
    """A rule that recurs: its condition over the runs' bits, its action, and who holds it."""

    condition: str
    action: int
    support: int  # runs that hold it or a more general rule of its action
    exact: int  # runs that hold exactly this condition and action
    numerosity: int  # summed over the supporting rules (each run's most specific supporter)
    prediction: float  # mean over the runs holding it exactly, else over the supporters
    runs: tuple[int, ...]  # the supporting runs' indices

    @property
    def specificity(self) -> int:
        return len(self.condition) - self.condition.count("#")


def _generalises(general: tuple[int, int], specific: tuple[int, int]) -> bool:
    """Whether condition ``general`` (care, value) matches every state ``specific`` matches."""
    g_care, g_value = general
    s_care, s_value = specific
    return (g_care & ~s_care) == 0 and ((g_value ^ s_value) & g_care) == 0


def basic_rules(tables: Sequence[RuleTable], min_support: int = 2, min_experience: int = 0,
                max_error: float = float("inf")) -> list[BasicRule]:
    """The basic rules of the runs' tables (module docstring); the tables must share their bits
    and actions (by name, in order)."""
    if len(tables) < 2:
        raise InputError(f"basic rules need two or more runs, got {len(tables)}")
    first = tables[0]
    for t in tables[1:]:
        if t.bits != first.bits or t.actions != first.actions:
            raise InputError(f"{t.source or 'a table'} has other bits or actions than {first.source or 'the first'}: "
                             "basic rules are found among runs of one task and encoder")
    if not 1 <= min_support:
        raise InputError(f"min_support={min_support}: use an integer >= 1")
    # per run and action: the rules as arrays of care and value (Python ints: any input length)
    runs: list[dict[int, tuple[np.ndarray, np.ndarray, list[NamedRule]]]] = []
    for t in tables:
        by_action: dict[int, list[NamedRule]] = {}
        for r in t.rules:
            if r.experience >= min_experience and r.error < max_error:
                by_action.setdefault(r.action, []).append(r)
        runs.append({a: (np.array([r.care_value()[0] for r in rs], dtype=object),
                         np.array([r.care_value()[1] for r in rs], dtype=object), rs) for a, rs in by_action.items()})
    candidates = sorted({(r.condition, r.action) for run in runs for _, _, rs in run.values() for r in rs})
    found = []
    for condition, action in candidates:
        care, value = NamedRule(condition, action, 0, 0, 1, 1, 0).care_value()
        supporters, exact, numerosity, exact_predictions, predictions = [], 0, 0, [], []
        for k, run in enumerate(runs):
            if action not in run:
                continue
            cares, values, rs = run[action]
            general = ((cares & ~care) == 0) & (((values ^ value) & cares) == 0)
            mine = [rs[i] for i in np.flatnonzero(general.astype(bool))]
            if not mine:
                continue
            supporters.append(k)
            r = max(mine, key=lambda x: (x.specificity, x.numerosity))  # the closest supporter
            numerosity += r.numerosity
            predictions.append(r.prediction)
            if r.condition == condition:
                exact += 1
                exact_predictions.append(r.prediction)
        if len(supporters) >= min_support:
            values_ = exact_predictions or predictions
            found.append(BasicRule(condition, action, len(supporters), exact, numerosity,
                                   sum(values_) / len(values_), tuple(supporters)))
    conditions = [NamedRule(b.condition, b.action, 0, 0, 1, 1, 0).care_value() for b in found]
    kept = []
    for i, b in enumerate(found):  # a more general basic rule of the same action and support says it already
        shadowed = any(j != i and o.action == b.action and o.support >= b.support and o.specificity < b.specificity
                       and _generalises(conditions[j], conditions[i]) for j, o in enumerate(found))
        if not shadowed:
            kept.append(b)
    kept.sort(key=lambda b: (-b.support, b.specificity, -b.numerosity, b.condition, b.action))
    return kept
