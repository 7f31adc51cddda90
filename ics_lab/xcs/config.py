"""The parameters of XCS, named as in Butz & Wilson (2001), "An algorithmic description of XCS".

All defaults live here, in one place. Where the paper gives a range, the default is
the value Wilson used for Woods2 (1995) unless a comment says otherwise.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ics_lab.errors import ConfigError, did_you_mean

SELECTIONS = ("roulette", "tournament")
CROSSOVERS = ("two_point", "uniform")
GA_NICHES = ("action", "match")
GA_DELETIONS = ("after_both", "after_each_child")
TRUNCATIONS = ("forget", "bootstrap")
TAUGHT_CREDITS = ("action_set", "rule")


_NUMBERS = ("N", "beta", "alpha", "epsilon_0", "nu", "gamma", "theta_GA", "chi", "mu", "theta_del", "delta",
            "theta_sub", "P_hash", "p_I", "epsilon_I", "F_I", "p_explr", "tau", "fitness_reduction",
            "error_reduction", "tie_tolerance", "taught_margin", "taught_floor")


@dataclass(frozen=True)
class XCSConfig:
    """Parameters of one XCS learner (Butz & Wilson 2001 names).

    Beyond Butz & Wilson's names, choices of the algorithm where implementations differ:

    - ``ga_deletion``: when the GA makes room for its two children. ``after_both`` (the
      default, as XCSJava): both children are inserted (or subsumed by a parent), then
      DELETE FROM POPULATION runs until the population fits N, so neither a child nor a
      parent can be deleted before the second child is placed. ``after_each_child`` (Butz
      & Wilson 2001's RUN GA): DELETE FROM POPULATION after each child, so the first child,
      or a parent, may be deleted before the second child is placed; a parent deleted by
      then cannot subsume the second child (it is inserted instead). The default keeps
      earlier results identical. On Woods2 (no teacher, 20 seeds x 2000 problems) the two
      orders are alike: steps to food 4.68 and 4.23 at exploit problem 100, 1.93 and 1.78
      at 500, 1.686 both at 1000 and 2000, each within the other's 95% interval
      (docs/xcs.md has the table and the command).
    - ``truncation``: what a multi-step problem cut at a step limit (not at its goal) does
      with its last action set, which was paid r and waits for the next state's prediction
      (``XCS.end_problem``). ``forget`` (the default, as XCSJava): it is dropped, neither
      updated nor given its reward r. ``bootstrap``: it is updated toward r + gamma * max PA
      of the state reached, as at every other step, since that state still has a value
      (the cut is the experimenter's, not the environment's; a task says so with discount 1
      at its last step), and the GA may run in it. The default keeps earlier results
      identical; on Woods2 cut after 10 steps (20 seeds x 1000 problems, no teacher and the
      oracle) the two are alike, each within the other's 95% interval (docs/xcs.md has the
      table and the command).
    - ``tie_tolerance``: predictions within this fraction of the best one (relative to
      max(|best|, 1)) are ties, which a greedy step breaks at random. The fitness-weighted
      mean of equal predictions is not always exactly equal in floating point (three rules
      at p_I = 10 average to 10.000000000000002), so with 0 (exact comparison) rounding
      noise picks one of several untried actions, the same one at every visit: a greedy
      animat walks into the same rock until the step limit. 1e-9 is the default; the
      robot tasks set 0, the comparison their figures were measured with.
    - ``taught_credit``: what a taught step (``XCS.teach``) credits. ``action_set`` (the
      default): every rule of the match set that advocates the taught action, as any step.
      ``rule``: the taught rule alone. A general rule that advocates the taught action is
      then not paid for the teacher's moves, which are right where the rule is tested only
      by them (measured on Woods2: the teaching table of docs/woods2.md).
    - ``protect_taught``: a taught rule is not deleted while its experience is at most
      theta_del, the experience after which deletion trusts a rule's fitness (the default
      False deletes it like any rule).
    - ``ga_in_teaching``: whether the GA runs in a taught step's action set (default True,
      as in any step); False leaves the GA to the learner's own steps, so that no child is
      bred from the teacher's moves alone.
    - ``condense_after``: learning steps after which the GA only copies its parents: no crossover
      and no mutation, so that the best rules of each niche gather numerosity and the others
      are deleted (Wilson 1995's "condensation"; Kovacs 1996 used it to reach optimal
      populations). Covering goes on. The default 0 never condenses.
    - ``breed_taught``: whether taught rules may be GA parents (default True, as any rule).
      False leaves them out of every GA niche: the GA breeds from the learner's own rules
      only. A fully specific taught rule is accurate, so it is picked as a parent often, and
      its unmutated children are copies that join it (numerosity + 1): on Woods2 the taught
      rules grew from the 84 copies the teacher made to about 177 microclassifiers (22% of
      N=800) by problem 300, room and fitness the general rules needed (the teaching study
      of docs/woods2.md).
    - ``taught_margin``: how much evidence a greedy choice needs to leave a taught action. Where
      a taught rule matches, the greedy step takes the best action that taught rules advocate,
      unless another action's prediction is higher by more than ``taught_margin`` times the
      two actions' prediction errors added (each the fitness-weighted mean error of its
      advocates, as the prediction array weighs predictions; of tied actions, the smallest).
      Where a taught action ties with the best, the taught one is taken. 0 (the default) is the plain
      greedy choice; a large value (1e9) keeps the taught action wherever a taught rule
      matches. Only the choice changes: the payoff a step is updated with is still r + gamma
      * the best prediction. Without it a learner leaves what it was taught on the first
      small difference of predictions, and the states that choice leads to are ones the
      teacher never showed (docs/wall-following.md, teaching that is kept).
    - ``taught_floor``: copies of a taught rule that deletion leaves. 0 (the default) deletes
      taught copies like any; 1 keeps a taught rule's last copy, so that the teacher's advice
      for its state stays for ``taught_margin`` to weigh against the learner's own evidence.
      A rule of the learner's may still subsume it (an accurate, experienced, more general
      rule of the same action). Deletion weighs numerosity: without a floor the copies a
      teacher made go first once the learner's own rules fill the population, and where a
      state's last taught copy goes the learner's predictions choose there again, from the
      few updates the taught action left them (docs/wall-following.md).
    """

    N: int = 800  # maximum population size, in microclassifiers
    beta: float = 0.2  # learning rate of prediction, error, fitness, action set size
    alpha: float = 0.1  # accuracy fall-off for errors above epsilon_0
    epsilon_0: float = 10.0  # error below which a classifier is accurate (1% of 1000)
    nu: float = 5.0  # exponent of the accuracy function
    gamma: float = 0.71  # discount factor of multi-step payoff
    theta_GA: float = 25.0  # GA runs when the action set's mean time stamp is older than this
    chi: float = 0.8  # probability of crossover
    mu: float = 0.04  # probability of mutating one attribute (and the action)
    theta_del: int = 20  # experience after which low fitness raises the deletion vote
    delta: float = 0.1  # fraction of mean fitness below which the deletion vote grows
    theta_sub: int = 20  # experience a classifier needs to subsume others
    P_hash: float = 0.33  # probability of '#' at an attribute of a covering classifier
    p_I: float = 10.0  # initial prediction of a new classifier
    epsilon_I: float = 0.0  # initial prediction error
    F_I: float = 0.01  # initial fitness
    p_explr: float = 1.0  # probability of a random action in explore mode (1.0: pure random exploration)
    theta_mna: int | None = None  # minimum actions in a match set before covering; None: all actions
    doGASubsumption: bool = True
    doActionSetSubsumption: bool = True
    cover_without_learning: bool = False  # covering in steps without learning (exploit); off: they never change the population
    selection: str = "roulette"  # parent selection in the GA: roulette or tournament
    tau: float = 0.4  # tournament size as a fraction of the action set's numerosity
    crossover: str = "two_point"  # two_point or uniform
    ga_niche: str = "action"  # the GA runs in the action set or (ICS option) the match set
    ga_deletion: str = "after_both"  # deletion after both GA children, or after each (see the docstring)
    truncation: str = "forget"  # the last action set of a problem cut at its step limit: forget or bootstrap
    fitness_reduction: float = 0.1  # children's fitness is multiplied by this
    error_reduction: float = 0.25  # children's error is multiplied by this (as in XCSJava and xcslib)
    tie_tolerance: float = 1e-9  # predictions this close to the best (relative) are ties (see the docstring)
    taught_credit: str = "action_set"  # a taught step credits its action set, or the taught rule alone
    protect_taught: bool = False  # taught rules kept until their experience exceeds theta_del
    ga_in_teaching: bool = True  # the GA runs in taught steps' action sets too
    breed_taught: bool = True  # taught rules may be GA parents
    condense_after: int = 0  # learning steps after which the GA copies without crossover or mutation (0: never)
    taught_margin: float = 0.0  # errors by which another action must beat a taught one in a greedy choice (0: off)
    taught_floor: int = 0  # copies of a taught rule deletion leaves (0: deleted as any rule; 1: its last copy kept)

    def __post_init__(self) -> None:
        for name in _NUMBERS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"XCSConfig.{name}={value!r} is not a number: give a number")
            if not math.isfinite(value):
                raise ConfigError(f"XCSConfig.{name}={value!r} is not finite: give a finite number")
        for name in ("doGASubsumption", "doActionSetSubsumption", "cover_without_learning", "protect_taught",
                     "ga_in_teaching", "breed_taught"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"XCSConfig.{name}={getattr(self, name)!r} is invalid: use true or false")

        def check(name: str, ok: bool, rule: str) -> None:
            if not ok:
                raise ConfigError(
                    f"XCSConfig.{name}={getattr(self, name)!r} is invalid: {rule}"
                )

        check("N", isinstance(self.N, int) and self.N >= 1, "use an integer >= 1")
        for name in ("beta", "chi", "mu", "P_hash", "p_explr", "delta", "tau", "fitness_reduction", "error_reduction"):
            value = getattr(self, name)
            check(name, isinstance(value, (int, float)) and 0.0 <= value <= 1.0, "use a number in [0, 1]")
        check("beta", self.beta > 0.0, "use a learning rate in (0, 1]")
        check("tau", self.tau > 0.0, "use a tournament fraction in (0, 1]")
        check("gamma", 0.0 <= self.gamma < 1.0, "use a discount in [0, 1)")
        check("alpha", 0.0 < self.alpha <= 1.0, "use a number in (0, 1]")
        check("epsilon_0", self.epsilon_0 > 0.0, "use a positive error threshold")
        check("nu", self.nu > 0.0, "use a positive exponent")
        check("theta_GA", self.theta_GA >= 0.0, "use a number >= 0")
        check("theta_del", isinstance(self.theta_del, int) and self.theta_del >= 0, "use an integer >= 0")
        check("theta_sub", isinstance(self.theta_sub, int) and self.theta_sub >= 0, "use an integer >= 0")
        check("epsilon_I", self.epsilon_I >= 0.0, "use an error >= 0")
        check("F_I", self.F_I > 0.0, "use a positive initial fitness")
        check(
            "theta_mna",
            self.theta_mna is None or (isinstance(self.theta_mna, int) and not isinstance(self.theta_mna, bool)
                                       and self.theta_mna >= 1),
            "use None (all actions) or an integer >= 1",
        )
        check("selection", self.selection in SELECTIONS, f"use one of {', '.join(SELECTIONS)}")
        check("crossover", self.crossover in CROSSOVERS, f"use one of {', '.join(CROSSOVERS)}")
        check("ga_niche", self.ga_niche in GA_NICHES, f"use one of {', '.join(GA_NICHES)}")
        check("ga_deletion", self.ga_deletion in GA_DELETIONS, f"use one of {', '.join(GA_DELETIONS)}")
        check("truncation", self.truncation in TRUNCATIONS, f"use one of {', '.join(TRUNCATIONS)}")
        check("taught_credit", self.taught_credit in TAUGHT_CREDITS, f"use one of {', '.join(TAUGHT_CREDITS)}")
        check("condense_after", isinstance(self.condense_after, int) and not isinstance(self.condense_after, bool)
              and self.condense_after >= 0, "use an integer >= 0 (learning steps; 0: never condense)")
        check("taught_margin", self.taught_margin >= 0.0, "use a number >= 0 (0: the plain greedy choice; a large "
              "value such as 1e9 keeps a taught action wherever a taught rule matches)")
        check("taught_floor", isinstance(self.taught_floor, int) and self.taught_floor >= 0,
              "use an integer >= 0 (copies of a taught rule that deletion leaves; 0: deleted as any rule)")
        check("tie_tolerance", 0.0 <= self.tie_tolerance < 1.0, "use a number in [0, 1): 1e-9 treats rounding "
              "noise as ties, 0 compares exactly")

    def replace(self, **changes: object) -> XCSConfig:
        """A copy with some parameters changed; unknown names are a ConfigError."""
        known = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise ConfigError(
                f"unknown XCS parameter {unknown[0]!r}: {did_you_mean(unknown[0], sorted(known))}"
            )
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def from_dict(cls, values: dict) -> XCSConfig:
        return cls().replace(**values)
