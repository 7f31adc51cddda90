"""Classifier records: rules handed to a learner by name, validated, then inserted.

A ``ClassifierRecord`` is one macroclassifier written out field by field (its
condition as a ternary string, character i for input bit i; its action as an index;
its parameters by their Butz & Wilson names). ``XCS.insert_records(records)`` checks
every record against the learner (length, characters, action range, finite and valid
parameters, no condition and action twice, the population's size N) before it changes
anything, so a bad record leaves the learner as it was; the error names the record and
the field.

Inserted rules are stamped with the learner's current time (``time_stamp`` of a record
is ignored unless ``keep_time_stamps``): a rule carried over from another run then
waits ``theta_GA`` steps for its niche's first GA, as a rule covered now would,
instead of the other run's clock.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ics_lab.errors import InputError
from ics_lab.xcs.population import ORIGINS, text_to_condition

if TYPE_CHECKING:
    from ics_lab.xcs.xcs import XCS


@dataclass(frozen=True)
class ClassifierRecord:
    """One rule to insert. ``None`` parameters take the learner's initial values (p_I,
    epsilon_I, F_I); ``origin`` is one of ``ORIGINS`` (``loaded`` for rules carried
    over from another run, ``inserted`` for rules written by hand)."""

    condition: str
    action: int
    prediction: float | None = None
    error: float | None = None
    fitness: float | None = None
    numerosity: int = 1
    experience: int = 0
    action_set_size: float = 1.0
    time_stamp: int = 0
    origin: str = "inserted"


def _check(record: ClassifierRecord, k: int, xcs: XCS) -> tuple[int, int, int, float, float, float]:
    """(care, value, action, prediction, error, fitness) of a valid record, else an InputError
    naming record ``k`` and its field."""
    where = f"record {k}"
    if not isinstance(record, ClassifierRecord):
        raise InputError(f"{where} is a {type(record).__name__}, not a ClassifierRecord")
    condition = record.condition
    if not isinstance(condition, str) or len(condition) != xcs.n_bits:
        size = len(condition) if isinstance(condition, str) else type(condition).__name__
        raise InputError(f"{where}: condition of length {size}, the learner has {xcs.n_bits} input bits: give "
                         f"one character (0, 1 or #) per bit")
    try:
        care, value = text_to_condition(condition)
    except InputError as exc:
        raise InputError(f"{where}: condition {condition!r}: {exc}") from None
    action = record.action
    if isinstance(action, bool) or not isinstance(action, int) or not 0 <= action < xcs.n_actions:
        raise InputError(f"{where}: action {action!r} is out of range: use an integer in 0..{xcs.n_actions - 1}")
    cfg = xcs.config
    values = {"prediction": cfg.p_I if record.prediction is None else record.prediction,
              "error": cfg.epsilon_I if record.error is None else record.error,
              "fitness": cfg.F_I if record.fitness is None else record.fitness,
              "action_set_size": record.action_set_size}
    for name, v in values.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(f"{where}: {name} {v!r} is not a finite number")
    if values["error"] < 0:
        raise InputError(f"{where}: error {values['error']!r} is negative: a prediction error is >= 0")
    if not values["fitness"] > 0:
        raise InputError(f"{where}: fitness {values['fitness']!r} is not > 0: XCS weighs predictions by fitness, "
                         "give a positive one")
    if not values["action_set_size"] > 0:
        raise InputError(f"{where}: action_set_size {values['action_set_size']!r} is not > 0")
    for name in ("numerosity", "experience", "time_stamp"):
        v = getattr(record, name)
        least = 1 if name == "numerosity" else 0 if name == "experience" else -(2**62)
        if isinstance(v, bool) or not isinstance(v, int) or v < least:
            raise InputError(f"{where}: {name} {v!r} is invalid: use an integer >= {least}")
    if record.origin not in ORIGINS:
        raise InputError(f"{where}: origin {record.origin!r} is unknown: use one of {', '.join(ORIGINS)}")
    return care, value, action, float(values["prediction"]), float(values["error"]), float(values["fitness"])


def insert_records(xcs: XCS, records: Iterable[ClassifierRecord], keep_time_stamps: bool = False) -> list[int]:
    """Insert the records as new macroclassifiers (see the module docstring); returns their slots.

    The learner must know its input length (``n_bits``). Every record is checked first;
    a condition and action the population already holds, or that two records share, is
    an error (give one record with the numerosity), as is a population that would
    exceed N. No random number is drawn."""
    records = list(records)
    if xcs.n_bits is None:
        raise InputError("the learner does not know its input length yet: create it with n_bits=...")
    checked = [_check(r, k, xcs) for k, r in enumerate(records)]
    seen: dict[tuple[int, int, int], int] = {}
    for k, (care, value, action, *_rest) in enumerate(checked):
        key = (care, value, action)
        if key in seen:
            raise InputError(f"records {seen[key]} and {k} have the same condition {records[k].condition!r} and "
                             f"action {action}: give one record with their numerosities added")
        seen[key] = k
        if xcs.pop.find(care, value, action) >= 0:
            raise InputError(f"record {k}: the learner already holds condition {records[k].condition!r} with "
                             f"action {action}")
    total = xcs.pop.micro_size + sum(r.numerosity for r in records)
    if total > xcs.config.N:
        raise InputError(f"{len(records)} records of {total - xcs.pop.micro_size} microclassifiers would make the "
                         f"population {total}, more than N={xcs.config.N}: insert fewer rules (compact them) or "
                         "raise N")
    slots = []
    for record, (care, value, action, prediction, error, fitness) in zip(records, checked):
        slots.append(xcs.pop.add(
            care, value, action, prediction=prediction, error=error, fitness=fitness,
            time_stamp=record.time_stamp if keep_time_stamps else xcs.time, numerosity=record.numerosity,
            experience=record.experience, action_set_size=float(record.action_set_size), origin=record.origin))
    return slots
