"""Real-time factor of the full wall-following loop: physics, sensing, XCS and teacher.

Runs explore+exploit episode pairs of ``wall_follow`` through the run's driver, one
ICS session per robot (teacher: wall_follower, with a budget), and prints simulated
seconds per wall-clock second, without the camera (IR encoder) and with a 64x48
camera image and its colour feature in the encoder (ir+camera), for one robot and
for two robots in one arena (each with its own learner and teacher).

``--baseline REV`` measures git revision REV of this repository in turns with this
tree (benchmarks/_side_by_side.py) and prints both and their ratio.

    python benchmarks/wall_follow_speed.py [--pairs 12] [--arena square] [--robots 1,2]
    python benchmarks/wall_follow_speed.py --baseline 12033b2 [--turns 5]
"""

from __future__ import annotations

import _one_thread  # noqa: F401, I001  (one thread per process: before numpy, MuJoCo and OpenCV)

import argparse
import time

from _side_by_side import Figure, add_options, forwarded, side_by_side

ENCODERS = (("ir", 100), ("ir+camera", 20))  # encoder, target real-time factor for one robot
FIGURES = tuple(Figure(f"{label} real-time factor", rf"^{label.replace('+', r'[+]')}\s.*real-time factor\s+([0-9.]+)x",
                       "higher")
                for label in ("ir", "ir+camera", "ir:2-robots", "ir+camera:2-robots"))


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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pairs", type=int, default=12, help="explore+exploit episode pairs (default 12)")
    parser.add_argument("--arena", default="square")
    parser.add_argument("--robots", default="1,2", help="robot counts to measure (default 1,2)")
    add_options(parser)
    parser.add_argument("--repeats", dest="turns", type=int, default=argparse.SUPPRESS,
                        help=argparse.SUPPRESS)  # the old name of --turns
    args = parser.parse_args(argv)
    if args.baseline:
        return side_by_side("wall_follow_speed.py", args.baseline, args.turns,
                            forwarded(argv, ("--baseline", "--turns", "--repeats")), FIGURES)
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
