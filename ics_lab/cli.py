"""The ``ics-lab`` command: it parses the arguments, calls the rooms below (runs, sweeps,
populations, analysis, store) and prints what they return."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from ics_lab.display.records import DEFAULT_IMAGE_INTERVAL
from ics_lab.errors import ConfigError, IcsLabError

if TYPE_CHECKING:
    from ics_lab.runs.run import RunSpec


def _image_interval(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} is invalid: give a number of steps, or 0 for no camera frames")
    return value


def _seed_range(text: str) -> tuple[int, int]:
    """--seeds N (seeds 0..N-1) or A..B (seeds A to B): (first seed, count)."""
    first, sep, last = text.partition("..")
    try:
        a, b = (int(first), int(last)) if sep else (0, int(first) - 1)
    except ValueError:
        a, b = -1, -2
    if a < 0 or b < a:
        raise ConfigError(f"--seeds {text!r} is invalid: give a number of seeds, 1 or more (5: seeds 0..4), or a "
                          "range A..B with 0 <= A <= B (10..19)")
    return a, b - a + 1


def _interval(args: argparse.Namespace, recording: bool) -> int:
    """The camera interval of a recording; --image-interval means nothing without --record."""
    if args.image_interval is None:
        return DEFAULT_IMAGE_INTERVAL
    if not recording:
        raise ConfigError(f"--image-interval {args.image_interval} needs --record: it sets how often a recording "
                          "keeps a camera frame")
    return args.image_interval


def _add_learning_options(p: argparse.ArgumentParser, defaults: dict[str, str] | None = None) -> None:
    """The learner's and the teaching options; ``defaults`` names the defaults a command sets
    otherwise than RunSpec (by option name, as its help shows them)."""
    from ics_lab.runs.run import TEACHING_OPTIONS

    defaults = defaults or {}
    g = p.add_argument_group("learner and teaching")
    g.add_argument("--xcs", action="append", default=[], metavar="NAME=VALUE",
                   help="override an XCS parameter (Butz & Wilson names: N, beta, theta_GA, P_hash, ...); repeatable")
    g.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                   help="a task option (ics-lab tasks shows them); repeatable")
    for option in TEACHING_OPTIONS.values():  # declared once, on RunSpec
        meta = option.metadata
        default = f" (default {defaults[option.name]})" if option.name in defaults else \
            "" if option.default is None else f" (default {option.default})"
        metavar = "{" + ",".join(meta["choices"]) + "}" if meta["choices"] else "VALUE"
        g.add_argument(meta["flag"], dest=option.name, default=None, metavar=metavar, help=meta["help"] + default)


def _teaching_options(args: argparse.Namespace) -> dict:
    """The teaching options given on the command line, parsed as RunSpec declares them (the
    ones not given keep RunSpec's defaults)."""
    from ics_lab.runs.run import TEACHING_OPTIONS, teaching_value

    return {option.name: teaching_value(grid, getattr(args, option.name), option.metadata["flag"])
            for grid, option in TEACHING_OPTIONS.items() if getattr(args, option.name) is not None}


def _spec(args: argparse.Namespace, task: str, teacher: str = "none", seed: int = 0, problems: int = 1) -> RunSpec:
    from ics_lab.runs.run import RunSpec, task_options, xcs_overrides

    return RunSpec(task=task, teacher=teacher, seed=seed, problems=problems,
                   task_options=task_options(task, args.option), xcs=xcs_overrides(args.xcs),
                   **_teaching_options(args))


def _task_spec(args: argparse.Namespace, task: str) -> RunSpec:
    from ics_lab.runs.run import RunSpec, task_options

    return RunSpec(task=task, task_options=task_options(task, args.option))


def _realtime(text: str | None) -> float | None:
    """--realtime FACTOR, checked before anything runs (a one-line error, no usage text)."""
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not (value > 0 and math.isfinite(value)):
        raise ConfigError(f"--realtime {text}: give a finite speed factor > 0 (1: real time, 0.5: half speed, "
                          "4: four times faster)")
    return value


def _live(text: str | None) -> str | None:
    """--live WHERE, its form checked before anything runs or is written."""
    if text is not None:
        from ics_lab.display.rerun import check_live_form

        check_live_form(text)
    return text


def cmd_run(args: argparse.Namespace) -> int:
    live, realtime = _live(args.live), _realtime(args.realtime)
    from ics_lab.store.results import to_arrow
    from ics_lab.runs.run import run
    from ics_lab.store.populations import population_files
    from ics_lab.analysis.summary import format_final, format_summary, milestones_for, summarize
    from ics_lab.plugins import load_task

    spec = _spec(args, args.task, args.teacher, args.seed, args.problems)
    step = max(args.problems // 10, 1)

    def progress(problem: int) -> None:
        if problem % step == 0 or problem == args.problems:
            print(f"\r  problem {problem}/{args.problems}", end="", file=sys.stderr, flush=True)

    def announce(url: str) -> None:
        print(f"streaming live to {url}" + (f" (point a viewer at it: rerun --connect {url} --bind "
                                            "127.0.0.1; it serves until the run ends)"
                                            if live.startswith("serve") else ""),
              file=sys.stderr, flush=True)

    result = run(spec, args.out, progress=None if args.quiet else progress, overwrite=args.force,
                 record=args.record, image_interval=_interval(args, args.record or live is not None),
                 live=live, realtime=realtime, announce=announce)
    if not args.quiet:
        print(file=sys.stderr)
    table = to_arrow(result.columns)
    task_cls = load_task(args.task)
    metrics = result.task_metrics
    print(format_summary(summarize(table, metrics=metrics, milestones=milestones_for(args.problems),
                                   group_by=task_cls.group_by)), end="")
    print(format_final(table, metric=metrics[0], group_by=task_cls.group_by), end="")
    if task_cls.baselines:
        _print_evaluation(_task_spec(args, args.task), list(task_cls.baselines) + [args.out], 5, 2024,
                          title="greedy episodes beside the baselines")
    if result.pacer is not None:
        print(result.pacer.summary())
    files = population_files(result.robots)
    rules = ", ".join(f"{name} {x.pop.macro_size} rules ({x.pop.micro_size} micro)"
                      for name, x in zip(result.robots, result.learners))
    print(f"{spec.run_id}: {args.problems} problems in {result.seconds:.1f} s; {rules}; wrote "
          f"{args.out}/results.parquet, results.csv, {', '.join(files)}, run.json"
          f"{', run.rrd (ics-lab view ' + args.out + ')' if args.record else ''}")
    return 0


TEACH_DEFAULTS = {"trigger": "any", "teachings": None, "steps_per_teaching": 1}  # ics-lab teach's own


def cmd_teach(args: argparse.Namespace) -> int:
    from ics_lab.runs.teach import TeachSettings, teach

    realtime = _realtime(args.realtime)
    live = None if args.live == "off" else _live(args.live)
    spec = _spec(args, args.task, "none", args.seed, 1)
    for option, value in TEACH_DEFAULTS.items():
        if getattr(args, option) is None:  # a person may step in at any step, without a limit
            setattr(spec, option, value)
    settings = TeachSettings(teacher=args.teacher, robot=args.robot, others=args.others, realtime=realtime,
                             view=args.view, live=live, viewer=args.viewer, record=args.record,
                             episodes=args.episodes, alarm_distance=args.alarm_distance,
                             greedy=args.autonomous == "greedy", force=args.force)
    result = teach(spec, args.out, settings)
    print(f"{result.reason}: {result.episodes} episodes, {result.steps} steps, {result.taught} taught; wrote "
          f"{result.session_file}, {', '.join(str(Path(args.out) / f) for f in result.populations)}"
          f"{', results, run.json' if result.episodes else ''}; replay it with --teacher replay:{result.session_file}")
    return 0


def _teach_parser(sub: argparse._SubParsersAction) -> None:
    t = sub.add_parser("teach", help="a person teaches a robot in real time, at the keyboard or with a gamepad",
                       description="Drive the robot with the keys (arrows or WASD) or a gamepad while the simulation "
                       "runs in real time and streams what the robot senses to the rerun viewer: every step you "
                       "drive is taught (a rule made and executed), and when you let go the robot acts from its "
                       "rules. The terminal shows a status line; a proximity alarm rings the bell (or rumbles the "
                       "pad). Keys: p pause, l learning on/off, v save, x quit (saving), +/- speed, h help. The "
                       "session is saved as DIR/teaching.jsonl (replay it to new learners with --teacher "
                       "replay:DIR/teaching.jsonl), with the population, results and run.json as ics-lab run "
                       "writes them.")
    t.add_argument("task", metavar="TASK", help="a task name (ics-lab tasks lists them)")
    t.add_argument("--teacher", default="keyboard", help="the person's device: keyboard (default) or gamepad, with "
                   "its parameters (keyboard:delay=0.5, gamepad:dead_zone=0.2)")
    t.add_argument("--out", required=True, metavar="DIR", help="output folder")
    t.add_argument("--robot", default=None, metavar="NAME", help="the robot you teach (default: the task's first)")
    t.add_argument("--others", default="none", metavar="SPEC",
                   help="the other robots' teachers: one spec for all, or one per robot joined by + (default none)")
    t.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    t.add_argument("--episodes", type=int, default=0, help="episodes to teach (default 0: until you quit)")
    t.add_argument("--realtime", default="1", metavar="FACTOR",
                   help="speed: simulated seconds per second (default 1; 0.5 slower for careful teaching, 4 faster "
                   "to watch the robot alone; + and - change it while you teach)")
    t.add_argument("--view", default="sensors", choices=("sensors", "world"),
                   help="what the live view shows: what the robot senses (its IR rays and camera, the default: "
                   "teaching from sensor information) or the arena from above (teaching from observation)")
    t.add_argument("--live", default="serve", metavar="WHERE",
                   help="where to stream: serve (default), serve:PORT, a viewer's rerun+http://127.0.0.1:PORT/proxy, "
                   "or off")
    t.add_argument("--viewer", default="auto", choices=("auto", "open", "none"),
                   help="open the rerun viewer on the stream: auto (where there is a display; default), open, none")
    t.add_argument("--record", action="store_true", help="also write run.rrd (ics-lab view DIR)")
    t.add_argument("--alarm-distance", type=float, default=0.02, metavar="METRES",
                   help="an IR range below this rings the alarm (default 0.02; 0: the task's own alarm only)")
    t.add_argument("--autonomous", default="greedy", choices=("greedy", "explore"),
                   help="when you let go, the robot takes its rules' best action (greedy, default) or explores as "
                   "in ics-lab run's explore problems")
    t.add_argument("--force", action="store_true", help="replace results already in --out")
    _add_learning_options(t, {"trigger": "any: you may step in at any step", "teachings": "-1: no limit",
                              "steps_per_teaching": "1"})
    t.set_defaults(func=cmd_teach)


def cmd_reproduce(args: argparse.Namespace) -> int:
    from ics_lab.sweeps.paper import reproduce

    try:
        text = reproduce(Path(args.out), teachers=args.teachers.split(","), seeds=args.seeds,
                         problems=args.problems, workers=args.workers, base=_spec(args, args.task),
                         overwrite=args.force, quiet=args.quiet)
    except KeyboardInterrupt:
        return _sweep_interrupted()
    print(text, end="")
    print(f"wrote {args.out}/results.parquet, results.csv, summary.csv, steps.png, system_error.png, runs/")
    return 0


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
    first, count = _seed_range(args.seeds)
    sweep = Sweep(_spec(args, args.task, problems=args.problems), tuple(args.teachers.split(",")), count,
                  grid=parse_grid(args.task, args.grid), record=args.record,
                  image_interval=_interval(args, args.record != "none"), first_seed=first)
    try:
        text = compare(sweep, Path(args.out), milestones=milestones, workers=args.workers, backend=args.backend,
                       address=args.ray_address, force=args.force, quiet=args.quiet, metric=args.metric,
                       count=args.count)
    except KeyboardInterrupt:
        return _sweep_interrupted()
    print(text, end="")
    print(f"wrote {args.out}/results.parquet, results.csv, summary.csv, tests.csv, curves.png, effort.png, "
          f"runs/{' (with run.rrd: ics-lab view ' + args.out + '/runs/NAME)' if args.record != 'none' else ''}")
    return 0


def _sweep_interrupted() -> int:
    print("ics-lab: interrupted; the finished runs are kept (each file is written atomically): run the same "
          "command again to go on from there", file=sys.stderr)
    return 130


def cmd_evaluate(args: argparse.Namespace) -> int:
    _print_evaluation(_task_spec(args, args.task), args.policy, args.episodes, args.seed)
    return 0


def _print_evaluation(spec: RunSpec, policies: list[str], episodes: int, seed: int, title: str = "") -> None:
    from ics_lab.populations.evaluate import evaluate

    results = {policy: evaluate(spec, policy, episodes=episodes, seed=seed) for policy in policies}
    several = len(next(iter(results.values()))) > 1
    rows = {f"{policy} {robot}" if several else policy: figures
            for policy, per_robot in results.items() for robot, figures in per_robot.items()}
    names = list(next(iter(rows.values())))
    if title:
        print(f"{title} ({episodes} episodes each)")
    print(_table([[label] + [f"{figures[k]:.3f}" for k in names] for label, figures in rows.items()],
                 ["policy", *names]))


def cmd_agree(args: argparse.Namespace) -> int:
    from ics_lab.populations.evaluate import compare_populations

    n_states, matrix = compare_populations(_task_spec(args, args.task), args.populations, episodes=args.episodes,
                                           robot=args.robot)
    print(f"agreement of greedy actions on {n_states} sampled sensor states")
    rows = [[f"#{i + 1} {path}"] + [f"{v:.2f}" for v in row] for i, (path, row) in enumerate(zip(args.populations, matrix))]
    print(_table(rows, [""] + [f"#{i + 1}" for i in range(len(args.populations))]))
    return 0


def cmd_differences(args: argparse.Namespace) -> int:
    from ics_lab.populations.differences import population_differences
    from ics_lab.mining.differences import Reliability, report

    if args.limit < 0:
        raise ConfigError(f"--limit {args.limit}: use a number >= 0")
    if args.min_experience is not None and args.min_experience < 0:
        raise ConfigError(f"--min-experience {args.min_experience}: use an integer >= 0")
    if args.max_error is not None and not (args.max_error > 0 and math.isfinite(args.max_error)):
        raise ConfigError(f"--max-error {args.max_error}: use a finite number > 0 (a reliable rule's error is below it)")
    found = population_differences(args.populations, task=args.task, options=args.option, robot=args.robot,
                                   episodes=args.episodes,
                                   reliability=Reliability(args.min_experience, args.max_error))
    print(report(found, limit=args.limit, full=args.full))
    return 0


def _table(rows: list[list[str]], headers: list[str]) -> str:
    """A text table: the first column to the left, the figures to the right (tabulate)."""
    from tabulate import tabulate

    return tabulate(rows, headers, tablefmt="plain", disable_numparse=True,
                    colalign=("left",) + ("right",) * (len(headers) - 1))


def cmd_view(args: argparse.Namespace) -> int:
    from ics_lab.display.viewer import view

    view(args.run, dry_run=args.print_command, bind=args.bind)
    return 0


def cmd_tasks(args: argparse.Namespace) -> int:
    from ics_lab.plugins import tasks

    for name, cls in sorted(tasks().items()):
        print(f"{name:<14}{cls.summary}")
        for key, spec in cls.options.items():
            default = "" if spec.default is None else f" (default {spec.default})"
            print(f"    --option {key}=<{spec.type.__name__}>  {spec.help}{default}")
        if cls.xcs_defaults:
            print("    XCS defaults (--xcs NAME=VALUE): " + ", ".join(f"{k}={v}" for k, v in cls.xcs_defaults.items()))
        if cls.teaching_defaults:
            print("    teaching defaults: " + ", ".join(f"--{k.replace('_', '-')} {v}"
                                                      for k, v in cls.teaching_defaults.items()))
    return 0


def cmd_teachers(args: argparse.Namespace) -> int:
    from ics_lab.plugins import teachers

    for name, cls in sorted(teachers().items()):
        sees = "its base's view" if cls.wraps else cls.sees
        if "sees" in cls.params:  # a teacher that can be told what it sees
            sees = "/".join(cls.params["sees"].choices)
        print(f"{name:<14} sees {sees:<17} {cls.summary}")
        for key, spec in cls.params.items():
            default = "" if spec.default is None else f" (default {spec.default})"
            print(f"    {name}:{key}=<{spec.type.__name__}>  {spec.help}{default}")
    return 0


def cmd_population(args: argparse.Namespace) -> int:
    from ics_lab.store.populations import load_population

    if args.limit < 0:
        raise ConfigError(f"--limit {args.limit}: use a number >= 0, or --all")
    print(load_population(args.file, args.robot).population.format(limit=None if args.all else args.limit))
    return 0


def cmd_rules(args: argparse.Namespace) -> int:
    """ics-lab rules show|export|compact|basic: the logic is ics_lab.populations.rules'."""
    from ics_lab.populations import rules
    from ics_lab.runs.run import task_options
    from ics_lab.store.populations import load_rules

    options = task_options(args.task, args.option) if args.task else None
    if args.option and not args.task:
        raise ConfigError("--option needs --task: task options are read for a population without run.json")
    limit = None if getattr(args, "all", False) else getattr(args, "limit", 20)
    if limit is not None and limit < 0:
        raise ConfigError(f"--limit {limit}: use a number >= 0, or --all")
    if args.rules_command == "show":
        print(rules.show(load_rules(args.source, args.robot, args.task, options), limit, args.full, args.sort,
                         label=args.source))
    elif args.rules_command == "export":
        table = load_rules(args.source, args.robot, args.task, options)
        fmt = rules.export(table, args.out, args.format, force=args.force)
        print(f"wrote {args.out} ({fmt}): {len(table)} rules ({table.micro_size} micro)")
    elif args.rules_command == "compact":
        methods = [m.strip() for m in args.method.split(",") if m.strip()]
        if args.out and (len(methods) != 1 or len(args.sources) != 1):
            raise ConfigError(f"--out {args.out}: writes one compacted set; give one SOURCE and one --method")
        reports, what = rules.compare_compactions(args.sources, methods, args.robot, args.task, args.episodes,
                                                  args.evaluation_episodes, args.seed, args.min_experience,
                                                  args.max_error)
        from ics_lab.plugins import load_task

        table = reports[0].compacted.table
        print(rules.format_compactions(reports, what, tuple(load_task(table.task).summary_metrics) +
                                       ("optimal_steps",)))
        if args.evaluation_episodes:
            print(f"(greedy episodes: the mean over {args.evaluation_episodes} episodes of seed {args.seed}, the same "
                  "starts for every set; in brackets the full population's)")
        if len(reports) == 1:
            print(rules.show(table, limit, sort="strength"))
        if args.out:
            fmt = rules.export(table, args.out, force=args.force)
            print(f"wrote {args.out} ({fmt}): {len(table)} rules")
    else:
        found, tables = rules.find_basic(args.sources, args.robot, args.task, args.min_support, not args.every_rule,
                                         args.min_experience, args.max_error, args.compact, args.episodes)
        print(rules.format_basic(found, tables, limit, args.full))
    return 0


def _rules_parser(sub: argparse._SubParsersAction) -> None:
    ru = sub.add_parser("rules", help="rule tables: show, export, compact, and the basic rules across runs",
                        description="Learned rules as named data: SOURCE is a rule table (.parquet, .csv or .txt "
                        "written by rules export), a population .npz or a run folder (names from its run.json, else "
                        "give --task). A run starts from rules with ics-lab run ... --init-rules FILE.")
    rs = ru.add_subparsers(dest="rules_command", metavar="show|export|compact|basic")
    rs.required = True

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("--robot", default=None, metavar="NAME", help="the robot's population, in a run of several")
        p.add_argument("--task", default=None, metavar="TASK",
                       help="the task of a population without run.json (its bit and action names)")
        p.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                       help="with --task: a task option; repeatable")

    def listing(p: argparse.ArgumentParser, default: int) -> None:
        p.add_argument("--limit", type=int, default=default, help=f"rules to show (default {default})")
        p.add_argument("--all", action="store_true", help="show every rule")
        p.add_argument("--full", action="store_true", help="every specified bit by name (default: short, a "
                       "sensor's levels and a camera object's bits as one term)")

    def thresholds(p: argparse.ArgumentParser) -> None:
        p.add_argument("--min-experience", type=int, default=None, metavar="N",
                       help="a reliable rule's least experience (default: more than the task's theta_sub)")
        p.add_argument("--max-error", type=float, default=None, metavar="E",
                       help="a reliable rule's error is below this (default: the task's epsilon_0)")
        p.add_argument("--episodes", type=int, default=4, help="episodes of sampling sensor states, for a task "
                       "that cannot list its states (default 4)")

    sh = rs.add_parser("show", help="print the rules, one a line, by name",
                       description="Print the rules by bit and action name, strongest first.")
    sh.add_argument("source", metavar="SOURCE")
    listing(sh, 20)
    sh.add_argument("--sort", default="strength", choices=("strength", "numerosity", "fitness", "prediction",
                                                            "experience", "specificity"),
                    help="order of the rules (default strength: numerosity x fitness)")
    common(sh)
    ex = rs.add_parser("export", help="write the rules as a rule table (Parquet, CSV or text)",
                       description="Write SOURCE's rules as a rule table: Parquet, CSV or text by --out's suffix "
                       "(.parquet, .csv, .txt or .rules) or --format. Every format reads back to the same table.")
    ex.add_argument("source", metavar="SOURCE")
    ex.add_argument("--out", required=True, metavar="FILE", help="the table's file")
    ex.add_argument("--format", default=None, choices=("parquet", "csv", "text"), help="default: by the suffix")
    ex.add_argument("--force", action="store_true", help="replace an --out file that is not a rule table ics-lab wrote "
                    "(one that is, is replaced anyway)")
    common(ex)
    co = rs.add_parser("compact", help="compact populations (Wilson's CRA, a quick filter) and judge them",
                       description="Compact each SOURCE by each --method and compare them on the same states "
                       "(every state of a task that lists them, Woods2; else sampled sensor states): rules kept, "
                       "the share of states where the compacted set's greedy answer is the full population's, "
                       "and greedy episodes of the compacted set alone beside the full population's.")
    co.add_argument("sources", nargs="+", metavar="SOURCE")
    co.add_argument("--method", default="cra,filter", help="cra (Wilson's compact ruleset algorithm), filter (drop "
                    "inexperienced and inaccurate rules, keep the best per niche), or both comma-separated (default)")
    co.add_argument("--out", default=None, metavar="FILE", help="write the compacted rule table (one SOURCE, one "
                    "--method)")
    co.add_argument("--force", action="store_true", help="replace an --out file that is not a rule table ics-lab wrote")
    co.add_argument("--evaluation-episodes", type=int, default=100, metavar="K",
                    help="greedy episodes of each set (default 100; 0: none)")
    co.add_argument("--seed", type=int, default=2024, help="seed of the greedy episodes (default 2024)")
    co.add_argument("--limit", type=int, default=20, help="compacted rules to show, for one source and method")
    thresholds(co)
    common(co)
    ba = rs.add_parser("basic", help="the basic rules: rules that recur across runs, with their support",
                       description="Rules that recur across runs (seeds, teachers, arenas): a rule of some run, "
                       "supported by every run that holds it or a more general rule of its action; reported with "
                       "their support, by bit and action name. By default the runs' reliable rules count "
                       "(experience above theta_sub, error below epsilon_0).")
    ba.add_argument("sources", nargs="+", metavar="SOURCE")
    ba.add_argument("--min-support", type=int, default=2, help="least runs that hold a basic rule (default 2)")
    ba.add_argument("--every-rule", action="store_true", help="count every rule, not only the reliable ones")
    ba.add_argument("--compact", default=None, choices=("cra", "filter"),
                    help="compact each run first and look for basic rules among the compacted sets")
    listing(ba, 20)
    thresholds(ba)
    common(ba)
    ru.set_defaults(func=cmd_rules)


class _Parser(argparse.ArgumentParser):
    """argparse, with a mistake on the command line reported in one line (the usage text
    is one --help away) like every other error of the workbench."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} ({self.prog} --help shows the options)\n")


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="ics-lab", description="A research workbench for the Interactive "
                                "Classifier System: robots that learn from teaching.")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    r = sub.add_parser("run", help="one run of a task with a teacher", description=
                       "Run TASK for N explore+exploit problem pairs and write results.parquet/.csv, "
                       "population.npz (one population-ROBOT.npz per robot in a task of several) and run.json "
                       "into --out.")
    r.add_argument("task", metavar="TASK", help="a task name (ics-lab tasks lists them)")
    r.add_argument("--teacher", default="none", help="teacher spec: none, oracle, noisy:0.2, ... (default none); "
                   "with several robots one for all, one per robot in order (wall_follower,none or "
                   "wall_follower+none), or by name (robot1=none+robot0=wall_follower)")
    r.add_argument("--seed", type=int, default=0, help="random seed (default 0): same seed, same results")
    r.add_argument("--problems", type=int, default=1000, help="explore+exploit problem pairs (default 1000)")
    r.add_argument("--out", required=True, metavar="DIR", help="output folder")
    r.add_argument("--force", action="store_true", help="replace results already in --out")
    r.add_argument("--quiet", action="store_true", help="no progress line")
    r.add_argument("--record", action="store_true", help="also write run.rrd for the rerun viewer (ics-lab view DIR)")
    r.add_argument("--image-interval", type=_image_interval, default=None, metavar="K",
                   help=f"with --record or --live: a camera frame every K steps (default {DEFAULT_IMAGE_INTERVAL}; "
                   "0: none)")
    r.add_argument("--live", nargs="?", const="serve", default=None, metavar="WHERE",
                   help="stream the recording live to a rerun viewer on this machine, each step within 0.1 s: "
                   "--live (or serve, serve:PORT) serves it on 127.0.0.1 and prints the URL to connect a viewer "
                   "to; --live rerun+http://127.0.0.1:PORT/proxy sends it to a viewer already listening there "
                   "(rerun --bind 127.0.0.1 --port PORT); with --record, the file is written too. Put it after "
                   "TASK, or write "
                   "--live=WHERE")
    r.add_argument("--realtime", nargs="?", const="1", default=None, metavar="FACTOR",
                   help="pace the run to the wall clock: FACTOR simulated seconds per second (default 1: real "
                   "time; 0.5 slower, 4 faster); prints how far the loop lagged behind (after TASK, or "
                   "--realtime=FACTOR)")
    _add_learning_options(r)
    r.set_defaults(func=cmd_run)
    _teach_parser(sub)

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
    c.add_argument("--workers", type=int, default=None, help="parallel runs (default: the number of cores)")
    c.add_argument("--backend", default="local", choices=("local", "ray"),
                   help="local processes (default), or Ray tasks (pip install 'ics-lab[ray]')")
    c.add_argument("--ray-address", default=None, metavar="ADDR",
                   help="with --backend ray: an existing Ray cluster (e.g. ray://head:10001 or auto); "
                   "default: start a local Ray")
    c.add_argument("--record", nargs="?", const="all", default="none", choices=("none", "first", "all"),
                   help="write run.rrd for the rerun viewer: for every run (--record or --record all), or only "
                   "for seed 0 of each teacher and setting (--record first)")
    c.add_argument("--image-interval", type=_image_interval, default=None, metavar="K",
                   help=f"with --record: a camera frame every K steps (default {DEFAULT_IMAGE_INTERVAL}; 0: none)")
    c.add_argument("--out", required=True, metavar="DIR", help="output folder (the same folder resumes a sweep)")
    c.add_argument("--force", action="store_true", help="replace another sweep's results in --out")
    c.add_argument("--quiet", action="store_true", help="no progress line")
    _add_learning_options(c)
    c.set_defaults(func=cmd_compare)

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
    _add_learning_options(rp)
    rp.set_defaults(func=cmd_reproduce)

    ev = sub.add_parser("evaluate", help="greedy episodes of policies: random, a teacher, or a population",
                        description="Run greedy episodes (no learning, no teaching) of each --policy and print "
                        "the task's metrics: 'random', a teacher spec, or a population (.npz or run folder). In a "
                        "task of several robots (--option robots=N) every robot follows the policy, a run folder "
                        "gives each robot its own population, and each robot's metrics are printed.")
    ev.add_argument("task", metavar="TASK")
    ev.add_argument("--policy", action="append", required=True,
                    help="random, a teacher spec, or a population (.npz or run folder); repeatable")
    ev.add_argument("--episodes", type=int, default=5, help="episodes per policy (default 5)")
    ev.add_argument("--seed", type=int, default=2024, help="seed of the start poses and noise (default 2024)")
    ev.add_argument("--option", action="append", default=[], metavar="NAME=VALUE", help="a task option")
    ev.set_defaults(func=cmd_evaluate)
    ag = sub.add_parser("agree", help="agreement of learned populations on sampled sensor states",
                        description="Per pair of populations, the probability that their greedy steps take the "
                        "same action, averaged over sampled sensor states (states met by the task's scripted teacher "
                        "and by random actions). Ties between best actions are broken at random, as the learner "
                        "does, so a population with ties agrees with itself below 1 (the diagonal).")
    ag.add_argument("task", metavar="TASK")
    ag.add_argument("populations", nargs="+", metavar="POPULATION", help="population.npz files or run folders")
    ag.add_argument("--episodes", type=int, default=4, help="episodes of sampling (default 4)")
    ag.add_argument("--option", action="append", default=[], metavar="NAME=VALUE", help="a task option")
    ag.add_argument("--robot", default=None, metavar="NAME",
                    help="in a task of several robots, the robot whose populations and states are compared "
                    "(default robot0)")
    ag.set_defaults(func=cmd_agree)
    df = sub.add_parser("differences", help="what differs between learned populations, in bit and action names",
                        description="Rules that some populations hold reliably and others do not (experience above "
                        "theta_sub and error below epsilon_0, as XCS trusts a subsumer; ranked by numerosity x "
                        "fitness), and sensor states they answer with different greedy actions (grouped by the "
                        "answers, written as the few shared bits that tell the group from the other states; --full: "
                        "every bit they share). Bit and action names come from the run folders' run.json, else from "
                        "--task. A run folder of several robots stands for each of its robots unless --robot names one.")
    df.add_argument("populations", nargs="+", metavar="POPULATION", help="population.npz files or run folders")
    df.add_argument("--task", default=None, metavar="TASK",
                    help="the populations' task (default: the one their run.json names)")
    df.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                    help="a task option (default: the first run's options)")
    df.add_argument("--robot", default=None, metavar="NAME",
                    help="in runs of several robots, compare this robot's populations (default: every robot's)")
    df.add_argument("--limit", type=int, default=10, help="differences of each kind to show (default 10)")
    df.add_argument("--episodes", type=int, default=4,
                    help="episodes of sampling states (default 4); 0: compare on the reliable rules' conditions")
    df.add_argument("--min-experience", type=int, default=None, metavar="N",
                    help="a reliable rule's least experience (default: more than the learner's theta_sub)")
    df.add_argument("--max-error", type=float, default=None, metavar="E",
                    help="a reliable rule's error is below this (default: the learner's epsilon_0)")
    df.add_argument("--full", action="store_true",
                    help="write every specified bit of a rule and every bit a group's states share (default: "
                    "short, the 1-bits first and a sensor's or camera object's bits as one term)")
    df.set_defaults(func=cmd_differences)

    vw = sub.add_parser("view", help="open a run's recording in the rerun viewer",
                        description="Open RUN/run.rrd (or an .rrd file) in the rerun viewer that ships with "
                        "rerun-sdk, with rerun's analytics turned off.")
    vw.add_argument("run", metavar="RUN", help="a run folder written with --record, or an .rrd file")
    vw.add_argument("--print-command", action="store_true", help="print the viewer command instead of running it")
    vw.add_argument("--bind", default="127.0.0.1", metavar="ADDR",
                    help="IP address the viewer's gRPC server listens on (default 127.0.0.1: only this machine "
                    "can connect; 0.0.0.0: every machine that reaches this one)")
    vw.set_defaults(func=cmd_view)

    t = sub.add_parser("tasks", help="list the tasks and their options", description="List tasks and options.")
    t.set_defaults(func=cmd_tasks)
    te = sub.add_parser("teachers", help="list the teachers and their parameters",
                        description="List teachers and their parameters.")
    te.set_defaults(func=cmd_teachers)
    pop = sub.add_parser("population", help="print a saved population", description="Print a population.npz.")
    pop.add_argument("file", metavar="FILE", help="a population .npz written by a run, or a run folder")
    pop.add_argument("--limit", type=int, default=40, help="rows to show (default 40)")
    pop.add_argument("--all", action="store_true", help="show every rule")
    pop.add_argument("--robot", default=None, metavar="NAME", help="the robot's population, in a run of several")
    pop.set_defaults(func=cmd_population)
    _rules_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except IcsLabError as exc:
        print(f"ics-lab: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a disk full or a folder that vanished mid-run
        print(f"ics-lab: error: {exc.filename or ''}: {exc.strerror or exc}; check the path and free space",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ics-lab: interrupted; every file already written is complete (each is written atomically), "
              "the run in progress was not saved", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
