"""Real-time factor of the full wall-following loop: physics, sensing, XCS and teacher.

Runs explore+exploit episode pairs of ``wall_follow`` through the run's driver, one
ICS session per robot (teacher: wall_follower, with a budget), and prints simulated
seconds per wall-clock second, without the camera (IR encoder) and with a 64x48
camera image and its colour feature in the encoder (ir+camera), for one robot and
for two robots in one arena (each with its own learner and teacher).

``--baseline REV`` measures another version of ics-lab side by side: the tree of git
revision REV is unpacked into a temporary folder, and its own copy of this benchmark
and this one run in turns as fresh processes (each going first every other time),
``--repeats`` times each; the medians and their ratio are printed (one robot: what both
versions can run).

    python benchmarks/wall_follow_speed.py [--pairs 12] [--arena square] [--robots 1,2]
    python benchmarks/wall_follow_speed.py --baseline 11de8ea [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ENCODERS = (("ir", 100), ("ir+camera", 20))  # encoder, target real-time factor for one robot
LINE = re.compile(r"^(\S+)\s.*real-time factor\s+([0-9.]+)x", re.M)


def measure(encoder: str, pairs: int, arena: str, robots: int = 1) -> tuple[float, float]:
    from ics_lab.runs.driver import Driver
    from ics_lab.runs.run import RunSpec, build

    spec = RunSpec("wall_follow", "wall_follower", seed=0, problems=pairs, teachings=100, steps_per_teaching=10,
                   task_options={"encoder": encoder, "arena": arena, "robots": robots})
    task, sessions, _ = build(spec)
    driver = Driver(task, sessions)
    start = time.perf_counter()
    for _ in range(pairs):
        for explore in (True, False):
            driver.run_problem(explore)
    wall = time.perf_counter() - start
    simulated = 2 * pairs * task.max_steps * task.control_dt
    task.close()
    return simulated, wall


def _factors(output: str) -> dict[str, float]:
    """The printed factors of one robot by encoder, from this benchmark's output or an older one's."""
    return {label: float(value) for label, value in LINE.findall(output)}


def _unpack(revision: str, into: Path) -> Path:
    """The tree of a git revision in ``into``, importable as ics_lab (its plug-in folders linked in)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", revision], capture_output=True)
    if archive.returncode:
        raise SystemExit(f"--baseline {revision}: {archive.stderr.decode().strip()} (give a commit of this repository)")
    with tarfile.open(fileobj=BytesIO(archive.stdout)) as tar:
        tar.extractall(into, filter="data")
    for folder in ("tasks", "teachers", "models"):
        (into / "ics_lab" / folder).symlink_to(into / folder)
    return into


def baseline(revision: str, pairs: int, arena: str, repeats: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        old = _unpack(revision, Path(tmp))
        runs = {"old": [], "new": []}
        for repeat in range(repeats):
            order = (("old", old), ("new", ROOT))
            for which, root in order if repeat % 2 == 0 else order[::-1]:  # neither always goes first
                env = {**os.environ, "PYTHONPATH": str(root)}
                args = [sys.executable, str(root / "benchmarks" / "wall_follow_speed.py"), "--pairs", str(pairs),
                        "--arena", arena] + (["--robots", "1"] if which == "new" else [])
                proc = subprocess.run(args, capture_output=True, text=True, env=env, cwd=root)
                if proc.returncode:
                    raise SystemExit(f"{which} benchmark failed:\n{proc.stderr}")
                runs[which].append(_factors(proc.stdout))
    print(f"one robot, {pairs} episode pairs, {repeats} runs of each version in turns (real-time factor, median "
          f"and range)")
    print(f"{'encoder':<11}{revision:>24}{'this tree':>24}{'ratio of medians':>18}")
    for encoder, _ in ENCODERS:
        old_f = [r[encoder] for r in runs["old"]]
        new_f = [r[encoder] for r in runs["new"]]
        cell = lambda f: f"{statistics.median(f):.1f}x [{min(f):.0f}, {max(f):.0f}]"  # noqa: E731
        print(f"{encoder:<11}{cell(old_f):>24}{cell(new_f):>24}"
              f"{statistics.median(new_f) / statistics.median(old_f):>17.3f}x")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pairs", type=int, default=12, help="explore+exploit episode pairs (default 12)")
    parser.add_argument("--arena", default="square")
    parser.add_argument("--robots", default="1,2", help="robot counts to measure (default 1,2)")
    parser.add_argument("--baseline", default=None, metavar="REV", help="measure git revision REV side by side")
    parser.add_argument("--repeats", type=int, default=5, help="with --baseline: runs of each version (default 5)")
    args = parser.parse_args(argv)
    if args.baseline:
        baseline(args.baseline, args.pairs, args.arena, args.repeats)
        return 0
    for robots in (int(n) for n in args.robots.split(",")):
        for encoder, target in ENCODERS:
            simulated, wall = measure(encoder, args.pairs, args.arena, robots)
            goal = f"(target >= {target}x)" if robots == 1 else f"({robots} robots, each learning)"
            label = encoder if robots == 1 else f"{encoder}:{robots}-robots"
            print(f"{label:20s} {simulated:7.1f} s simulated in {wall:6.2f} s: real-time factor "
                  f"{simulated / wall:6.1f}x {goal}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
