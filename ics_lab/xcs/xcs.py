"""XCS, following Butz & Wilson (2001), "An algorithmic description of XCS".

The public loop is ``act(bits, explore) -> action`` then ``reward(r, terminal)``.
A multi-step problem pays the previous action set ``r + gamma * max PA`` when the
next match set is formed, and the last one ``r`` alone at its goal (``terminal``);
a problem cut at a step limit ends with ``end_problem(bits)``, which forgets the
last action set or bootstraps it from the state reached (``XCSConfig.truncation``).
A single-step problem calls ``reward(r, terminal=True)`` every step.
``teach(bits, action)`` inserts a rule for the input and executes the given action
through the same credit assignment (the ICS teaching mode).

Method names below follow the procedures of the algorithmic description:
generate match set (with covering), generate prediction array, select action,
update set, update fitness, action set subsumption, run GA, insert in
population, delete from population.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from ics_lab.errors import ConfigError, InputError, UsageError
from ics_lab.xcs.config import XCSConfig
from ics_lab.xcs.rules import MatchSetView
from ics_lab.xcs.population import (ACTION_SET_SIZE, ERROR, FITNESS, ORIGIN_CODE, PREDICTION, Population, bits_to_int,
                                    int_to_words)

if TYPE_CHECKING:
    from collections.abc import Iterable

    from ics_lab.xcs.records import ClassifierRecord
    from ics_lab.xcs.table import PopulationTable

_ENCODE_CACHE_LIMIT = 1 << 16
_TAUGHT = ORIGIN_CODE["taught"]


def inverse_power(x: np.ndarray, exponent: float) -> np.ndarray:
    """``x ** -exponent``, element by element with the C library's ``pow``.

    numpy computes a vector power with the CPU's vector maths where it has some (on a CPU with
    AVX-512, Intel's SVML), which rounds the last place otherwise than the C library in about 5%
    of cases, so a run's floats, and in time its decisions, depended on whether the CPU has
    AVX-512. The C library's ``pow`` is what numpy itself calls on every other CPU, so this
    gives the bits numpy gave there. (glibc takes other code for ``pow`` on a CPU without FMA,
    which may round a hard case otherwise: see docs/reproducibility.md.)
    """
    return np.array([math.pow(v, -exponent) for v in x.tolist()], dtype=float)


@dataclass(frozen=True)
class Cover:
    """A covering classifier: its condition, action, and initial parameters (None: p_I, epsilon_I, F_I)."""

    care: int
    value: int
    action: int
    prediction: float | None = None
    error: float | None = None
    fitness: float | None = None


class Coverer(Protocol):
    """Makes covering classifiers, and picks an action where nothing matches and nothing may be learned."""

    def cover(self, xcs: XCS, state: int, missing: np.ndarray) -> Cover:
        """A classifier matching ``state`` whose action is in ``missing``."""
        ...

    def suggest(self, xcs: XCS, state: int) -> int | None:
        """The action to take where no classifier matches in a step without learning (None: random)."""
        ...


class RandomCovering:
    """Wilson's covering: '#' with probability P_hash, else the input bit; a random missing action."""

    name = "random"

    def cover(self, xcs: XCS, state: int, missing: np.ndarray) -> Cover:
        care = xcs.random_mask(1.0 - xcs.config.P_hash)
        return Cover(care, state & care, int(missing[xcs.rng.integers(len(missing))]))

    def suggest(self, xcs: XCS, state: int) -> int | None:
        return None


@dataclass
class Step:
    """What the learner did at the last act() or teach(): read by sessions and recorders."""

    state: int  # the input as an integer (bit i = input bit i)
    match_set: np.ndarray  # slots
    action_set: np.ndarray  # slots
    prediction_array: np.ndarray  # NaN where no classifier advocates the action
    action: int
    chosen_by: str  # "learner" (greedy), "explore", "covering", "teacher"; where nothing matched
    # in a step without learning: the coverer's name if it suggested the action (e.g. "similar"), else "random"
    learn: bool
    ids: np.ndarray  # ids of the action set, to recognise slots reused later
    match_ids: np.ndarray  # ids of the match set
    version: int  # the population's version when the sets were formed


