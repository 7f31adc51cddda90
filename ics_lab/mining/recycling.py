"""Recycling rules: a rule table's rules as the initial rules of a new learner, in another
arena or task (the seed's "recycling acquired rules as initial rules in a new niche
environment").

Rules are mapped by name: each bit a rule specifies goes to the target's bit of the same
name, bits the target has and the table does not are '#' (the rule does not look at
them), and the action goes to the target's action of the same name. A specified bit or an
action that the target lacks is an error naming them (the rules would mean something
else, or nothing); a table none of whose bits the target has is of another task.

``parameters``: ``keep`` carries prediction, error, fitness, numerosity, experience and
action set size over; ``reset`` keeps the conditions, actions and numerosities and starts
the rest at the learner's initial values (p_I, epsilon_I, F_I, experience 0), so the new
arena judges them afresh. Either way the rules are stamped with the new learner's time
(``XCS.insert_records``), so the GA works in their niches from the start of the run, and
their origin becomes ``loaded``.
"""

from __future__ import annotations

from collections.abc import Sequence

from ics_lab.errors import ConfigError
from ics_lab.mining.rules import NamedRule, RuleTable
from ics_lab.xcs import XCS, ClassifierRecord

PARAMETERS = ("keep", "reset")


def _listed(names: Sequence[str], limit: int = 4) -> str:
    shown = ", ".join(names[:limit])
    return shown + (f" and {len(names) - limit} more" if len(names) > limit else "")


def map_rules(table: RuleTable, bits: Sequence[str], actions: Sequence[str], target: str = "the target") -> list[NamedRule]:
    """The table's rules over the target's ``bits`` and ``actions`` (module docstring);
    ``target`` names it in errors (e.g. "robot0 of task wall_follow")."""
    bits, actions = list(bits), list(actions)
    index = {name: i for i, name in enumerate(bits)}
    if not any(name in index for name in table.bits):
        raise ConfigError(f"rules of other bits: none of the table's {len(table.bits)} bits ({_listed(table.bits)}; "
                          f"task {table.task!r}) is a bit of {target} ({_listed(bits)}); recycle rules of a task "
                          "that senses with the same bit names")
    used = sorted({b for r in table.rules for b, ch in zip(table.bits, r.condition) if ch != "#"},
                  key=table.bits.index)
    missing = [b for b in used if b not in index]
    if missing:
        raise ConfigError(f"{len(missing)} bit{'s' if len(missing) > 1 else ''} that rules test "
                          f"({_listed(missing)}) {'are' if len(missing) > 1 else 'is'} not among the bits of {target}: "
                          "the rules would not mean the same there; use task options that sense those bits, or "
                          "leave out the rules that test them")
    action_index = {name: i for i, name in enumerate(actions)}
    lacking = sorted({table.actions[r.action] for r in table.rules} - set(action_index))
    if lacking:
        raise ConfigError(f"action{'s' if len(lacking) > 1 else ''} {_listed(lacking)} of the rules "
                          f"{'are' if len(lacking) > 1 else 'is'} not an action of {target} ({_listed(actions, 8)})")
    out = []
    for r in table.rules:
        cells = ["#"] * len(bits)
        for name, ch in zip(table.bits, r.condition):
            if ch != "#":
                cells[index[name]] = ch
        out.append(NamedRule("".join(cells), action_index[table.actions[r.action]], r.prediction, r.error, r.fitness,
                             r.numerosity, r.experience, r.action_set_size, r.time_stamp, r.origin))
    return out


def records(rules: Sequence[NamedRule], parameters: str = "keep", origin: str = "loaded") -> list[ClassifierRecord]:
    """Classifier records of mapped rules, parameters kept or reset (module docstring)."""
    if parameters not in PARAMETERS:
        raise ConfigError(f"parameters {parameters!r}: use keep or reset")
    if parameters == "reset":
        return [ClassifierRecord(r.condition, r.action, numerosity=r.numerosity, origin=origin) for r in rules]
    return [ClassifierRecord(r.condition, r.action, r.prediction, r.error, r.fitness, r.numerosity, r.experience,
                             r.action_set_size, 0, origin) for r in rules]


def recycle(xcs: XCS, table: RuleTable, bits: Sequence[str], actions: Sequence[str], parameters: str = "keep",
            target: str = "the target") -> int:
    """Insert the table's rules into a learner of ``bits`` and ``actions``; returns how many."""
    if xcs.n_bits != len(bits) or xcs.n_actions != len(actions):
        raise ConfigError(f"{target}: the learner has {xcs.n_bits} bits and {xcs.n_actions} actions, the names given "
                          f"{len(bits)} and {len(actions)}")
    mapped = map_rules(table, bits, actions, target)
    xcs.insert_records(records(mapped, parameters))
    return len(mapped)
