"""Where the XCS learner's time goes, step by step, on the Woods2 protocol of woods2_speed.py.

Each phase of a learning step is timed on its own: encoding the input, matching,
covering (with the deletions it causes), the prediction array, action selection, the
step's bookkeeping, the update of the action set, subsumption, the GA (without the
deletions it causes) and deletion. A phase's time is exclusive: the time of the phases
it calls is not counted in its own. The rest of the learner's time (the public calls'
checks and plumbing) is "other". Prints, per phase, its calls per step (explore and exploit), its
microseconds per call and per step, and its share of the learner's time; then the
learner's time per step uninstrumented (a second run of the same seed), so the timers'
own cost can be read off.

    python benchmarks/learner_profile.py [--pairs 2000] [--seed 0]
    python benchmarks/learner_profile.py --without-avx512        (numpy as on a CPU without AVX-512)
    python benchmarks/learner_profile.py --N 400,800,1600,3200,6400   (the cost per step against N)
    python benchmarks/learner_profile.py --baseline REV [--turns 5]

``--without-avx512`` sets NPY_DISABLE_CPU_FEATURES before numpy is imported (it runs the
benchmark again in a fresh process), so that both CPU cases can be measured on one machine.
"""

from __future__ import annotations

import os
import sys

import _one_thread  # noqa: I001  (one thread per process: before numpy)

AVX512 = "X86_V4 AVX512_ICL AVX512_SPR"
if "--without-avx512" in sys.argv[1:] and os.environ.get("NPY_DISABLE_CPU_FEATURES") != AVX512:
    os.environ["NPY_DISABLE_CPU_FEATURES"] = AVX512  # read once, when numpy is first imported
    os.execv(sys.executable, [sys.executable, *sys.argv])

import argparse  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from _side_by_side import Figure, add_options, forwarded, side_by_side  # noqa: E402
from ics_lab.plugins import load_task  # noqa: E402
from ics_lab.xcs import XCS, XCSConfig  # noqa: E402

FIGURES = (Figure("learner us per step, instrumented", r"^learner\s+([0-9.]+) us per step", "lower"),
           Figure("learner us per step", r"^uninstrumented\s+([0-9.]+) us per step", "lower"))

# (phase, object, method): the object is "xcs" or "pop" (the learner's population)
PHASES = (
    ("encode", "xcs", "encode"),
    ("match", "pop", "match"),
    ("match set, covering", "xcs", "_generate_match_set"),
    ("prediction array", "xcs", "_prediction_array"),
    ("select action", "xcs", "_select_action"),
    ("bookkeeping", "xcs", "_finish_step"),
    ("update", "xcs", "_update_set"),
    ("subsumption", "xcs", "_action_set_subsumption"),
    ("GA", "xcs", "_run_ga"),
    ("deletion", "xcs", "_delete_until_full"),
)
PUBLIC = ("act", "reward", "end_problem")  # the learner's time: the time in these calls


