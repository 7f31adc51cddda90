"""The commands on learned populations: evaluate, agree, differences, population and rules."""

from __future__ import annotations

import argparse
import math

from ics_lab.cli.arguments import add_task_option, task_spec
from ics_lab.cli.report import basic_rules_text, compactions_text, evaluation_text, rules_text, snapshots_text, table
from ics_lab.errors import ConfigError


def _judging_spec(args: argparse.Namespace, paths: list[str]):
    """The task of ``args`` in the options its run folders among ``paths`` were run with, the
    given --option over them (``judging_options``)."""
    from ics_lab.populations.evaluate import judging_options
    from ics_lab.runs.run import RunSpec

    given = task_spec(args, args.task).task_options
    return RunSpec(task=args.task, task_options=judging_options(args.task, paths, given))


def cmd_evaluate(args: argparse.Namespace) -> int:
    from ics_lab.populations.evaluate import evaluations

    print(evaluation_text(evaluations(_judging_spec(args, args.policy), args.policy, args.episodes, args.seed),
                          args.episodes), end="")
    return 0


def add_evaluate(sub: argparse._SubParsersAction) -> None:
    """ics-lab evaluate"""
    ev = sub.add_parser("evaluate", help="greedy episodes of policies: random, a teacher, or a population",
                        description="Run greedy episodes (no learning, no teaching) of each --policy and print "
                        "the task's metrics: 'random', a teacher spec, or a population (.npz or run folder). In a "
                        "task of several robots (--option robots=N) every robot follows the policy, a run folder "
                        "gives each robot its own population, and each robot's metrics are printed. Run folders "
                        "give the task options they were run with (every option their run.json records); --option "
                        "changes the world they are judged in (arena=lshape), not their robots.")
    ev.add_argument("task", metavar="TASK")
    ev.add_argument("--policy", action="extend", nargs="+", required=True, metavar="POLICY",
                    help="random, a teacher spec, or a population (.npz, a run folder, or a snapshot folder of "
                    "one: RUN/snapshots/*); several after one --policy, and repeatable")
    ev.add_argument("--episodes", type=int, default=5, help="episodes per policy (default 5)")
    ev.add_argument("--seed", type=int, default=2024, help="seed of the start poses and noise (default 2024)")
    add_task_option(ev, "a task option; repeatable")
    ev.set_defaults(func=cmd_evaluate)


def cmd_snapshots(args: argparse.Namespace) -> int:
    from ics_lab.plugins import load_task
    from ics_lab.populations.evaluate import evaluate_snapshots
    from ics_lab.runs.run import task_options

    metric = args.metric or load_task(args.task).summary_metrics[0]
    found = evaluate_snapshots(args.task, args.runs, task_options(args.task, args.option), args.reference,
                               args.episodes, args.seed, args.start, metric)
    print(snapshots_text(found, metric), end="")
    return 0


def add_snapshots(sub: argparse._SubParsersAction) -> None:
    """ics-lab snapshots"""
    sn = sub.add_parser("snapshots", help="greedy episodes of the population snapshots of runs (a learning curve "
                        "that shows a collapse)",
                        description="Evaluate every population snapshot (RUN/snapshots/K/, saved by run or compare "
                        "--snapshots K) of each RUN in the same greedy episodes, in the task options the run was "
                        "run with (--option overrides them: learned in one room, judged in another), beside a "
                        "reference policy; print the metric per snapshot and run, and each run's last, mean and "
                        "lowest snapshot as a share of the reference's.")
    sn.add_argument("task", metavar="TASK")
    sn.add_argument("runs", nargs="+", metavar="RUN", help="run folders with snapshots (a sweep's: DIR/runs/*)")
    sn.add_argument("--episodes", type=int, default=10, help="greedy episodes per snapshot (default 10)")
    sn.add_argument("--seed", type=int, default=2024, help="seed of the start poses and noise (default 2024)")
    sn.add_argument("--reference", default=None, metavar="POLICY",
                    help="the policy the snapshots are judged against (default: the task's scripted teacher)")
    sn.add_argument("--metric", default=None, help="the metric shown (default: the task's main one)")
    sn.add_argument("--from", dest="start", type=int, default=0, metavar="K",
                    help="only the snapshots from problem K on (default 0: all)")
    add_task_option(sn, "a task option, over the runs' own; repeatable")
    sn.set_defaults(func=cmd_snapshots)


