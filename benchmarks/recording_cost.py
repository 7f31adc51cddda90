"""Cost of recording a run for the rerun viewer, at the default camera interval.

Runs the same run without and with ``record=True`` (run.rrd written beside the
results), as ``--repeats`` pairs one after the other, and prints the median of the
pairs' slowdowns (target: at most 25%) with a 95% bootstrap interval of that median
and the range, and the median wall times. Timings on a shared machine drift by 10% and more between runs; a pair's two runs are
close in time, so their ratio is steadier than the ratio of separate bests. rerun is
imported before the timings; the import, paid once by a process that records, is
printed on its own.

    python benchmarks/recording_cost.py [--task wall_follow] [--problems 12] [--repeats 7]
    python benchmarks/recording_cost.py --baseline REV [--turns 3]   (this tree and git revision REV in turns)
"""

from __future__ import annotations

import _one_thread  # noqa: F401, I001  (one thread per process: before numpy, MuJoCo and OpenCV)

import argparse
import statistics
import tempfile
import time
from pathlib import Path


import numpy as np
from scipy import stats

from ics_lab.runs.run import RunSpec, run
from _side_by_side import Figure, add_options, forwarded, side_by_side

FIGURES = (Figure("seconds without recording", r"median ([0-9.]+) s without recording", "lower"),
           Figure("seconds with recording", r"s without recording, ([0-9.]+) s with", "lower"),
           Figure("slowdown %", r"slowdown median ([-+0-9.]+)%", "lower"))

def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="wall_follow")
    parser.add_argument("--teacher", default=None, help="default: the task's scripted teacher")
    parser.add_argument("--problems", type=int, default=12, help="problem pairs (default 12)")
    parser.add_argument("--repeats", type=int, default=7, help="pairs of runs (default 7)")
    parser.add_argument("--image-interval", type=int, default=None, help="steps between camera frames "
                        "(default: the run's default)")
    add_options(parser)
    args = parser.parse_args(argv)
    if args.baseline:
        return side_by_side("recording_cost.py", args.baseline, args.turns, forwarded(argv), FIGURES)
    from ics_lab.plugins import load_task

    start = time.perf_counter()
    from ics_lab.display.rerun import import_rerun

    import_rerun()
    import_seconds = time.perf_counter() - start
    teacher = args.teacher or load_task(args.task).default_teacher
    spec = RunSpec(args.task, teacher, seed=0, problems=args.problems)
    times: dict[bool, list[float]] = {False: [], True: []}
    interval = {} if args.image_interval is None else {"image_interval": args.image_interval}
    with tempfile.TemporaryDirectory() as tmp:
        run(spec, Path(tmp) / "warm-up", record=True, **interval)  # first-time costs, not timed
        for repeat in range(args.repeats):
            for record in (False, True):
                start = time.perf_counter()
                run(spec, Path(tmp) / f"{repeat}-{record}", record=record, **interval)
                times[record].append(time.perf_counter() - start)
        size = (Path(tmp) / "0-True" / "run.rrd").stat().st_size
    slowdowns = np.array([100 * (on / off - 1) for off, on in zip(times[False], times[True])])
    off, on = statistics.median(times[False]), statistics.median(times[True])
    low, high = _median_interval(slowdowns)
    print(f"{args.task} ({teacher}, {args.problems} problem pairs, {args.repeats} pairs of runs): median "
          f"{off:.2f} s without recording, {on:.2f} s with; slowdown median {np.median(slowdowns):+.1f}% "
          f"(95% bootstrap interval {low:+.1f}% to {high:+.1f}%, range {slowdowns.min():+.0f}% to "
          f"{slowdowns.max():+.0f}%; target <= +25%); run.rrd {size / 1e6:.1f} MB; importing rerun once: "
          f"{import_seconds:.2f} s")
    return 0


def _median_interval(x: np.ndarray, level: float = 0.95) -> tuple[float, float]:
    """Percentile-bootstrap interval of the median (seeded: the same timings give the same interval)."""
    if len(x) < 2:
        return float("nan"), float("nan")
    result = stats.bootstrap((x,), np.median, confidence_level=level, n_resamples=9999, method="percentile",
                             random_state=np.random.default_rng(0))
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


if __name__ == "__main__":
    raise SystemExit(main())