class Timers:
    """Exclusive time per phase: a stack of running phases, each paused while one it calls runs."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self.stack: list[list[Any]] = []  # [phase, start of its current stretch]

    def wrap(self, phase: str, method: Callable) -> Callable:
        seconds, calls, stack, clock = self.seconds, self.calls, self.stack, time.perf_counter
        seconds.setdefault(phase, 0.0)
        calls.setdefault(phase, 0)

        def timed(*args: Any, **kwargs: Any) -> Any:
            now = clock()
            if stack:
                caller = stack[-1]
                seconds[caller[0]] += now - caller[1]
            frame = [phase, now]
            stack.append(frame)
            try:
                return method(*args, **kwargs)
            finally:
                now = clock()
                seconds[phase] += now - frame[1]
                calls[phase] += 1
                stack.pop()
                if stack:
                    stack[-1][1] = now

        return timed


def instrument(xcs: XCS) -> Timers:
    timers = Timers()
    for name in PUBLIC:  # "other": the public calls' own time, outside every phase
        setattr(xcs, name, timers.wrap("other", getattr(xcs, name)))
    for phase, owner, method in PHASES:
        target = xcs if owner == "xcs" else xcs.pop
        setattr(target, method, timers.wrap(phase, getattr(target, method)))
    return timers


def run(xcs: XCS, task: Any, pairs: int) -> tuple[float, int]:
    """The woods2_speed protocol, timing the learner alone; (seconds in the learner, steps:
    explore and exploit)."""
    learner_seconds, clock, steps = 0.0, time.perf_counter, 0
    for _ in range(pairs):
        for explore in (True, False):
            ts = task.reset()
            while True:
                start = clock()
                action = xcs.act(ts.observation[0]["bits"], explore=explore)
                learner_seconds += clock() - start
                steps += 1
                ts = task.step((action,))
                terminal = ts.last() and ts.discount == 0.0
                start = clock()
                xcs.reward(ts.reward[0], terminal)
                if ts.last() and not terminal:
                    xcs.end_problem(ts.observation[0]["bits"])
                learner_seconds += clock() - start
                if ts.last():
                    break
    return learner_seconds, steps


def measure(config: XCSConfig, pairs: int, seed: int, timed: bool) -> tuple[float, int, Timers | None, XCS]:
    """One run of the protocol: (seconds in the learner, steps, the timers or None, the learner)."""
    woods2 = load_task("woods2")
    task_seed, learner_seed = np.random.SeedSequence(seed).generate_state(2)
    task = woods2(np.random.default_rng(task_seed))
    xcs = XCS(config, n_actions=8, n_bits=24, seed=int(learner_seed) % 2**31)
    timers = instrument(xcs) if timed else None
    seconds, steps = run(xcs, task, pairs)
    return seconds, steps, timers, xcs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pairs", type=int, default=2000, help="explore+exploit problem pairs (default 2000)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--N", default=None, metavar="N[,N...]",
                        help="population sizes: several give a table of the cost per step against N (default: "
                        "Woods2's, 800, phase by phase)")
    parser.add_argument("--without-avx512", action="store_true",
                        help="numpy as on a CPU without AVX-512 (NPY_DISABLE_CPU_FEATURES, set in a fresh process)")
    add_options(parser)
    args = parser.parse_args(argv)
    if args.baseline:
        return side_by_side("learner_profile.py", args.baseline, args.turns, forwarded(argv), FIGURES)
    config = XCSConfig().replace(**load_task("woods2").xcs_defaults)
    try:
        sizes = [int(n) for n in args.N.split(",")] if args.N else [config.N]
    except ValueError:
        parser.error(f"--N {args.N}: give population sizes as integers, e.g. --N 400,800,1600")
    if any(n < 8 for n in sizes):
        parser.error(f"--N {args.N}: a population size is at least 8 (Woods2's 8 actions must fit)")
    from numpy._core._multiarray_umath import __cpu_features__ as features

    disabled = os.environ.get("NPY_DISABLE_CPU_FEATURES", "")
    print(f"Woods2, {args.pairs} pairs; numpy {np.__version__}, AVX512F {'on' if features.get('AVX512F') else 'off'}"
          f"{f' (disabled: {disabled})' if disabled else ''}; {_one_thread.described()}")
    if len(sizes) > 1:
        return scaling(config, sizes, args.pairs, args.seed)
    config = config.replace(N=sizes[0])
    seconds, steps, timers, _ = measure(config, args.pairs, args.seed, timed=True)
    plain, plain_steps, _, _ = measure(config, args.pairs, args.seed, timed=False)
    assert steps == plain_steps, "the instrumented run took other steps than the plain one"
    print(f"N={config.N}, {steps} steps (explore and exploit)")
    print(f"{'phase':20s} {'calls/step':>10s} {'us/call':>9s} {'us/step':>9s} {'share':>7s}")
    total = sum(timers.seconds.values())
    for phase in [p for p, _, _ in PHASES] + ["other"]:
        s, n = timers.seconds[phase], timers.calls[phase]
        print(f"{phase:20s} {n / steps:10.2f} {1e6 * s / max(n, 1):9.2f} {1e6 * s / steps:9.2f} {s / total:7.1%}")
    print(f"learner {1e6 * seconds / steps:.2f} us per step (instrumented; the phases sum to "
          f"{1e6 * total / steps:.2f})")
    print(f"uninstrumented {1e6 * plain / steps:.2f} us per step")
    return 0


SCALING_PHASES = ("match", "update", "GA", "deletion")


def scaling(config: XCSConfig, sizes: list[int], pairs: int, seed: int) -> int:
    """The cost per step against the population size: the plain learner's time, and the shares
    of the phases that grow with it, from an instrumented run of the same seed."""
    print(f"{'N':>6s} {'macro':>6s} {'us/step':>8s} " + " ".join(f"{p:>9s}" for p in SCALING_PHASES))
    for n in sizes:
        sized = config.replace(N=n)
        plain, steps, _, xcs = measure(sized, pairs, seed, timed=False)
        _, _, timers, _ = measure(sized, pairs, seed, timed=True)
        total = sum(timers.seconds.values())
        print(f"{n:6d} {xcs.pop.macro_size:6d} {1e6 * plain / steps:8.2f} "
              + " ".join(f"{timers.seconds[p] / total:9.1%}" for p in SCALING_PHASES), flush=True)
    return 0

if __name__ == "__main__":
    raise SystemExit(main())
