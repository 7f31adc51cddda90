"""Autonomous-mode covering of the ICS: a new rule built from the most similar stored rule.

The seed's autonomous mode: "if there is no rule to match input, perform a new
rule generated from any other rules"; the system "finds a similar stored rule
and executes it". Similarity is the Hamming distance between a rule's
condition and the input, counted on the rule's specified bits. When nothing
matches, the nearest rule (ties broken uniformly)
gives its action, its parameters and its condition, with the mismatching bits
set to the input's, so the new rule matches the input and keeps its parent's
generality. In a step without learning nothing is inserted: the nearest rule's
action is just performed. Where some rules match but actions are missing
(theta_mna), and in an empty population, Wilson's random covering fills in.

The learner checks every covering rule (``XCS._checked``): one that does not match
the input, or advocates an action the match set already has, would make it cover
forever, and is an error naming the coverer.
"""

from __future__ import annotations

import numpy as np

from ics_lab.xcs import XCS, Cover, RandomCovering
from ics_lab.xcs.population import int_to_words


class SimilarityCovering:
    name = "similar"

    def __init__(self) -> None:
        self._random = RandomCovering()

    def _nearest(self, xcs: XCS, state: int) -> int | None:
        pop = xcs.pop
        candidates = pop.slots()
        if candidates.size == 0:
            return None
        words = int_to_words(state, pop.n_words)
        distance = np.bitwise_count((pop.value[candidates] ^ words) & pop.care[candidates]).sum(axis=1)
        nearest = candidates[distance == distance.min()]
        return int(nearest[xcs.rng.integers(len(nearest))]) if len(nearest) > 1 else int(nearest[0])

    def cover(self, xcs: XCS, state: int, missing: np.ndarray) -> Cover:
        if len(missing) == xcs.n_actions:  # nothing matches
            slot = self._nearest(xcs, state)
            if slot is not None:
                pop = xcs.pop
                care, _, action = pop.keys[slot]
                return Cover(care, state & care, action, float(pop.prediction[slot]), float(pop.error[slot]),
                             float(pop.fitness[slot]) / float(pop.numerosity[slot]))
        return self._random.cover(xcs, state, missing)

    def suggest(self, xcs: XCS, state: int) -> int | None:
        slot = self._nearest(xcs, state)
        return None if slot is None else int(xcs.pop.action[slot])


# The coverers by name: --covering, and the name a saved population records.
COVERINGS = {cls.name: cls for cls in (RandomCovering, SimilarityCovering)}
