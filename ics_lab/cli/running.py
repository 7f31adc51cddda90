"""ics-lab run and ics-lab teach: one run of a task, and a person's teaching session."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ics_lab.cli.arguments import (add_learning_options, add_snapshots, image_interval, interval, live_target,
                                  realtime_factor, spec_of, task_spec)
from ics_lab.cli.report import evaluation_text, final_text, pacer_text, summary_text
from ics_lab.display.records import DEFAULT_IMAGE_INTERVAL


def cmd_run(args: argparse.Namespace) -> int:
    live, realtime = live_target(args.live), realtime_factor(args.realtime)
    from ics_lab.store.results import to_arrow
    from ics_lab.runs.run import run
    from ics_lab.store.populations import population_files
    from ics_lab.analysis.summary import final_figures, milestones_for, summarize
    from ics_lab.plugins import load_task

    spec = spec_of(args, args.task, args.teacher, args.seed, args.problems)
    step = max(args.problems // 10, 1)

    def progress(problem: int) -> None:
        if problem % step == 0 or problem == args.problems:
            print(f"\r  problem {problem}/{args.problems}", end="", file=sys.stderr, flush=True)

    def announce(url: str) -> None:
        if url.startswith("http://"):  # --live web: rerun's web viewer, for a browser
            from ics_lab.display.viewer import served_text, web_ports

            print(served_text("the live run in rerun's web viewer", url, web_ports(url)).replace(
                "Ctrl-C stops it.", "It serves until the run ends."), file=sys.stderr, flush=True)
            return
        print(f"streaming live to {url}" + (f" (point a viewer at it: rerun --connect {url} --bind "
                                            "127.0.0.1; it serves until the run ends)"
                                            if live.startswith("serve") else ""),
              file=sys.stderr, flush=True)

    result = run(spec, args.out, progress=None if args.quiet else progress, overwrite=args.force,
                 record=args.record, image_interval=interval(args, args.record or live is not None),
                 live=live, realtime=realtime, announce=announce)
    if not args.quiet:
        print(file=sys.stderr)
    table = to_arrow(result.columns)
    task_cls = load_task(args.task)
    metrics = result.task_metrics
    print(summary_text(summarize(table, metrics=metrics, milestones=milestones_for(args.problems),
                                 group_by=task_cls.group_by)), end="")
    print(final_text(final_figures(table, metric=metrics[0], group_by=task_cls.group_by)), end="")
    if task_cls.baselines:
        from ics_lab.populations.evaluate import evaluations

        found = evaluations(task_spec(args, args.task), [*task_cls.baselines, args.out], episodes=5, seed=2024)
        print(evaluation_text(found, 5, title="greedy episodes beside the baselines"), end="")
    if result.pacer is not None:
        print(pacer_text(result.pacer))
    files = population_files(result.robots)
    rules = ", ".join(f"{name} {x.pop.macro_size} rules ({x.pop.micro_size} micro)"
                      for name, x in zip(result.robots, result.learners))
    taken = args.problems // spec.snapshots if spec.snapshots else 0
    print(f"{spec.run_id}: {args.problems} problems in {result.seconds:.1f} s; {rules}; wrote "
          f"{args.out}/results.parquet, results.csv, {', '.join(files)}, run.json"
          f"{', run.rrd (ics-lab view ' + args.out + ')' if args.record else ''}"
          f"{f', snapshots/ ({taken}: ics-lab snapshots {args.task} {args.out})' if taken else ''}")
    return 0


def add_run(sub: argparse._SubParsersAction) -> None:
    """ics-lab run"""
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
    r.add_argument("--image-interval", type=image_interval, default=None, metavar="K",
                   help=f"with --record or --live: a camera frame every K steps (default {DEFAULT_IMAGE_INTERVAL}; "
                   "0: none)")
    r.add_argument("--live", nargs="?", const="serve", default=None, metavar="WHERE",
                   help="stream the recording live to a rerun viewer on this machine, each step within 0.1 s: "
                   "--live (or serve, serve:PORT) serves it on 127.0.0.1 and prints the URL to connect a viewer "
                   "to; --live web (or web:PORT) serves rerun's web viewer too and prints the page's URL for a "
                   "browser; --live rerun+http://127.0.0.1:PORT/proxy sends it to a viewer already listening there "
                   "(rerun --bind 127.0.0.1 --port PORT); with --record, the file is written too. Put it after "
                   "TASK, or write "
                   "--live=WHERE")
    r.add_argument("--realtime", nargs="?", const="1", default=None, metavar="FACTOR",
                   help="pace the run to the wall clock: FACTOR simulated seconds per second (default 1: real "
                   "time; 0.5 slower, 4 faster); prints how far the loop lagged behind (after TASK, or "
                   "--realtime=FACTOR)")
    add_snapshots(r, "--out's ")
    add_learning_options(r)
    r.set_defaults(func=cmd_run)


TEACH_DEFAULTS = {"trigger": "any", "teachings": None, "steps_per_teaching": 1}  # ics-lab teach's own


def cmd_teach(args: argparse.Namespace) -> int:
    from ics_lab.runs.teach import TeachSettings, teach

    realtime = realtime_factor(args.realtime)
    live = None if args.live == "off" else live_target(args.live)
    spec = spec_of(args, args.task, "none", args.seed, 1)
    for option, value in TEACH_DEFAULTS.items():
        if getattr(args, option) is None:  # a person may step in at any step, without a limit
            setattr(spec, option, value)
    settings = TeachSettings(teacher=args.teacher, robot=args.robot, others=args.others, realtime=realtime,
                             view=args.view, live=live, viewer=args.viewer, record=args.record,
                             episodes=args.episodes, alarm_distance=args.alarm_distance,
                             greedy=args.autonomous == "greedy", force=args.force)
    result = teach(spec, args.out, settings)
    try:
        print(f"{result.reason}: {result.episodes} episodes, {result.steps} steps, {result.taught} taught; wrote "
              f"{result.session_file}, {', '.join(str(Path(args.out) / f) for f in result.populations)}"
              f"{', results, run.json' if result.episodes else ''}; replay it with --teacher "
              f"replay:{result.session_file}", flush=True)
    except OSError:  # the terminal is gone (a hang-up): the session is saved, and there is no one to tell
        pass
    return 0


def add_teach(sub: argparse._SubParsersAction) -> None:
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
                   help="where to stream: serve (default), serve:PORT, web (rerun's web viewer for a browser, here "
                   "or on a laptop through ssh: the page's URL is printed), web:PORT, a viewer's "
                   "rerun+http://127.0.0.1:PORT/proxy, or off")
    t.add_argument("--viewer", default="auto", choices=("auto", "open", "none"),
                   help="open the rerun viewer on the stream: auto (where there is a display; default), open, none")
    t.add_argument("--record", action="store_true", help="also write run.rrd (ics-lab view DIR)")
    t.add_argument("--alarm-distance", type=float, default=0.02, metavar="METRES",
                   help="an IR range below this rings the alarm (default 0.02; 0: the task's own alarm only)")
    t.add_argument("--autonomous", default="greedy", choices=("greedy", "explore"),
                   help="when you let go, the robot takes its rules' best action (greedy, default) or explores as "
                   "in ics-lab run's explore problems")
    t.add_argument("--force", action="store_true", help="replace results already in --out")
    add_learning_options(t, {"trigger": "any: you may step in at any step", "teachings": "-1: no limit",
                              "steps_per_teaching": "1"})
    t.set_defaults(func=cmd_teach)