def cmd_agree(args: argparse.Namespace) -> int:
    from ics_lab.populations.evaluate import agree_with_teacher, compare_populations

    if args.teacher is not None:
        found = agree_with_teacher(_judging_spec(args, args.populations), args.populations, args.teacher,
                                   episodes=args.episodes, robot=args.robot)
        print(f"agreement with {found.teacher}'s advice on the {found.n_states} steps it advised when it drove "
              f"({args.episodes} episodes, {found.n_distinct} distinct sensor states)")
        rows = [[path, f"{v:.2f}"] for path, v in zip(args.populations, found.agreement)]
        print(table(rows, ["population", "agreement"]))
        if len(args.populations) < 2:
            return 0
        print()
    n_states, matrix = compare_populations(_judging_spec(args, args.populations), args.populations,
                                           episodes=args.episodes, robot=args.robot, states=args.states)
    what = "sensor states met in the populations' own greedy episodes" if args.states == "learned" else \
        "sampled sensor states"
    print(f"agreement of greedy actions on {n_states} {what}")
    rows = [[f"#{i + 1} {path}"] + [f"{v:.2f}" for v in row] for i, (path, row) in enumerate(zip(args.populations, matrix))]
    print(table(rows, [""] + [f"#{i + 1}" for i in range(len(args.populations))]))
    return 0


def add_agree(sub: argparse._SubParsersAction) -> None:
    """ics-lab agree"""
    ag = sub.add_parser("agree", help="agreement of learned populations on sampled sensor states",
                        description="Per pair of populations, the probability that their greedy steps take the "
                        "same action, averaged over sampled sensor states (states met by the task's scripted teacher "
                        "and by random actions, or with --states learned by the populations themselves). Ties "
                        "between best actions are broken at random, as the learner does, so a population with "
                        "ties agrees with itself below 1 (the diagonal).")
    ag.add_argument("task", metavar="TASK")
    ag.add_argument("populations", nargs="+", metavar="POPULATION", help="population.npz files or run folders")
    ag.add_argument("--episodes", type=int, default=4, help="episodes of sampling (default 4; with --states "
                    "learned, per population)")
    ag.add_argument("--states", choices=("teacher", "learned"), default="teacher",
                    help="teacher (default): states met by the task's scripted teacher and by random actions; "
                    "learned: states met by each population's own greedy episodes, pooled")
    add_task_option(ag, "a task option; repeatable")
    ag.add_argument("--robot", default=None, metavar="NAME",
                    help="in a task of several robots, the robot whose populations and states are compared "
                    "(default robot0)")
    ag.add_argument("--teacher", default=None, metavar="SPEC",
                    help="first each population's agreement with this teacher's advice, on the states the "
                    "teacher meets when it drives the robot itself (--episodes of them): how much of what "
                    "it taught a learner does; one population is enough")
    ag.set_defaults(func=cmd_agree)


def cmd_differences(args: argparse.Namespace) -> int:
    from ics_lab.populations.differences import between_groups, population_differences
    from ics_lab.mining.differences import Reliability, group_report, report

    if args.limit < 0:
        raise ConfigError(f"--limit {args.limit}: use a number >= 0")
    if args.min_experience is not None and args.min_experience < 0:
        raise ConfigError(f"--min-experience {args.min_experience}: use an integer >= 0")
    if args.max_error is not None and not (args.max_error > 0 and math.isfinite(args.max_error)):
        raise ConfigError(f"--max-error {args.max_error}: use a finite number > 0 (a reliable rule's error is below it)")
    reliability = Reliability(args.min_experience, args.max_error)
    if args.group:
        if args.populations:
            raise ConfigError(f"give populations ({' '.join(args.populations)}) or two --group, not both")
        found = between_groups(args.group, task=args.task, options=args.option, robot=args.robot,
                               episodes=args.episodes, reliability=reliability, correction=args.correction or "holm")
        print(group_report(found, limit=args.limit, full=args.full))
        return 0
    if args.correction is not None:
        raise ConfigError(f"--correction {args.correction} applies to two --group only")
    found = population_differences(args.populations, task=args.task, options=args.option, robot=args.robot,
                                   episodes=args.episodes, reliability=reliability)
    print(report(found, limit=args.limit, full=args.full))
    return 0