class XCS:
    """An XCS learning classifier system over fixed-length bit inputs and discrete actions.

    ``xcs = XCS(XCSConfig(N=800), n_actions=8, seed=0)``. The input length is fixed
    by ``n_bits`` or by the first input seen. ``seed`` may be an int or a
    ``numpy.random.Generator`` (all randomness comes from it).
    """

    def __init__(
        self,
        config: XCSConfig | None = None,
        n_actions: int = 2,
        *,
        n_bits: int | None = None,
        seed: int | np.random.Generator | None = None,
        coverer: Coverer | None = None,
    ) -> None:
        self.config = config if config is not None else XCSConfig()
        if not isinstance(n_actions, (int, np.integer)) or n_actions < 1:
            raise InputError(f"n_actions={n_actions!r} is invalid: use an integer >= 1")
        self.n_actions = int(n_actions)
        mna = self.config.theta_mna
        self.theta_mna = self.n_actions if mna is None else min(mna, self.n_actions)
        if self.config.N < self.theta_mna:
            raise ConfigError(
                f"XCSConfig.N={self.config.N} is smaller than theta_mna={self.theta_mna}: covering could never "
                "fill a match set; raise N or lower theta_mna"
            )
        self.rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        self.coverer: Coverer = coverer if coverer is not None else RandomCovering()
        self.time = 0  # actual time t: learning steps so far
        self.n_bits: int | None = None
        self.pop: Population | None = None
        self.last: Step | None = None  # the last act() or teach()
        # [A]-1 awaiting its payoff: action set and its ids, match set and its ids, input,
        # population version, reward.
        self._previous: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int, int, float] | None = None
        self._taught_ids: np.ndarray | None = None  # the ids of the last taught step's action set (ga_in_teaching)
        self._max_pa = 0.0
        self._no_advocate = np.full(self.n_actions, np.nan)  # a prediction array before division
        self._encode_cache: dict[tuple, tuple[int, np.ndarray]] = {}
        self._reward_pending = False
        if n_bits is not None:
            self._fix_length(int(n_bits))

    # -- inputs ---------------------------------------------------------------

    def _fix_length(self, n_bits: int) -> None:
        if n_bits < 1:
            raise InputError(f"n_bits={n_bits} is invalid: an input needs at least one bit")
        self.n_bits = n_bits
        # Room for N classifiers plus a few in flight; a very large N grows as needed.
        self.pop = Population(n_bits, min(self.config.N + 8, 4096))

    def encode(self, bits: object) -> tuple[int, np.ndarray]:
        """The input as an int and as packed words; checks its length and values once per distinct input."""
        arr = bits if isinstance(bits, np.ndarray) else np.asarray(bits)
        key = (arr.tobytes(), arr.dtype.str, arr.shape)
        hit = self._encode_cache.get(key)
        if hit is not None:
            return hit
        if arr.ndim != 1:
            raise InputError(f"bits must be a 1-D sequence of 0/1, got an array of shape {arr.shape}")
        if self.n_bits is not None and len(arr) != self.n_bits:
            raise InputError(
                f"expected {self.n_bits} bits, got {len(arr)}: every input of one learner has the same length"
            )
        if arr.dtype == bool:
            arr = arr.astype(np.uint8)
        if not np.issubdtype(arr.dtype, np.number) or not np.isin(arr, (0, 1)).all():
            raise InputError(f"bits must be 0 or 1, got {np.unique(arr)[:5].tolist()}")
        if self.n_bits is None:  # the first valid input fixes the length
            self._fix_length(len(arr))
        state = bits_to_int(arr.astype(np.uint8))
        hit = (state, int_to_words(state, self.pop.n_words))
        if len(self._encode_cache) >= _ENCODE_CACHE_LIMIT:
            self._encode_cache.clear()
        self._encode_cache[key] = hit
        return hit

    def _check_action(self, action: object) -> int:
        if not isinstance(action, (int, np.integer)) or not 0 <= action < self.n_actions:
            raise InputError(f"action {action!r} is out of range: use an integer in 0..{self.n_actions - 1}")
        return int(action)

    def random_mask(self, p_one: float) -> int:
        """An n_bits-wide int whose bits are 1 independently with probability p_one."""
        return bits_to_int(self.rng.random(self.n_bits) < p_one)

    def sparse_random_mask(self, p_one: float) -> int:
        """Same distribution as random_mask, drawn as a binomial count of distinct positions (fast for small p)."""
        k = int(self.rng.binomial(self.n_bits, p_one))
        if k == 0:
            return 0
        if k == 1:
            return 1 << int(self.rng.integers(self.n_bits))
        mask = 0
        for i in self.rng.choice(self.n_bits, size=k, replace=False):
            mask |= 1 << int(i)
        return mask

    # -- the performance component --------------------------------------------

    def act(self, bits: object, explore: bool = True, learn: bool | None = None) -> int:
        """Choose an action for the input; ``learn`` (default: ``explore``) turns learning on for this step."""
        learn = explore if learn is None else learn
        state, words = self._begin_step(bits, learn)
        if learn or self.config.cover_without_learning:
            match_set, actions = self._generate_match_set(state, words)
        else:  # a step without learning leaves the population as it is: no covering
            match_set = self.pop.match(words)
            actions = self.pop.action[match_set]
        pa = self._prediction_array(match_set, actions)
        action, chosen_by = self._select_action(pa, explore, match_set, actions)
        if chosen_by == "random":
            suggested = self.coverer.suggest(self, state)
            if suggested is not None and not 0 <= int(suggested) < self.n_actions:
                raise UsageError(f"coverer {getattr(self.coverer, 'name', type(self.coverer).__name__)!r} suggested "
                                 f"action {suggested}; suggest one of 0..{self.n_actions - 1} or None")
            if suggested is not None:
                action, chosen_by = suggested, getattr(self.coverer, "name", "suggested")
        if self.pop.version != self._version_before_matching:
            advocates = self.pop.id[match_set[actions == action]]
            if advocates.max(initial=-1) >= self._first_new_id:
                chosen_by = "covering"  # the action exists only because covering made it
        return self._finish_step(state, match_set, actions, pa, action, chosen_by, learn)

    def teach(
        self,
        bits: object,
        action: object,
        *,
        condition: tuple[int, int] | None = None,
        prediction: float | None = None,
        error: float | None = None,
        fitness: float | None = None,
        learn: bool = True,
    ) -> int:
        """Insert the rule (input -> action) macro-style and execute the action (ICS teaching mode).

        Teaching always inserts the rule; ``learn=False`` only skips crediting the action.

        ``condition`` is (care, value) as ints and must match the input; by default
        the rule is fully specific. Initial parameters default to p_I, epsilon_I, F_I.
        Returns the slot of the taught rule (its numerosity went up by one if it existed),
        or -1 in the rare case that deletion removed it at once.
        """
        action = self._check_action(action)
        if self._reward_pending:
            raise UsageError("act() or teach() called twice without reward() in between: pay each action")
        state, _ = self.encode(bits)
        care, value = condition if condition is not None else (self.pop.full_mask, state)
        if care < 0 or care & ~self.pop.full_mask:
            raise InputError(f"the taught condition has bits beyond the {self.n_bits} input bits")
        if (state ^ value) & care:
            raise InputError("the taught condition does not match the taught input")
        state, words = self._begin_step(bits, learn)
        slot = self.insert(
            care,
            value & care,
            action,
            prediction=self.config.p_I if prediction is None else prediction,
            error=self.config.epsilon_I if error is None else error,
            fitness=self.config.F_I if fitness is None else fitness,
            origin="taught",
        )
        taught_id = int(self.pop.id[slot])
        self._delete_until_full()
        match_set = self.pop.match(words)
        actions = self.pop.action[match_set]
        pa = self._prediction_array(match_set, actions)
        advocated = pa[~np.isnan(pa)]
        self._max_pa = float(advocated.max()) if advocated.size else 0.0  # pays [A]-1 like act() does
        self._finish_step(state, match_set, actions, pa, action, "teacher", learn)
        alive = self.pop.id[slot] == taught_id  # learning the previous step may have deleted it
        if self.config.taught_credit == "rule":  # the taught rule alone is paid for this step
            step = self.last
            keep = step.action_set[step.ids == taught_id] if alive else step.action_set[:0]
            self.last = dataclasses.replace(step, action_set=keep, ids=self.pop.id[keep])
        if not self.config.ga_in_teaching:  # _learn knows this step's action set by its ids array
            self._taught_ids = self.last.ids
        return slot if alive else -1

    def reward(self, r: float, terminal: bool) -> None:
        """Pay the last action; ``terminal``: the problem ended at its goal (the action set is
        updated toward r alone; always True in single-step problems). Otherwise the action set
        waits for the next step's prediction, or for ``end_problem`` if the problem is cut."""
        if not self._reward_pending:
            raise UsageError("reward() must follow act() or teach(): there is no action to pay")
        try:
            r = float(r)
        except (TypeError, ValueError):
            raise InputError(f"reward {r!r} is not a number") from None
        if not np.isfinite(r):
            raise InputError(f"reward {r!r} is not a finite number")
        self._reward_pending = False
        step = self.last
        if not step.learn:
            if terminal:
                self._previous = None
            return
        if terminal:
            self._learn(step.action_set, step.ids, step.match_set, step.match_ids, step.state, step.version, r)
            self._previous = None
        else:
            self._previous = (step.action_set, step.ids, step.match_set, step.match_ids, step.state,
                              step.version, r)

    def end_problem(self, bits: object | None = None) -> None:
        """Close a problem that stopped without reaching its goal (cut at a step limit).

        Its last action set was paid r by ``reward(r, terminal=False)`` and waits for the
        prediction of the next state, which no act() will form. ``config.truncation`` says
        what happens to it: ``forget`` (the default) drops it, not updated and its r not
        credited; ``bootstrap`` updates it toward r + gamma * max PA(``bits``), ``bits``
        being the state the last action reached, as the next step would have (PA from the
        classifiers matching that state, without covering: where none matches there is no
        estimate, and no update), and runs the GA in it. ``bits`` is needed only then.
        """
        previous = self._previous
        if previous is not None and self.config.truncation == "bootstrap" and bits is None:
            raise UsageError("end_problem() with truncation='bootstrap' needs the state the last action reached: "
                             "pass end_problem(bits), or set truncation='forget'")
        self._previous = None
        self._reward_pending = False
        if previous is None or self.config.truncation != "bootstrap":
            return
        _, words = self.encode(bits)
        match_set = self.pop.match(words)
        if match_set.size == 0:
            return
        pa = self._prediction_array(match_set, self.pop.action[match_set])
        action_set, ids, prev_match, prev_match_ids, state, version, r = previous
        self._learn(action_set, ids, prev_match, prev_match_ids, state, version,
                    r + self.config.gamma * float(np.nanmax(pa)))

    # -- step plumbing ---------------------------------------------------------

    def _begin_step(self, bits: object, learn: bool) -> tuple[int, np.ndarray]:
        if self._reward_pending:
            raise UsageError("act() or teach() called twice without reward() in between: pay each action")
        state, words = self.encode(bits)
        if learn:
            self.time += 1
        self._version_before_matching = self.pop.version
        self._first_new_id = self.pop.next_id
        return state, words

    def _finish_step(
        self, state: int, match_set: np.ndarray, actions: np.ndarray, pa: np.ndarray,
        action: int, chosen_by: str, learn: bool,
    ) -> int:
        pop = self.pop
        action_set = match_set[actions == action]
        action_ids, match_ids = pop.id[action_set], pop.id[match_set]
        if not learn:
            self._previous = None  # a step without learning breaks the payoff chain
        elif self._previous is not None:
            prev_set, prev_ids, prev_match, prev_match_ids, prev_state, prev_version, prev_reward = self._previous
            version = pop.version
            self._learn(prev_set, prev_ids, prev_match, prev_match_ids, prev_state, prev_version,
                        prev_reward + self.config.gamma * self._max_pa)
            self._previous = None
            if pop.version != version:  # learning may have removed members (and refilled their slots)
                keep = pop.id[action_set] == action_ids
                action_set, action_ids = action_set[keep], action_ids[keep]
                keep = pop.id[match_set] == match_ids
                match_set, match_ids = match_set[keep], match_ids[keep]
        self.last = Step(state, match_set, action_set, pa, action, chosen_by, learn,
                         action_ids, match_ids, pop.version)
        self._reward_pending = True
        return action

    def _learn(self, action_set: np.ndarray, ids: np.ndarray, match_set: np.ndarray, match_ids: np.ndarray,
               state: int, version: int, payoff: float) -> None:
        """UPDATE SET then RUN GA on an action set formed when the population had ``version``."""
        pop = self.pop
        if pop.version != version:  # drop members deleted since (their slots may hold others now)
            action_set = action_set[pop.id[action_set] == ids]
            match_set = match_set[pop.id[match_set] == match_ids]
        if action_set.size == 0:
            return
        self._update_set(action_set, payoff)
        if ids is not self._taught_ids:  # a taught step's action set runs no GA without ga_in_teaching
            self._run_ga(action_set, match_set, state)

    def _generate_match_set(self, state: int, words: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """GENERATE MATCH SET with covering: the match set's slots and their actions."""
        pop = self.pop
        while True:
            match_set = pop.match(words)
            actions = pop.action[match_set]
            counts = np.bincount(actions, minlength=self.n_actions)
            if np.count_nonzero(counts) >= self.theta_mna:
                return match_set, actions
            missing = (counts == 0).nonzero()[0]
            cover = self._checked(self.coverer.cover(self, state, missing), state, missing)
            cfg = self.config
            pop.add(
                cover.care, cover.value & cover.care, cover.action,
                prediction=cfg.p_I if cover.prediction is None else cover.prediction,
                error=cfg.epsilon_I if cover.error is None else cover.error,
                fitness=cfg.F_I if cover.fitness is None else cover.fitness,
                time_stamp=self.time, origin="covering",
            )
            self._delete_until_full()

    def _checked(self, cover: Cover, state: int, missing: np.ndarray) -> Cover:
        """``cover`` if the learner can add it for ``state``: its condition specifies input bits
        only and matches the input, and its action is one of the ``missing`` ones; covering
        goes on until the match set has enough actions, so any other rule would make it cover
        forever. Otherwise a UsageError naming the coverer."""
        name = getattr(self.coverer, "name", type(self.coverer).__name__)
        care, value, action = int(cover.care), int(cover.value), int(cover.action)
        if care < 0 or value < 0 or (self.n_bits is not None and care >> self.n_bits):
            raise UsageError(f"coverer {name!r} made a condition outside the input's {self.n_bits} bits (care mask "
                             f"{care:#x}); a covering condition may only specify input bits")
        if (state ^ value) & care:
            raise UsageError(f"coverer {name!r} made a rule that does not match the input it covers (specified bits "
                             f"{(state ^ value) & care:#x} differ): the learner would cover forever; a covering rule's "
                             "condition must match the input (value = input & care)")
        if action not in missing.tolist():
            raise UsageError(f"coverer {name!r} made a rule for action {action}, which the match set already has or "
                             f"which does not exist: the learner would cover forever; cover one of the missing "
                             f"actions {missing.tolist()}")
        return cover

    def _prediction_array(self, match_set: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """GENERATE PREDICTION ARRAY: fitness-weighted mean prediction per action, NaN where none."""
        q = self.pop.params[:, match_set]
        fitness = q[FITNESS]
        fsa = np.bincount(actions, weights=fitness, minlength=self.n_actions)
        weighted = np.bincount(actions, weights=q[PREDICTION] * fitness, minlength=self.n_actions)
        # Fitness is positive for every live classifier, so fsa > 0 exactly where an action is advocated.
        return np.divide(weighted, fsa, out=self._no_advocate.copy(), where=fsa > 0)

    def _select_action(self, pa: np.ndarray, explore: bool, match_set: np.ndarray,
                       actions: np.ndarray) -> tuple[int, str]:
        values = pa.tolist()  # a handful of actions: plain Python beats numpy calls here
        valid = [a for a, v in enumerate(values) if v == v]  # v != v only for NaN
        if not valid:  # nothing matches and nothing was covered: a uniformly random action
            self._max_pa = 0.0
            return int(self.rng.integers(self.n_actions)), "random"
        best_value = max(values[a] for a in valid)
        self._max_pa = best_value
        if explore and self.rng.random() < self.config.p_explr:
            return valid[int(self.rng.integers(len(valid)))], "explore"
        best = self._greedy(values, valid, best_value, match_set, actions)
        if len(best) == 1:
            return best[0], "learner"
        return best[int(self.rng.integers(len(best)))], "learner"

    def _greedy(self, values: list[float], valid: list[int], best_value: float, match_set: np.ndarray,
                actions: np.ndarray) -> list[int]:
        """The actions a greedy step chooses among: the best and its ties, or, with
        ``config.taught_margin``, the best of the taught rules' actions unless another action
        is better by more than the margin (XCSConfig)."""
        best = self._tied(values, valid, best_value)
        margin = self.config.taught_margin
        if not margin or not match_set.size:
            return best
        taught = self.pop.origin[match_set] == _TAUGHT
        if not taught.any():
            return best
        kept = sorted({int(a) for a in actions[taught]})
        kept_best = self._tied(values, kept, max(values[a] for a in kept))
        if set(best) & set(kept_best):
            return kept_best
        errors = self._error_array(match_set, actions)
        own = kept_best[0]
        least = min(errors[b] for b in best)  # the tied best actions predict alike: the surest of them
        if values[best[0]] - values[own] <= margin * (least + min(errors[a] for a in kept_best)):
            return kept_best
        return best

    def _error_array(self, match_set: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """The fitness-weighted mean prediction error per action (as the prediction array
        weighs predictions), NaN where none advocates it."""
        q = self.pop.params[:, match_set]
        fitness = q[FITNESS]
        fsa = np.bincount(actions, weights=fitness, minlength=self.n_actions)
        weighted = np.bincount(actions, weights=q[ERROR] * fitness, minlength=self.n_actions)
        return np.divide(weighted, fsa, out=self._no_advocate.copy(), where=fsa > 0)

    def _tied(self, values: list[float], valid: list[int], best_value: float) -> list[int]:
        """The actions of ``valid`` whose prediction ties with ``best_value`` (within
        ``config.tie_tolerance``, relative to max(|best|, 1))."""
        tolerance = self.config.tie_tolerance
        if not tolerance:
            return [a for a in valid if values[a] == best_value]
        floor = best_value - tolerance * max(abs(best_value), 1.0)
        return [a for a in valid if values[a] >= floor]

    def best_actions(self, pa: np.ndarray) -> list[int]:
        """The best actions of the prediction array ``pa``, with every one that ties with it;
        empty where no action is advocated. A greedy step chooses among these unless
        ``config.taught_margin`` keeps a taught action (``greedy_actions``)."""
        values = pa.tolist()
        valid = [a for a, v in enumerate(values) if v == v]  # v != v only for NaN
        return self._tied(values, valid, max(values[a] for a in valid)) if valid else []

    def greedy_actions(self, bits: object) -> list[int]:
        """The actions a greedy step chooses among (uniformly) for an input, without covering or
        learning: the best of the prediction array with its ties, or the taught action that
        ``config.taught_margin`` keeps; empty where no rule matches."""
        _, words = self.encode(bits)
        match_set = self.pop.match(words)
        actions = self.pop.action[match_set]
        values = self._prediction_array(match_set, actions).tolist()
        valid = [a for a, v in enumerate(values) if v == v]
        if not valid:
            return []
        return self._greedy(values, valid, max(values[a] for a in valid), match_set, actions)

    def prediction_array(self, bits: object) -> np.ndarray:
        """The prediction array for an input, without covering or learning (NaN: no advocate)."""
        _, words = self.encode(bits)
        match_set = self.pop.match(words)
        return self._prediction_array(match_set, self.pop.action[match_set])

    def match_set_view(self) -> MatchSetView:
        """The match set of the last act() or teach(), as the population holds it now (rules
        deleted since the step are left out): for recorders, valid until the next change of
        the population (the step's reward)."""
        step = self.last
        if step is None:
            raise UsageError("match_set_view() needs a step first: call act() or teach()")
        rows = step.match_set
        if self.pop.version != step.version:  # classifiers deleted since the match set was formed
            rows = rows[self.pop.id[rows] == step.match_ids]
        return MatchSetView(self.pop, rows)

    def match_set(self, bits: object) -> np.ndarray:
        """Slots of the classifiers matching an input, without covering."""
        _, words = self.encode(bits)
        return self.pop.match(words)

    # -- the reinforcement component --------------------------------------------

    def _update_set(self, action_set: np.ndarray, payoff: float) -> None:
        """UPDATE SET with the MAM technique, then UPDATE FITNESS and action set subsumption."""
        pop, cfg = self.pop, self.config
        q = pop.params[:, action_set]
        exp = pop.experience[action_set] + 1
        pop.experience[action_set] = exp
        # MAM: average the first 1/beta updates, then a fixed learning rate.
        rate = np.maximum(1.0 / exp, cfg.beta)
        p = q[PREDICTION]
        diff = payoff - p  # prediction and error both use the prediction before this payoff
        p += rate * diff
        e = q[ERROR]
        e += rate * (np.abs(diff) - e)
        numerosity = pop.numerosity[action_set]
        size = q[ACTION_SET_SIZE]
        size += rate * (numerosity.sum() - size)
        # UPDATE FITNESS: accuracy relative to the action set, numerosity-weighted.
        kappa = np.where(
            e < cfg.epsilon_0, 1.0, cfg.alpha * inverse_power(np.maximum(e, cfg.epsilon_0) * (1.0 / cfg.epsilon_0), cfg.nu)
        )
        relative = kappa * numerosity
        relative *= 1.0 / relative.sum()
        f = q[FITNESS]
        f += cfg.beta * (relative - f)
        pop.params[:, action_set] = q
        if cfg.doActionSetSubsumption:
            self._action_set_subsumption(action_set)

    def _could_subsume(self, slots: np.ndarray) -> np.ndarray:
        pop = self.pop
        return (pop.experience[slots] > self.config.theta_sub) & (pop.error[slots] < self.config.epsilon_0)

    def _action_set_subsumption(self, action_set: np.ndarray) -> None:
        pop = self.pop
        able = action_set[self._could_subsume(action_set)]
        if able.size == 0:
            return
        spec = pop.specificity(able)
        most_general = able[spec == spec.min()]
        # Among equally general subsumers, Butz & Wilson replace the candidate by a coin flip as
        # they scan (which favours later ones when three or more tie); we choose uniformly.
        cl = int(most_general[self.rng.integers(len(most_general))]) if len(most_general) > 1 else int(most_general[0])
        others = action_set[action_set != cl]
        if others.size == 0:
            return
        if pop.n_words == 1:
            c_care, c_value = pop._care1[cl], pop._value1[cl]
            care, value = pop._care1[others], pop._value1[others]
            general = ((c_care & ~care) == 0) & (((c_value ^ value) & c_care) == 0)
        else:
            c_care, c_value = pop.care[cl], pop.value[cl]
            care, value = pop.care[others], pop.value[others]
            general = (((c_care & ~care) == 0) & (((c_value ^ value) & c_care) == 0)).all(axis=1)
        general &= pop.specificity(others) > pop.specificity(np.array([cl]))[0]
        for slot in others[general]:
            pop.add_numerosity(cl, int(pop.numerosity[slot]))
            pop.remove(int(slot))

    # -- the discovery component ------------------------------------------------

    def _run_ga(self, action_set: np.ndarray, match_set: np.ndarray, state: int) -> None:
        pop, cfg = self.pop, self.config
        niche = match_set if cfg.ga_niche == "match" else action_set
        if not cfg.breed_taught:  # the GA breeds from the learner's own rules only
            niche = niche[pop.origin[niche] != _TAUGHT]
        if cfg.doActionSetSubsumption:  # subsumption may have emptied slots of the niche
            niche = niche[pop.alive[niche]]
        if niche.size == 0:
            return
        numerosity = pop.numerosity[niche]
        mean_stamp = float(np.dot(pop.time_stamp[niche], numerosity)) / float(numerosity.sum())
        if self.time - mean_stamp <= cfg.theta_GA:
            return
        pop.time_stamp[niche] = self.time
        parent1, parent2 = self._select_parents(niche)
        children = []
        for parent in (parent1, parent2):
            care, value = pop.condition_int(parent)
            children.append(
                [care, value, int(pop.action[parent]), float(pop.prediction[parent]),
                 float(pop.error[parent]), float(pop.fitness[parent]), float(pop.action_set_size[parent])]
            )
        c1, c2 = children
        condensing = 0 < cfg.condense_after < self.time  # copies only (config: condense_after)
        if not condensing and self.rng.random() < cfg.chi:
            self._crossover(c1, c2)
            c1[3:6] = c2[3:6] = [(a + b) / 2.0 for a, b in zip(c1[3:6], c2[3:6])]
        for child in children:
            child[4] *= cfg.error_reduction
            child[5] *= cfg.fitness_reduction
            if not condensing:
                self._mutate(child, state)
        # cfg.ga_deletion: "after_both" deletes once both children are placed (parents stay alive
        # until then); "after_each_child" (Butz & Wilson's order) after each, so a parent may be
        # gone (its slot freed, or reused) when the second child is placed: it then cannot subsume.
        each = cfg.ga_deletion == "after_each_child"
        parents = ((parent1, int(pop.id[parent1])), (parent2, int(pop.id[parent2])))
        for child in children:
            care, value, action, prediction, error, fitness, action_set_size = child
            subsumer = -1
            if cfg.doGASubsumption:
                subsumer = next((p for p, pid in parents if (not each or pop.id[p] == pid)
                                 and self._does_subsume(p, care, value, action)), -1)
            if subsumer >= 0:
                pop.add_numerosity(subsumer, 1)
            else:
                self.insert(care, value, action, prediction=prediction, error=error, fitness=fitness,
                            action_set_size=action_set_size, origin="ga")
            if each:
                self._delete_until_full()
        if not each:
            self._delete_until_full()

    def _select_parents(self, niche: np.ndarray) -> tuple[int, int]:
        """SELECT OFFSPRING twice: roulette wheel on fitness, or tournament."""
        pop = self.pop
        if self.config.selection == "roulette":
            cum = np.cumsum(pop.fitness[niche])
            picks = np.searchsorted(cum, self.rng.random(2) * cum[-1], side="right")
            np.minimum(picks, len(niche) - 1, out=picks)  # guards the float edge choice == total
            return int(niche[picks[0]]), int(niche[picks[1]])
        return self._tournament(niche), self._tournament(niche)

    def _tournament(self, niche: np.ndarray) -> int:
        """Butz, Sastry & Goldberg (2003): each microclassifier of the niche enters with
        probability tau; the best fitness per microclassifier wins."""
        pop = self.pop
        numerosity = pop.numerosity[niche]
        entrants = self.rng.binomial(numerosity, self.config.tau)
        while not entrants.any():
            entrants = self.rng.binomial(numerosity, self.config.tau)
        micro_fitness = np.where(entrants > 0, pop.fitness[niche] / numerosity, -np.inf)
        best = (micro_fitness == micro_fitness.max()).nonzero()[0]
        return int(niche[best[0] if len(best) == 1 else best[self.rng.integers(len(best))]])

    def _crossover(self, c1: list, c2: list) -> None:
        n = self.n_bits
        if self.config.crossover == "two_point":
            x = int(self.rng.random() * (n + 1))
            y = int(self.rng.random() * (n + 1))
            if x > y:
                x, y = y, x
            mask = ((1 << y) - 1) ^ ((1 << x) - 1)
        else:
            mask = self.random_mask(0.5)
        for k in (0, 1):
            a, b = c1[k], c2[k]
            swap = (a ^ b) & mask
            c1[k], c2[k] = a ^ swap, b ^ swap

    def _mutate(self, child: list, state: int) -> None:
        """Niche mutation: a mutated attribute flips between '#' and the input's bit."""
        mask = self.sparse_random_mask(self.config.mu)
        care, value = child[0], child[1]
        if mask:
            full = self.pop.full_mask
            new_care = care ^ mask
            child[0] = new_care
            child[1] = ((value & ~mask) | (state & mask & ~care)) & new_care & full
        if self.n_actions > 1 and self.rng.random() < self.config.mu:
            other = int(self.rng.integers(self.n_actions - 1))
            child[2] = other + (other >= child[2])

    def _does_subsume(self, slot: int, care: int, value: int, action: int) -> bool:
        pop = self.pop
        if int(pop.action[slot]) != action:
            return False
        if not (pop.experience[slot] > self.config.theta_sub and pop.error[slot] < self.config.epsilon_0):
            return False
        g_care, g_value, _ = pop.keys[slot]
        return (g_care & ~care) == 0 and ((g_value ^ value) & g_care) == 0 and g_care.bit_count() < care.bit_count()

    # -- population bookkeeping ---------------------------------------------------

    def insert(
        self,
        care: int,
        value: int,
        action: int,
        *,
        prediction: float,
        error: float,
        fitness: float,
        origin: str,
        action_set_size: float = 1.0,
    ) -> int:
        """INSERT IN POPULATION: an identical classifier gains one numerosity, else a new one is added.

        Does not delete: callers delete until the population fits N.
        """
        pop = self.pop
        slot = pop.find(care, value, action)
        if slot >= 0:
            pop.add_numerosity(slot, 1)
            return slot
        return pop.add(
            care, value, action,
            prediction=prediction, error=error, fitness=fitness, time_stamp=self.time, origin=origin,
            action_set_size=action_set_size,
        )

    def _delete_until_full(self) -> None:
        pop, cfg = self.pop, self.config
        while pop.micro_size > cfg.N:
            numerosity = pop.numerosity
            fitness = pop.fitness
            mean_fitness = fitness.sum() / pop.micro_size
            vote = pop.action_set_size * numerosity
            # A low micro fitness F/n < delta * mean raises the vote by mean / (F/n).
            weak = ((fitness < (cfg.delta * mean_fitness) * numerosity) & (pop.experience > cfg.theta_del)).nonzero()[0]
            if weak.size:
                vote[weak] *= mean_fitness * numerosity[weak] / np.maximum(fitness[weak], 1e-300)
            if cfg.protect_taught:  # taught rules stay until deletion may judge their fitness
                vote[(pop.origin == _TAUGHT) & (pop.experience <= cfg.theta_del)] = 0.0
            floor = None
            if cfg.taught_floor:  # a taught rule keeps its last taught_floor copies
                floor = (pop.origin == _TAUGHT) & (numerosity <= cfg.taught_floor)
                vote[floor] = 0.0
            cum = np.cumsum(vote, out=vote)
            if cum[-1] <= 0.0:  # every vote is zero (no action set seen yet): uniform over microclassifiers
                weights = numerosity.astype(float)
                if floor is not None and weights[~floor].sum() > 0.0:  # but for the floor, while others remain
                    weights[floor] = 0.0
                cum = np.cumsum(weights)
            choice = self.rng.random() * cum[-1]
            slot = int(np.searchsorted(cum, choice, side="right"))
            pop.add_numerosity(slot, -1)

    # -- reading and storing ------------------------------------------------------

    @property
    def population(self) -> PopulationTable:
        """The population as a printable table (see PopulationTable)."""
        from ics_lab.xcs.table import PopulationTable

        return PopulationTable(self)

    def insert_records(self, records: Iterable[ClassifierRecord], keep_time_stamps: bool = False) -> list[int]:
        """Insert classifier records (named, validated rules: ``ics_lab.xcs.records``) as new
        macroclassifiers; returns their slots. A bad record changes nothing."""
        from ics_lab.xcs.records import insert_records

        return insert_records(self, records, keep_time_stamps)

    def save(self, path: str | os.PathLike) -> None:
        from ics_lab.xcs.storage import save

        save(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike, seed: int | np.random.Generator | None = None, coverer: Coverer | None = None) -> XCS:
        from ics_lab.xcs.storage import load

        return load(path, seed=seed, coverer=coverer)
