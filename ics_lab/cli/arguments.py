"""The arguments several commands share, declared once: the learner and teaching options, the
seeds, the camera interval, real-time pacing, the live stream, and the parser that reports a
mistake in one line."""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING, NoReturn

from ics_lab.display.records import DEFAULT_IMAGE_INTERVAL
from ics_lab.errors import ConfigError

if TYPE_CHECKING:
    from ics_lab.runs.run import RunSpec


class Parser(argparse.ArgumentParser):
    """argparse, with a mistake on the command line reported in one line (the usage text
    is one --help away) like every other error of the workbench."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} ({self.prog} --help shows the options)\n")


def image_interval(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} is invalid: give a number of steps, or 0 for no camera frames")
    return value


def seed_range(text: str) -> tuple[int, int]:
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


def interval(args: argparse.Namespace, recording: bool) -> int:
    """The camera interval of a recording; --image-interval means nothing without --record."""
    if args.image_interval is None:
        return DEFAULT_IMAGE_INTERVAL
    if not recording:
        raise ConfigError(f"--image-interval {args.image_interval} needs --record: it sets how often a recording "
                          "keeps a camera frame")
    return args.image_interval


def add_task_option(p: argparse.ArgumentParser | argparse._ArgumentGroup, help: str) -> None:
    """--option NAME=VALUE, a task option (repeatable), as every command that builds a task takes it."""
    p.add_argument("--option", action="append", default=[], metavar="NAME=VALUE", help=help)


def add_learning_options(p: argparse.ArgumentParser, defaults: dict[str, str] | None = None) -> None:
    """The learner's and the teaching options; ``defaults`` names the defaults a command sets
    otherwise than RunSpec (by option name, as its help shows them)."""
    from ics_lab.runs.run import TEACHING_OPTIONS

    defaults = defaults or {}
    g = p.add_argument_group("learner and teaching")
    g.add_argument("--xcs", action="append", default=[], metavar="NAME=VALUE",
                   help="override an XCS parameter (Butz & Wilson names: N, beta, theta_GA, P_hash, ...); repeatable")
    add_task_option(g, "a task option (ics-lab tasks shows them); repeatable")
    for option in TEACHING_OPTIONS.values():  # declared once, on RunSpec
        meta = option.metadata
        fallback = option.metadata["fallback"]
        default = f" (default {defaults[option.name]})" if option.name in defaults else \
            f" (default: the task's, ics-lab tasks shows it; else {fallback})" if fallback is not None else \
            "" if option.default is None else f" (default {option.default})"
        metavar = "{" + ",".join(meta["choices"]) + "}" if meta["choices"] else "VALUE"
        g.add_argument(meta["flag"], dest=option.name, default=None, metavar=metavar, help=meta["help"] + default)


def add_snapshots(p: argparse.ArgumentParser, whose: str) -> None:
    """--snapshots K: the populations saved every K problems (run and compare)."""
    p.add_argument("--snapshots", type=int, default=0, metavar="K",
                   help=f"save each robot's population every K problems into {whose}snapshots/PROBLEM/ (default 0: "
                   "none); ics-lab evaluate --policy takes such a folder, so a collapse of the greedy policy shows")


def teaching_options(args: argparse.Namespace) -> dict:
    """The teaching options given on the command line, parsed as RunSpec declares them (the
    ones not given keep RunSpec's defaults)."""
    from ics_lab.runs.run import TEACHING_OPTIONS, teaching_value

    return {option.name: teaching_value(grid, getattr(args, option.name), option.metadata["flag"])
            for grid, option in TEACHING_OPTIONS.items() if getattr(args, option.name) is not None}


def spec_of(args: argparse.Namespace, task: str, teacher: str = "none", seed: int = 0, problems: int = 1) -> RunSpec:
    from ics_lab.runs.run import RunSpec, task_options, xcs_overrides

    return RunSpec(task=task, teacher=teacher, seed=seed, problems=problems,
                   task_options=task_options(task, args.option), xcs=xcs_overrides(args.xcs),
                   snapshots=getattr(args, "snapshots", 0), **teaching_options(args))


def task_spec(args: argparse.Namespace, task: str) -> RunSpec:
    from ics_lab.runs.run import RunSpec, task_options

    return RunSpec(task=task, task_options=task_options(task, args.option))


def realtime_factor(text: str | None) -> float | None:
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


def live_target(text: str | None) -> str | None:
    """--live WHERE, its form checked before anything runs or is written."""
    if text is not None:
        from ics_lab.display.rerun import check_live_form

        check_live_form(text)
    return text