def add_differences(sub: argparse._SubParsersAction) -> None:
    """ics-lab differences"""
    df = sub.add_parser("differences", help="what differs between learned populations, in bit and action names",
                        description="Rules that some populations hold reliably and others do not (experience above "
                        "theta_sub and error below epsilon_0, as XCS trusts a subsumer; ranked by numerosity x "
                        "fitness), and sensor states they answer with different greedy actions (grouped by the "
                        "answers, written as the few shared bits that tell the group from the other states; --full: "
                        "every bit they share). Bit and action names come from the run folders' run.json, else from "
                        "--task. A run folder of several robots stands for each of its robots unless --robot names "
                        "one. With two --group (a condition's runs, a seed each), the states and rules whose answers "
                        "differ between the groups more than between the seeds of one group: an exact permutation "
                        "test of each, corrected for the number tested (--correction).")
    df.add_argument("populations", nargs="*", metavar="POPULATION", help="population.npz files or run folders")
    df.add_argument("--group", action="append", nargs="+", default=[], metavar="NAME_OR_RUN",
                    help="a group to compare: its name, then its runs (population files or run folders, one seed "
                    "each); give it twice, e.g. --group cooperative runs/coop/* --group competitive runs/comp/*")
    df.add_argument("--correction", choices=("holm", "bh"), default=None,
                    help="with --group: Holm's (the family-wise error, default) or Benjamini-Hochberg's (the false "
                    "discovery rate) correction for the number of states, and of rules, tested")
    df.add_argument("--task", default=None, metavar="TASK",
                    help="the populations' task (default: the one their run.json names)")
    add_task_option(df, "a task option (default: the first run's options)")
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


def cmd_population(args: argparse.Namespace) -> int:
    from ics_lab.store.populations import load_population

    if args.limit < 0:
        raise ConfigError(f"--limit {args.limit}: use a number >= 0, or --all")
    print(load_population(args.file, args.robot).population.format(limit=None if args.all else args.limit))
    return 0


def add_population(sub: argparse._SubParsersAction) -> None:
    """ics-lab population"""
    pop = sub.add_parser("population", help="print a saved population", description="Print a population.npz.")
    pop.add_argument("file", metavar="FILE", help="a population .npz written by a run, or a run folder")
    pop.add_argument("--limit", type=int, default=40, help="rows to show (default 40)")
    pop.add_argument("--all", action="store_true", help="show every rule")
    pop.add_argument("--robot", default=None, metavar="NAME", help="the robot's population, in a run of several")
    pop.set_defaults(func=cmd_population)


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
        print(rules_text(load_rules(args.source, args.robot, args.task, options), limit, args.full, args.sort,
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
                                                  args.max_error, args.states)
        from ics_lab.plugins import load_task

        table = reports[0].compacted.table
        print(compactions_text(reports, what, tuple(load_task(table.task).summary_metrics) +
                                       ("optimal_steps",)))
        if args.evaluation_episodes:
            print(f"(greedy episodes: the mean over {args.evaluation_episodes} episodes of seed {args.seed}, the same "
                  "starts for every set; in brackets the full population's)")
        if len(reports) == 1:
            print(rules_text(table, limit, sort="strength"))
        if args.out:
            fmt = rules.export(table, args.out, force=args.force)
            print(f"wrote {args.out} ({fmt}): {len(table)} rules")
    else:
        found, tables = rules.find_basic(args.sources, args.robot, args.task, args.min_support, not args.every_rule,
                                         args.min_experience, args.max_error, args.compact, args.episodes)
        print(basic_rules_text(found, tables, limit, args.full))
    return 0


def add_rules(sub: argparse._SubParsersAction) -> None:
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
        add_task_option(p, "with --task: a task option; repeatable")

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
    co.add_argument("--states", choices=("teacher", "learned"), default="teacher",
                    help="for a task that cannot list its states: teacher (default), the states of the task's "
                    "scripted teacher and of random actions; learned, the states the full population meets in "
                    "its own greedy episodes (--episodes of them)")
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


def cmd_picture(args: argparse.Namespace) -> int:
    from ics_lab.populations.pictures import picture

    path, title = picture(_judging_spec(args, [args.policy]), args.policy, args.out, args.seed)
    print(f"{path}: {title}")
    return 0


def add_picture(sub: argparse._SubParsersAction) -> None:
    """ics-lab picture"""
    pi = sub.add_parser("picture", help="draw a policy's greedy episode from above as a PNG",
                        description="Run one greedy episode of --policy (the first of ics-lab evaluate's at the "
                        "same --seed) and draw it as a PNG: the arena from above, each robot's path (coloured by "
                        "the task's reward where the task says what a rewarded step is: wall following's band), its "
                        "start and its last heading, and the moving things (soccer: the ball and the scripted side). "
                        "The same episode gives the same bytes with the locked versions.")
    pi.add_argument("task", metavar="TASK", help="a task name (ics-lab tasks lists them)")
    pi.add_argument("--policy", required=True, metavar="POLICY",
                    help="random, a teacher spec, or a population (.npz, a run folder, or a snapshot folder of one)")
    pi.add_argument("--out", required=True, metavar="FILE.png", help="the picture to write")
    pi.add_argument("--seed", type=int, default=2024, help="seed of the start pose and noise (default 2024)")
    add_task_option(pi, "a task option; repeatable (arena=lshape: a run judged in another room)")
    pi.set_defaults(func=cmd_picture)
