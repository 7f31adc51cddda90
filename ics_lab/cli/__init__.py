"""The ``ics-lab`` command: it parses the arguments, calls the rooms below (runs, sweeps,
populations, analysis, store) and prints what they return.

- ``arguments``: the arguments several commands share, declared once;
- ``running`` (run, teach), ``sweeping`` (compare, reproduce), ``populations`` (evaluate, agree,
  differences, population, rules), ``listing`` (view, tasks, teachers): one module per family,
  each command's parser beside the function that carries it out;
- ``report``: text made from data.

May import: every room (lazily, inside the commands, so that ``--help`` and a Woods2 run stay
light).
"""

from __future__ import annotations

import sys

from ics_lab.cli import listing, populations, running, sweeping
from ics_lab.cli.arguments import Parser
from ics_lab.errors import IcsLabError


def parser() -> Parser:
    p = Parser(prog="ics-lab", description="A research workbench for the Interactive "
                                "Classifier System: robots that learn from teaching.")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for add in (running.add_run, running.add_teach, sweeping.add_compare, sweeping.add_reproduce,
                populations.add_evaluate, populations.add_picture, populations.add_snapshots, populations.add_agree,
                populations.add_differences, listing.add_view, listing.add_tasks, listing.add_teachers,
                populations.add_population, populations.add_rules):
        add(sub)  # in this order, the order --help lists them
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except IcsLabError as exc:
        print(f"ics-lab: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a disk full or a folder that vanished mid-run, where no writer named its file
        what = f"{exc.filename}: " if exc.filename else "a file could not be read or written: "
        print(f"ics-lab: error: {what}{exc.strerror or exc}; check the path, its permissions and its file system's "
              "free space", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ics-lab: interrupted; every file already written is complete (each is written atomically), "
              "the run in progress was not saved", file=sys.stderr)
        return 130
