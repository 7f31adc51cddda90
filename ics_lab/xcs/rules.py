"""The learner's public view of its match sets, for recorders and tools.

``XCS.match_set_view()`` gives the last step's match set (``MatchSetView``);
``RuleLog`` keeps the match sets of many steps as growable named columns. Both
live in the learner's room, so that a reader never depends on how the population
lays out its columns: it asks for ``id``, ``action``, ``prediction``, ... by name.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ics_lab.xcs.population import Population, conditions_to_chars

RULE_FIELDS = ("id", "action", "numerosity", "prediction", "error", "fitness")
# RuleLog copies the population's integer block (ID, ACTION, NUMEROSITY) and the first
# three rows of its parameter block (PREDICTION, ERROR, FITNESS) whole: it relies on that
# order of the rows, the learner's own (tests/test_display.py compares what it logs with
# MatchSetView.columns(), which reads the columns by name).


@dataclass(slots=True)
class MatchSetView:
    """The match set of the learner's last step, as the population holds it now.

    Valid only until the learner changes its population (the step's reward, the next
    step): copy what you keep at once, with ``columns()`` or ``RuleLog.append``.
    """

    population: Population
    rows: np.ndarray  # the match set's slots in the population

    def __len__(self) -> int:
        return len(self.rows)

    def columns(self) -> dict[str, np.ndarray]:
        """Copies of the match set's columns: id, action, numerosity, prediction, error,
        fitness, and ``condition`` as (n, n_bits) ASCII codes of '0', '1' and '#'."""
        pop, rows = self.population, self.rows
        out = {name: getattr(pop, name)[rows] for name in RULE_FIELDS}
        out["condition"] = conditions_to_chars(pop.care[rows], pop.value[rows], pop.n_bits)
        return out


class RuleLog:
    """The match sets of many steps, one after the other, as named columns.

    ``append(view)`` copies a step's match set (a few gathers, no per-rule Python);
    ``columns(rows)`` and ``conditions(rows)`` read the first ``rows`` rules back.
    Arrays handed out are views of the log's storage: a log that hands its arrays to
    a consumer that reads them later (rerun does) is not appended to afterwards.
    """

    def __init__(self, n_bits: int, rows: int = 4096) -> None:
        self.n_bits = n_bits
        self.rows = 0
        self._allocate(max(rows, 1), (n_bits + 63) // 64)  # pages are touched only when used

    def _allocate(self, rows: int, n_words: int) -> None:
        self._ints = np.empty((3, rows), dtype=np.int64)  # id, action, numerosity
        self._care = np.empty((rows, n_words), dtype=np.uint64)
        self._value = np.empty((rows, n_words), dtype=np.uint64)
        self._params = np.empty((3, rows))  # prediction, error, fitness

    def _grow(self, needed: int) -> None:
        rows = self.rows
        ints, care, value, params = self._ints, self._care, self._value, self._params
        self._allocate(max(needed, 2 * ints.shape[1]), care.shape[1])
        self._ints[:, :rows], self._params[:, :rows] = ints[:, :rows], params[:, :rows]
        self._care[:rows], self._value[:rows] = care[:rows], value[:rows]

    def append(self, view: MatchSetView) -> int:
        """Copy a match set in; returns the number of rules logged so far."""
        pop, rows = view.population, view.rows
        start = self.rows
        end = start + len(rows)
        if end > self._ints.shape[1]:
            self._grow(end)
        # Measured during runs: gathering the 2-D blocks into a new array and copying that
        # is quicker than gathering into the log's (strided) slices, and the other way round
        # for the condition words (mode="clip": the rows are valid, so numpy writes in place).
        self._ints[:, start:end] = pop.ints.take(rows, axis=1)
        self._params[:, start:end] = pop.params[:3].take(rows, axis=1)  # not the action set size
        pop.care.take(rows, axis=0, out=self._care[start:end], mode="clip")
        pop.value.take(rows, axis=0, out=self._value[start:end], mode="clip")
        self.rows = end
        return end

    def columns(self, rows: int | None = None) -> dict[str, np.ndarray]:
        """The first ``rows`` logged rules (all by default): id, action, numerosity,
        prediction, error, fitness (views, not copies)."""
        n = self.rows if rows is None else rows
        ids, actions, numerosity = self._ints[:, :n]
        prediction, error, fitness = self._params[:, :n]
        return {"id": ids, "action": actions, "numerosity": numerosity, "prediction": prediction, "error": error,
                "fitness": fitness}

    def conditions(self, rows: np.ndarray) -> np.ndarray:
        """The conditions of the given logged rules as (len(rows), n_bits) ASCII codes."""
        return conditions_to_chars(self._care[rows], self._value[rows], self.n_bits)
