"""Speed of ics-lab's XCS against xcsf's C++ core on the standard Woods2 protocol.

Both learners run the same protocol in the same process, on the same Woods2
task object (explore problems with pure random actions and learning,
alternating with greedy exploit problems without learning, 50-step limit), with
the same XCS parameters: ternary conditions, integer actions, N=800. Prints the
wall time of each, the ratio ics-lab / xcsf, and each one's mean steps to food
over the last 1000 exploit problems as a sanity check.

    python benchmarks/woods2_speed.py [--pairs 5000] [--seed 0]
    python benchmarks/woods2_speed.py --baseline REV [--turns 5]   (this tree and git revision REV in turns)

xcsf comes with the ``dev`` extra, which ``scripts/setup`` installs.
"""

from __future__ import annotations

import _one_thread  # noqa: F401, I001  (one thread per process: before numpy, MuJoCo and OpenCV)

import argparse
import os
import sys
import time
from typing import Any

import numpy as np


from ics_lab.plugins import load_task
from ics_lab.xcs import XCS, XCSConfig
from _side_by_side import Figure, add_options, forwarded, side_by_side

FIGURES = (Figure("ics-lab seconds", r"^ics-lab\s+([0-9.]+) s", "lower"),
           Figure("xcsf seconds", r"^xcsf\s+([0-9.]+) s", "lower"),
           Figure("ics-lab / xcsf", r"^ratio ics-lab / xcsf = ([0-9.]+)", "lower"))

class IcsLabLearner:
    name = "ics-lab"

    def __init__(self, config: XCSConfig, seed: int) -> None:
        self.xcs = XCS(config, n_actions=8, seed=seed)

    def begin(self) -> None:
        pass

    def act(self, bits: np.ndarray, explore: bool) -> int:
        return self.xcs.act(bits, explore=explore)

    def reward(self, r: float, terminal: bool) -> None:
        self.xcs.reward(r, terminal)

    def end(self, terminal: bool, bits: np.ndarray) -> None:
        if not terminal:
            self.xcs.end_problem(bits)  # the state reached: the learner's truncation decides


class XcsfLearner:
    name = "xcsf"

    def __init__(self, config: XCSConfig, seed: int) -> None:
        import xcsf

        self.xcs = xcsf.XCS(
            x_dim=24, y_dim=1, n_actions=8, pop_size=config.N, random_state=seed, omp_num_threads=1,
            e0=config.epsilon_0, beta=config.beta, alpha=config.alpha, nu=config.nu, gamma=config.gamma,
            theta_del=config.theta_del, delta=config.delta, init_fitness=config.F_I, init_error=config.epsilon_I,
            p_explore=config.p_explr, set_subsumption=config.doActionSetSubsumption, theta_sub=config.theta_sub,
            loss_func="mae", teletransportation=50,
            ea={"select_type": "roulette", "theta_ea": config.theta_GA, "lambda": 2, "p_crossover": config.chi,
                "err_reduc": config.error_reduction, "fit_reduc": config.fitness_reduction,
                "subsumption": config.doGASubsumption, "pred_reset": False},
            condition={"type": "ternary", "args": {"bits": 1, "p_dontcare": config.P_hash}},
            prediction={"type": "constant"},
            action={"type": "integer"},
        )

    def begin(self) -> None:
        self.xcs.init_trial()

    def act(self, bits: np.ndarray, explore: bool) -> int:
        self.xcs.init_step()
        return int(self.xcs.decision(bits.astype(np.float64), explore))

    def reward(self, r: float, terminal: bool) -> None:
        self.xcs.update(r, terminal)
        self.xcs.end_step()

    def end(self, terminal: bool, bits: np.ndarray) -> None:
        self.xcs.end_trial()


def run(learner: Any, task: Any, pairs: int) -> tuple[float, float]:
    """Seconds for the protocol, and mean steps over the last 1000 exploit problems."""
    steps = np.zeros(pairs)
    start = time.perf_counter()
    for problem in range(pairs):
        for explore in (True, False):
            learner.begin()
            ts = task.reset()
            n = 0
            while True:
                action = learner.act(ts.observation[0]["bits"], explore)
                ts = task.step((action,))
                n += 1
                terminal = ts.last() and ts.discount == 0.0
                learner.reward(ts.reward[0], terminal)
                if ts.last():
                    learner.end(terminal, ts.observation[0]["bits"])
                    break
            if not explore:
                steps[problem] = n
    return time.perf_counter() - start, float(steps[-1000:].mean())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pairs", type=int, default=5000, help="explore+exploit problem pairs (default 5000)")
    parser.add_argument("--seed", type=int, default=0)
    add_options(parser)
    args = parser.parse_args(argv)
    if args.baseline:
        return side_by_side("woods2_speed.py", args.baseline, args.turns, forwarded(argv), FIGURES)
    try:
        import xcsf  # noqa: F401
    except ImportError:
        print("xcsf is not installed: run scripts/setup (or pip install -e '.[dev]')", file=sys.stderr)
        return 2
    woods2 = load_task("woods2")
    config = XCSConfig().replace(**woods2.xcs_defaults)
    results = {}
    task_seed, learner_seed = np.random.SeedSequence(args.seed).generate_state(2)
    for learner_class in (IcsLabLearner, XcsfLearner):
        task = woods2(np.random.default_rng(task_seed))  # the same start cells for both learners
        learner = learner_class(config, int(learner_seed) % 2**31)
        seconds, mean_steps = run(learner, task, args.pairs)
        results[learner.name] = seconds
        print(f"{learner.name:8s} {seconds:8.2f} s   mean steps (last 1000 exploit problems) {mean_steps:.3f}", flush=True)
    ratio = results["ics-lab"] / results["xcsf"]
    print(f"ratio ics-lab / xcsf = {ratio:.2f}  ({args.pairs} pairs, N={config.N}, cpu={os.cpu_count()})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
