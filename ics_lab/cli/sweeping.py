"""ics-lab compare and ics-lab reproduce: sweeps of runs and what they show."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ics_lab.cli.report import compare_text, reproduce_text
from ics_lab.cli.arguments import add_learning_options, add_snapshots, image_interval, interval, seed_range, spec_of
from ics_lab.display.records import DEFAULT_IMAGE_INTERVAL
from ics_lab.errors import ConfigError


def cmd_compare(args: argparse.Namespace) -> int:
    from ics_lab.sweeps.compare import compare
    from ics_lab.sweeps.grid import parse_grid
    from ics_lab.sweeps.sweep import Sweep

    milestones = None
    if args.milestones:
        try:
            milestones = [int(k) for k in args.milestones.split(",") if k.strip()]
        except ValueError:
            raise ConfigError(f"--milestones {args.milestones!r}: give exploit problems as integers, "
                              "e.g. 50,100,200") from None
    change = None
    if args.change is not None:
        try:
            change = tuple(int(k) for k in args.change.split(","))
        except ValueError:
            change = ()
        if len(change) != 2:
            raise ConfigError(f"--change {args.change!r}: give two milestones K1,K2 (exploit problems), e.g. 50,200")
    first, count = seed_range(args.seeds)
    sweep = Sweep(spec_of(args, args.task, problems=args.problems), tuple(args.teachers.split(",")), count,
                  grid=parse_grid(args.task, args.grid), record=args.record,
                  image_interval=interval(args, args.record != "none"), first_seed=first)
    try:
        found = compare(sweep, Path(args.out), milestones=milestones, workers=args.workers, backend=args.backend,
                       address=args.ray_address, force=args.force, quiet=args.quiet, metric=args.metric,
                       count=args.count, change=change)
    except KeyboardInterrupt:
        return sweep_interrupted()
    print(compare_text(found), end="")
    print(f"wrote {args.out}/results.parquet, results.csv, summary.csv, tests.csv, curves.png, effort.png, "
          f"runs/{' (with run.rrd: ics-lab view ' + args.out + '/runs/NAME)' if args.record != 'none' else ''}")
    return 0


def add_compare(sub: argparse._SubParsersAction) -> None:
    """ics-lab compare"""
    c = sub.add_parser("compare", help="compare teachers: a parallel, resumable sweep with statistics and plots",
                       description="Runs every (teacher, grid setting, seed) combination as an independent run, "
                       "in parallel, and compares the teachers: a tidy table of all runs, a summary (mean and "
                       "95% bootstrap interval of the task's main metric at milestones, teaching effort), "
                       "pairwise Mann-Whitney U tests with effect sizes, and PNG plots. Run the same command "
                       "again with the same --out to resume: finished runs are kept.")
    c.add_argument("task", metavar="TASK", help="a task name (ics-lab tasks lists them)")
    c.add_argument("--teachers", required=True, help="comma-separated teacher specs, e.g. none,oracle,noisy:0.2; "
                   "for a task of several robots, one spec teaches them all, and per-robot teachers are joined "
                   "by + (wall_follower+none)")
    c.add_argument("--seeds", default="5", metavar="N|A..B",
                   help="the runs' seeds per teacher and setting: N for seeds 0..N-1 (default 5), or A..B for the "
                   "seeds A to B (e.g. 10..19: seeds held out from choosing a setting)")
    c.add_argument("--problems", type=int, default=1000, help="explore+exploit problem pairs per run (default 1000)")
    c.add_argument("--grid", action="append", default=[], metavar="NAME=V1,V2",
                   help="also vary an option over values; repeatable (a run per combination). NAME is one of "
                   "teaching.budget, teaching.steps, teaching.trigger, teaching.condition, teaching.prediction, "
                   "teaching.error, teaching.fitness, covering, init.rules (initial rules: a file, or none to start empty), "
                   "init.parameters, xcs.NAME, task.NAME")
    c.add_argument("--milestones", default=None, metavar="K1,K2",
                   help="exploit problems to summarise at (default: 50, 100, 200, 500, 1000, 5000 up to --problems; "
                   "with --count every, problems; with --count steps, learning steps)")
    c.add_argument("--metric", default=None, metavar="NAME",
                   help="the metric printed and tested (default: the task's main one, e.g. steps; also goal: the "
                   "share of problems that ended at their goal, not cut at the step limit, and steps_to_goal: the "
                   "steps of those problems alone)")
    c.add_argument("--count", default="exploit", choices=("exploit", "every", "steps"),
                   help="what k counts: exploit problems (default); every problem, explore and exploit, in the "
                   "order they ran (the paper's counting: k=50 is 25 explore and 25 exploit problems); or steps: "
                   "learning steps, the steps of explore problems, taught ones included (learners compared at "
                   "equal experience: k=2000 is the last 50 exploit problems run before the 2000th learning step, or all "
                   "where fewer have run; "
                   "default milestones 500, 1000, 2000, 5000, ... as far as every run reaches)")
    c.add_argument("--change", default=None, metavar="K1,K2",
                   help="also print, per teacher, how the metric moved within each run from milestone K1 to K2 "
                   "(K2's value minus K1's, run by run; the mean with its 95%% bootstrap interval): whether what "
                   "a learner had at K1 it kept at K2")
    c.add_argument("--workers", type=int, default=None, help="parallel runs (default: the number of cores)")
    c.add_argument("--backend", default="local", choices=("local", "ray"),
                   help="local processes (default), or Ray tasks (Ray comes with ./scripts/setup)")
    c.add_argument("--ray-address", default=None, metavar="ADDR",
                   help="with --backend ray: an existing Ray cluster: auto, or the head's HOST:6379 from a node of "
                   "the cluster (docs/comparing.md); default: start a local Ray")
    c.add_argument("--record", nargs="?", const="all", default="none", choices=("none", "first", "all"),
                   help="write run.rrd for the rerun viewer: for every run (--record or --record all), or only "
                   "for seed 0 of each teacher and setting (--record first)")
    c.add_argument("--image-interval", type=image_interval, default=None, metavar="K",
                   help=f"with --record: a camera frame every K steps (default {DEFAULT_IMAGE_INTERVAL}; 0: none)")
    c.add_argument("--out", required=True, metavar="DIR", help="output folder (the same folder resumes a sweep)")
    c.add_argument("--force", action="store_true", help="replace another sweep's results in --out")
    c.add_argument("--quiet", action="store_true", help="no progress line")
    add_snapshots(c, "each run's folder's ")
    add_learning_options(c)
    c.set_defaults(func=cmd_compare)


def cmd_reproduce(args: argparse.Namespace) -> int:
    from ics_lab.sweeps.paper import reproduce

    try:
        found = reproduce(Path(args.out), teachers=args.teachers.split(","), seeds=args.seeds,
                         problems=args.problems, workers=args.workers, base=spec_of(args, args.task),
                         overwrite=args.force, quiet=args.quiet)
    except KeyboardInterrupt:
        return sweep_interrupted()
    print(reproduce_text(found), end="")
    print(f"wrote {args.out}/results.parquet, results.csv, summary.csv, steps.png, system_error.png, runs/")
    return 0


def add_reproduce(sub: argparse._SubParsersAction) -> None:
    """ics-lab reproduce"""
    rp = sub.add_parser("reproduce", help="the paper's Woods2 experiment (Table 1, Figs. 6 and 7)", description=
                        "Teaching against no teaching on Woods2 over seeds; writes the tidy table, a summary "
                        "and the two plots.")
    rp.add_argument("task", metavar="TASK", nargs="?", default="woods2", help="woods2 (the paper's task)")
    rp.add_argument("--teachers", default="none,oracle", help="comma-separated teacher specs (default none,oracle)")
    rp.add_argument("--seeds", type=int, default=10, help="runs per teacher (default 10, as the paper)")
    rp.add_argument("--problems", type=int, default=5000, help="problem pairs per run (default 5000, as the paper)")
    rp.add_argument("--workers", type=int, default=None, help="parallel processes (default: the number of cores)")
    rp.add_argument("--out", required=True, metavar="DIR", help="output folder")
    rp.add_argument("--force", action="store_true", help="replace results already in --out (without it, the "
                    "same command resumes: finished runs are kept)")
    rp.add_argument("--quiet", action="store_true", help="no progress line")
    add_learning_options(rp)
    rp.set_defaults(func=cmd_reproduce)


def sweep_interrupted() -> int:
    print("ics-lab: interrupted; the finished runs are kept (each file is written atomically): run the same "
          "command again to go on from there", file=sys.stderr)
    return 130
