"""ics-lab view, tasks and teachers: a recording in the viewer, and what the registry holds."""

from __future__ import annotations

import argparse


def cmd_view(args: argparse.Namespace) -> int:
    from ics_lab.display.viewer import view, view_web

    if args.web:
        if args.bind != "127.0.0.1":
            from ics_lab.errors import ConfigError

            raise ConfigError("--bind with --web: the web viewer serves on 127.0.0.1 only; reach it from another "
                              "machine through the ssh tunnel it prints")
        view_web(args.run, port=args.port, dry_run=args.print_command)
        return 0
    if args.port is not None:
        from ics_lab.errors import ConfigError

        raise ConfigError("--port needs --web (the port of the web viewer's page)")
    view(args.run, dry_run=args.print_command, bind=args.bind)
    return 0


def add_view(sub: argparse._SubParsersAction) -> None:
    """ics-lab view"""
    vw = sub.add_parser("view", help="open a run's recording in the rerun viewer",
                        description="Open RUN/run.rrd (or an .rrd file) in the rerun viewer that ships with "
                        "rerun-sdk, with rerun's analytics turned off: in a window, or with --web in a browser, "
                        "served from this machine (a headless server: open it from a laptop through ssh).")
    vw.add_argument("run", metavar="RUN", help="a run folder written with --record, or an .rrd file")
    vw.add_argument("--web", action="store_true",
                    help="serve rerun's web viewer on 127.0.0.1 instead of opening a window (no display needed): "
                    "prints its URL and the ssh tunnel to reach it from a laptop; runs until Ctrl-C")
    vw.add_argument("--port", type=int, metavar="P",
                    help="with --web: the page's port (default 9090, or a free one if it is taken)")
    vw.add_argument("--print-command", action="store_true",
                    help="print the viewer command (with --web: the URL the page would have) instead of running it")
    vw.add_argument("--bind", default="127.0.0.1", metavar="ADDR",
                    help="IP address the viewer's gRPC server listens on (default 127.0.0.1: only this machine "
                    "can connect; 0.0.0.0: every machine that reaches this one); not with --web, which serves on "
                    "127.0.0.1 only (reach it through the ssh tunnel it prints)")
    vw.set_defaults(func=cmd_view)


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


def add_tasks(sub: argparse._SubParsersAction) -> None:
    """ics-lab tasks"""
    t = sub.add_parser("tasks", help="list the tasks and their options", description="List tasks and options.")
    t.set_defaults(func=cmd_tasks)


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


def add_teachers(sub: argparse._SubParsersAction) -> None:
    """ics-lab teachers"""
    te = sub.add_parser("teachers", help="list the teachers and their parameters",
                        description="List teachers and their parameters.")
    te.set_defaults(func=cmd_teachers)

