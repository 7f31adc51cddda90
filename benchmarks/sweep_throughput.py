"""Sweep throughput: the same sweep on 1 worker and on 2 (target: a speed-up of at least 1.9x on 2 cores).

Each sweep runs in a fresh folder (nothing to resume). One worker runs the runs in
this process; more workers are spawned processes, whose start-up is part of the time.

    python benchmarks/sweep_throughput.py [--task woods2] [--teachers none,oracle] [--seeds 4] [--problems 800]
    python benchmarks/sweep_throughput.py --baseline REV [--turns 5]   (this tree and git revision REV in turns)
"""

from __future__ import annotations

import _one_thread  # noqa: F401, I001  (one thread per process: before numpy, MuJoCo and OpenCV)

import argparse
import tempfile
import time
from pathlib import Path


from ics_lab.runs.run import RunSpec
from ics_lab.sweeps.sweep import Sweep, execute_sweep
from _side_by_side import Figure, add_options, forwarded, side_by_side

FIGURES = (Figure("1 worker seconds", r"^1 worker: .* in ([0-9.]+) s", "lower"),
           Figure("2 workers seconds", r"^2 workers: .* in ([0-9.]+) s", "lower"),
           Figure("speed-up", r"^speed-up ([0-9.]+)x", "higher"))

def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="woods2")
    parser.add_argument("--teachers", default="none,oracle")
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--problems", type=int, default=800, help="problem pairs per run (default 800)")
    parser.add_argument("--workers", type=int, default=2, help="the parallel case (default 2)")
    add_options(parser)
    args = parser.parse_args(argv)
    if args.baseline:
        return side_by_side("sweep_throughput.py", args.baseline, args.turns, forwarded(argv), FIGURES)
    sweep = Sweep(RunSpec(args.task, problems=args.problems), tuple(args.teachers.split(",")), args.seeds)
    runs = len(sweep.jobs())
    times = {}
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, args.workers):
            start = time.perf_counter()
            execute_sweep(sweep, Path(tmp) / str(workers), workers=workers, quiet=True)
            times[workers] = time.perf_counter() - start
    for workers, seconds in times.items():
        print(f"{workers} worker{'s' if workers > 1 else ''}: {runs} runs of {args.task} ({args.problems} problem "
              f"pairs) in {seconds:.1f} s, {runs / seconds:.2f} runs/s")
    print(f"speed-up {times[1] / times[args.workers]:.2f}x with {args.workers} workers (target >= 1.9x on 2 cores)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
