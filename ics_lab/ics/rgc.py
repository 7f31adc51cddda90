"""The Rule Generation Component: a classifier from each teaching.

The teacher's action for the current input becomes a classifier. If one with
the identical condition and action exists, its numerosity goes up by one;
otherwise the new one is inserted (macroclassifier style, the seed's section
4.3). The learner then executes the taught action and credits it like any
action set (the Reinforcement Component), which ``XCS.teach`` does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ics_lab.errors import ConfigError
from ics_lab.xcs import XCS

CONDITIONS = ("specific", "general")


@dataclass(frozen=True)
class RuleGeneration:
    """How taught rules are made.

    condition: ``specific`` (every bit as sensed) or ``general`` (each bit '#'
        with probability P_hash, like covering).
    prediction, error, fitness: initial parameters of a new taught rule; None
        means the learner's p_I, epsilon_I, F_I.

    Fully specific conditions were chosen by measurement on Woods2 (see the
    teaching defaults of docs/ics.md); runs give taught rules the task's top reward as
    their initial prediction.
    """

    condition: str = "specific"
    prediction: float | None = None
    error: float | None = None
    fitness: float | None = None

    def __post_init__(self) -> None:
        if self.condition not in CONDITIONS:
            raise ConfigError(f"taught condition {self.condition!r} is invalid: use one of {', '.join(CONDITIONS)}")
        for name in ("prediction", "error", "fitness"):
            value = getattr(self, name)
            if value is not None and not math.isfinite(value):
                raise ConfigError(f"taught {name} {value} is not finite: give a finite number")
        if self.fitness is not None and self.fitness <= 0:
            raise ConfigError(f"taught fitness {self.fitness} is invalid: use a positive number")
        if self.error is not None and self.error < 0:
            raise ConfigError(f"taught error {self.error} is invalid: use a number >= 0")

    def teach(self, xcs: XCS, bits: object, action: int) -> tuple[int, bool]:
        """Make the taught rule, insert it and execute the action: (slot, inserted as new)."""
        state, _ = xcs.encode(bits)
        full = xcs.pop.full_mask
        care = full if self.condition == "specific" else xcs.random_mask(1.0 - xcs.config.P_hash)
        existed = xcs.pop.find(care, state & care, int(action)) >= 0
        slot = xcs.teach(
            bits, action, condition=(care, state & care),
            prediction=self.prediction, error=self.error, fitness=self.fitness,
        )
        return slot, not existed
